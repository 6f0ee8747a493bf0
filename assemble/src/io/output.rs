//! Writing what `assemble` computed: the bundle (matrices, manifest), the
//! mesh, the steady fields for ParaView, and the coordinates of every unknown.
//!
//! Besides the bundle's matrices the directory holds
//!
//! * `mesh.msh` — the mesh (Gmsh 4.1),
//! * `steady.vtu` — w, p and c_w on quadratic triangles (VTK type 22),
//! * `dofs_z.mtx` — nv x 3 array: x, y and the component (0 = x, 1 = y) of
//!   each velocity unknown, in the order of the rows of Mz,
//! * `dofs_c.mtx` — nc x 2 array: x, y of each concentration unknown,
//!
//! so that a row of K, split into its z and c parts, can be drawn as a field.

use crate::gmsh;
use crate::linearization::{Assembled, BundleMatrices, Params};
use crate::steady::SteadyFlow;
use crate::vtu::{Data, Grid, VTK_QUADRATIC_TRIANGLE};
use faer::Mat;
use flowlqr::bundle::Manifest;
use flowlqr::Result;
use std::path::Path;

/// The steady fields on the P2 nodes: velocity, and P1 pressure and
/// concentration interpolated linearly at the edge nodes.
pub fn write_steady_vtu(a: &Assembled, path: &Path) -> Result<()> {
    let gen: Vec<i32> = a.space.mesh.generation.iter().map(|&g| g as i32).collect();
    write_fields(
        &a.space,
        &a.flow.u,
        &a.flow.p,
        &a.cw,
        None,
        &[("generation", Data::Int(&gen))],
        path,
    )
}

/// Flow fields on the quadratic triangles of `space` (VTK type 22): the
/// velocity `u` (full vector), the P1 pressure `p` and concentration `c`
/// interpolated linearly at the edge nodes, optionally a second velocity-like
/// field (`extra`: name and full vector), and cell data.
pub fn write_fields(
    space: &crate::dofs::Space,
    u: &[f64],
    p: &[f64],
    c: &[f64],
    extra: Option<(&str, &[f64])>,
    cell_data: &[(&str, Data<'_>)],
    path: &Path,
) -> Result<()> {
    let s = space;
    let vec2 = |u: &[f64]| -> Vec<[f64; 2]> {
        (0..s.nnodes()).map(|n| [u[2 * n], u[2 * n + 1]]).collect()
    };
    let w = vec2(u);
    let x = extra.map(|(_, v)| vec2(v));
    let p1 = |f: &[f64]| -> Vec<f64> {
        let mut out = f.to_vec();
        for [x, y] in &s.topo.edges {
            out.push(0.5 * (f[*x] + f[*y]));
        }
        out
    };
    let (p, c) = (p1(p), p1(c));
    let cells = (0..s.mesh.triangles.len())
        .map(|t| {
            let n = s.p2_nodes(t);
            (
                VTK_QUADRATIC_TRIANGLE,
                vec![n[0], n[1], n[2], n[5], n[3], n[4]],
            )
        })
        .collect();
    let mut point_data = vec![
        ("velocity", Data::Vector(&w)),
        ("pressure", Data::Scalar(&p)),
        ("concentration", Data::Scalar(&c)),
    ];
    if let (Some((name, _)), Some(x)) = (extra, x.as_ref()) {
        point_data.push((name, Data::Vector(x)));
    }
    Grid {
        points: crate::vtu::Points::Plane(&s.nodes),
        cells,
        point_data,
        cell_data: cell_data.to_vec(),
    }
    .write(path)
}

/// Write the bundle directory. `manifest` carries parameters, provenance and
/// description; sizes, results and file names are filled in here.
pub fn write_bundle(a: &Assembled, dir: &Path, manifest: Manifest) -> Result<Manifest> {
    flowlqr::atomic::create_dir(dir)?;
    let s = &a.space;
    gmsh::write(&s.mesh, &dir.join("mesh.msh"), gmsh::Version::V41)?;
    write_steady_vtu(a, &dir.join("steady.vtu"))?;
    let dz = Mat::from_fn(s.vel_free_list.len(), 3, |i, k| {
        let full = s.vel_free_list[i];
        match k {
            2 => (full % 2) as f64,
            _ => s.nodes[full / 2][k],
        }
    });
    flowlqr::mtx::write_dense(
        &dir.join("dofs_z.mtx"),
        dz.as_ref(),
        "x, y, component of each velocity unknown (rows of Mz)",
    )?;
    let dc = Mat::from_fn(s.conc_free_list.len(), 2, |i, k| {
        s.mesh.vertices[s.conc_free_list[i]][k]
    });
    flowlqr::mtx::write_dense(
        &dir.join("dofs_c.mtx"),
        dc.as_ref(),
        "x, y of each concentration unknown (rows of Mc)",
    )?;
    let keys = [
        ("q", serde_json::json!(a.q)),
        ("drag", serde_json::json!(a.drag)),
        ("lift", serde_json::json!(a.lift)),
    ];
    let steady = (&a.flow, a.conc_residual);
    write_matrices(dir, manifest, &a.matrices, &a.params, &keys, steady)
}

/// The manifest of an assembly in either dimension and its bundle written
/// to `dir`: the sizes of `m`, the physical parameters, then `keys` (the
/// flux `q`, the forces, ...), the steady state's record (its Newton steps,
/// residuals and the concentration's residual) and the files beside the
/// matrices; returns the manifest as written.
pub(crate) fn write_matrices(
    dir: &Path,
    mut manifest: Manifest,
    m: &BundleMatrices,
    p: &Params,
    keys: &[(&str, serde_json::Value)],
    (flow, conc_residual): (&SteadyFlow, f64),
) -> Result<Manifest> {
    manifest.nv = Some(m.mz.nrows);
    manifest.np = Some(m.g.ncols);
    manifest.nc = Some(m.mc.nrows);
    manifest.m = Some(m.bz.ncols());
    manifest.mc = Some(0);
    manifest.p = Some(m.cz.nrows());
    for (k, v) in [
        ("Re", p.re),
        ("Sc", p.sc),
        ("penalty", p.penalty),
        ("inflow_peak", p.inflow_peak),
        ("h_in", p.h_in),
    ] {
        manifest.parameters.insert(k.into(), serde_json::json!(v));
    }
    let ex = &mut manifest.extra;
    for (k, v) in keys {
        ex.insert((*k).into(), v.clone());
    }
    ex.insert(
        "steady".into(),
        serde_json::json!({
            "newton": flow.history,
            "residual": flow.residual,
            "relative_residual": flow.relative_residual,
            "concentration_residual": conc_residual,
        }),
    );
    ex.insert(
        "files".into(),
        serde_json::json!({
            "mesh": "mesh.msh", "steady": "steady.vtu",
            "dofs_z": "dofs_z.mtx", "dofs_c": "dofs_c.mtx",
        }),
    );
    m.bundle(dir, manifest.clone()).writer(manifest).write(dir)
}
