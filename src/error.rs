//! Errors of the library, one enum, each variant printed as a single line that
//! names the file, the matrix and (for parse errors) the line number.

use std::fmt;
use std::path::{Path, PathBuf};

/// Every failure the library reports. `Display` gives one line meant for a
/// user's terminal; [`Error::exit_code`] maps it onto the documented exit codes.
#[derive(Debug)]
pub enum Error {
    /// A file could not be opened, read or written.
    Io {
        path: PathBuf,
        what: String,
        source: std::io::Error,
    },
    /// A Matrix Market file is malformed: bad header, bad entry, index out of range.
    Parse {
        path: PathBuf,
        line: usize,
        msg: String,
    },
    /// A Matrix Market file is well formed but of a kind we do not accept (complex, hermitian ...).
    Unsupported {
        path: PathBuf,
        line: usize,
        msg: String,
    },
    /// The manifest `problem.json` is malformed.
    Manifest { path: PathBuf, msg: String },
    /// A matrix of a bundle violates the contract (size, symmetry, zero column, ...).
    Matrix {
        name: String,
        path: PathBuf,
        msg: String,
    },
    /// Two sizes of a bundle disagree; both sides are named.
    Size { msg: String },
    /// Bad input that is not tied to a file (options, shifts, K0 ...).
    Input(String),
    /// A numerical failure (singular factorization, unstable start, breakdown).
    Numerical(String),
}

impl Error {
    pub fn io(path: &Path, what: &str, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            what: what.to_string(),
            source,
        }
    }
    pub fn parse(path: &Path, line: usize, msg: impl Into<String>) -> Self {
        Error::Parse {
            path: path.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    pub fn matrix(name: &str, path: &Path, msg: impl Into<String>) -> Self {
        Error::Matrix {
            name: name.to_string(),
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
    /// Attach the bundle's matrix name to a file-level error.
    pub fn for_matrix(self, name: &str) -> Self {
        match self {
            Error::Parse { path, line, msg } => Error::Parse {
                path,
                line,
                msg: format!("matrix {name}: {msg}"),
            },
            Error::Unsupported { path, line, msg } => Error::Unsupported {
                path,
                line,
                msg: format!("matrix {name}: {msg}"),
            },
            Error::Io { path, what, source } => Error::Io {
                path,
                what: format!("matrix {name}: {what}"),
                source,
            },
            e => e,
        }
    }
    /// Exit code of the binaries: 2 for bad input, 1 for a numerical failure
    /// (see README.md, "Exit codes").
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Numerical(_) => 1,
            _ => 2,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Io { path, what, source } => write!(f, "{}: {what}: {source}", path.display()),
            Error::Parse { path, line, msg } => write!(f, "{}:{line}: {msg}", path.display()),
            Error::Unsupported { path, line, msg } => {
                write!(f, "{}:{line}: unsupported: {msg}", path.display())
            }
            Error::Manifest { path, msg } => write!(f, "{}: {msg}", path.display()),
            Error::Matrix { name, path, msg } => {
                write!(f, "{}: matrix {name}: {msg}", path.display())
            }
            Error::Size { msg } => write!(f, "size mismatch: {msg}"),
            Error::Input(msg) => write!(f, "{msg}"),
            Error::Numerical(msg) => write!(f, "{msg}"),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
