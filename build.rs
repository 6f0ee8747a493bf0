//! Builds the MPI glue of the MUMPS back end where the `mumps` feature is on
//! (src/algebra/mumps/shim.c, against the installed MUMPS headers and MPI);
//! nothing otherwise. Where MUMPS and MPI are found (see docs/distributed.md):
//! - `MUMPS_INCLUDE_DIR`, `MUMPS_LIB_DIR`: a MUMPS outside the system paths
//!   (e.g. a cluster's module: `$MUMPS_ROOT/include`, `$MUMPS_ROOT/lib`);
//! - `MPICC` (default `mpicc`): the MPI compiler wrapper whose
//!   `--showme:compile` / `--showme:link` (Open MPI) or `-compile-info` /
//!   `-link-info` (MPICH) give MPI's flags.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_MUMPS").is_none() {
        return;
    }
    #[cfg(feature = "mumps")]
    mumps::build();
}

#[cfg(feature = "mumps")]
mod mumps {
    use std::process::Command;

    /// The flags `mpicc` adds, split into include dirs and link arguments.
    fn mpi_flags() -> (Vec<String>, Vec<String>) {
        let mpicc = std::env::var("MPICC").unwrap_or_else(|_| "mpicc".into());
        let run = |args: &[&str]| -> Option<String> {
            let out = Command::new(&mpicc).args(args).output().ok()?;
            out.status
                .success()
                .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
        };
        let compile = run(&["--showme:compile"]).or_else(|| run(&["-compile-info"]));
        let link = run(&["--showme:link"]).or_else(|| run(&["-link-info"]));
        let (Some(compile), Some(link)) = (compile, link) else {
            panic!(
                "feature mumps: cannot run `{mpicc} --showme:compile` (Open MPI) or `-compile-info` (MPICH); \
                 install MPI (Debian: apt-get install libopenmpi-dev openmpi-bin) or set MPICC"
            );
        };
        let inc = compile
            .split_whitespace()
            .filter_map(|f| f.strip_prefix("-I").map(String::from))
            .collect();
        let link = link.split_whitespace().map(String::from).collect();
        (inc, link)
    }

    pub fn build() {
        println!("cargo:rerun-if-changed=src/algebra/mumps/shim.c");
        for v in ["MUMPS_INCLUDE_DIR", "MUMPS_LIB_DIR", "MPICC"] {
            println!("cargo:rerun-if-env-changed={v}");
        }
        let (mpi_inc, mpi_link) = mpi_flags();
        let mut b = cc::Build::new();
        b.file("src/algebra/mumps/shim.c").opt_level(2);
        for d in &mpi_inc {
            b.include(d);
        }
        if let Ok(d) = std::env::var("MUMPS_INCLUDE_DIR") {
            b.include(d);
        }
        b.compile("flowlqr_mumps_shim");
        if let Ok(d) = std::env::var("MUMPS_LIB_DIR") {
            println!("cargo:rustc-link-search=native={d}");
        }
        for lib in ["dmumps", "zmumps", "mumps_common"] {
            println!("cargo:rustc-link-lib={lib}");
        }
        for a in mpi_link {
            if let Some(d) = a.strip_prefix("-L") {
                println!("cargo:rustc-link-search=native={d}");
            } else if let Some(l) = a.strip_prefix("-l") {
                println!("cargo:rustc-link-lib={l}");
            } else if a.starts_with("-Wl,") {
                println!("cargo:rustc-link-arg={a}");
            }
        }
    }
}
