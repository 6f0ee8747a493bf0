//! 3-D Gmsh meshes as Gmsh writes them (`assemble::io::gmsh3d`): a box
//! meshed by Gmsh's Python module with physical surfaces `inflow`, `outflow`,
//! `wall` and a volume, in the formats 4.1 and 2.2. Skips with a notice
//! where python3 has no gmsh (`pip install gmsh`; `.ci/run` installs it).
use assemble::gmsh3d;
use assemble::tet_space::TetSpace;
use flowlqr::atomic::ScratchDir;
use std::process::Command;

const SCRIPT: &str = r#"
import sys, gmsh
gmsh.initialize(); gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.occ.addBox(0, 0, 0, 2.0, 0.5, 0.4); gmsh.model.occ.synchronize()
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.2)
inflow, outflow, wall = [], [], []
for (d, t) in gmsh.model.getEntities(2):
    x, y, z = gmsh.model.occ.getCenterOfMass(d, t)
    (inflow if x < 1e-9 else outflow if x > 2.0 - 1e-9 else wall).append(t)
gmsh.model.addPhysicalGroup(2, inflow, name="inflow")
gmsh.model.addPhysicalGroup(2, outflow, name="outflow")
gmsh.model.addPhysicalGroup(2, wall, name="wall")
gmsh.model.addPhysicalGroup(3, [1], name="fluid")
gmsh.model.mesh.generate(3)
for v in ("4.1", "2.2"):
    gmsh.option.setNumber("Mesh.MshFileVersion", float(v))
    gmsh.write(sys.argv[1] + "/box" + v + ".msh")
gmsh.finalize()
"#;

#[test]
fn a_gmsh_box_reads_in_both_formats_with_its_groups() {
    let has = Command::new("python3")
        .args(["-c", "import gmsh"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has {
        flowlqr::reference::skip_notice(
            "assemble/tests/mesh3d.rs: python3 has no gmsh (pip install gmsh): 3-D .msh reading not checked on Gmsh's files",
        );
        return;
    }
    let d = ScratchDir::new("mesh3d");
    let o = Command::new("python3")
        .args(["-c", SCRIPT, d.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut sizes = Vec::new();
    for v in ["4.1", "2.2"] {
        let m = gmsh3d::read(&d.join(format!("box{v}.msh"))).unwrap();
        let (nt, nf) = (m.mesh.tets.len(), m.faces.len());
        assert!(nt > 100, "{v}: {nt} tetrahedra");
        let space = TetSpace::new(m.mesh.clone());
        let vol: f64 = (0..nt).map(|t| space.geometry(t).volume).sum();
        assert!((vol - 0.4).abs() < 1e-12, "{v}: volume {vol}");
        // every face where its group says: inflow at x = 0, outflow at x = 2
        let area = |f: &[usize; 3]| {
            let p = f.map(|k| m.mesh.vertices[k]);
            let (a, b) = (
                [0, 1, 2].map(|c| p[1][c] - p[0][c]),
                [0, 1, 2].map(|c| p[2][c] - p[0][c]),
            );
            let n = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
        };
        let mut total = std::collections::BTreeMap::new();
        for (f, groups) in &m.faces {
            assert_eq!(groups.len(), 1, "{groups:?}");
            let x: Vec<f64> = f.iter().map(|&k| m.mesh.vertices[k][0]).collect();
            match groups[0].as_str() {
                "inflow" => assert!(x.iter().all(|&x| x.abs() < 1e-12)),
                "outflow" => assert!(x.iter().all(|&x| (x - 2.0).abs() < 1e-12)),
                "wall" => {}
                g => panic!("unexpected group {g}"),
            }
            *total.entry(groups[0].clone()).or_insert(0.0) += area(f);
        }
        assert!((total["inflow"] - 0.2).abs() < 1e-12, "{total:?}");
        assert!((total["outflow"] - 0.2).abs() < 1e-12);
        assert!((total["wall"] - 2.0 * (2.0 * 0.5 + 2.0 * 0.4)).abs() < 1e-12);
        sizes.push((nt, nf, m.mesh.vertices.len()));
    }
    assert_eq!(sizes[0], sizes[1], "the two formats of one mesh");
}
