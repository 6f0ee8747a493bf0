//! `assemble --level NAME --re RE --sc SC --out DIR`: the whole NAVIER side.

use crate::mesh_cmd::{Built, GeometryKind};
use crate::AssembleArgs;
use assemble::cylinder;
use assemble::linearization::{assemble, Assembled, Params};
use assemble::output::write_bundle;
use assemble::steady::SteadyOptions;
use flowlqr::bundle::{Manifest, Provenance};
use flowlqr::{Error, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::Instant;

pub fn run(a: &AssembleArgs) -> Result<()> {
    let (out, cylinder) = check_args(a)?;
    let t = Instant::now();
    let (mesh, level_name) = match crate::mesh_cmd::build_any(&a.source, !a.no_renumber)? {
        Built::Plane(m, name) => (m, name),
        Built::Space(d, name) => {
            let channel = a.source.geometry == GeometryKind::Cylinder3d && a.source.mesh.is_none();
            let t_mesh = t.elapsed().as_secs_f64();
            return crate::assemble3_cmd::run(a, out, d, &name, channel, t_mesh);
        }
    };
    let params = params_of(a, cylinder);
    params.validate()?;
    let bar = progress(a.quiet);
    let mut timing = serde_json::Map::new();
    let t_all = t;
    bar.set_prefix("mesh");
    timing.insert("mesh".into(), serde_json::json!(t.elapsed().as_secs_f64()));
    if !a.quiet {
        bar.suspend(|| {
            flowlqr::say!(
                "mesh {level_name}: {} vertices, {} triangles",
                mesh.vertices.len(),
                mesh.triangles.len()
            )
        });
    }
    bar.inc(1);
    bar.set_prefix("steady");
    // the continuation runs in 1/ν; the user's Reynolds number scales with it
    let mut log = steady_log(&bar, a.quiet, a.re / params.re);
    let t = Instant::now();
    let mut asm = assemble(mesh, &params, &mut log)?;
    if cylinder {
        // outputs: the vertical velocity at the wake probes
        asm.matrices.cz = assemble::linearization::probe_rows(&asm.space, &cylinder::PROBES)?;
        asm.matrices.cc = faer::Mat::zeros(cylinder::PROBES.len(), asm.matrices.mc.nrows);
    }
    let total = t.elapsed().as_secs_f64();
    timing.insert("steady".into(), serde_json::json!(asm.time_steady));
    timing.insert(
        "linearization".into(),
        serde_json::json!(asm.time_linearization),
    );
    timing.insert(
        "assembly_other".into(),
        serde_json::json!((total - asm.time_steady - asm.time_linearization).max(0.0)),
    );
    bar.inc(2);
    bar.set_prefix("writing");
    let t = Instant::now();
    let man = manifest_of(a, cylinder, &level_name, &asm);
    // the manifest is written last, so timing of the writing phase is measured up to it
    let mut man = write_bundle(&asm, out, man)?;
    timing.insert(
        "writing".into(),
        serde_json::json!(t.elapsed().as_secs_f64()),
    );
    if cylinder {
        cylinder_parameters(&mut man, a.re);
    }
    record_timing(&mut man, &timing, t_all.elapsed().as_secs_f64());
    flowlqr::atomic::write_bytes(&out.join("problem.json"), man.to_json().as_bytes())?;
    bar.inc(2);
    bar.finish_and_clear();
    if !a.quiet {
        print_summary(out, &asm, &timing);
    }
    Ok(())
}

/// The output directory, and whether the built-in cylinder is assembled;
/// errors for what is missing or contradicts it, before any work.
fn check_args(a: &AssembleArgs) -> Result<(&std::path::Path, bool)> {
    let out = a.out.as_ref().ok_or_else(|| {
        Error::Input(
            "assemble: give --out DIR (and --level NAME or --mesh FILE.msh; see --help)".into(),
        )
    })?;
    flowlqr::atomic::check_writable(out)?;
    if a.source.level.is_none() && a.source.mesh.is_none() {
        return Err(Error::Input(
            "assemble: give --level NAME (see `assemble mesh --list`) or --mesh FILE.msh".into(),
        ));
    }
    let cylinder = a.source.geometry == GeometryKind::Cylinder && a.source.mesh.is_none();
    let channel3 = a.source.geometry == GeometryKind::Cylinder3d && a.source.mesh.is_none();
    if cylinder && a.inflow_peak != 1.0 {
        return Err(Error::Input(
            "--inflow-peak: on the cylinder --re sets it (U_peak = 1.5 Re ν / D, ν = 1e-3, D = 0.1)".into(),
        ));
    }
    if channel3 && a.inflow_peak != 1.0 {
        return Err(Error::Input(
            "--inflow-peak: in the 3-D channel --re sets it (U_peak = 9/4 Re ν / D, ν = 1e-3, D = 0.1)".into(),
        ));
    }
    if (cylinder || channel3) && !(a.re > 0.0 && a.re.is_finite()) {
        return Err(Error::Input(format!("--re must be positive, got {}", a.re)));
    }
    Ok((out, cylinder))
}

/// The physical parameters: the cylinder's Re is the benchmark's
/// `U_mean D / ν` at `ν = 1e-3`, while `Params` take `1/ν` with the peak
/// inflow velocity.
fn params_of(a: &AssembleArgs, cylinder: bool) -> Params {
    Params {
        re: if cylinder { 1.0 / cylinder::NU } else { a.re },
        sc: a.sc,
        penalty: a.penalty,
        inflow_peak: if cylinder {
            cylinder::inflow_peak(a.re)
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

/// The progress bar of the five phases (hidden with `--quiet`).
fn progress(quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::with_draw_target(Some(5), ProgressDrawTarget::stderr());
    b.set_style(
        ProgressStyle::with_template("{prefix:>12} [{bar:20}] {pos}/{len} {msg}")
            .unwrap()
            .progress_chars("=> "),
    );
    b
}

/// A line per Newton iteration of the steady state, with the user's
/// Reynolds number (`re_of` converts the continuation's `1/ν` to it).
fn steady_log(
    bar: &ProgressBar,
    quiet: bool,
    re_of: f64,
) -> impl FnMut(&assemble::steady::NewtonStep) {
    let bar = bar.clone();
    move |s: &assemble::steady::NewtonStep| {
        if quiet {
            return;
        }
        let what = if s.stokes {
            "Stokes".to_string()
        } else {
            format!("Navier-Stokes Re = {}", (s.re * re_of * 1e9).round() / 1e9)
        };
        bar.suspend(|| {
            flowlqr::say!(
                "  steady {what}: iteration {} residual {:.3e}",
                s.iteration,
                s.residual
            )
        });
        bar.set_message(format!(
            "Newton {} residual {:.2e}",
            s.iteration, s.residual
        ));
    }
}

/// The manifest before the files are written: provenance, description, the
/// mesh and its counts, and a warning for a bundle without inputs.
fn manifest_of(a: &AssembleArgs, cylinder: bool, level_name: &str, asm: &Assembled) -> Manifest {
    let mut man = Manifest::new();
    man.provenance = Some(Provenance::of_this_process(
        "assemble",
        env!("CARGO_PKG_VERSION"),
    ));
    man.description = if cylinder {
        format!(
            "Linearized Navier-Stokes + diffusion-convection in the Schäfer-Turek channel with a cylinder: P2-P1 / P1, mesh {level_name}, Re = U_mean D / ν = {}, Sc = {}; outputs: vertical velocity at the wake probes {:?}",
            a.re, a.sc, cylinder::PROBES
        )
    } else {
        format!(
            "Linearized Navier-Stokes + diffusion-convection in the reactor (seed paper, Sect. 3): P2-P1 / P1, mesh {level_name}, Re = {}, Sc = {}",
            a.re, a.sc
        )
    };
    man.parameters
        .insert("mesh".into(), serde_json::json!(level_name));
    let c = asm.space.mesh.counts();
    man.extra.insert("mesh_counts".into(), serde_json::json!(c));
    if asm.matrices.bz.ncols() == 0 {
        // still a useful bundle (steady state, forces, simulation), but no
        // feedback can be computed for it: say so where it is made
        let w = "the mesh has no control segments (physical groups control1, control2, ... on the inflow boundary), so the bundle has no inputs (m = 0): `solve` cannot compute a feedback for it";
        flowlqr::say!("warning: {w}");
        man.extra.insert("warnings".into(), serde_json::json!([w]));
    }
    man
}

/// The built-in cylinder's parameters in the manifest: its Re (the
/// benchmark's), ν and the probes.
fn cylinder_parameters(man: &mut Manifest, re: f64) {
    let p = &mut man.parameters;
    p.insert("geometry".into(), serde_json::json!("cylinder"));
    p.insert("Re".into(), serde_json::json!(re));
    p.insert(
        "Re_definition".into(),
        serde_json::json!("U_mean D / nu, U_mean = 2/3 inflow_peak, D = 0.1"),
    );
    p.insert("nu".into(), serde_json::json!(cylinder::NU));
    p.insert("probes".into(), serde_json::json!(cylinder::PROBES));
}

/// Times and memory in the manifest: `timing_s` and `peak_rss_bytes` (kept
/// for scripts that read them) and, in the vocabulary of solve's reports,
/// `seconds` (with the `total`) and `peak_memory_bytes`.
pub(crate) fn record_timing(
    man: &mut Manifest,
    timing: &serde_json::Map<String, serde_json::Value>,
    total: f64,
) {
    man.extra
        .insert("timing_s".into(), serde_json::Value::Object(timing.clone()));
    man.extra.insert(
        "peak_rss_bytes".into(),
        serde_json::json!(flowlqr::report::peak_rss_bytes()),
    );
    let mut seconds = timing.clone();
    seconds.insert("total".into(), serde_json::json!(total));
    man.extra
        .insert("seconds".into(), serde_json::Value::Object(seconds));
    man.extra.insert(
        "peak_memory_bytes".into(),
        serde_json::json!(flowlqr::report::peak_rss_bytes()),
    );
}

/// The closing lines: sizes and functionals of the bundle, times by phase.
fn print_summary(
    out: &std::path::Path,
    asm: &Assembled,
    timing: &serde_json::Map<String, serde_json::Value>,
) {
    flowlqr::say!(
        "wrote bundle {}: nv = {}, np = {}, nc = {}, m = {}; q = {:.6e}, drag = {:.6e}, lift = {:.6e}",
        out.display(),
        asm.matrices.mz.nrows,
        asm.matrices.g.ncols,
        asm.matrices.mc.nrows,
        asm.matrices.bz.ncols(),
        asm.q,
        asm.drag,
        asm.lift
    );
    let f = |k: &str| timing.get(k).and_then(|v| v.as_f64()).unwrap_or(0.0);
    flowlqr::say!(
        "time: mesh {:.2} s, steady {:.2} s, linearization {:.2} s, writing {:.2} s; peak memory {:.0} MiB",
        f("mesh"),
        f("steady"),
        f("linearization"),
        f("writing"),
        flowlqr::report::peak_rss_bytes().unwrap_or(0) as f64 / 1048576.0
    );
}
