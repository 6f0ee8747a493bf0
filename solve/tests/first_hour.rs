//! What a new user meets in the first hour (issue 29): the README's commands
//! as it spells them, the console line that says what ran (method, start,
//! verdict), RADI's reports under names that fit it, outputs checked before
//! any work, and the error a bundle without its external data gives.
use flowlqr::synthetic::Synthetic;
use std::path::Path;
use std::process::Command;

mod common;
use common::{json, root, solve, tmp};

fn is_png(p: &Path) -> bool {
    std::fs::read(p).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

/// The closing line of λ (the last line that starts with `λ = L: ` and is
/// not a warning or a note).
fn run_line<'a>(err: &'a str, lambda: &str) -> &'a str {
    let head = format!("λ = {lambda}: ");
    err.lines()
        .rev()
        .find(|l| l.starts_with(&head) && l.contains("; wrote "))
        .unwrap_or_else(|| panic!("no closing line for λ = {lambda} in:\n{err}"))
}

fn shared_re300() -> bool {
    let ok = root()
        .join("../shared/data/nse-cylinder-lvl1/re300_A.mtx")
        .is_file();
    if !ok {
        flowlqr::reference::skip_notice(
            "../shared/data/nse-cylinder-lvl1 is absent: solve/tests/first_hour.rs skips the README's Re 300 commands",
        );
    }
    ok
}

/// The README's Re 300 command: RADI from zero (the bundle's K0 is not
/// used, and the note says so), its reports name what RADI did.
#[test]
#[ignore = "needs ../shared/data/nse-cylinder-lvl1; run with -- --include-ignored (.ci/run does where the data are)"]
fn readme_re300_radi_says_what_ran() {
    if !shared_re300() {
        return;
    }
    let d = tmp("re300");
    let out = d.join("re300");
    let (code, err) = solve(&["matrices/nse-re300", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("not from the bundle's K0"), "{err}");
    let line = run_line(&err, "1");
    assert!(
        line.starts_with("λ = 1: RADI from zero: converged in "),
        "{line}"
    );
    assert!(line.contains("closed loop stable"), "{line}");
    let rep = json(&out.join("report.json"));
    assert_eq!(rep["method"], "radi");
    assert_eq!(rep["initial_feedback"]["source"], "zero");
    // the stopping rule RADI used, not Newton's relative change
    let why = rep["status"]["why"].as_str().unwrap();
    assert!(
        why.contains("normalized residual") && why.contains("residual_tol 1e-10"),
        "{why}"
    );
    assert_eq!(rep["options"]["residual_tol"], 1e-10);
    let steps = rep["radi_steps"].as_array().unwrap();
    let last = steps.last().unwrap();
    assert_eq!(rep["iterations"], last["step"]);
    assert_eq!(rep["solution_rank"], last["rank"]);
    assert!(last["residual"].as_f64().unwrap() <= 1e-10);
    assert!(rep["iterations"].as_u64().unwrap() > 20);
    assert_eq!(rep["newton_steps"], 0, "the old key stays");
    for f in ["convergence.svg", "newton.svg"] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.contains("RADI"), "{f}");
        assert!(
            !svg.contains("relative change"),
            "{f}: RADI draws only its residual"
        );
    }
    assert!(is_png(&out.join("convergence.png")));
}

/// Newton-ADI on an unstable flow without K0: the console says that the run
/// from zero failed, that the open loop was unstable and which eigenvalues
/// the Bernoulli feedback moved, and the closing line names that start.
#[test]
fn newton_from_no_k0_says_the_bernoulli_start() {
    let d = tmp("bernoulli");
    let b = Synthetic {
        sigma: 8.0,
        ..Default::default()
    }
    .bundle();
    b.writer(b.manifest.clone())
        .write(&d.join("bundle"))
        .unwrap();
    let out = d.join("out");
    let (code, err) = solve(&[
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--method",
        "newton",
    ]);
    assert_eq!(code, 0, "{err}");
    let rep = json(&out.join("report.json"));
    let initial = &rep["initial_feedback"];
    assert_eq!(initial["source"], "bernoulli", "{err}");
    let moved = initial["moved"].as_array().unwrap();
    assert!(!moved.is_empty());
    assert!(err.contains("Newton-ADI from zero failed"), "{err}");
    let line = run_line(&err, "1");
    assert!(
        line.starts_with(
            "λ = 1: Newton-ADI from the Bernoulli feedback (open loop unstable, mirrored "
        ),
        "{line}"
    );
    // the eigenvalue it moved, as the report has it (four digits)
    let from = moved[0]["from"][0].as_f64().unwrap();
    assert!(from > 0.0);
    assert!(line.contains(&format!("{:.2}", from)[..3]), "{line}");
    assert!(line.contains("closed loop stable"), "{line}");
    assert_eq!(
        rep["status"]["why"]
            .as_str()
            .unwrap()
            .contains("newton_tol"),
        true
    );
    assert_eq!(rep["iterations"], rep["newton_steps"]);
}

/// A λ list: summary.json says per λ which method ran and how many of its
/// steps, besides the old Newton counts.
#[test]
fn summary_counts_the_methods_steps() {
    let d = tmp("summary");
    let b = Synthetic::default().bundle();
    b.writer(b.manifest.clone())
        .write(&d.join("bundle"))
        .unwrap();
    let out = d.join("out");
    let (code, err) = solve(&[
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--lambda",
        "1,100",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let sum = json(&out.join("summary.json"));
    for row in sum["lambdas"].as_array().unwrap() {
        assert_eq!(row["method"], "radi");
        let dir = out.join(row["dir"].as_str().unwrap());
        let rep = json(&dir.join("report.json"));
        let steps = rep["radi_steps"].as_array().unwrap();
        assert_eq!(row["iterations"], steps.last().unwrap()["step"]);
        assert!(row["iterations"].as_u64().unwrap() > 0);
        assert_eq!(row["solution_rank"], rep["solution_rank"]);
    }
}

/// An output directory that cannot be written is found before the bundle is
/// read or anything computed: one line, exit 2, for every command.
#[test]
fn unwritable_out_fails_before_the_work() {
    let d = tmp("unwritable");
    let b = Synthetic::default().bundle();
    let bundle = d.join("bundle");
    b.writer(b.manifest.clone()).write(&bundle).unwrap();
    let blocker = d.join("a-file");
    std::fs::write(&blocker, "not a directory").unwrap();
    let bad = blocker.join("out");
    let (bs, bad_s) = (bundle.to_str().unwrap(), bad.to_str().unwrap());
    let k = d.join("K.mtx");
    flowlqr::mtx::write_dense(
        &k,
        faer::Mat::<f64>::zeros(2, b.sizes().n()).as_ref(),
        "zero",
    )
    .unwrap();
    let ks = k.to_str().unwrap();
    let runs: Vec<Vec<&str>> = vec![
        vec![bs, "--out", bad_s],
        vec!["spectrum", bs, "--out", bad_s],
        vec!["simulate", bs, "--k", ks, "--out", bad_s],
    ];
    for args in runs {
        let (code, err) = solve(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        let first = err.lines().next().unwrap_or("");
        assert!(
            first.starts_with("error: ") && first.contains("cannot write the outputs"),
            "{args:?}: the first line must be the error: {err}"
        );
        assert_eq!(
            err.lines().count(),
            1,
            "{args:?}: nothing before or after: {err}"
        );
        assert!(!blocker.is_dir());
    }
    // a directory without write permission (not for root, who may write anyway)
    let ro = d.join("read-only");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // root may write into it anyway: then a directory no one may write
    // into, sysfs, stands in for it
    let ro_dir = if std::fs::write(ro.join("probe"), "x").is_ok() {
        Path::new("/sys/flowlqr-first-hour-out").to_path_buf()
    } else {
        ro.join("out")
    };
    let (code, err) = solve(&[bs, "--out", ro_dir.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("cannot write the outputs")
            && (err.contains("ermission") || err.contains("ead-only")),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// A manifest that names files outside its directory which are not there
/// (a fresh clone without ../shared/data): the error names the manifest,
/// says the data comes from elsewhere and what it is.
#[test]
fn missing_external_data_is_named() {
    let d = tmp("missing");
    let man = std::fs::read_to_string(root().join("matrices/nse-re300/problem.json")).unwrap();
    let man = man.replace("../../../shared/data", "../../no-such-place/data");
    std::fs::create_dir_all(d.join("b")).unwrap();
    std::fs::write(d.join("b/problem.json"), man).unwrap();
    let (code, err) = solve(&[
        d.join("b").to_str().unwrap(),
        "--out",
        d.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("matrix Mz: file not found"), "{err}");
    assert!(
        err.contains("problem.json") && err.contains("outside the bundle's directory"),
        "{err}"
    );
    assert!(err.contains("C-M.E.S.S. test data"), "{err}");
    assert!(!d.join("o").exists(), "nothing written");
}

/// Help texts say what runs: RADI is the default, its tolerance, the closed
/// loop each --equation means.
#[test]
fn help_says_what_runs() {
    let (_, _) = solve(&["--help"]);
    let o = Command::new(env!("CARGO_BIN_EXE_solve"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    let first = help.lines().next().unwrap();
    assert!(first.contains("RADI (default)"), "{first}");
    let rt = help.split("--residual-tol").nth(1).unwrap();
    assert!(rt[..400.min(rt.len())].contains("1e-10"), "{rt}");
    assert!(help.contains("convergence.svg"));
    let o = Command::new(env!("CARGO_BIN_EXE_solve"))
        .args(["help", "spectrum"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(
        help.contains("closed loop A - B K") && help.contains("closed loop A - L C"),
        "{help}"
    );
}

/// `solve spectrum --out` writes the figure as PNG too.
#[test]
fn spectrum_writes_png() {
    let d = tmp("spectrum");
    let b = Synthetic::default().bundle();
    b.writer(b.manifest.clone())
        .write(&d.join("bundle"))
        .unwrap();
    let out = d.join("sp");
    let (code, err) = solve(&[
        "spectrum",
        d.join("bundle").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(is_png(&out.join("spectrum.png")));
    assert!(out.join("spectrum.svg").is_file());
}
