//! The reactor mesh: conformity, exact area and boundary lengths, angle bounds,
//! locality of the refinement, numbering, Gmsh round trips and bad files.

use assemble::geometry::Reactor;
use assemble::gmsh::{self, Version};
use assemble::levels::{level, LEVELS};
use assemble::mesh::{Boundary, Mesh, Tag};
use assemble::numbering;
use assemble::refinement::{refine, refine_by_rules, Rule};
use std::path::Path;

/// V - E + T: 1 for a disc, 0 for a domain with one hole (the obstacle).
fn euler(m: &Mesh) -> i64 {
    let t = m.topology();
    m.vertices.len() as i64 - t.edges.len() as i64 + m.triangles.len() as i64
}

/// No vertex lies inside an edge (a hanging node), checked geometrically.
fn no_hanging_nodes(m: &Mesh) {
    let topo = m.topology();
    // vertices by position on a grid of buckets
    let h = 1e-9;
    let mut by_pos = std::collections::HashMap::new();
    for (i, p) in m.vertices.iter().enumerate() {
        by_pos.insert(((p[0] / h).round() as i64, (p[1] / h).round() as i64), i);
    }
    for [a, b] in &topo.edges {
        let (p, q) = (m.vertices[*a], m.vertices[*b]);
        let mid = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
        let k = ((mid[0] / h).round() as i64, (mid[1] / h).round() as i64);
        assert!(
            !by_pos.contains_key(&k),
            "hanging node at the midpoint of edge {a}-{b}"
        );
    }
}

fn check_exact_geometry(m: &Mesh, r: &Reactor) {
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(
        rel(m.area(), r.area()) < 1e-13,
        "area {} vs {}",
        m.area(),
        r.area()
    );
    for b in Boundary::ALL {
        let l = m.boundary_length(|t| t.kind == b);
        assert!(rel(l, r.boundary_length(b)) < 1e-13, "{b:?}: {l}");
    }
    for k in 1..=r.controls as u16 {
        let l = m.boundary_length(|t| t.control == Some(k));
        assert!(rel(l, r.control_length()) < 1e-13, "control{k}: {l}");
        // control segments lie on the inflow boundary
        assert!(m
            .boundary
            .iter()
            .all(|(_, t)| t.control.is_none() || t.kind == Boundary::Inflow));
    }
    assert!((0..m.triangles.len()).all(|t| m.area_of(t) > 0.0));
}

#[test]
fn default_reactor_has_the_papers_dimensions() {
    let r = Reactor::default();
    assert_eq!(r.inflow_channel().x1 - r.inflow_channel().x0, 3.0);
    assert_eq!(r.inflow_channel().y1 - r.inflow_channel().y0, 1.0);
    let c = r.chamber();
    let mut dims = [c.x1 - c.x0, c.y1 - c.y0];
    dims.sort_by(f64::total_cmp);
    assert_eq!(dims, [5.0, 7.0]);
    let o = r.obstacle();
    assert_eq!((o.x1 - o.x0, o.y1 - o.y0), (1.5, 1.5));
    assert_eq!(r.area(), 6.0 + 35.0 - 2.25);
}

#[test]
fn coarse_mesh_is_valid_and_exact() {
    let r = Reactor::default();
    let m = r.coarse_mesh().unwrap();
    m.check().unwrap();
    check_exact_geometry(&m, &r);
    assert_eq!(euler(&m), 0);
    assert!(
        m.triangles.len() < 200,
        "coarse mesh should have few triangles"
    );
}

#[test]
fn every_refinement_round_is_conforming_and_exact() {
    let r = Reactor::default();
    let lv = level("small").unwrap();
    let bound = r.coarse_mesh().unwrap().bisection_angle_bound();
    let mut rounds = 0;
    // round by round, with the same marking as refine_by_rules
    let mut m = r.coarse_mesh().unwrap();
    loop {
        let touch = m.touching(|t| t.kind == Boundary::Obstacle);
        let oc = r.outflow_channel();
        let marked: Vec<bool> = (0..m.triangles.len())
            .map(|t| {
                let c = m.centroid(t);
                let mut target = lv.global;
                if oc.contains(c) {
                    target = target.max(lv.outflow);
                }
                if touch[t] {
                    target = target.max(lv.obstacle);
                }
                m.generation[t] < target
            })
            .collect();
        if !marked.iter().any(|&x| x) {
            break;
        }
        let nt = m.triangles.len();
        refine(&mut m, &marked);
        rounds += 1;
        assert!(m.triangles.len() > nt);
        m.check().unwrap();
        check_exact_geometry(&m, &r);
        assert_eq!(euler(&m), 0);
        no_hanging_nodes(&m);
        assert!(m.quality().min_angle >= bound - 1e-9);
    }
    assert_eq!(rounds as u32, lv.obstacle);
}

#[test]
fn levels_keep_the_angle_bound_and_are_exact() {
    let r = Reactor::default();
    let bound = r.coarse_mesh().unwrap().bisection_angle_bound();
    // the coarse cells have aspect ratio <= 2: right triangles, atan(1/2)
    assert!(
        (bound - 0.5f64.atan().to_degrees()).abs() < 1e-9,
        "bound {bound}"
    );
    for name in ["coarse", "tiny", "small", "medium", "paper"] {
        let m = level(name).unwrap().build(&r).unwrap();
        let q = m.quality();
        assert!(q.min_angle >= bound - 1e-9, "{name}: {}", q.min_angle);
        assert!(
            q.max_angle <= 180.0 - 2.0 * bound + 1e-9,
            "{name}: {}",
            q.max_angle
        );
        check_exact_geometry(&m, &r);
        assert_eq!(euler(&m), 0);
    }
}

#[test]
fn refinement_is_local() {
    let r = Reactor::default();
    let coarse = r.coarse_mesh().unwrap();
    let lv = level("paper").unwrap();
    let m = lv.build(&r).unwrap();
    let oc = r.outflow_channel();
    let ic = r.inflow_channel();
    let ob = r.obstacle();
    let touch = m.touching(|t| t.kind == Boundary::Obstacle);
    for t in 0..m.triangles.len() {
        let c = m.centroid(t);
        let g = m.generation[t];
        assert!(g >= lv.global);
        if oc.contains(c) {
            assert!(
                g >= lv.outflow,
                "outflow channel triangle of generation {g}"
            );
        }
        if touch[t] {
            assert!(g >= lv.obstacle, "obstacle triangle of generation {g}");
        }
        // far from both refined regions only the global level
        if c[0] < ic.x1 - 1.0 {
            assert_eq!(g, lv.global, "inflow channel triangle at {c:?}");
        }
    }
    // the inflow channel's triangles multiply by 2^global exactly
    let count = |m: &Mesh, pred: &dyn Fn([f64; 2]) -> bool| {
        (0..m.triangles.len())
            .filter(|&t| pred(m.centroid(t)))
            .count()
    };
    let far = |c: [f64; 2]| c[0] < ic.x1 - 1.0;
    assert_eq!(count(&m, &far), count(&coarse, &far) << lv.global);
    // the outflow channel at least 2^outflow
    let inoc = |c: [f64; 2]| oc.contains(c);
    assert!(count(&m, &inoc) >= count(&coarse, &inoc) << lv.outflow);
    // the obstacle band is much finer than the chamber far away
    let h_near = (0..m.triangles.len())
        .filter(|&t| touch[t])
        .map(|t| m.area_of(t))
        .fold(0.0, f64::max);
    let h_far = (0..m.triangles.len())
        .filter(|&t| {
            let c = m.centroid(t);
            c[1] < 0.5 && c[0] > ob.x0 - 2.0 && c[0] < ob.x0
        })
        .map(|t| m.area_of(t))
        .fold(f64::INFINITY, f64::min);
    assert!(h_near * 64.0 < h_far, "near {h_near} far {h_far}");
}

#[test]
fn reverse_cuthill_mckee_reduces_bandwidth() {
    let r = Reactor::default();
    let lv = level("paper").unwrap();
    let mut m = r.coarse_mesh().unwrap();
    refine_by_rules(&mut m, &lv.rules(&r));
    let before = numbering::bandwidth(&m);
    let area = m.area();
    numbering::renumber(&mut m);
    let after = numbering::bandwidth(&m);
    m.check().unwrap();
    assert!((m.area() - area).abs() < 1e-12);
    assert!(after * 8 < before, "bandwidth {before} -> {after}");
}

#[test]
fn custom_geometry_and_levels() {
    let r = Reactor {
        chamber_length: 5.0,
        chamber_height: 7.0,
        channel_y: 3.0,
        obstacle_x: 1.75,
        obstacle_y: 2.75,
        controls: 3,
        hmax: 0.75,
        ..Default::default()
    };
    let m = level("2/4/6").unwrap().build(&r).unwrap();
    check_exact_geometry(&m, &r);
    assert_eq!(m.controls(), 3);
    assert!(level("nonsense").unwrap_err().to_string().contains("paper"));
    let bad = Reactor {
        obstacle_x: 6.0,
        ..Default::default()
    };
    assert!(bad
        .coarse_mesh()
        .unwrap_err()
        .to_string()
        .contains("obstacle"));
}

#[test]
fn level_names_include_the_paper() {
    let p = level("paper").unwrap();
    assert_eq!((p.global, p.outflow, p.obstacle), (3, 9, 11));
    assert!(LEVELS.windows(2).all(|w| w[0].obstacle <= w[1].obstacle));
}

fn boundary_set(m: &Mesh) -> Vec<([usize; 2], Tag)> {
    let mut b = m.boundary.clone();
    b.sort();
    b
}

#[test]
fn msh_round_trip_both_versions() {
    let r = Reactor::default();
    let m = level("tiny").unwrap().build(&r).unwrap();
    for v in [Version::V22, Version::V41] {
        let s = gmsh::to_string(&m, v);
        let back = gmsh::parse(Path::new("rt.msh"), &s).unwrap();
        assert_eq!(back.vertices, m.vertices, "{v:?}");
        assert_eq!(back.triangles, m.triangles, "{v:?}");
        assert_eq!(back.generation, m.generation, "{v:?}");
        assert_eq!(boundary_set(&back), boundary_set(&m), "{v:?}");
        // determinism
        assert!(
            gmsh::to_string(&back, v) == s,
            "{v:?}: rewritten file differs"
        );
    }
}

#[test]
fn users_mesh_is_relabelled_and_refined() {
    // a coarse mesh written with rotated vertex orders and clockwise triangles
    let r = Reactor::default();
    let mut m = r.coarse_mesh().unwrap();
    for (i, t) in m.triangles.iter_mut().enumerate() {
        t.rotate_left(i % 3);
    }
    let mut s = gmsh::to_string(&m, Version::V22);
    // flip the orientation of every triangle line in the file
    let mut out = String::new();
    let mut in_el = false;
    for line in s.lines() {
        if line == "$Elements" {
            in_el = true;
        } else if line == "$EndElements" {
            in_el = false;
        }
        let w: Vec<&str> = line.split_whitespace().collect();
        if in_el && w.len() == 8 && w[1] == "2" {
            out.push_str(&format!(
                "{} {} {} {} {} {} {} {}\n",
                w[0], w[1], w[2], w[3], w[4], w[5], w[7], w[6]
            ));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    s = out;
    let mut back = gmsh::parse(Path::new("user.msh"), &s).unwrap();
    assert!((0..back.triangles.len()).all(|t| back.area_of(t) > 0.0));
    back.label_longest_edge();
    refine_by_rules(&mut back, &[Rule::Everywhere(4)]);
    back.check().unwrap();
    check_exact_geometry(&back, &r);
    assert_eq!(back.triangles.len(), m.triangles.len() << 4);
}

fn parse_err(text: &str) -> String {
    let e = gmsh::parse(Path::new("bad.msh"), text)
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\n'), "multi-line error: {e}");
    assert!(e.contains("bad.msh"), "error does not name the file: {e}");
    e
}

const HEADER: &str = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";
const NAMES: &str = "$PhysicalNames\n2\n1 1 \"wall\"\n2 100 \"domain\"\n$EndPhysicalNames\n";
const NODES: &str = "$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 1 1 0\n4 0 1 0\n$EndNodes\n";

#[test]
fn malformed_and_unsupported_msh_get_one_line_errors() {
    let quad = format!("{HEADER}{NAMES}{NODES}$Elements\n1\n1 3 2 100 1 1 2 3 4\n$EndElements\n");
    let e = parse_err(&quad);
    assert!(e.contains("bad.msh:") && e.contains("quadrilateral"), "{e}");
    let tet = format!("{HEADER}{NAMES}{NODES}$Elements\n1\n1 4 2 100 1 1 2 3 4\n$EndElements\n");
    assert!(parse_err(&tet).contains("3-D"));
    let second =
        format!("{HEADER}{NAMES}{NODES}$Elements\n1\n1 9 2 100 1 1 2 3 4 1 2\n$EndElements\n");
    assert!(parse_err(&second).contains("higher-order"));
    // triangles without any boundary groups
    let tris = "$Elements\n2\n1 2 2 100 1 1 2 3\n2 2 2 100 1 1 3 4\n$EndElements\n";
    let e = parse_err(&format!("{HEADER}{NAMES}{NODES}{tris}"));
    assert!(
        e.contains("4 boundary edges are in no physical group"),
        "{e}"
    );
    // lines but no names at all
    let lines = "$Elements\n3\n1 1 2 1 1 1 2\n2 2 2 100 1 1 2 3\n3 2 2 100 1 1 3 4\n$EndElements\n";
    assert!(parse_err(&format!("{HEADER}{NODES}{lines}")).contains("$PhysicalNames"));
    // an unknown group name
    let names = "$PhysicalNames\n1\n1 1 \"symmetry\"\n$EndPhysicalNames\n";
    assert!(parse_err(&format!("{HEADER}{names}{NODES}{lines}")).contains("symmetry"));
    // 3-D node
    let nodes3 = "$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 1 1 0.5\n4 0 1 0\n$EndNodes\n";
    assert!(parse_err(&format!("{HEADER}{NAMES}{nodes3}{tris}")).contains("z = 0.5"));
    // a bad number, with its line
    let badnum = "$Nodes\n4\n1 0 0 0\n2 1 zero 0\n3 1 1 0\n4 0 1 0\n$EndNodes\n";
    assert!(parse_err(&format!("{HEADER}{NAMES}{badnum}{tris}")).contains("bad.msh:12:"));
    // truncated
    assert!(parse_err(&format!("{HEADER}{NAMES}$Nodes\n4\n1 0 0 0\n")).contains("end of file"));
    // binary and unknown versions
    assert!(parse_err("$MeshFormat\n4.1 1 8\n$EndMeshFormat\n").contains("binary"));
    assert!(parse_err("$MeshFormat\n3.0 0 8\n$EndMeshFormat\n").contains("version 3.0"));
    assert!(parse_err("hello\n").contains("$MeshFormat"));
    // a triangle referring to a missing node
    let missing = "$Elements\n1\n1 2 2 100 1 1 2 9\n$EndElements\n";
    assert!(parse_err(&format!("{HEADER}{NAMES}{NODES}{missing}")).contains("unknown node 9"));
    // an interior line in a boundary group
    let interior =
        "$Elements\n3\n1 1 2 1 1 1 3\n2 2 2 100 1 1 2 3\n3 2 2 100 1 1 3 4\n$EndElements\n";
    assert!(parse_err(&format!("{HEADER}{NAMES}{NODES}{interior}")).contains("interior edge"));
}

#[test]
fn msh41_from_gmsh_style_entities() {
    // a unit square as Gmsh 4.1 writes it: points, curves with physical tags, one surface
    let text = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n3\n1 1 \"inflow\"\n1 2 \"Wall\"\n1 3 \"control1\"\n$EndPhysicalNames\n\
$Entities\n1 2 1 0\n1 0 0 0 0\n1 0 0 0 0 1 0 2 1 3 0\n2 0 0 0 1 1 0 1 2 0\n1 0 0 0 1 1 0 0 2 1 2\n$EndEntities\n\
$Nodes\n2 4 1 4\n0 1 0 1\n1\n0 0 0\n2 1 0 3\n2\n3\n4\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n\
$Elements\n3 6 1 6\n1 1 1 1\n1 4 1\n1 2 1 3\n2 1 2\n3 2 3\n4 3 4\n2 1 2 2\n5 1 2 3\n6 1 3 4\n$EndElements\n";
    let m = gmsh::parse(Path::new("sq.msh"), text).unwrap();
    assert_eq!(m.vertices.len(), 4);
    assert_eq!(m.triangles.len(), 2);
    assert!((m.area() - 1.0).abs() < 1e-15);
    assert!((m.boundary_length(|t| t.kind == Boundary::Inflow) - 1.0).abs() < 1e-15);
    assert!((m.boundary_length(|t| t.control == Some(1)) - 1.0).abs() < 1e-15);
    assert!((m.boundary_length(|t| t.kind == Boundary::Wall) - 3.0).abs() < 1e-15);
}

#[test]
fn band_refinement_refines_near_the_obstacle_only() {
    let r = Reactor::default();
    let mut m = r.coarse_mesh().unwrap();
    let width = 0.3;
    refine_by_rules(
        &mut m,
        &[
            Rule::Everywhere(1),
            Rule::Band {
                kind: Boundary::Obstacle,
                width,
                k: 6,
            },
        ],
    );
    m.check().unwrap();
    check_exact_geometry(&m, &r);
    let ob = r.obstacle();
    let dist = |c: [f64; 2]| {
        let dx = (ob.x0 - c[0]).max(c[0] - ob.x1).max(0.0);
        let dy = (ob.y0 - c[1]).max(c[1] - ob.y1).max(0.0);
        (dx * dx + dy * dy).sqrt()
    };
    for t in 0..m.triangles.len() {
        let c = m.centroid(t);
        if dist(c) <= width - 1e-12 {
            assert!(
                m.generation[t] >= 6,
                "triangle at distance {} of generation {}",
                dist(c),
                m.generation[t]
            );
        }
        if dist(c) > 2.0 {
            assert!(
                m.generation[t] <= 2,
                "far triangle refined: {}",
                m.generation[t]
            );
        }
    }
}
