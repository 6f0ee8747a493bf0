//! Terminal output that never kills a run: progress and log lines whose
//! stream was closed early (`solve ... 2>&1 | head -3`) are dropped, and the
//! run goes on to write its results.

/// `eprintln!` that ignores a closed or failing stderr.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// `eprint!` that ignores a closed or failing stderr.
#[macro_export]
macro_rules! say_raw {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($t)*);
    }};
}

/// `print!` that ignores a closed or failing stdout (tables for pipes).
#[macro_export]
macro_rules! out_raw {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}
