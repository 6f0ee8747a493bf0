//! `solve study` on the CI study file (the paper's five sets on the `tiny`
//! level): every report, figure and the results page are written, and the
//! page's verdicts on the paper's findings agree with the reports.
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn assemble_binary() -> PathBuf {
    let solve = PathBuf::from(env!("CARGO_BIN_EXE_solve"));
    let sib = solve.with_file_name(format!("assemble{}", std::env::consts::EXE_SUFFIX));
    if sib.is_file() {
        return sib;
    }
    // `cargo test -p solve` alone does not build the other binary
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let st = Command::new(env!("CARGO"))
        .args(["build", "--release", "-q", "-p", "assemble"])
        .current_dir(&root)
        .status()
        .unwrap();
    assert!(st.success());
    root.join("target/release/assemble")
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn ci_study_runs_and_reports_consistently() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::env::temp_dir().join(format!("flowlqr-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_solve"))
        .args([
            "study",
            root.join("studies/ci.json").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .env("FLOWLQR_ASSEMBLE", assemble_binary())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(1),
        "{err}"
    );
    let page = std::fs::read_to_string(out.join("results.md")).unwrap();
    for sec in [
        "## Sets and sizes",
        "## Fig. 2",
        "## Runs",
        "## Fig. 3",
        "## Reuse across λ",
        "## The paper's findings",
    ] {
        assert!(page.contains(sec), "results.md lacks {sec}");
    }
    for f in [
        "fig2_lambda_1.svg",
        "fig2_lambda_10.svg",
        "fig2_lambda_100.svg",
        "fig3a_adi_tol.svg",
        "fig3b_adi_steps.svg",
    ] {
        let s = std::fs::read_to_string(out.join("figures").join(f)).unwrap();
        assert!(
            s.starts_with("<svg") && (s.contains("polyline") || s.contains("<rect x")),
            "{f}: an SVG with curves (Fig. 2, 3a) or bars (Fig. 3b)"
        );
        assert!(page.contains(f), "results.md does not show {f}");
    }
    // verdicts against the reports, recomputed here
    let study = json(&out.join("study.json"));
    let newton = |set: &str, l: &str| -> usize {
        json(
            &out.join("runs")
                .join(set)
                .join(format!("lambda_{l}"))
                .join("report.json"),
        )["newton_steps"]
            .as_u64()
            .unwrap() as usize
    };
    let more_for_lambda = ["I", "II", "III", "IV", "V"]
        .iter()
        .all(|s| newton(s, "1") <= newton(s, "10") && newton(s, "10") <= newton(s, "100"));
    let f = study["findings"].as_array().unwrap();
    let verdict = |prefix: &str| {
        f.iter()
            .find(|x| x["claim"].as_str().unwrap().starts_with(prefix))
            .unwrap_or_else(|| panic!("no finding {prefix}"))["holds"]
            .as_bool()
            .unwrap()
    };
    assert_eq!(verdict("More Newton steps for larger λ"), more_for_lambda);
    let tols = ["1e-7", "1e-8", "1e-9"];
    let adi_avg: Vec<f64> = tols
        .iter()
        .map(|t| {
            json(&out.join("adi").join(format!("tol_{t}")).join("report.json"))["adi_steps_average"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert_eq!(
        verdict("A tighter tol_ADI"),
        adi_avg.windows(2).all(|w| w[1] >= w[0])
    );
    // every run converged to the normalized residual the ADI tolerance allows
    for r in study["runs"].as_array().unwrap() {
        assert!(r["converged"].as_bool().unwrap(), "{r}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
