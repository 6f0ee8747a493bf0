//! `assemble` on a 3-D domain (`--geometry cylinder3d --level NAME` or
//! `--mesh FILE.msh` with tetrahedra): steady state, linearization, bundle,
//! the same phases and files as in 2-D.

use crate::AssembleArgs;
use assemble::cylinder3d;
use assemble::linearization::Params;
use assemble::linearization3d::{assemble3, Assembled3, Outputs3};
use assemble::output3d::write_bundle3;
use assemble::steady::SteadyOptions;
use assemble::tet_domain::TetDomain;
use flowlqr::bundle::{Manifest, Provenance};
use flowlqr::Result;
use std::path::Path;
use std::time::Instant;

/// Assemble the bundle of `domain` (from `level_name`; `channel`: the
/// built-in DFG 3-D channel, whose Re is the benchmark's) into `out`.
pub fn run(
    a: &AssembleArgs,
    out: &Path,
    domain: TetDomain,
    level_name: &str,
    channel: bool,
    t_mesh: f64,
) -> Result<()> {
    let params = params_of(a, channel);
    params.validate()?;
    let t_all = Instant::now();
    if !a.quiet {
        let c = domain.counts();
        flowlqr::say!(
            "mesh {level_name}: {} vertices, {} tetrahedra, {} P2 velocity unknowns (before boundary conditions)",
            c.vertices,
            c.tetrahedra,
            c.p2_velocity
        );
    }
    let outputs = if channel {
        Outputs3::Probes {
            points: cylinder3d::PROBES.to_vec(),
            component: 1,
        }
    } else {
        Outputs3::Flux
    };
    let re_of = a.re / params.re;
    let quiet = a.quiet;
    let mut log = move |s: &assemble::steady::NewtonStep| {
        if quiet {
            return;
        }
        let what = if s.stokes {
            "Stokes".to_string()
        } else {
            format!("Navier-Stokes Re = {}", (s.re * re_of * 1e9).round() / 1e9)
        };
        flowlqr::say!(
            "  steady {what}: iteration {} residual {:.3e}",
            s.iteration,
            s.residual
        );
    };
    let asm = assemble3(domain, &params, &outputs, &mut log)?;
    let t = Instant::now();
    let man = manifest_of(a, channel, level_name, &asm);
    let mut man = write_bundle3(&asm, out, man)?;
    let t_write = t.elapsed().as_secs_f64();
    if channel {
        channel_parameters(&mut man, a.re, &asm);
    }
    let mut timing = serde_json::Map::new();
    for (k, v) in [
        ("mesh", t_mesh),
        ("steady", asm.time_steady),
        ("linearization", asm.time_linearization),
        ("writing", t_write),
    ] {
        timing.insert(k.into(), serde_json::json!(v));
    }
    crate::assemble_cmd::record_timing(&mut man, &timing, t_mesh + t_all.elapsed().as_secs_f64());
    flowlqr::atomic::write_bytes(&out.join("problem.json"), man.to_json().as_bytes())?;
    if !a.quiet {
        summary(out, &asm, channel, a.re, t_write);
    }
    Ok(())
}

/// The physical parameters (as in 2-D: `Params` take `1/ν` with the peak
/// inflow velocity; the channel's Re is `U_mean D / ν` at `ν = 1e-3`).
fn params_of(a: &AssembleArgs, channel: bool) -> Params {
    Params {
        re: if channel { 1.0 / cylinder3d::NU } else { a.re },
        sc: a.sc,
        penalty: a.penalty,
        inflow_peak: if channel {
            cylinder3d::inflow_peak(a.re)
        } else {
            a.inflow_peak
        },
        h_in: a.h_in,
        steady: SteadyOptions {
            tol: a.steady_tol,
            ..Default::default()
        },
    }
}

fn manifest_of(a: &AssembleArgs, channel: bool, level_name: &str, asm: &Assembled3) -> Manifest {
    let mut man = Manifest::new();
    man.provenance = Some(Provenance::of_this_process(
        "assemble",
        env!("CARGO_PKG_VERSION"),
    ));
    man.description = if channel {
        format!(
            "Linearized Navier-Stokes + diffusion-convection in the DFG 3-D channel with a cylinder (3D-1Z/3D-2Z geometry): P2-P1 / P1 on tetrahedra, mesh {level_name}, Re = U_mean D / ν = {}, Sc = {}; outputs: vertical velocity at the wake probes {:?}",
            a.re, a.sc, cylinder3d::PROBES
        )
    } else {
        format!(
            "Linearized Navier-Stokes + diffusion-convection on a 3-D mesh: P2-P1 / P1 on tetrahedra, mesh {level_name}, Re = {}, Sc = {}; output: the species' flux through the obstacle",
            a.re, a.sc
        )
    };
    man.parameters
        .insert("mesh".into(), serde_json::json!(level_name));
    man.extra.insert(
        "mesh_counts".into(),
        serde_json::json!(asm.space.domain().counts()),
    );
    if asm.matrices.bz.ncols() == 0 {
        let w = "the mesh has no control patches (surface groups control1, control2, ...), so the bundle has no inputs (m = 0): `solve` cannot compute a feedback for it";
        flowlqr::say!("warning: {w}");
        man.extra.insert("warnings".into(), serde_json::json!([w]));
    }
    man
}

/// The channel's parameters and its drag and lift coefficients.
fn channel_parameters(man: &mut Manifest, re: f64, asm: &Assembled3) {
    let p = &mut man.parameters;
    p.insert("geometry".into(), serde_json::json!("cylinder3d"));
    p.insert("Re".into(), serde_json::json!(re));
    p.insert(
        "Re_definition".into(),
        serde_json::json!("U_mean D / nu, U_mean = 4/9 inflow_peak, D = 0.1"),
    );
    p.insert("nu".into(), serde_json::json!(cylinder3d::NU));
    p.insert("probes".into(), serde_json::json!(cylinder3d::PROBES));
    man.extra.insert(
        "coefficients".into(),
        serde_json::json!({
            "c_D": cylinder3d::coefficient(asm.force[0], re),
            "c_L": cylinder3d::coefficient(asm.force[1], re),
            "definition": "2 F / (U_mean^2 D H), H = 0.41",
        }),
    );
}

fn summary(out: &Path, asm: &Assembled3, channel: bool, re: f64, t_write: f64) {
    let f = asm.force;
    flowlqr::say!(
        "wrote bundle {}: nv = {}, np = {}, nc = {}, m = {}; q = {:.6e}, drag = {:.6e}, lift = {:.6e}, side force = {:.3e}",
        out.display(),
        asm.matrices.mz.nrows,
        asm.matrices.g.ncols,
        asm.matrices.mc.nrows,
        asm.matrices.bz.ncols(),
        asm.q,
        f[0],
        f[1],
        f[2]
    );
    if channel {
        let reference = if re == 20.0 {
            format!(
                " (3D-1Z; reference c_D = {}, c_L = {})",
                cylinder3d::CD_3D1Z,
                cylinder3d::CL_3D1Z
            )
        } else {
            String::new()
        };
        flowlqr::say!(
            "c_D = {:.5}, c_L = {:.5}{reference}",
            cylinder3d::coefficient(f[0], re),
            cylinder3d::coefficient(f[1], re),
        );
    }
    flowlqr::say!(
        "time: steady {:.2} s, linearization {:.2} s, writing {:.2} s; peak memory {:.0} MiB",
        asm.time_steady,
        asm.time_linearization,
        t_write,
        flowlqr::report::peak_rss_bytes().unwrap_or(0) as f64 / 1048576.0
    );
}
