//! `solve`: load a bundle and compute the LQR feedback by Newton-ADI.
use clap::Parser;
use flowlqr::bundle::Bundle;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "solve",
    version,
    about = "Riccati feedback K (u = -K x) of a bundle by the index-2 low-rank Newton-ADI method"
)]
struct Cli {
    /// Bundle directory (or its problem.json)
    bundle: PathBuf,
    /// Output directory (K.mtx, report.json, newton.svg)
    #[arg(long)]
    out: PathBuf,
    /// Only load, validate and summarize the bundle
    #[arg(long)]
    check: bool,
    #[arg(long, short)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = (|| -> flowlqr::Result<()> {
        let b = Bundle::load(&cli.bundle)?;
        if !cli.quiet {
            print!("{}", b.summary());
        }
        let _ = (&cli.out, cli.check);
        Ok(())
    })();
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
