//! Atomic output: every file is written to a temporary sibling and renamed into
//! place only when complete, so an interrupted or failed run never leaves a file
//! that looks finished.

use crate::error::{Error, Result};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Write `path` through `f` into a temporary file, then rename it into place.
pub fn write_with<F>(path: &Path, f: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let tmp = temp_name(path);
    let res = (|| -> std::io::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        f(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(())
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, "cannot write", e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, "cannot rename into place", e)
    })
}

/// Write bytes atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// Create a directory (and parents), with a one-line error.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create directory", e))
}

/// Whether outputs can be written into `dir`, checked before any work: in
/// `dir` when it exists, else in its nearest existing ancestor (where it
/// would be created), by creating and removing a probe file. Nothing is
/// left behind; the error names the directory and the reason (e.g.
/// `Permission denied`, or a path component that is a file).
pub fn check_writable(dir: &Path) -> Result<()> {
    let what = "cannot write the outputs into";
    let mut probe_in = dir;
    loop {
        match std::fs::metadata(probe_in) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                let e = std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    format!("{} is a file, not a directory", probe_in.display()),
                );
                return Err(Error::io(dir, what, e));
            }
            Err(_) => match probe_in.parent() {
                Some(p) if !p.as_os_str().is_empty() => probe_in = p,
                _ => {
                    probe_in = Path::new(".");
                    break;
                }
            },
        }
    }
    let probe = probe_in.join(format!(".flowlqr-write-check.{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::io(dir, what, e)),
    }
}

/// A fresh directory that is removed with everything in it when dropped
/// (scratch space for tests and benchmarks; derefs to its path).
pub struct ScratchDir(PathBuf);

impl ScratchDir {
    /// `temp_dir()/<tag>-<pid>`, emptied first.
    pub fn new(tag: &str) -> ScratchDir {
        let d = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("cannot create a scratch directory");
        ScratchDir(d)
    }
}

impl std::ops::Deref for ScratchDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for ScratchDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for ScratchDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
