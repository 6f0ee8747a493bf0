//! The MUMPS back end over MPI (`--lu mumps`, feature `mumps`): the gains,
//! spectra and simulations of the test bundles on 1, 2 and 3 ranks against
//! the default engine and the dense reference, and the error paths (a
//! singular matrix, a working memory too small, a rank killed mid-run, a
//! launch on several ranks without `--lu mumps`).
//!
//! Run with `cargo test --release -p solve --features mumps --test
//! distributed` where MPI's `mpirun` is installed (`.ci/run` does); a build
//! without the feature checks the one-line refusal of `--lu mumps`, and a
//! machine without `mpirun` skips with a notice.
mod common;

use common::{root, tmp};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[cfg(not(feature = "mumps"))]
#[test]
fn lu_mumps_without_the_feature_says_how_to_build_it() {
    let d = tmp("mumps-missing");
    let out = d.join("k");
    let (code, err) = common::solve(&[
        "matrices/reactor-tiny",
        "--out",
        out.to_str().unwrap(),
        "--lu",
        "mumps",
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("--features mumps"), "{err}");
    assert!(!out.join("K.mtx").exists());
    // (.ci/run runs the MUMPS tests in a second build with the feature)
    eprintln!(
        "NOTICE: the MUMPS back end's tests need the feature: \
         cargo test --release -p solve --features mumps --test distributed"
    );
}

/// `mpirun`, where installed.
#[allow(dead_code)]
fn mpirun() -> Option<PathBuf> {
    let found = Command::new("mpirun")
        .arg("--version")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .ok()?;
    found.status.success().then(|| PathBuf::from("mpirun"))
}

/// `(exit code, stderr)` of `mpirun -n RANKS solve ARGS`, killed (and the
/// test failed) after `limit`.
#[allow(dead_code)]
fn mpi_solve(ranks: usize, args: &[&str], limit: Duration) -> (i32, String) {
    let mut child = mpi_command(ranks, args).spawn().unwrap();
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code().unwrap_or(-1), err);
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("mpirun -n {ranks} solve {args:?} still running after {limit:?}: a hang");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[allow(dead_code)]
fn mpi_command(ranks: usize, args: &[&str]) -> Command {
    let mut c = Command::new("mpirun");
    c.current_dir(root())
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .args(["-n", &ranks.to_string()])
        .arg(env!("CARGO_BIN_EXE_solve"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// A dense matrix from a Matrix Market file (array or coordinate).
#[allow(dead_code)]
fn read_dense(p: &Path) -> faer::Mat<f64> {
    flowlqr::mtx::read(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .try_into_dense()
        .unwrap()
}

#[allow(dead_code)]
fn rel(a: &faer::Mat<f64>, b: &faer::Mat<f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    (a - b).norm_l2() / b.norm_l2()
}

#[cfg(feature = "mumps")]
mod with_mumps {
    use super::*;

    const LIMIT: Duration = Duration::from_secs(300);

    fn have_mpi() -> bool {
        if mpirun().is_none() {
            flowlqr::reference::skip_notice(
                "the MUMPS back end's tests: no mpirun on this machine (Debian: apt-get install openmpi-bin libopenmpi-dev)",
            );
            return false;
        }
        true
    }

    /// The gain a run wrote.
    fn gain(dir: &Path, equation: &str) -> faer::Mat<f64> {
        read_dense(&dir.join(if equation == "control" {
            "K.mtx"
        } else {
            "L.mtx"
        }))
    }

    /// K (control and filter, RADI and Newton-ADI) on MUMPS with 1, 2, 3
    /// ranks equals the default engine's to 1e-10, and the dense reference
    /// to 1e-8 (the synthetic coupled bundle and the reactor's tiny level).
    #[test]
    fn gains_on_one_two_and_three_ranks_equal_the_default_engines() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-gains");
        for bundle in ["matrices/synthetic-coupled", "matrices/reactor-tiny"] {
            let b = flowlqr::bundle::Bundle::load(&root().join(bundle)).unwrap();
            for equation in ["control", "filter"] {
                let reference = dense_reference(&b, equation);
                for method in ["radi", "newton"] {
                    let tight: &[&str] = if method == "radi" {
                        &["--residual-tol", "1e-13"]
                    } else {
                        &[
                            "--newton-tol",
                            "1e-13",
                            "--adi-tol",
                            "1e-13",
                            "--residual-tol",
                            "1e-13",
                        ]
                    };
                    let tag = format!("{}-{equation}-{method}", bundle.replace('/', "_"));
                    let base = d.join(format!("{tag}-default"));
                    let mut args = vec![
                        bundle,
                        "--quiet",
                        "--equation",
                        equation,
                        "--method",
                        method,
                        "--out",
                    ];
                    let base_s = base.to_str().unwrap().to_string();
                    let mut a = args.clone();
                    a.push(&base_s);
                    a.extend_from_slice(tight);
                    let (code, err) = common::solve(&a);
                    assert_eq!(code, 0, "{tag}: {err}");
                    let k_default = gain(&base, equation);
                    assert!(
                        rel(&k_default, &reference) < 1e-8,
                        "{tag}: default engine against dense {:.2e}",
                        rel(&k_default, &reference)
                    );
                    for ranks in [1, 2, 3] {
                        let out = d.join(format!("{tag}-mumps{ranks}"));
                        let out_s = out.to_str().unwrap().to_string();
                        args.truncate(7);
                        let mut a = args.clone();
                        a.push(&out_s);
                        a.extend_from_slice(tight);
                        a.extend_from_slice(&["--lu", "mumps"]);
                        let (code, err) = mpi_solve(ranks, &a, LIMIT);
                        assert_eq!(code, 0, "{tag} on {ranks} ranks: {err}");
                        let k = gain(&out, equation);
                        let (to_default, to_dense) = (rel(&k, &k_default), rel(&k, &reference));
                        eprintln!(
                            "{tag}, {ranks} rank(s): against the default engine {to_default:.2e}, against dense {to_dense:.2e}"
                        );
                        assert!(
                            to_default < 1e-10,
                            "{tag} on {ranks} ranks: {to_default:.2e}"
                        );
                        assert!(to_dense < 1e-8, "{tag} on {ranks} ranks: {to_dense:.2e}");
                        let r = common::json(&out.join("report.json"));
                        let op = r["operator"].as_str().unwrap();
                        let plural = if ranks == 1 { "rank" } else { "ranks" };
                        assert!(
                            op.contains("MUMPS") && op.contains(&format!("({ranks} {plural})")),
                            "{op}"
                        );
                    }
                }
            }
        }
    }

    /// The external NAVIER data at Re 300 (unstable; Newton-ADI from the
    /// bundle's K0 = Feed0): K on 2 ranks equals the default engine's to
    /// 1e-8 (skipped with a notice where ../shared/data is absent). Not
    /// 1e-10: this Riccati solution is ill-conditioned, both runs end at a
    /// normalized residual of 7e-16 and still differ by 2.3e-9, as much as
    /// the default engine with 12 and with 14 shifts does (2.2e-9, measured
    /// 2026-12-20).
    #[test]
    fn navier_re300_newton_from_feed0_on_two_ranks() {
        if !have_mpi() {
            return;
        }
        if !root()
            .join("../shared/data/nse-cylinder-lvl1/re300_A.mtx")
            .exists()
        {
            flowlqr::reference::skip_notice(
                "MUMPS on the NAVIER Re 300 data (solve/tests/distributed.rs): ../shared/data is absent",
            );
            return;
        }
        let d = tmp("mumps-re300");
        let tight = ["--newton-tol", "1e-13", "--adi-tol", "1e-13"];
        let (a, b) = (d.join("default"), d.join("mumps"));
        let common_args = ["matrices/nse-re300", "--quiet", "--method", "newton"];
        let (code, err) =
            common::solve(&[&common_args[..], &tight, &["--out", a.to_str().unwrap()]].concat());
        assert_eq!(code, 0, "{err}");
        let (code, err) = mpi_solve(
            2,
            &[
                &common_args[..],
                &tight,
                &["--out", b.to_str().unwrap(), "--lu", "mumps"],
            ]
            .concat(),
            LIMIT,
        );
        assert_eq!(code, 0, "{err}");
        let r = rel(&gain(&b, "control"), &gain(&a, "control"));
        eprintln!(
            "NAVIER Re 300, Newton-ADI from Feed0, 2 ranks: against the default engine {r:.2e}"
        );
        assert!(r < 1e-8, "{r:.2e}");
    }

    /// The dense reference gain (control K, or filter L as p x n rows: as the
    /// files are written, n x p for L).
    fn dense_reference(b: &flowlqr::bundle::Bundle, equation: &str) -> faer::Mat<f64> {
        use flowlqr::dense;
        let (m, a, gt) = dense::dense_system(b);
        let (bm, ct) = (dense::dense_b(b), dense::dense_ct(b));
        if equation == "control" {
            dense::reference_gain(&m, &a, &gt, &bm, &ct, 1.0).unwrap()
        } else {
            dense::reference_gain(&m, &a.transpose().to_owned(), &gt, &ct, &bm, 1.0)
                .unwrap()
                .transpose()
                .to_owned()
        }
    }

    /// `solve spectrum` and `solve simulate` on 2 ranks agree with the
    /// default engine (eigenvalues to 1e-10 relative, trajectories to 1e-10).
    #[test]
    fn spectrum_and_simulation_on_two_ranks_agree() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-spectrum");
        let k_dir = d.join("k");
        let k_s = k_dir.to_str().unwrap();
        let (code, err) = common::solve(&["matrices/reactor-tiny", "--quiet", "--out", k_s]);
        assert_eq!(code, 0, "{err}");
        let k = k_dir.join("K.mtx");
        let k = k.to_str().unwrap();
        let eig = |dir: &Path| -> Vec<(f64, f64)> {
            let s = common::json(&dir.join("spectrum.json"));
            s["spectrum"]["eigenvalues"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| (e["re"].as_f64().unwrap(), e["im"].as_f64().unwrap()))
                .collect()
        };
        let (a, b) = (d.join("s-default"), d.join("s-mumps"));
        let (a_s, b_s) = (a.to_str().unwrap(), b.to_str().unwrap());
        let args = [
            "spectrum",
            "matrices/reactor-tiny",
            "--k",
            k,
            "--count",
            "6",
        ];
        let (code, err) = common::solve(&[&args[..], &["--out", a_s]].concat());
        assert!(code == 0, "{err}");
        let (code, err) = mpi_solve(
            2,
            &[&args[..], &["--out", b_s, "--lu", "mumps"]].concat(),
            LIMIT,
        );
        assert!(code == 0, "{err}");
        let (ea, eb) = (eig(&a), eig(&b));
        assert!(ea.len() >= 6 && ea.len() == eb.len(), "{ea:?} {eb:?}");
        for (x, y) in ea.iter().zip(&eb) {
            let scale = x.0.hypot(x.1);
            assert!(
                (x.0 - y.0).hypot(x.1 - y.1) <= 1e-10 * scale,
                "{x:?} against {y:?}"
            );
        }
        let (a, b) = (d.join("t-default"), d.join("t-mumps"));
        let (a_s, b_s) = (a.to_str().unwrap(), b.to_str().unwrap());
        let args = [
            "simulate",
            "matrices/reactor-tiny",
            "--k",
            k,
            "--t-end",
            "2",
            "--quiet",
        ];
        let (code, err) = common::solve(&[&args[..], &["--out", a_s]].concat());
        assert!(code == 0, "{err}");
        let (code, err) = mpi_solve(
            2,
            &[&args[..], &["--out", b_s, "--lu", "mumps"]].concat(),
            LIMIT,
        );
        assert!(code == 0, "{err}");
        for f in ["open.csv", "closed.csv"] {
            let read = |p: PathBuf| -> Vec<Vec<f64>> {
                std::fs::read_to_string(p)
                    .unwrap()
                    .lines()
                    .skip(1)
                    .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
                    .collect()
            };
            let (ra, rb) = (read(a.join(f)), read(b.join(f)));
            assert_eq!(ra.len(), rb.len(), "{f}");
            assert!(ra.len() > 50, "{f}: {} rows", ra.len());
            let scale = ra.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = ra
                .iter()
                .flatten()
                .zip(rb.iter().flatten())
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(worst <= 1e-10 * scale, "{f}: {worst:.2e} of {scale:.2e}");
        }
    }

    /// `solve study` on 2 ranks: each of its solves runs on MUMPS over the 2
    /// ranks (its own mpirun), and the study's K equals a default study's.
    #[test]
    fn a_study_on_two_ranks_solves_on_mumps() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-study");
        let file = d.join("study.json");
        std::fs::write(
            &file,
            r#"{"title": "one set", "level": "tiny", "sets": [{"name": "V", "re": 10, "sc": 10}], "lambdas": [1]}"#,
        )
        .unwrap();
        let (a, b) = (d.join("default"), d.join("mumps"));
        let (code, err) = common::solve(&[
            "study",
            file.to_str().unwrap(),
            "--out",
            a.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let (code, err) = mpi_solve(
            2,
            &[
                "study",
                file.to_str().unwrap(),
                "--out",
                b.to_str().unwrap(),
                "--quiet",
                "--lu",
                "mumps",
            ],
            LIMIT,
        );
        assert_eq!(code, 0, "{err}");
        let find = |root: &Path| -> PathBuf {
            let mut todo = vec![root.to_path_buf()];
            while let Some(p) = todo.pop() {
                for e in std::fs::read_dir(&p).unwrap().flatten() {
                    if e.path().is_dir() {
                        todo.push(e.path());
                    } else if e.file_name() == "K.mtx" {
                        return p;
                    }
                }
            }
            panic!("no K.mtx under {}", root.display())
        };
        let (ka, kb) = (find(&a), find(&b));
        let op = common::json(&kb.join("report.json"))["operator"]
            .as_str()
            .unwrap()
            .to_string();
        assert!(op.contains("MUMPS") && op.contains("(2 ranks)"), "{op}");
        let r = rel(&gain(&kb, "control"), &gain(&ka, "control"));
        assert!(r < 1e-10, "{r:.2e}");
    }

    /// Out-of-core factors (`--mumps-ooc DIR`) give the same K, and MUMPS
    /// removes its files when the run ends.
    #[test]
    fn out_of_core_factors_give_the_same_gain() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-ooc");
        let (a, b, ooc) = (d.join("in-core"), d.join("ooc"), d.join("factors"));
        let args = ["matrices/reactor-tiny", "--quiet", "--lu", "mumps", "--out"];
        let (code, err) = mpi_solve(2, &[&args[..], &[a.to_str().unwrap()]].concat(), LIMIT);
        assert_eq!(code, 0, "{err}");
        let (code, err) = mpi_solve(
            2,
            &[
                &args[..],
                &[b.to_str().unwrap(), "--mumps-ooc", ooc.to_str().unwrap()],
            ]
            .concat(),
            LIMIT,
        );
        assert_eq!(code, 0, "{err}");
        let r = rel(&gain(&b, "control"), &gain(&a, "control"));
        assert!(r < 1e-12, "{r:.2e}");
        assert!(ooc.is_dir());
        assert_eq!(
            std::fs::read_dir(&ooc).unwrap().count(),
            0,
            "files left in {}",
            ooc.display()
        );
        // the MUMPS options without --lu mumps are refused
        let (code, err) = common::solve(&[
            "matrices/reactor-tiny",
            "--out",
            d.join("x").to_str().unwrap(),
            "--mumps-ooc",
            ooc.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("need --lu mumps"), "{err}");
    }

    /// A singular shifted matrix (G with a zero column) and a working memory
    /// too small end with exit 1 or 2, a one-line message naming the matrix
    /// and what to change, and no K.
    #[test]
    fn singular_matrix_and_small_memory_end_with_a_message() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-errors");
        let mut b = flowlqr::bundle::Bundle::load(&root().join("matrices/reactor-tiny")).unwrap();
        let g = b.g.as_mut().unwrap();
        let last = g.ncols - 1;
        for k in g.colptr[last]..g.colptr[last + 1] {
            g.vals[k] = 0.0;
        }
        let bad = d.join("singular");
        common::write(&b, &bad);
        let out = d.join("k1");
        let (code, err) = mpi_solve(
            2,
            &[
                bad.to_str().unwrap(),
                "--quiet",
                "--out",
                out.to_str().unwrap(),
                "--lu",
                "mumps",
            ],
            LIMIT,
        );
        let line = err.lines().find(|l| l.starts_with("error:")).unwrap_or("");
        assert!(code == 1 || code == 2, "{code}: {err}");
        assert!(line.contains("singular") || line.contains("rank"), "{err}");
        assert!(line.contains("saddle point") || line.contains("G"), "{err}");
        assert!(!out.join("K.mtx").exists());

        let out = d.join("k2");
        let (code, err) = mpi_solve(
            2,
            &[
                "matrices/reactor-tiny",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
                "--lu",
                "mumps",
                "--mumps-memory",
                "1",
            ],
            LIMIT,
        );
        let line = err.lines().find(|l| l.starts_with("error:")).unwrap_or("");
        assert_eq!(code, 1, "{err}");
        assert!(
            line.contains("--mumps-memory") && line.contains("MB"),
            "{err}"
        );
        assert!(line.contains("saddle point"), "{err}");
        assert!(!out.join("K.mtx").exists());
    }

    /// A rank killed mid-run ends the whole run (non-zero exit, a message)
    /// instead of leaving rank 0 waiting.
    #[test]
    fn a_rank_killed_mid_run_ends_the_run() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-kill");
        let out = d.join("k");
        // Newton-ADI that would run for minutes: ADI to an unreachable tolerance
        let args = [
            "matrices/reactor-tiny",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--method",
            "newton",
            "--no-inexact",
            "--adi-tol",
            "1e-300",
            "--max-adi",
            "1000000",
            "--lu",
            "mumps",
        ];
        let mut child = mpi_command(2, &args).spawn().unwrap();
        let t = Instant::now();
        // the rank-1 process: a descendant of mpirun with OMPI_COMM_WORLD_RANK=1
        let victim = loop {
            if let Some(p) = find_rank(child.id(), 1) {
                break p;
            }
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "rank 1 never started"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        std::thread::sleep(Duration::from_secs(3));
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before the kill"
        );
        Command::new("kill")
            .args(["-9", &victim.to_string()])
            .status()
            .unwrap();
        let t = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                panic!("the run hangs after rank 1 was killed");
            }
            std::thread::sleep(Duration::from_millis(100));
        };
        let mut err = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert!(!status.success(), "{err}");
        assert!(
            err.to_lowercase().contains("signal")
                || err.contains("killed")
                || err.contains("exited"),
            "{err}"
        );
        assert!(!out.join("K.mtx").exists());
    }

    /// The pid of the process with `OMPI_COMM_WORLD_RANK=rank` among the
    /// descendants of `parent`.
    fn find_rank(parent: u32, rank: usize) -> Option<u32> {
        let want = format!("OMPI_COMM_WORLD_RANK={rank}");
        let mut todo = vec![parent];
        while let Some(p) = todo.pop() {
            let children = std::fs::read_to_string(format!("/proc/{p}/task/{p}/children")).ok()?;
            for c in children
                .split_whitespace()
                .filter_map(|c| c.parse::<u32>().ok())
            {
                if let Ok(env) = std::fs::read(format!("/proc/{c}/environ")) {
                    if env.split(|&b| b == 0).any(|v| v == want.as_bytes()) {
                        return Some(c);
                    }
                }
                todo.push(c);
            }
        }
        None
    }

    /// Several ranks without `--lu mumps` are refused (each would solve
    /// alone), exit 2.
    #[test]
    fn several_ranks_without_lu_mumps_are_refused() {
        if !have_mpi() {
            return;
        }
        let d = tmp("mumps-refuse");
        let out = d.join("k");
        let (code, err) = mpi_solve(
            2,
            &[
                "matrices/reactor-tiny",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            LIMIT,
        );
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("without --lu mumps"), "{err}");
        assert!(!out.join("K.mtx").exists());
    }
}
