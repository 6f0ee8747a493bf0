//! The `solve` command line as users' scripts call it: outputs, exit codes,
//! one-line errors for bad cases.
use flowlqr::bundle::Bundle;
use flowlqr::synthetic::Synthetic;
use std::path::Path;
use std::process::Command;

mod common;
use common::{solve, tmp, write};

#[test]
fn converged_run_writes_k_report_and_plot() {
    let d = tmp("ok");
    let b = Synthetic::default().bundle();
    write(&b, &d.join("bundle"));
    let out = d.join("out");
    let (code, err) = solve(&[
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--lambda",
        "1,10",
        "--method",
        "newton",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "--quiet must be quiet: {err}");
    for l in ["lambda_1", "lambda_10"] {
        let k = flowlqr::mtx::read(&out.join(l).join("K.mtx"))
            .unwrap()
            .into_dense();
        assert_eq!((k.nrows(), k.ncols()), (2, b.sizes().n()));
        let rep: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(l).join("report.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(rep["status"]["converged"], true);
        assert!(rep["final_rel_change"].as_f64().unwrap() < 1e-8);
        assert!(rep["steps"].as_array().unwrap().len() >= 2);
        assert!(std::fs::read_to_string(out.join(l).join("newton.svg"))
            .unwrap()
            .starts_with("<svg"));
    }
    // the second λ reuses the factorizations of the first
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lambda_10/report.json")).unwrap())
            .unwrap();
    let c = &rep["counts"];
    assert_eq!(
        c["factorizations_real"].as_u64().unwrap() + c["factorizations_complex"].as_u64().unwrap(),
        0,
        "{c}"
    );
    // summary.json: one row per λ with its own time, and the total
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rows = sum["lambdas"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[1]["dir"], "lambda_10");
    assert_eq!(rows[0]["converged"], true);
    let total = sum["seconds"]["total"].as_f64().unwrap();
    let own: Vec<f64> = rows
        .iter()
        .map(|r| r["seconds"].as_f64().unwrap())
        .collect();
    assert!(
        own.iter().all(|&t| t > 0.0) && own.iter().sum::<f64>() < total,
        "{own:?} vs {total}"
    );
    let rep10 = rep["seconds"]["lambda"].as_f64().unwrap();
    assert!(rep10 < rep["seconds"]["total_so_far"].as_f64().unwrap());
    // a second run with one λ into the same DIR: the earlier results go, with a note
    let (code, err) = solve(&[
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--lambda",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("held results of an earlier run"), "{err}");
    assert!(out.join("K.mtx").is_file() && out.join("report.json").is_file());
    assert!(!out.join("lambda_1").exists() && !out.join("lambda_10").exists());
    assert!(!out.join("summary.json").exists());
    // and back: no K.mtx or report.json left at the top beside lambda_<L>/
    let (code, err) = solve(&[
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--lambda",
        "1,10",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.join("K.mtx").exists() && !out.join("report.json").exists());
    assert!(out.join("summary.json").is_file() && out.join("lambda_10/K.mtx").is_file());
}

#[test]
fn not_converged_exits_1_and_still_writes() {
    let d = tmp("nc");
    write(&Synthetic::default().bundle(), &d.join("bundle"));
    let out = d.join("out");
    let (code, err) = solve(&[
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--max-newton",
        "1",
    ]);
    assert_eq!(code, 1, "{err}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(rep["status"]["converged"], false);
    assert!(rep["status"]["why"]
        .as_str()
        .unwrap()
        .contains("maximum of 1 Newton steps"));
    assert!(out.join("K.mtx").is_file());
}

/// The unstable eigenvalues (upper half plane) of a bundle's projected open
/// loop, by a dense eigensolver: the independent reference of the messages.
fn dense_unstable(b: &Bundle) -> Vec<faer::c64> {
    let (m, a, gt) = flowlqr::dense::dense_system(b);
    let mut v: Vec<faer::c64> = flowlqr::dense::manifold_eigenvalues(&m, &a, &gt)
        .unwrap()
        .into_iter()
        .filter(|l| l.re > 0.0 && l.im >= 0.0)
        .collect();
    v.sort_by(|x, y| y.re.total_cmp(&x.re));
    v
}

/// The first digits of the real part as the messages print it (`{:.6e}`).
fn leading(x: f64) -> String {
    format!("{x:.6e}")[..5].to_string()
}

fn one_line_error(args: &[&str], want: &str) {
    let (code, err) = solve(args);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(want), "'{err}' lacks '{want}'");
}

#[test]
fn rank_deficient_g_is_refused() {
    let d = tmp("rank");
    let mut b = Synthetic::default().bundle();
    // add a column equal to the sum of two others: no zero column, but rank deficient
    let g = b.g.as_ref().unwrap();
    let extra = g.add_scaled(1.0, g, 0.0);
    let (c0, c1) = (extra.col(0), extra.col(1));
    let mut rows: Vec<usize> = vec![];
    let mut cols: Vec<usize> = vec![];
    let mut vals: Vec<f64> = vec![];
    for j in 0..g.ncols {
        let (ri, vi) = g.col(j);
        rows.extend(ri);
        cols.extend(std::iter::repeat(j).take(ri.len()));
        vals.extend(vi);
    }
    for (ri, vi) in [c0, c1] {
        rows.extend(ri);
        cols.extend(std::iter::repeat(g.ncols).take(ri.len()));
        vals.extend(vi);
    }
    b.g = Some(flowlqr::sparse::Csc::from_triplets(
        g.nrows,
        g.ncols + 1,
        &rows,
        &cols,
        &vals,
    ));
    b.manifest.np = None;
    write(&b, &d.join("bundle"));
    one_line_error(
        &[
            d.join("bundle").to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
            "--quiet",
        ],
        "G does not have full column rank",
    );
}

#[test]
fn unstable_open_loop_bernoulli_start_initial_zero_and_a_bad_k0() {
    let d = tmp("k0");
    let b = Synthetic {
        sigma: 8.0,
        ..Default::default()
    }
    .bundle();
    write(&b, &d.join("bundle"));
    let bundle = d.join("bundle");
    let unstable = dense_unstable(&b);
    let top = leading(unstable[0].re);
    // --initial zero: refused within seconds, the eigenvalues named, no K
    let t = std::time::Instant::now();
    one_line_error(
        &[
            bundle.to_str().unwrap(),
            "--out",
            d.join("z").to_str().unwrap(),
            "--quiet",
            "--initial",
            "zero",
        ],
        &format!("the open loop is unstable, eigenvalues {top}"),
    );
    assert!(t.elapsed().as_secs_f64() < 10.0);
    assert!(!d.join("z/K.mtx").exists() && !d.join("z/report.json").exists());
    // by default RADI: from zero its shifts see the unstable Ritz values,
    // and it runs from zero all the same (it needs no stabilizing start),
    // their mirror images among its first shifts; with ten unstable pairs
    // it diverges, and the Bernoulli feedback of the open loop's spectrum
    // starts it again; the console says all of it
    let (code, err) = solve(&[
        bundle.to_str().unwrap(),
        "--out",
        d.join("r").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/report.json")).unwrap()).unwrap();
    assert_eq!(rep["method"], "radi");
    assert_eq!(rep["initial_feedback"]["source"], "bernoulli");
    assert_eq!(rep["closed_loop_stable"], true);
    assert!(
        err.contains("λ = 1: the open loop's Ritz values show it unstable (")
            && err.contains("RADI runs from zero"),
        "{err}"
    );
    assert!(
        err.contains("λ = 1: RADI from zero failed: RADI diverged"),
        "{err}"
    );
    assert!(
        err.contains("λ = 1: RADI from the Bernoulli feedback (open loop unstable, mirrored "),
        "{err}"
    );
    // Newton-ADI: the Bernoulli start, a stabilizing K
    let (code, err) = solve(&[
        bundle.to_str().unwrap(),
        "--out",
        d.join("o").to_str().unwrap(),
        "--quiet",
        "--method",
        "newton",
    ]);
    assert_eq!(code, 0, "{err}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o/report.json")).unwrap()).unwrap();
    assert_eq!(rep["initial_feedback"]["source"], "bernoulli");
    assert_eq!(
        rep["initial_feedback"]["moved"].as_array().unwrap().len(),
        unstable.len()
    );
    assert_eq!(rep["closed_loop_stable"], true);
    let open_top = rep["spectra"]["open_loop"]["eigenvalues"][0]["re"]
        .as_f64()
        .unwrap();
    assert!(
        (open_top - unstable[0].re).abs() < 1e-8 * unstable[0].re,
        "{open_top}"
    );
    assert!(
        rep["spectra"]["final"]["eigenvalues"][0]["re"]
            .as_f64()
            .unwrap()
            < 0.0
    );
    // RADI from zero and Newton-ADI from the Bernoulli feedback: the same
    // stabilizing solution by two independent ways
    let k = |dir: &str| {
        flowlqr::mtx::read(&d.join(dir).join("K.mtx"))
            .unwrap()
            .into_dense()
    };
    let (kr, kn) = (k("r"), k("o"));
    let e = (&kr - &kn).norm_l2() / kn.norm_l2();
    assert!(
        e < 1e-6,
        "K of RADI from zero vs Newton-ADI from Bernoulli: {e:.2e}"
    );
    // K0 = 0 given explicitly does not stabilize: the eigenvalues that stay
    let k0 = faer::Mat::<f64>::zeros(2, b.sizes().n());
    flowlqr::mtx::write_dense(&d.join("k0.mtx"), k0.as_ref(), "").unwrap();
    one_line_error(
        &[
            bundle.to_str().unwrap(),
            "--out",
            d.join("o2").to_str().unwrap(),
            "--quiet",
            "--k0",
            d.join("k0.mtx").to_str().unwrap(),
        ],
        &format!("K0 does not stabilize: the closed loop keeps the eigenvalues {top}"),
    );
}

#[test]
fn spectrum_subcommand_prints_a_table_and_writes_json_and_svg() {
    let d = tmp("spec");
    let b = Synthetic {
        sigma: 8.0,
        ..Default::default()
    }
    .bundle();
    write(&b, &d.join("bundle"));
    let out = Command::new(env!("CARGO_BIN_EXE_solve"))
        .args([
            "spectrum",
            d.join("bundle").to_str().unwrap(),
            "--count",
            "5",
            "--out",
        ])
        .arg(d.join("s"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("verdict: UNSTABLE"), "{table}");
    let top = leading(dense_unstable(&b)[0].re);
    assert!(table.contains(&format!("  {top}")), "{table}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s/spectrum.json")).unwrap()).unwrap();
    assert_eq!(rep["closed_loop_stable"], false);
    assert_eq!(rep["spectrum"]["eigenvalues"].as_array().unwrap().len(), 5);
    assert!(std::fs::read_to_string(d.join("s/spectrum.svg"))
        .unwrap()
        .starts_with("<svg"));
}

#[test]
fn bundle_without_output_is_refused() {
    let d = tmp("noout");
    let mut b = Synthetic::default().bundle();
    b.cc = None;
    b.cz = None;
    b.manifest.p = None;
    write(&b, &d.join("bundle"));
    one_line_error(
        &[
            d.join("bundle").to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
            "--quiet",
        ],
        "no output matrix",
    );
}

#[test]
fn bundle_without_inputs_is_refused_naming_the_control_groups() {
    let d = tmp("noin");
    let mut b = Synthetic::default().bundle();
    b.bz = faer::Mat::zeros(b.bz.nrows(), 0);
    b.bc = None;
    b.manifest.m = None;
    write(&b, &d.join("bundle"));
    one_line_error(
        &[
            d.join("bundle").to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
            "--quiet",
        ],
        "no inputs (Bz has 0 columns)",
    );
    one_line_error(
        &[
            d.join("bundle").to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
            "--quiet",
        ],
        "control1, control2",
    );
    assert!(!d.join("o").join("K.mtx").exists());
}

#[test]
fn every_bad_bundle_of_the_corpus_exits_2_with_one_line() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/bad_bundles");
    let text = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let (name, want) = line.split_once(" | ").unwrap();
        one_line_error(
            &[
                dir.join(name).to_str().unwrap(),
                "--out",
                tmp("corpus").to_str().unwrap(),
                "--quiet",
            ],
            want,
        );
    }
}

#[test]
fn bad_solver_options_are_refused_before_the_bundle_is_read() {
    let d = tmp("opts");
    // the bundle does not even exist: the options are checked first
    let bundle = d.join("missing");
    let out = d.join("o");
    for (flag, value, what) in [
        ("--forcing", "1.5", "--forcing must be in (0, 1)"),
        ("--adi-tol", "2", "--adi-tol must be in (0, 1)"),
        ("--newton-tol", "0", "--newton-tol must be in (0, 1)"),
        ("--arnoldi-plus", "0", "--arnoldi-plus must be at least 1"),
        ("--arnoldi-minus", "0", "--arnoldi-minus must be at least 1"),
        ("--num-shifts", "0", "--num-shifts must be at least 1"),
        ("--threads", "0", "--threads must be at least 1"),
        ("--omega-max", "nan", "--omega-max must be >= 0"),
        (
            "--spectrum-shifts",
            "0",
            "--spectrum-shifts must be at least 1",
        ),
        ("--spectrum-shift", "x", "--spectrum-shift: cannot read 'x'"),
        ("--lanes", "3", "--lanes must be 1 or 2, got 3"),
        ("--lanes", "0", "--lanes must be 1 or 2, got 0"),
    ] {
        one_line_error(
            &[
                bundle.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                flag,
                value,
                "--quiet",
            ],
            what,
        );
    }
    assert!(!out.exists(), "no output directory for refused options");
}

#[test]
fn a_closed_stderr_pipe_does_not_kill_the_run() {
    use std::io::{BufRead, BufReader};
    let d = tmp("pipe");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut child = Command::new(env!("CARGO_BIN_EXE_solve"))
        .arg(root.join("matrices/reactor-tiny"))
        .arg("--out")
        .arg(d.join("o"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // read the first line, then close the pipe as `| head -1` does
    let mut line = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "first line: {line}");
    assert!(d.join("o/K.mtx").is_file() && d.join("o/report.json").is_file());
}

#[test]
fn check_needs_no_out_and_prints_the_summary_to_stdout() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let o = Command::new(env!("CARGO_BIN_EXE_solve"))
        .arg(root.join("matrices/reactor-tiny"))
        .arg("--check")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = String::from_utf8_lossy(&o.stdout);
    // the counts as the matrix files' own size lines give them (read here,
    // apart from the program's reader): nv rows of Mz, np columns of G, nc
    // rows of Mc
    let size = |name: &str| -> (usize, usize) {
        let text = std::fs::read_to_string(root.join("matrices/reactor-tiny").join(name)).unwrap();
        let line = text
            .lines()
            .find(|l| !l.starts_with('%') && !l.trim().is_empty())
            .unwrap();
        let v: Vec<usize> = line
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        (v[0], v[1])
    };
    let (nv, np, nc) = (size("Mz.mtx").0, size("G.mtx").1, size("Mc.mtx").0);
    assert!(nv > 0 && np > 0 && nc > 0);
    let want = format!("nv = {nv}, np = {np}, nc = {nc}");
    assert!(out.contains(&want), "{want} not in {out}");
}

#[test]
fn help_lists_the_subcommands_and_help_study_works() {
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_solve"))
            .args(args)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    let (code, out) = run(&["--help"]);
    assert_eq!(code, Some(0));
    assert!(
        out.contains("Commands:") && out.contains("study") && out.contains("spectrum"),
        "{out}"
    );
    for sub in ["study", "spectrum"] {
        let (code, out) = run(&["help", sub]);
        assert_eq!(code, Some(0), "solve help {sub}");
        assert!(out.contains(&format!("Usage: solve {sub}")), "{out}");
    }
}

/// A machine's ceiling below the process itself (`FLOWLQR_MEMORY_CEILING`):
/// the cache keeps no factorization beside the next one, so every new one
/// evicts the last and the evictions are the memory's; the run still ends,
/// with the spectra's two lanes, at the same K and verdict. A ceiling that
/// cannot be read is refused in one line naming the variable.
#[test]
fn the_machine_ceiling_evicts_for_memory_and_keeps_the_answer() {
    let d = tmp("ceiling");
    let bundle = Path::new(env!("CARGO_MANIFEST_DIR")).join("../matrices/reactor-tiny");
    let run = |out: &str, ceiling: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_solve"));
        c.arg(&bundle)
            .arg("--out")
            .arg(d.join(out))
            .arg("--quiet")
            .env_remove("FLOWLQR_MEMORY_CEILING");
        if let Some(v) = ceiling {
            c.env("FLOWLQR_MEMORY_CEILING", v);
        }
        let o = c.output().unwrap();
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let report = |out: &str| common::json(&d.join(out).join("report.json"));
    let (code, err) = run("free", None);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run("tight", Some("1"));
    assert_eq!(code, 0, "{err}");
    let (free, tight) = (report("free"), report("tight"));
    assert_eq!(
        free["counts"]["evictions_for_memory"], 0,
        "{}",
        free["counts"]
    );
    let evicted = tight["counts"]["evictions_for_memory"].as_u64().unwrap();
    assert!(evicted > 0, "{}", tight["counts"]);
    assert_eq!(tight["counts"]["evictions"].as_u64(), Some(evicted));
    assert_eq!(tight["memory"]["memory_ceiling"], 1);
    let held = |r: &serde_json::Value| r["memory"]["peak_factor_bytes"].as_u64().unwrap();
    assert!(
        2 * held(&tight) < held(&free),
        "held {} under the ceiling against {} without",
        held(&tight),
        held(&free)
    );
    assert_eq!(tight["closed_loop_stable"], free["closed_loop_stable"]);
    assert_eq!(free["closed_loop_stable"], true);
    let rel = common::gain_difference(&d.join("free"), &d.join("tight"));
    assert!(rel < 1e-8, "K differs by {rel:.1e} under the ceiling");
    // a share of the machine's memory is read too (the machine tells here)
    let (code, err) = run("share", Some("50%"));
    assert_eq!(code, 0, "{err}");
    assert!(
        report("share")["memory"]["memory_ceiling"]
            .as_u64()
            .unwrap()
            > 1 << 20
    );
    for bad in ["abc", "0", "150%"] {
        let (code, err) = run("bad", Some(bad));
        assert_eq!(code, 2, "{bad}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.contains(&format!("FLOWLQR_MEMORY_CEILING={bad}")),
            "{err}"
        );
        assert!(!d.join("bad").join("K.mtx").exists());
    }
}

#[test]
fn the_memory_budget_bounds_the_factorizations_and_a_too_small_one_is_refused() {
    let d = tmp("budget");
    let bundle = Path::new(env!("CARGO_MANIFEST_DIR")).join("../matrices/reactor-tiny");
    let b = bundle.to_str().unwrap();
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![b, "--out", out.to_str().unwrap(), "--quiet", "--no-spectra"];
        args.extend_from_slice(extra);
        solve(&args)
    };
    let report = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
    };
    let (code, err) = run(&d.join("free"), &[]);
    assert_eq!(code, 0, "{err}");
    let free = report(&d.join("free"));
    let peak = free["memory"]["peak_factor_bytes"].as_u64().unwrap();
    assert_eq!(free["counts"]["evictions"], 0);
    // a third of what the free run held: factorizations are evicted before
    // new ones are made, the held bytes never exceed the budget, same K
    let budget = (peak / 3).to_string();
    let (code, err) = run(&d.join("tight"), &["--memory-budget", &budget]);
    assert_eq!(code, 0, "{err}");
    let tight = report(&d.join("tight"));
    assert!(
        tight["counts"]["evictions"].as_u64().unwrap() > 0,
        "{}",
        tight["counts"]
    );
    let held = tight["memory"]["peak_factor_bytes"].as_u64().unwrap();
    assert!(held <= peak / 3, "held {held} > budget {}", peak / 3);
    assert!(tight["memory"]["working_set_bytes"].as_u64().is_some());
    let k = |o: &str| {
        flowlqr::mtx::read(&d.join(o).join("K.mtx"))
            .unwrap()
            .into_dense()
    };
    let (k1, k2) = (k("free"), k("tight"));
    let rel = (&k1 - &k2).norm_l2() / k1.norm_l2();
    assert!(rel < 1e-8, "K differs by {rel:.1e} under the budget");
    // smaller than one factorization: refused, nothing written
    let (code, err) = run(&d.join("none"), &["--memory-budget", "4K"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("smaller than one factorization"), "{err}");
    assert!(!d.join("none").join("K.mtx").exists());
    // a count of factorizations: the plan as given and what it came to in
    // bytes; the same K
    let (code, err) = run(&d.join("count"), &["--memory-budget", "3x"]);
    assert_eq!(code, 0, "{err}");
    let count = report(&d.join("count"));
    let plan = count["options"]["memory_budget"].as_str().unwrap();
    assert!(plan.contains("room for 3 real factorizations"), "{plan}");
    let bytes = count["options"]["memory_budget_bytes"].as_u64().unwrap();
    let held = count["memory"]["peak_factor_bytes"].as_u64().unwrap();
    assert!(
        held <= bytes && bytes < 1 << 30,
        "held {held}, budget {bytes}"
    );
    let rel = (&k1 - &k("count")).norm_l2() / k1.norm_l2();
    assert!(rel < 1e-8, "K differs by {rel:.1e} with room for 3");
    // a count that cannot be: one line, exit 2
    for bad in ["0x", "x", "ax", "infx"] {
        let (code, err) = run(&d.join("bad"), &["--memory-budget", bad]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("--memory-budget"), "{err}");
    }
}

#[test]
fn method_radi_reaches_newtons_gain_and_refuses_a_k0() {
    let d = tmp("radi");
    let b = Synthetic::default().bundle();
    write(&b, &d.join("bundle"));
    let bundle = d.join("bundle");
    let run = |out: &str, extra: &[&str]| {
        let o = d.join(out);
        let mut args = vec![
            bundle.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--quiet",
            "--residual-tol",
            "1e-12",
        ];
        args.extend_from_slice(extra);
        solve(&args)
    };
    let (code, err) = run("newton", &["--method", "newton"]);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run("radi", &["--method", "radi"]);
    assert_eq!(code, 0, "{err}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("radi/report.json")).unwrap())
            .unwrap();
    assert_eq!(rep["method"], "radi");
    let steps = rep["radi_steps"].as_array().unwrap();
    assert!(steps.len() > 3);
    // the residual after every step, the rank growing, the shift used
    assert!(steps
        .windows(2)
        .all(|w| w[1]["rank"].as_u64() > w[0]["rank"].as_u64()));
    assert!(rep["final_residual"].as_f64().unwrap() <= 1e-12);
    assert_eq!(rep["closed_loop_stable"], true);
    let k = |o: &str| {
        flowlqr::mtx::read(&d.join(o).join("K.mtx"))
            .unwrap()
            .into_dense()
    };
    let (kn, kr) = (k("newton"), k("radi"));
    let rel = (&kn - &kr).norm_l2() / kn.norm_l2();
    assert!(rel < 1e-8, "RADI and Newton-ADI gains differ by {rel:.1e}");
    // a K0 without the X0 behind it cannot start RADI
    let k0 = d.join("newton/K.mtx");
    let (code, err) = run("bad", &["--method", "radi", "--k0", k0.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--k0") && err.contains("--method"), "{err}");
    let (code, err) = run("bad2", &["--method", "radi", "--newton-form", "kleinman"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--newton-form"), "{err}");
    // the default, auto: RADI, but Newton-ADI with a K0 or Newton's options
    let method = |out: &str, extra: &[&str]| {
        let (code, err) = run(out, extra);
        assert_eq!(code, 0, "{err}");
        let rep: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join(out).join("report.json")).unwrap(),
        )
        .unwrap();
        rep["method"].as_str().unwrap().to_string()
    };
    assert_eq!(method("auto", &[]), "radi");
    assert_eq!(method("auto_k0", &["--k0", k0.to_str().unwrap()]), "newton");
    assert_eq!(
        method("auto_kleinman", &["--newton-form", "kleinman"]),
        "newton"
    );
    let rel = (&kn - &k("auto")).norm_l2() / kn.norm_l2();
    assert!(
        rel < 1e-8,
        "the default run's gain differs from Newton-ADI's by {rel:.1e}"
    );
}

#[test]
fn simulate_writes_open_and_closed_loop_and_refuses_bad_input() {
    let d = tmp("simulate");
    let b = Synthetic {
        sigma: 0.4,
        ..Default::default()
    }
    .bundle();
    write(&b, &d.join("bundle"));
    let bundle = d.join("bundle");
    let out = d.join("out");
    let (code, err) = solve(&[
        bundle.to_str().unwrap(),
        "--out",
        d.join("k").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let k = d.join("k/K.mtx");
    let sim = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            bundle.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--t-end",
            "4",
            "--dt",
            "0.05",
        ];
        args.extend_from_slice(extra);
        solve(&args)
    };
    let (code, err) = sim(&["--k", k.to_str().unwrap(), "--every", "4"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "--quiet must be quiet: {err}");
    let p = b.sizes().p;
    for f in ["open.csv", "closed.csv"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let mut want = vec!["t".to_string(), "energy".into(), "u_norm".into()];
        want.extend((1..=p).map(|i| format!("y{i}")));
        assert_eq!(header, want);
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        // 80 steps, every 4th kept: t = 0, 0.2, ..., 4
        assert_eq!(rows.len(), 21, "{f}");
        assert!(
            (rows[0][1] - 1.0).abs() < 1e-12,
            "x0 is M-normalized: {}",
            rows[0][1]
        );
        assert!((rows[20][0] - 4.0).abs() < 1e-12);
        if f == "open.csv" {
            assert!(
                rows.iter().all(|r| r[2] == 0.0),
                "no control in the open loop"
            );
        } else {
            assert!(rows[0][2] > 0.0, "u = -K x0 is not zero");
        }
    }
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("simulation.json")).unwrap())
            .unwrap();
    let (open, closed) = (
        rep["open"]["growth_rate"].as_f64().unwrap(),
        rep["closed"]["growth_rate"].as_f64().unwrap(),
    );
    assert!(closed < open, "the feedback must damp: {closed} vs {open}");
    assert_eq!(rep["x0"]["source"], "rightmost");
    assert!(std::fs::read_to_string(out.join("simulation.svg"))
        .unwrap()
        .starts_with("<svg"));
    // without --k: no closed.csv left from the run before
    let (code, err) = sim(&["--x0", "random"]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.join("closed.csv").exists());
    // bad input: one line, exit 2, nothing written
    let bad = d.join("bad");
    for (extra, needle) in [
        (vec!["--dt", "0"], "--dt"),
        (vec!["--every", "0"], "--every"),
        (
            vec!["--x0", d.join("k/K.mtx").to_str().unwrap()],
            "initial state",
        ),
        (
            vec!["--k", bundle.join("Bz.mtx").to_str().unwrap()],
            "Bz.mtx",
        ),
    ] {
        let mut args = vec![
            "simulate",
            bundle.to_str().unwrap(),
            "--out",
            bad.to_str().unwrap(),
            "--quiet",
        ];
        args.extend(extra.iter().copied());
        let (code, err) = solve(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{needle}: {err}");
        assert!(!bad.join("open.csv").exists());
    }
}

/// Negative numbers reach the validators (issue 29): one line that names
/// the option and the value, exit 2, not clap's "unexpected argument".
#[test]
fn negative_numbers_get_the_validators_message() {
    let d = tmp("negative");
    let b = Synthetic::default().bundle();
    write(&b, &d.join("bundle"));
    let bs = d.join("bundle");
    let out = d.join("out");
    for (args, want) in [
        (vec!["--lambda", "-1"], "--lambda must be positive, got -1"),
        (
            vec!["--adi-tol", "-1"],
            "--adi-tol must be in (0, 1), got -1",
        ),
    ] {
        let mut a = vec![bs.to_str().unwrap(), "--out", out.to_str().unwrap()];
        a.extend(args);
        let (code, err) = solve(&a);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains(want) && !err.contains("unexpected argument"),
            "{err}"
        );
    }
    let (code, err) = solve(&[
        "simulate",
        bs.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dt",
        "-1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--dt must be positive, got -1"), "{err}");
    assert!(!out.join("K.mtx").exists());
}
