//! `assemble`: the NAVIER side of the pipeline. Writes bundles.
//!
//! * `assemble --level NAME --re RE --sc SC --out DIR` (or `--mesh FILE.msh`):
//!   mesh, steady state, linearization, bundle;
//! * `assemble mesh`: the reactor meshes and Gmsh files;
//! * `assemble import BUNDLE --out DIR` rewrites any bundle (foreign file
//!   names, gzip, symmetric storage) as a canonical one with default file names;
//! * `assemble synthetic`: small MAC test bundles.

/// `println!` that ends the process quietly when stdout is closed early
/// (`assemble mesh --list | head`) instead of panicking.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout(), $($t)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
        }
    }};
}

use clap::{Args, Parser, Subcommand};
use flowlqr::bundle::{Bundle, Provenance};
use std::path::PathBuf;
use std::process::ExitCode;

mod cmd;
use cmd::{assemble3_cmd, assemble_cmd, mesh_cmd, simulate_cmd};
use mesh_cmd::MeshArgs;

#[derive(Parser, Debug)]
#[command(name = "assemble", version, about = "Assemble a linearized flow model (Navier-Stokes + diffusion-convection, P2-P1 / P1) on the seed paper's reactor, the DFG cylinder channel (--geometry cylinder) or a Gmsh mesh (--mesh), and write it as a bundle",
    after_help = "Example: assemble --level tiny --re 10 --sc 10 --out out/reactor-tiny\n         assemble --geometry cylinder --level tiny --re 100 --out out/cyl100\nExit codes: 0 written, 1 the steady state did not converge, 2 bad input.",
    long_about = None, args_conflicts_with_subcommands = true, allow_negative_numbers = true)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    #[command(flatten)]
    asm: AssembleArgs,
}

#[derive(Args, Debug)]
pub struct AssembleArgs {
    #[command(flatten)]
    pub source: mesh_cmd::MeshSource,
    /// Reynolds number: on the reactor and a Gmsh mesh ν = 1/Re with the peak inflow --inflow-peak; on the cylinder the benchmark's U_mean D / ν with ν = 1e-3 (it sets the inflow)
    #[arg(long, default_value_t = 1.0)]
    pub re: f64,
    /// Schmidt number Sc (κ = 1/(Re Sc))
    #[arg(long, default_value_t = 1.0)]
    pub sc: f64,
    /// Robin penalty ε of the boundary control on the control segments
    #[arg(long, default_value = "1e-3")]
    pub penalty: f64,
    /// Peak velocity of the parabolic inflow (reactor and Gmsh meshes; the cylinder's follows --re)
    #[arg(long, default_value_t = 1.0)]
    pub inflow_peak: f64,
    /// Concentration on the inflow boundary (2.3a)
    #[arg(long, default_value_t = 1.0)]
    pub h_in: f64,
    /// Relative tolerance of the steady Newton iteration
    #[arg(long, default_value = "1e-11")]
    pub steady_tol: f64,
    /// Output bundle directory
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Keep the numbering of the bisection instead of reverse Cuthill-McKee (for benchmarks)
    #[arg(long)]
    pub no_renumber: bool,
    /// No progress output
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Build the mesh of a built-in geometry's level (reactor or cylinder), or refine a user's mesh, and write it as Gmsh .msh or .vtu
    Mesh(MeshArgs),
    /// The nonlinear flow of a bundle in time (BDF2), from its steady state plus a perturbation, open loop and with --k through the boundary control: open.csv, closed.csv, .pvd/.vtu, simulation.json, simulation.svg
    Simulate(simulate_cmd::SimulateArgs),
    /// Write a small synthetic bundle (MAC finite differences, Oseen + transport in a box) for tests and examples
    Synthetic {
        /// Cells in x
        #[arg(long, default_value_t = 12)]
        nx: usize,
        /// Cells in y
        #[arg(long, default_value_t = 8)]
        ny: usize,
        /// Destabilizing reaction σ of the flow (σ > ~5 makes the open loop unstable)
        #[arg(long, default_value_t = 0.0)]
        sigma: f64,
        /// Without the concentration (plain Oseen)
        #[arg(long)]
        no_concentration: bool,
        /// Output bundle directory
        #[arg(long)]
        out: PathBuf,
    },
    /// Rewrite any bundle as a canonical one (default file names, general storage)
    Import {
        /// Bundle directory or problem.json
        bundle: PathBuf,
        /// Output bundle directory
        #[arg(long)]
        out: PathBuf,
    },
}

fn import(src: &std::path::Path, out: &std::path::Path) -> flowlqr::Result<()> {
    flowlqr::atomic::check_writable(out)?;
    let b = Bundle::load(src)?;
    let s = b.sizes();
    let mut man = b.manifest.clone();
    man.matrices.clear();
    man.nv = Some(s.nv);
    man.np = Some(s.np);
    man.nc = Some(s.nc);
    man.m = Some(s.m);
    man.mc = Some(s.mc);
    man.p = Some(s.p);
    man.provenance = Some(Provenance::of_this_process(
        "assemble import",
        env!("CARGO_PKG_VERSION"),
    ));
    if man.description.is_empty() {
        man.description = format!("imported from {}", b.dir.display());
    }
    b.writer(man).write(out)?;
    out!(
        "wrote bundle {} (nv = {}, np = {}, nc = {})",
        out.display(),
        s.nv,
        s.np,
        s.nc
    );
    Ok(())
}

fn synthetic(
    nx: usize,
    ny: usize,
    sigma: f64,
    concentration: bool,
    out: &std::path::Path,
) -> flowlqr::Result<()> {
    if nx < 2 || ny < 2 {
        return Err(flowlqr::Error::Input(
            "assemble synthetic: --nx and --ny must be at least 2".into(),
        ));
    }
    flowlqr::atomic::check_writable(out)?;
    let b = flowlqr::synthetic::Synthetic {
        nx,
        ny,
        sigma,
        concentration,
        ..Default::default()
    }
    .bundle();
    let mut man = b.manifest.clone();
    man.provenance = Some(Provenance::of_this_process(
        "assemble synthetic",
        env!("CARGO_PKG_VERSION"),
    ));
    man.parameters.insert("nu".into(), serde_json::json!(0.05));
    man.parameters
        .insert("kappa".into(), serde_json::json!(0.05));
    man.parameters
        .insert("sigma".into(), serde_json::json!(sigma));
    b.writer(man).write(out)?;
    let s = b.sizes();
    out!(
        "wrote synthetic bundle {} (nv = {}, np = {}, nc = {})",
        out.display(),
        s.nv,
        s.np,
        s.nc
    );
    Ok(())
}

/// Counts the bytes each thread holds, so that factorizations are sized
/// exactly (the memory budget's plan).
#[global_allocator]
static ALLOC: flowlqr::allocated::CountingAllocator = flowlqr::allocated::CountingAllocator;

fn main() -> ExitCode {
    ALLOC.activate();
    let cli = Cli::parse();
    if let Err(e) = flowlqr::machine::memory_ceiling_from_env() {
        flowlqr::say!("error: {e}");
        return ExitCode::from(2);
    }
    let res = match cli.cmd {
        Some(Cmd::Import { bundle, out }) => import(&bundle, &out),
        Some(Cmd::Synthetic {
            nx,
            ny,
            sigma,
            no_concentration,
            out,
        }) => synthetic(nx, ny, sigma, !no_concentration, &out),
        Some(Cmd::Mesh(args)) => mesh_cmd::run(&args),
        Some(Cmd::Simulate(args)) => simulate_cmd::run(&args),
        None => assemble_cmd::run(&cli.asm),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            flowlqr::say!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
