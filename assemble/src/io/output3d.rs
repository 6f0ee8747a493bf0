//! Writing what `assemble` computed on a tetrahedral domain: the bundle (the
//! same matrices and manifest keys as in 2-D), and beside it
//!
//! * `mesh.msh` — the domain (Gmsh 4.1, surface groups as read),
//! * `steady.vtu` — w, p and c_w on quadratic tetrahedra (VTK type 24),
//! * `dofs_z.mtx` — nv x 4 array: x, y, z and the component (0, 1, 2) of
//!   each velocity unknown, in the order of the rows of Mz,
//! * `dofs_c.mtx` — nc x 3 array: x, y, z of each concentration unknown.

use crate::fem::tet_flow::TetFlowSpace;
use crate::linearization3d::Assembled3;
use crate::vtu::{Data, Grid, Points, VTK_QUADRATIC_TETRA};
use faer::Mat;
use flowlqr::bundle::Manifest;
use flowlqr::Result;
use std::path::Path;

/// Flow fields on the quadratic tetrahedra of `s`: the velocity `u` (full
/// vector), the P1 pressure `p` and concentration `c` interpolated linearly
/// at the edge nodes, and optionally a second velocity-like field.
pub fn write_fields3(
    s: &TetFlowSpace,
    u: &[f64],
    p: &[f64],
    c: &[f64],
    extra: Option<(&str, &[f64])>,
    path: &Path,
) -> Result<()> {
    let nn = s.nnodes();
    let vec3 = |u: &[f64]| -> Vec<[f64; 3]> {
        (0..nn)
            .map(|n| [u[3 * n], u[3 * n + 1], u[3 * n + 2]])
            .collect()
    };
    let w = vec3(u);
    let x = extra.map(|(_, v)| vec3(v));
    let mut ends = vec![(0, 0); nn - s.nvert()];
    for (&(a, b), &n) in &s.space.edge_nodes {
        ends[n - s.nvert()] = (a, b);
    }
    let p1 = |f: &[f64]| -> Vec<f64> {
        let mut out = f.to_vec();
        out.extend(ends.iter().map(|&(a, b)| 0.5 * (f[a] + f[b])));
        out
    };
    let (p, c) = (p1(p), p1(c));
    let cells = s
        .space
        .p2
        .iter()
        .map(|n| (VTK_QUADRATIC_TETRA, n.to_vec()))
        .collect();
    let mut point_data = vec![
        ("velocity", Data::Vector3(&w)),
        ("pressure", Data::Scalar(&p)),
        ("concentration", Data::Scalar(&c)),
    ];
    if let (Some((name, _)), Some(x)) = (extra, x.as_ref()) {
        point_data.push((name, Data::Vector3(x)));
    }
    Grid {
        points: Points::Space(&s.space.nodes),
        cells,
        point_data,
        cell_data: vec![],
    }
    .write(path)
}

/// Write the bundle directory of a 3-D problem.
pub fn write_bundle3(a: &Assembled3, dir: &Path, manifest: Manifest) -> Result<Manifest> {
    flowlqr::atomic::create_dir(dir)?;
    let s = &a.space;
    crate::gmsh3d::write(&s.domain(), &dir.join("mesh.msh"))?;
    write_fields3(
        s,
        &a.flow.u,
        &a.flow.p,
        &a.cw,
        None,
        &dir.join("steady.vtu"),
    )?;
    let dz = Mat::from_fn(s.vel_free_list.len(), 4, |i, k| {
        let full = s.vel_free_list[i];
        match k {
            3 => (full % 3) as f64,
            _ => s.space.nodes[full / 3][k],
        }
    });
    flowlqr::mtx::write_dense(
        &dir.join("dofs_z.mtx"),
        dz.as_ref(),
        "x, y, z, component of each velocity unknown (rows of Mz)",
    )?;
    let dc = Mat::from_fn(s.conc_free_list.len(), 3, |i, k| {
        s.space.mesh.vertices[s.conc_free_list[i]][k]
    });
    flowlqr::mtx::write_dense(
        &dir.join("dofs_c.mtx"),
        dc.as_ref(),
        "x, y, z of each concentration unknown (rows of Mc)",
    )?;
    let keys = [
        ("dimension", serde_json::json!(3)),
        ("q", serde_json::json!(a.q)),
        ("drag", serde_json::json!(a.force[0])),
        ("lift", serde_json::json!(a.force[1])),
        ("side_force", serde_json::json!(a.force[2])),
        (
            "inflow_patches",
            serde_json::json!({"patches": a.inflow_patches.0, "rectangles": a.inflow_patches.1}),
        ),
    ];
    let steady = (&a.flow, a.conc_residual);
    crate::output::write_matrices(dir, manifest, &a.matrices, &a.params, &keys, steady)
}
