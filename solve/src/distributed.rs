//! `--lu`: the LU engine of every shifted solve, and the MPI session of the
//! MUMPS back end (feature `mumps`): started before the command line is
//! parsed (every rank sees the same arguments), so that ranks other than 0
//! serve MUMPS and exit, and finished on rank 0 before it exits.

use std::path::PathBuf;

/// The engine options, global to every subcommand.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct LuArgs {
    /// LU engine of the shifted solves: `multifrontal` (the default: the
    /// project's multifrontal LU from 3 000 unknowns on, faer's LU below),
    /// `faer` (faer's general LUs only), `mumps` (MUMPS over MPI: a build with
    /// `--features mumps`, run as `mpirun -n N solve ... --lu mumps`; see
    /// docs/distributed.md)
    #[arg(long, value_enum, default_value_t = LuArg::Multifrontal, global = true)]
    pub lu: LuArg,
    /// MUMPS: keep the factors out of core, in files under DIR (created; one
    /// set per rank and shift)
    #[arg(long, value_name = "DIR", global = true)]
    pub mumps_ooc: Option<PathBuf>,
    /// MUMPS: the workspace relaxation ICNTL(14), in per cent, of a
    /// factorization's first attempt (MUMPS's default 20); one that runs out
    /// is retried with twice as much, up to 4 times
    #[arg(long, value_name = "PERCENT", global = true)]
    pub mumps_workspace: Option<i32>,
    /// MUMPS: at most this many MB (10^6 bytes) of working memory per rank
    /// (ICNTL(23)); a factorization that needs more ends with the size it
    /// needs
    #[arg(long, value_name = "MB", global = true)]
    pub mumps_memory: Option<i32>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LuArg {
    Multifrontal,
    Faer,
    Mumps,
}

/// Whether the raw arguments ask for `--lu mumps`.
fn asks_for_mumps() -> bool {
    let args: Vec<String> = std::env::args().collect();
    args.iter().any(|a| a == "--lu=mumps")
        || args.windows(2).any(|w| w[0] == "--lu" && w[1] == "mumps")
}

/// The number of ranks an MPI launcher started this process among (Open MPI,
/// MPICH, Slurm), where it tells.
fn launched_ranks() -> Option<usize> {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_SIZE",
        "MPI_LOCALNRANKS",
    ]
    .iter()
    .find_map(|v| std::env::var(v).ok()?.parse().ok())
}

/// What main does next.
pub(crate) enum Start {
    /// Run the command (this is rank 0, or there is no MPI).
    Run,
    /// This rank served MUMPS and is done: exit 0.
    #[cfg_attr(not(feature = "mumps"), allow(dead_code))]
    WorkerDone,
    /// Exit with this code after the message was printed.
    Fail(u8),
}

/// Start the MPI session where `--lu mumps` is asked for; refuse a launch
/// on several ranks without it (each rank would solve alone).
pub(crate) fn start() -> Start {
    if !asks_for_mumps() {
        if let Some(n) = launched_ranks().filter(|&n| n > 1) {
            eprintln!(
                "error: started on {n} MPI ranks without --lu mumps (each rank would solve alone); add --lu mumps or run one process"
            );
            return Start::Fail(2);
        }
        return Start::Run;
    }
    #[cfg(feature = "mumps")]
    {
        match flowlqr::mumps::start() {
            Ok(flowlqr::mumps::Role::Worker) => Start::WorkerDone,
            Ok(flowlqr::mumps::Role::Host { .. }) => {
                // a panic on rank 0 ends every rank, never a hang
                let hook = std::panic::take_hook();
                std::panic::set_hook(Box::new(move |info| {
                    hook(info);
                    flowlqr::mumps::abort(101);
                }));
                Start::Run
            }
            Err(e) => {
                eprintln!("error: --lu mumps: {e}");
                Start::Fail(2)
            }
        }
    }
    #[cfg(not(feature = "mumps"))]
    Start::Run
}

/// Choose the engine the options name (after parsing, on rank 0).
pub(crate) fn select(lu: &LuArgs) -> flowlqr::Result<()> {
    use flowlqr::factor::{select_engine, LuEngine};
    let input = |e: String| flowlqr::Error::Input(e);
    if lu.lu != LuArg::Mumps
        && (lu.mumps_ooc.is_some() || lu.mumps_workspace.is_some() || lu.mumps_memory.is_some())
    {
        return Err(input(
            "--mumps-ooc, --mumps-workspace and --mumps-memory need --lu mumps".into(),
        ));
    }
    match lu.lu {
        LuArg::Multifrontal => select_engine(LuEngine::Multifrontal).map_err(input),
        LuArg::Faer => select_engine(LuEngine::Faer).map_err(input),
        LuArg::Mumps => {
            #[cfg(feature = "mumps")]
            {
                let ooc_dir = match &lu.mumps_ooc {
                    Some(d) => {
                        std::fs::create_dir_all(d).map_err(|e| flowlqr::Error::Io {
                            path: d.clone(),
                            what: "cannot create the out-of-core directory".into(),
                            source: e,
                        })?;
                        let s = d.display().to_string();
                        if s.len() > 255 {
                            return Err(input(format!(
                                "--mumps-ooc {s}: MUMPS takes at most 255 characters"
                            )));
                        }
                        Some(s)
                    }
                    None => None,
                };
                if let Some(p) = lu.mumps_workspace.filter(|&p| p < 0) {
                    return Err(input(format!("--mumps-workspace {p}: a per cent >= 0")));
                }
                if let Some(m) = lu.mumps_memory.filter(|&m| m < 1) {
                    return Err(input(format!("--mumps-memory {m}: a size in MB >= 1")));
                }
                flowlqr::mumps::configure(flowlqr::mumps::Config {
                    ooc_dir,
                    workspace_percent: lu.mumps_workspace,
                    memory_mb: lu.mumps_memory,
                    icntl: flowlqr::mumps::icntl_from_env().map_err(input)?,
                });
            }
            select_engine(LuEngine::Mumps).map_err(input)
        }
    }
}

/// Release the other ranks and finalize MPI (rank 0, before exiting).
pub(crate) fn finish() {
    #[cfg(feature = "mumps")]
    flowlqr::mumps::finish();
}

/// How `solve study` starts its `solve` runs: with this command line's engine
/// options; on several MPI ranks each run gets them under `mpirun -n RANKS`
/// (`MPIRUN` names another launcher), and this process's own ranks are
/// released first, so that the runs have the machine's cores.
pub(crate) fn study_launch(lu: &LuArgs) -> solve::study::Launch {
    let mut solve_args = Vec::new();
    match lu.lu {
        LuArg::Multifrontal => {}
        LuArg::Faer => solve_args.extend(["--lu".to_string(), "faer".into()]),
        LuArg::Mumps => {
            solve_args.extend(["--lu".to_string(), "mumps".into()]);
            if let Some(d) = &lu.mumps_ooc {
                solve_args.extend(["--mumps-ooc".to_string(), d.display().to_string()]);
            }
            if let Some(p) = lu.mumps_workspace {
                solve_args.extend(["--mumps-workspace".to_string(), p.to_string()]);
            }
            if let Some(m) = lu.mumps_memory {
                solve_args.extend(["--mumps-memory".to_string(), m.to_string()]);
            }
        }
    }
    #[allow(unused_mut)]
    let mut mpi = None;
    #[cfg(feature = "mumps")]
    if lu.lu == LuArg::Mumps {
        if let Some(r) = flowlqr::mumps::ranks().filter(|&r| r > 1) {
            finish();
            let mpirun = std::env::var_os("MPIRUN").unwrap_or_else(|| "mpirun".into());
            mpi = Some((PathBuf::from(mpirun), r));
        }
    }
    solve::study::Launch { mpi, solve_args }
}
