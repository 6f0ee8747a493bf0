//! `assemble mesh` as users' scripts call it.
mod common;

use common::{assemble as run, manifest};
use flowlqr::atomic::ScratchDir;
use std::process::Command;

fn tmp(tag: &str) -> ScratchDir {
    ScratchDir::new(&format!("assemble-cli-{tag}"))
}

#[test]
fn mesh_list_names_the_paper_level() {
    let (code, out, _) = run(&["mesh", "--list"]);
    assert_eq!(code, 0);
    let paper = out
        .lines()
        .find(|l| l.starts_with("paper"))
        .expect("paper level");
    let w: Vec<&str> = paper.split_whitespace().collect();
    assert_eq!(&w[1..4], &["3", "9", "11"]);
}

#[test]
fn mesh_writes_msh_and_vtu_deterministically() {
    let d = tmp("mesh");
    let (a, b, v) = (d.join("a.msh"), d.join("b.msh"), d.join("a.vtu"));
    let (code, out, err) = run(&[
        "mesh",
        "--level",
        "tiny",
        "--out",
        a.to_str().unwrap(),
        "--vtu",
        v.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for key in [
        "vertices",
        "triangles",
        "P2 velocity",
        "P1 pressure",
        "angles",
    ] {
        assert!(out.contains(key), "missing {key} in\n{out}");
    }
    let (code, _, _) = run(&["mesh", "--level", "tiny", "--out", b.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(
        std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
        "outputs differ"
    );
    let vtu = std::fs::read_to_string(&v).unwrap();
    assert!(vtu.contains("Name=\"generation\"") && vtu.contains("Name=\"boundary\""));
    // the written mesh reads back, refines, and reports the same counts at --refine 0
    let (code, out2, err) = run(&[
        "mesh",
        "--mesh",
        a.to_str().unwrap(),
        "--format",
        "2.2",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let tri = |s: &str| {
        s.lines()
            .find(|l| l.starts_with("triangles"))
            .unwrap()
            .to_string()
    };
    assert_eq!(tri(&out), tri(&out2));
    let (code, out3, err) = run(&[
        "mesh",
        "--mesh",
        b.to_str().unwrap(),
        "--refine",
        "2",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out3).unwrap();
    let n0: u64 = tri(&out)
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    // our file keeps its labelling: every triangle bisected twice, closure adds a few
    let nt = j["counts"]["triangles"].as_u64().unwrap();
    assert!(nt >= 4 * n0 && nt < 5 * n0, "{nt} vs {n0}");
    assert!((j["area"].as_f64().unwrap() - 38.75).abs() < 1e-10);
}

#[test]
fn bad_level_and_bad_mesh_exit_2_with_one_line() {
    let (code, _, err) = run(&["mesh", "--level", "huge"]);
    assert_eq!(code, 2);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("unknown level"));
    let d = tmp("bad");
    let f = d.join("quad.msh");
    std::fs::write(&f, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 1 0\n1 0 0 0 1 1 0 0 0\n$EndEntities\n$Nodes\n1 4 1 4\n2 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n$Elements\n1 1 1 1\n2 1 3 1\n1 1 2 3 4\n$EndElements\n").unwrap();
    let (code, _, err) = run(&["mesh", "--mesh", f.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("quad.msh:22:") && err.contains("quadrilateral"),
        "{err}"
    );
    let (code, _, err) = run(&["mesh", "--mesh", d.join("missing.msh").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.msh"));
}

#[test]
fn assemble_level_writes_a_bundle_that_solve_reads() {
    let d = tmp("asm");
    let out = d.join("bundle");
    let (code, _, err) = run(&[
        "--level",
        "coarse",
        "--re",
        "10",
        "--sc",
        "10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("steady") && err.contains("residual"),
        "no Newton log:\n{err}"
    );
    let man: serde_json::Value = manifest(&out);
    for k in [
        "drag",
        "lift",
        "q",
        "steady",
        "timing_s",
        "parameters",
        "provenance",
    ] {
        assert!(man.get(k).is_some(), "problem.json lacks {k}");
    }
    assert_eq!(man["parameters"]["Re"], serde_json::json!(10.0));
    let b = flowlqr::bundle::Bundle::load(&out).unwrap();
    assert_eq!(b.sizes().m, 2);
    // quiet: nothing on stderr
    let (code, _, err) = run(&[
        "--level",
        "coarse",
        "--out",
        d.join("q").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0);
    assert!(err.is_empty(), "{err}");
}

#[test]
fn assemble_refuses_bad_parameters_with_one_line() {
    let d = tmp("asmbad");
    for args in [
        vec!["--level", "coarse", "--re=-1", "--out"],
        vec!["--level", "nosuch", "--out"],
        vec!["--mesh", "/nonexistent.msh", "--out"],
    ] {
        let mut a = args.clone();
        let o = d.join("x");
        a.push(o.to_str().unwrap());
        let (code, _, err) = run(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(!o.join("problem.json").exists());
    }
    let (code, _, err) = run(&["--level", "coarse"]);
    assert_eq!(code, 2);
    assert!(err.contains("--out"));
}

#[test]
fn a_users_msh_assembles_like_the_level_it_came_from() {
    let d = tmp("usermesh");
    let msh = d.join("coarse.msh");
    let (code, _, err) = run(&[
        "mesh",
        "--level",
        "coarse",
        "--format",
        "2.2",
        "--out",
        msh.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let a = d.join("a");
    let b = d.join("b");
    assert_eq!(
        run(&[
            "--level",
            "coarse",
            "--re",
            "5",
            "--out",
            a.to_str().unwrap(),
            "-q"
        ])
        .0,
        0
    );
    let (code, _, err) = run(&[
        "--mesh",
        msh.to_str().unwrap(),
        "--re",
        "5",
        "--out",
        b.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let ja: serde_json::Value = manifest(&a);
    let jb: serde_json::Value = manifest(&b);
    for k in ["nv", "np", "nc", "m", "p"] {
        assert_eq!(ja[k], jb[k], "{k}");
    }
    for k in ["q", "drag", "lift"] {
        let (x, y) = (ja[k].as_f64().unwrap(), jb[k].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{k}: {x} vs {y}");
    }
}

#[test]
fn mesh_out_format_follows_the_extension() {
    let d = tmp("ext");
    let vtu = d.join("m.vtu");
    let (code, _, err) = run(&["mesh", "--level", "coarse", "--out", vtu.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(&vtu).unwrap().starts_with("<?xml"));
    let msh = d.join("m.msh");
    let (code, _, err) = run(&["mesh", "--level", "coarse", "--out", msh.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(&msh)
        .unwrap()
        .starts_with("$MeshFormat"));
    let bad = d.join("m.txt");
    let (code, _, err) = run(&["mesh", "--level", "coarse", "--out", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(".msh (Gmsh) or .vtu (ParaView)"), "{err}");
    assert!(!bad.exists());
}

#[test]
fn options_that_cannot_apply_are_errors() {
    let d = tmp("noapply");
    let msh = d.join("c.msh");
    let (code, _, err) = run(&["mesh", "--level", "coarse", "--out", msh.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let m = msh.to_str().unwrap();
    let out = d.join("b");
    let o = out.to_str().unwrap();
    for (args, named) in [
        (
            vec!["--mesh", m, "--controls", "3", "--out", o],
            "--controls",
        ),
        (
            vec!["--mesh", m, "--chamber-length", "5", "--out", o],
            "--chamber-length",
        ),
        (
            vec!["mesh", "--mesh", m, "--obstacle-size", "1", "--out", o],
            "--obstacle-size",
        ),
        (
            vec!["--level", "coarse", "--refine", "2", "--out", o],
            "--refine",
        ),
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?} was accepted: {err}");
        assert!(
            err.contains(named) && err.contains("cannot be used with"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?} wrote output");
    }
}

/// A Gmsh 2.2 mesh of ours with the control groups and their lines removed.
fn without_controls(text: &str) -> String {
    let mut out = Vec::new();
    let mut lines = text.lines();
    while let Some(l) = lines.next() {
        match l {
            "$PhysicalNames" => {
                let n: usize = lines.next().unwrap().trim().parse().unwrap();
                let kept: Vec<&str> = (0..n)
                    .map(|_| lines.next().unwrap())
                    .filter(|l| !l.contains("control"))
                    .collect();
                out.push(l.to_string());
                out.push(kept.len().to_string());
                out.extend(kept.iter().map(|s| s.to_string()));
            }
            "$Elements" => {
                let n: usize = lines.next().unwrap().trim().parse().unwrap();
                // 2.2 element line: id type ntags physical ...; control tags are 11, 12, ...
                let kept: Vec<&str> = (0..n)
                    .map(|_| lines.next().unwrap())
                    .filter(|l| {
                        let t: Vec<&str> = l.split_whitespace().collect();
                        t[3].parse::<u32>().unwrap() < 11 || t[3].parse::<u32>().unwrap() >= 100
                    })
                    .collect();
                out.push(l.to_string());
                out.push(kept.len().to_string());
                out.extend(kept.iter().map(|s| s.to_string()));
            }
            _ => out.push(l.to_string()),
        }
    }
    out.join("\n") + "\n"
}

#[test]
fn a_mesh_without_control_groups_gives_a_bundle_that_says_it_has_no_inputs() {
    let d = tmp("noctl");
    let msh = d.join("c.msh");
    let (code, _, err) = run(&[
        "mesh",
        "--level",
        "coarse",
        "--format",
        "2.2",
        "--out",
        msh.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let stripped = d.join("noctl.msh");
    let text = without_controls(&std::fs::read_to_string(&msh).unwrap());
    assert!(!text.contains("control"));
    std::fs::write(&stripped, text).unwrap();
    let out = d.join("b");
    let (code, _, err) = run(&[
        "--mesh",
        stripped.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    // said where the bundle is made, even with --quiet, and kept in problem.json
    assert!(
        err.contains("warning:") && err.contains("control1") && err.contains("m = 0"),
        "{err}"
    );
    let man: serde_json::Value = manifest(&out);
    assert!(man["warnings"][0].as_str().unwrap().contains("no inputs"));
    let b = flowlqr::bundle::Bundle::load(&out).unwrap();
    assert_eq!(b.sizes().m, 0);
}

/// `assemble simulate` refuses what it cannot run with one line and exit 2,
/// writing nothing: a bundle not written by `assemble`, a feedback of the
/// wrong size, a non-positive step; and a second run leaves no snapshot of
/// the first behind.
#[test]
fn simulate_refuses_bad_input_and_replaces_old_snapshots() {
    let d = tmp("simulate");
    let syn = d.join("syn");
    let (code, _, err) = run(&["synthetic", "--out", syn.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let out = d.join("out");
    let (code, _, err) = run(&[
        "simulate",
        syn.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("mesh.msh") && err.trim().lines().count() == 1,
        "{err}"
    );
    let b = d.join("b");
    let (code, _, err) = run(&[
        "--level",
        "coarse",
        "--re",
        "1",
        "--sc",
        "1",
        "--out",
        b.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    for (extra, needle) in [
        (
            vec![
                "--k".to_string(),
                b.join("Bz.mtx").to_str().unwrap().to_string(),
            ],
            "Bz.mtx",
        ),
        (vec!["--dt".into(), "0".into()], "--dt"),
    ] {
        let mut args = vec![
            "simulate".to_string(),
            b.to_str().unwrap().into(),
            "--out".into(),
            out.to_str().unwrap().into(),
            "--quiet".into(),
        ];
        args.extend(extra);
        let (code, _, err) = run(&args.iter().map(|s| s.as_str()).collect::<Vec<_>>());
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(needle) && err.trim().lines().count() == 1,
            "{err}"
        );
        assert!(!out.join("open.csv").exists());
    }
    let sim = |t: &str| {
        let (code, _, err) = run(&[
            "simulate",
            b.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--t-end",
            t,
            "--dt",
            "0.1",
            "--vtu-every",
            "1",
        ]);
        assert_eq!(code, 0, "{err}");
    };
    sim("0.4");
    assert!(out.join("open_00004.vtu").is_file());
    sim("0.2");
    assert!(out.join("open_00002.vtu").is_file() && !out.join("open_00004.vtu").exists());
    let csv = std::fs::read_to_string(out.join("open.csv")).unwrap();
    assert!(csv.starts_with("t,energy,drag,lift,q,u1,u2\n"), "{csv}");
}

/// Negative numbers reach the validators (issue 29): one line that names
/// the option and the value, exit 2, not clap's "unexpected argument".
#[test]
fn negative_numbers_get_the_validators_message() {
    let d = tmp("negative");
    let out = d.join("b");
    let (code, _, err) = run(&[
        "--level",
        "tiny",
        "--re",
        "-10",
        "--sc",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--re must be positive") && err.contains("-10"),
        "{err}"
    );
    assert!(!err.contains("unexpected argument"), "{err}");
    let (code, _, err) = run(&[
        "simulate",
        out.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dt",
        "-1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("must be positive") && !err.contains("unexpected argument"),
        "{err}"
    );
}

/// The README's example Gmsh mesh assembles as the README spells it: two
/// control arcs on the disc, the concentration, a converged steady state.
#[test]
fn readme_example_mesh_assembles() {
    let d = tmp("example-mesh");
    let out = d.join("mine");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let o = Command::new(env!("CARGO_BIN_EXE_assemble"))
        .current_dir(&root)
        .args([
            "--mesh",
            "matrices/meshes/channel-disc.msh",
            "--re",
            "20",
            "--sc",
            "1",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let b = flowlqr::bundle::Bundle::load(&out).unwrap();
    let s = b.sizes();
    assert_eq!(s.m, 2, "two control arcs on the disc");
    assert!(s.nv > 1000 && s.nc > 100, "{s:?}");
    assert!(err.contains("steady Navier-Stokes Re = 20:"), "{err}");
}

/// The cylinder's steady iteration prints the Reynolds number the user gave
/// (U_mean D / ν), not the internal 1/ν.
#[test]
fn cylinder_prints_the_users_reynolds_number() {
    let d = tmp("cyl-re");
    let (code, _, err) = run(&[
        "--geometry",
        "cylinder",
        "--level",
        "tiny",
        "--re",
        "100",
        "--out",
        d.join("c").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("steady Navier-Stokes Re = 100:"), "{err}");
    assert!(!err.contains("Re = 1000"), "{err}");
}

/// An --out below a file is refused before the mesh is built, for every
/// command that writes.
#[test]
fn unwritable_out_fails_before_the_work() {
    let d = tmp("unwritable");
    let f = d.join("a-file");
    std::fs::write(&f, "x").unwrap();
    let bad = f.join("out");
    let bad = bad.to_str().unwrap();
    let msh = f.join("m.msh");
    for args in [
        vec!["--level", "tiny", "--out", bad],
        vec!["synthetic", "--out", bad],
        vec!["mesh", "--level", "tiny", "--out", msh.to_str().unwrap()],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(
            err.lines().count(),
            1,
            "{args:?}: one line, nothing before: {err}"
        );
        assert!(err.contains("cannot write the outputs"), "{args:?}: {err}");
    }
}
