//! Every file the project writes for other tools (.msh 2.2 and 4.1, .vtu) is
//! read by meshio (what FEniCS/DOLFINx users convert with, and ParaView's
//! route to .msh) and by Gmsh's own Python module, with the same information:
//! the counts, the physical groups, the generation of every triangle. Runs
//! where `python3` has `meshio` / `gmsh` (`pip install meshio gmsh`); says
//! SKIPPED where it has not.
use flowlqr::atomic::ScratchDir;
use flowlqr::reference::skip_notice;
use std::path::Path;
use std::process::Command;

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn python(script: &str, args: &[&Path]) -> serde_json::Value {
    let o = Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

const MESHIO: &str = r#"
import sys, json, warnings
warnings.simplefilter("ignore")
import meshio
out = []
for f in sys.argv[1:]:
    m = meshio.read(f)
    cells = {}
    for c in m.cells:
        cells[c.type] = cells.get(c.type, 0) + len(c.data)
    gen = None
    if "generation" in m.cell_data:
        gen = [float(x) for c, d in zip(m.cells, m.cell_data["generation"]) if c.type == "triangle" for x in d]
    elif "gmsh:geometrical" in m.cell_data and f.endswith(".msh"):
        gen = [float(x) - 1 for c, d in zip(m.cells, m.cell_data["gmsh:geometrical"]) if c.type == "triangle" for x in d]
    out.append({"points": len(m.points), "cells": cells, "generation": gen,
                "point_data": sorted(m.point_data), "cell_data": sorted(m.cell_data),
                "groups": sorted(m.field_data)})
print(json.dumps(out))
"#;

const GMSH: &str = r#"
import sys, json
import gmsh
gmsh.initialize(["-noenv"])
gmsh.option.setNumber("General.Terminal", 0)
out = []
for f in sys.argv[1:]:
    gmsh.open(f)
    tri = gmsh.model.mesh.getElements(2)[1]
    lines = gmsh.model.mesh.getElements(1)[1]
    names = sorted(gmsh.model.getPhysicalName(d, t) for d, t in gmsh.model.getPhysicalGroups())
    nodes = gmsh.model.mesh.getNodes()[0]
    views = gmsh.view.getTags()
    gen = None
    if len(views) > 0:
        _, tags, data, _, _ = gmsh.view.getModelData(views[0], 0)
        by_tag = dict(zip([int(t) for t in tags], [d[0] for d in data]))
        gen = [by_tag[int(t)] for t in tri[0]]
    out.append({"nodes": len(nodes), "triangles": int(sum(len(t) for t in tri)),
                "lines": int(sum(len(t) for t in lines)), "groups": names, "generation": gen})
    gmsh.clear()
gmsh.finalize()
print(json.dumps(out))
"#;

fn run_assemble(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_assemble"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn meshio_and_gmsh_read_every_file_we_write() {
    let has_meshio = python_has("meshio");
    let has_gmsh = python_has("gmsh");
    if !has_meshio {
        skip_notice("other_tools: python3 has no meshio (pip install meshio): .msh/.vtu not checked with meshio");
    }
    if !has_gmsh {
        skip_notice(
            "other_tools: python3 has no gmsh (pip install gmsh): .msh not checked with Gmsh",
        );
    }
    if !has_meshio && !has_gmsh {
        return;
    }
    let d = ScratchDir::new("other-tools");
    let (m22, m41, vtu) = (d.join("m22.msh"), d.join("m41.msh"), d.join("mesh.vtu"));
    for (f, v) in [(&m22, "2.2"), (&m41, "4.1")] {
        run_assemble(&[
            "mesh",
            "--level",
            "small",
            "--format",
            v,
            "--out",
            f.to_str().unwrap(),
            "-q",
        ]);
    }
    run_assemble(&[
        "mesh",
        "--level",
        "small",
        "--out",
        vtu.to_str().unwrap(),
        "-q",
    ]);
    let bundle = d.join("b");
    run_assemble(&["--level", "coarse", "--out", bundle.to_str().unwrap(), "-q"]);
    // what we know the files hold
    let ours = assemble::gmsh::read_file(&m41).unwrap().mesh;
    let c = ours.counts();
    let lines = ours.boundary.len();
    let max_gen = *ours.generation.iter().max().unwrap() as f64;
    assert!(max_gen >= 3.0, "the small level is refined");
    let gen: Vec<f64> = ours.generation.iter().map(|&g| g as f64).collect();
    // our own reader gets the same generations back from 2.2
    let back = assemble::gmsh::read_file(&m22).unwrap();
    assert!(back.labelled);
    assert_eq!(back.mesh.generation, ours.generation);
    let groups = [
        "control1", "control2", "domain", "inflow", "obstacle", "outflow", "wall",
    ];
    if has_meshio {
        let steady = bundle.join("steady.vtu");
        let r = python(
            MESHIO,
            &[&m22, &m41, &vtu, &steady, &bundle.join("mesh.msh")],
        );
        for (k, f) in ["m22.msh", "m41.msh"].iter().enumerate() {
            let x = &r[k];
            assert_eq!(x["points"], c.vertices, "{f}");
            assert_eq!(x["cells"]["triangle"], c.triangles, "{f}");
            // 2.2 writes a control segment once per group it belongs to
            assert!(
                x["cells"]["line"].as_u64().unwrap() as usize >= lines,
                "{f}"
            );
            let g: Vec<f64> = serde_json::from_value(x["generation"].clone()).unwrap();
            assert_eq!(g, gen, "{f}: generation per triangle");
            let names: Vec<String> = serde_json::from_value(x["groups"].clone()).unwrap();
            for n in groups {
                assert!(
                    names.iter().any(|s| s == n),
                    "{f}: group {n} missing: {names:?}"
                );
            }
        }
        let v = &r[2];
        assert_eq!(v["points"], c.vertices);
        assert_eq!(v["cells"]["triangle"], c.triangles);
        let cd: Vec<String> = serde_json::from_value(v["cell_data"].clone()).unwrap();
        assert!(
            cd.iter().any(|s| s == "generation"),
            "mesh.vtu cell data {cd:?}"
        );
        let s = &r[3];
        let pd: Vec<String> = serde_json::from_value(s["point_data"].clone()).unwrap();
        assert!(!pd.is_empty(), "steady.vtu has no point data");
        assert!(
            s["cells"]["triangle6"].as_u64().unwrap_or(0) > 0
                || s["cells"]["triangle"].as_u64().unwrap_or(0) > 0,
            "{s}"
        );
        let b = &r[4];
        assert!(b["generation"].is_array(), "the bundle's mesh.msh: {b}");
    }
    if has_gmsh {
        let r = python(GMSH, &[&m22, &m41]);
        for (k, f) in ["m22.msh", "m41.msh"].iter().enumerate() {
            let x = &r[k];
            assert_eq!(x["nodes"], c.vertices, "{f}");
            assert_eq!(x["triangles"], c.triangles, "{f}");
            assert!(x["lines"].as_u64().unwrap() as usize >= lines, "{f}");
            let names: Vec<String> = serde_json::from_value(x["groups"].clone()).unwrap();
            assert_eq!(names, groups, "{f}");
        }
        // 4.1: the generation view, element by element
        let g: Vec<f64> = serde_json::from_value(r[1]["generation"].clone()).unwrap();
        assert_eq!(g, gen, "Gmsh's view of m41.msh");
    }
}
