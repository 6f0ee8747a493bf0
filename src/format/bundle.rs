//! The bundle: a directory of Matrix Market files plus the manifest
//! `problem.json`, describing the index-2 DAE of the seed paper (eqs. 2.9-2.13)
//! with `x = [z; c]`:
//!
//! ```text
//!   Mz z' = Az z + G p + Bz uz
//!    0    = G^T z
//!   Mc c' = Ac c - Rw z + Bc uc
//!    y    = Cz z + Cc c
//! ```
//!
//! See docs/bundle.md for the full contract.

use crate::algebra::sparse::Csc;
use crate::error::{Error, Result};
use crate::format::mtx::{self, MtxData};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Value of the manifest's `format` key.
pub const FORMAT: &str = "flowlqr-bundle";
/// Current manifest version.
pub const VERSION: u32 = 1;
/// File name of the manifest inside a bundle directory.
pub const MANIFEST: &str = "problem.json";

/// Names of the matrices a bundle may hold, in the order of docs/bundle.md.
pub const NAMES: [&str; 11] = [
    "Mz", "Az", "G", "Mc", "Ac", "Rw", "Bz", "Bc", "Cz", "Cc", "K0",
];

/// Who wrote a bundle.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Provenance {
    #[serde(default)]
    pub tool: String,
    #[serde(default)]
    pub version: String,
    #[serde(default)]
    pub command: String,
    #[serde(default)]
    pub date: String,
}

impl Provenance {
    /// This process as the writer: `tool` at `version`, the command line
    /// it was started with, and the time now (RFC 3339).
    pub fn of_this_process(tool: &str, version: &str) -> Provenance {
        Provenance {
            tool: tool.into(),
            version: version.into(),
            command: std::env::args().collect::<Vec<_>>().join(" "),
            date: crate::report::now_rfc3339(),
        }
    }
}

/// The manifest `problem.json`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    /// Velocity unknowns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nv: Option<usize>,
    /// Pressure unknowns (columns of G); 0 for a state-space bundle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub np: Option<usize>,
    /// Concentration unknowns; 0 for plain (Navier-)Stokes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nc: Option<usize>,
    /// Velocity inputs (columns of Bz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m: Option<usize>,
    /// Concentration inputs (columns of Bc), 0 when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mc: Option<usize>,
    /// Outputs (rows of Cz and Cc).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p: Option<usize>,
    /// Matrix name -> file, relative to the bundle directory.
    #[serde(default)]
    pub matrices: BTreeMap<String, String>,
    /// Physical parameters (Re, Sc, ...), where known.
    #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
    pub parameters: serde_json::Map<String, serde_json::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    #[serde(default)]
    pub description: String,
    /// Further top-level keys, kept as they are: results of the writer that
    /// are not part of the DAE (steady-state residuals, flux `q`, forces
    /// `drag` and `lift`, ...).
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Manifest {
    /// A fresh manifest with format and version set.
    pub fn new() -> Self {
        Manifest {
            format: FORMAT.into(),
            version: VERSION,
            nv: None,
            np: None,
            nc: None,
            m: None,
            mc: None,
            p: None,
            matrices: BTreeMap::new(),
            parameters: Default::default(),
            provenance: None,
            description: String::new(),
            extra: Default::default(),
        }
    }

    /// Parse and check a manifest's text.
    pub fn from_json(path: &Path, text: &str) -> Result<Self> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| Error::Manifest {
            path: path.into(),
            msg: format!("invalid manifest: {e}"),
        })?;
        if m.format != FORMAT {
            return Err(Error::Manifest {
                path: path.into(),
                msg: format!("format is '{}', expected '{FORMAT}'", m.format),
            });
        }
        if m.version != VERSION {
            return Err(Error::Manifest {
                path: path.into(),
                msg: format!(
                    "version {} is not supported (this tool reads {VERSION})",
                    m.version
                ),
            });
        }
        // a misspelled key would be kept as an extra key and its content
        // silently missed: refuse keys a close edit away from a known one
        for k in m.extra.keys() {
            if let Some(known) = KEYS.iter().find(|known| edit_distance(k, known) <= 2) {
                return Err(Error::Manifest {
                    path: path.into(),
                    msg: format!("unknown key '{k}': did you mean '{known}'?"),
                });
            }
        }
        for k in m.matrices.keys() {
            if !NAMES.contains(&k.as_str()) {
                return Err(Error::Manifest {
                    path: path.into(),
                    msg: format!("unknown matrix name '{k}' (known: {})", NAMES.join(", ")),
                });
            }
        }
        Ok(m)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("manifest serializes") + "\n"
    }
}

impl Default for Manifest {
    fn default() -> Self {
        Self::new()
    }
}

/// A loaded and validated bundle. Sparse operators are CSC, the thin input and
/// output blocks dense. Absent optional blocks are `None`.
#[derive(Clone, Debug)]
pub struct Bundle {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub mz: Csc,
    pub az: Csc,
    pub g: Option<Csc>,
    pub mc: Option<Csc>,
    pub ac: Option<Csc>,
    pub rw: Option<Csc>,
    pub bz: Mat<f64>,
    pub bc: Option<Mat<f64>>,
    pub cz: Option<Mat<f64>>,
    pub cc: Option<Mat<f64>>,
    pub k0: Option<Mat<f64>>,
    /// Per matrix: file it came from and stored entries.
    pub files: BTreeMap<String, (PathBuf, usize)>,
}

/// Sizes of a bundle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Sizes {
    pub nv: usize,
    pub np: usize,
    pub nc: usize,
    pub m: usize,
    pub mc: usize,
    pub p: usize,
}

impl Sizes {
    /// State dimension nv + nc.
    pub fn n(&self) -> usize {
        self.nv + self.nc
    }
    /// Total inputs m + mc.
    pub fn inputs(&self) -> usize {
        self.m + self.mc
    }
}

/// Resolve the file of matrix `name`: the manifest's entry, else `NAME.mtx`
/// or `NAME.mtx.gz` in the directory.
fn locate(dir: &Path, manifest: Option<&Manifest>, name: &str) -> Option<PathBuf> {
    if let Some(m) = manifest {
        if let Some(f) = m.matrices.get(name) {
            return Some(dir.join(f));
        }
        if !m.matrices.is_empty() {
            return None;
        }
    }
    for cand in [format!("{name}.mtx"), format!("{name}.mtx.gz")] {
        let p = dir.join(&cand);
        if p.is_file() {
            return Some(p);
        }
    }
    None
}

/// The message for a matrix file the bundle names but that is not there:
/// a file named in the manifest outside the bundle's directory is data
/// from elsewhere (e.g. `matrices/nse-re300`, which points to the
/// C-M.E.S.S. test data under `../shared/data`): the message says which
/// manifest names it and what the data is (the manifest's provenance).
fn missing_file(mpath: &Path, manifest: Option<&Manifest>, name: &str) -> String {
    let Some(f) = manifest.and_then(|m| m.matrices.get(name)) else {
        return "file not found".into();
    };
    let mut msg = format!("file not found (named \"{f}\" in {}", mpath.display());
    let outside = Path::new(f)
        .components()
        .any(|c| c == std::path::Component::ParentDir)
        || Path::new(f).is_absolute();
    if outside {
        msg += ", outside the bundle's directory";
        if let Some(p) = manifest.and_then(|m| m.provenance.as_ref()) {
            if !p.tool.is_empty() {
                msg += &format!("; the data: {}", p.tool);
            }
        }
        msg += "; get the files and fix the path in the manifest, see docs/bundle.md";
    }
    msg + ")"
}

/// The manifest's own keys long enough that a close misspelling is not a
/// writer's result key (`q`, `drag`, ...).
const KEYS: [&str; 6] = [
    "format",
    "version",
    "matrices",
    "parameters",
    "provenance",
    "description",
];

/// Levenshtein distance (small strings).
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

impl Bundle {
    /// Load a bundle from a directory, or from a `problem.json` path.
    pub fn load(path: &Path) -> Result<Bundle> {
        let (dir, mpath) = if path.is_dir() {
            (path.to_path_buf(), path.join(MANIFEST))
        } else if path.is_file() {
            let looks_mtx = std::fs::read(path)
                .map(|b| b.starts_with(b"%%MatrixMarket") || b.starts_with(&[0x1f, 0x8b]))
                .unwrap_or(false);
            if looks_mtx {
                return Err(Error::Input(format!(
                    "{} is a matrix file, not a bundle: a bundle is a directory of matrices (or its {MANIFEST})",
                    path.display()
                )));
            }
            (
                path.parent()
                    .map(Path::to_path_buf)
                    .unwrap_or_else(|| PathBuf::from(".")),
                path.to_path_buf(),
            )
        } else {
            return Err(Error::Input(format!(
                "{}: no such bundle directory or manifest",
                path.display()
            )));
        };
        let manifest = if mpath.is_file() {
            let text = std::fs::read_to_string(&mpath)
                .map_err(|e| Error::io(&mpath, "cannot read manifest", e))?;
            Some(Manifest::from_json(&mpath, &text)?)
        } else {
            None
        };
        let mut files = BTreeMap::new();
        // every size line is checked against the matrices read before it,
        // so that no absurd size reaches an allocation
        let mut read = |name: &str,
                        required: bool,
                        (max_rows, max_cols): (usize, usize),
                        why: String|
         -> Result<Option<MtxData>> {
            match locate(&dir, manifest.as_ref(), name) {
                None if required => Err(Error::Input(format!(
                    "{}: bundle has no matrix {name} (expected {name}.mtx or an entry in {MANIFEST})",
                    dir.display()
                ))),
                None => Ok(None),
                Some(p) => {
                    if !p.is_file() {
                        return Err(Error::matrix(
                            name,
                            &p,
                            missing_file(&mpath, manifest.as_ref(), name),
                        ));
                    }
                    let limits = mtx::Limits {
                        max_rows,
                        max_cols,
                    };
                    let d = mtx::read_within(&p, limits, &why).map_err(|e| e.for_matrix(name))?;
                    files.insert(name.to_string(), (p, d.nnz()));
                    Ok(Some(d))
                }
            }
        };
        let any = (usize::MAX, usize::MAX);
        let mz = read("Mz", true, any, String::new())?.unwrap();
        let nv = mz.shape().0;
        let by_mz = format!("Mz is {nv} x {nv}");
        let az = read("Az", true, (nv, nv), by_mz.clone())?.unwrap();
        // (a few more columns than rows pass here, for the rank message below)
        let g = read(
            "G",
            false,
            (nv, nv.saturating_mul(4).saturating_add(16)),
            by_mz.clone(),
        )?;
        let mc = read("Mc", false, any, String::new())?;
        let nc = mc.as_ref().map_or(0, |m| m.shape().0);
        let n = nv.saturating_add(nc);
        let by_mc = format!("Mc is {nc} x {nc}");
        let by_n =
            format!("n = {n} states (Mz and Mc); at most one input, output or row per state");
        let ac = read("Ac", false, (nc, nc), by_mc.clone())?;
        let rw = read("Rw", false, (n, n), by_n.clone())?;
        let bz = read("Bz", true, (nv, n), by_n.clone())?.unwrap();
        let bc = read("Bc", false, (nc, n), by_n.clone())?;
        let cz = read("Cz", false, (n, nv), by_n.clone())?;
        let cc = read("Cc", false, (n, nc), by_n.clone())?;
        let k0 = read("K0", false, (n, n), by_n)?;
        let dense = |name: &str, d: MtxData| -> Result<Mat<f64>> {
            d.try_into_dense().map_err(|msg| {
                let p = files.get(name).map(|f| f.0.clone()).unwrap_or_default();
                Error::matrix(name, &p, msg)
            })
        };
        let bz = dense("Bz", bz)?;
        let bc = bc.map(|d| dense("Bc", d)).transpose()?;
        let cz = cz.map(|d| dense("Cz", d)).transpose()?;
        let cc = cc.map(|d| dense("Cc", d)).transpose()?;
        let k0 = k0.map(|d| dense("K0", d)).transpose()?;
        let b = Bundle {
            manifest: manifest.clone().unwrap_or_default(),
            mz: mz.into_sparse(),
            az: az.into_sparse(),
            g: g.map(MtxData::into_sparse),
            mc: mc.map(MtxData::into_sparse),
            ac: ac.map(MtxData::into_sparse),
            rw: rw.map(MtxData::into_sparse),
            bz,
            bc,
            cz,
            cc,
            k0,
            files,
            dir,
        };
        b.validate(manifest.as_ref().map(|_| mpath.as_path()))?;
        Ok(b)
    }

    fn file(&self, name: &str) -> PathBuf {
        self.files
            .get(name)
            .map(|f| f.0.clone())
            .unwrap_or_else(|| self.dir.join(format!("{name}.mtx")))
    }

    /// Sizes derived from the matrices.
    pub fn sizes(&self) -> Sizes {
        let nv = self.mz.nrows;
        Sizes {
            nv,
            np: self.g.as_ref().map_or(0, |g| g.ncols),
            nc: self.mc.as_ref().map_or(0, |m| m.nrows),
            m: self.bz.ncols(),
            mc: self.bc.as_ref().map_or(0, |b| b.ncols()),
            p: self
                .cz
                .as_ref()
                .map(|c| c.nrows())
                .or(self.cc.as_ref().map(|c| c.nrows()))
                .unwrap_or(0),
        }
    }

    /// The checks of the bundle contract; `mpath` is the manifest if there is one.
    /// Sizes, structure and values of every matrix against each other and
    /// against the manifest at `mpath`: the first mistake as one error
    /// naming the matrix, its file and what it must be.
    fn validate(&self, mpath: Option<&Path>) -> Result<()> {
        self.check_velocity_blocks()?;
        self.check_concentration_blocks()?;
        self.check_inputs_and_outputs()?;
        self.check_masses()?;
        self.check_finite()?;
        match mpath {
            Some(mp) => self.check_manifest_sizes(mp),
            None => Ok(()),
        }
    }

    /// `Ok` when `name` is `got` = `want` in size; otherwise the error that
    /// names what is required: the rows, the columns, or both, and `why`.
    fn shape(
        &self,
        name: &str,
        got: (usize, usize),
        want: (usize, usize),
        why: &str,
    ) -> Result<()> {
        if got == want {
            return Ok(());
        }
        let f = self.file(name);
        let what = match (got.0 == want.0, got.1 == want.1) {
            (false, true) => format!("has {} rows but must have {}", got.0, want.0),
            (true, false) => format!("has {} columns but must have {}", got.1, want.1),
            _ => format!(
                "is {} x {} but must be {} x {}",
                got.0, got.1, want.0, want.1
            ),
        };
        Err(Error::Size {
            msg: format!("{name} ({}) {what}: {why}", f.display()),
        })
    }

    /// `Mz` square, `Az` like it, `G` nv x np of full column rank (no
    /// more columns than rows, no zero column).
    fn check_velocity_blocks(&self) -> Result<()> {
        let nv = self.mz.nrows;
        if self.mz.ncols != nv {
            return Err(Error::matrix(
                "Mz",
                &self.file("Mz"),
                format!("must be square, is {} x {}", nv, self.mz.ncols),
            ));
        }
        self.shape(
            "Az",
            (self.az.nrows, self.az.ncols),
            (nv, nv),
            &format!("square like Mz, nv = {nv}"),
        )?;
        if let Some(g) = &self.g {
            self.shape(
                "G",
                (g.nrows, g.ncols),
                (nv, g.ncols),
                &format!("one row per velocity unknown, nv = {nv} (Mz)"),
            )?;
            if g.ncols > nv {
                return Err(Error::matrix(
                    "G",
                    &self.file("G"),
                    format!(
                        "has more columns ({}) than rows ({nv}): cannot have full column rank",
                        g.ncols
                    ),
                ));
            }
            if let Some(&j) = g.zero_columns().first() {
                return Err(Error::matrix(
                    "G",
                    &self.file("G"),
                    format!(
                        "column {} is all zero (G must have full column rank)",
                        j + 1
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `Mc` and `Ac` both or neither, square, `Rw` nc x nv.
    fn check_concentration_blocks(&self) -> Result<()> {
        let nv = self.mz.nrows;
        match (&self.mc, &self.ac) {
            (Some(_), None) => {
                return Err(Error::Input(format!(
                    "{}: bundle has Mc but no Ac",
                    self.dir.display()
                )))
            }
            (None, Some(_)) => {
                return Err(Error::Input(format!(
                    "{}: bundle has Ac but no Mc",
                    self.dir.display()
                )))
            }
            _ => {}
        }
        let nc = self.mc.as_ref().map_or(0, |m| m.nrows);
        if let Some(mc) = &self.mc {
            if mc.ncols != nc {
                return Err(Error::matrix(
                    "Mc",
                    &self.file("Mc"),
                    format!("must be square, is {} x {}", nc, mc.ncols),
                ));
            }
        }
        if let Some(ac) = &self.ac {
            self.shape(
                "Ac",
                (ac.nrows, ac.ncols),
                (nc, nc),
                &format!("square like Mc, nc = {nc}"),
            )?;
        }
        if let Some(rw) = &self.rw {
            if nc == 0 {
                return Err(Error::Input(format!(
                    "{}: bundle has Rw but no concentration blocks Mc, Ac",
                    self.dir.display()
                )));
            }
            self.shape("Rw", (rw.nrows, rw.ncols), (nc, nv), &format!("rows: the nc = {nc} concentration unknowns (Mc), columns: the nv = {nv} velocity unknowns (Mz)"))?;
        }
        Ok(())
    }

    /// `Bz`, `Bc`, `Cz`, `Cc`, `K0` against the state's blocks.
    fn check_inputs_and_outputs(&self) -> Result<()> {
        let (nv, nc) = (self.mz.nrows, self.mc.as_ref().map_or(0, |m| m.nrows));
        let m = self.bz.ncols();
        self.shape(
            "Bz",
            (self.bz.nrows(), m),
            (nv, m),
            &format!("one row per velocity unknown, nv = {nv} (Mz)"),
        )?;
        let mc = self.bc.as_ref().map_or(0, |b| b.ncols());
        if let Some(bc) = &self.bc {
            if nc == 0 {
                return Err(Error::Input(format!(
                    "{}: bundle has Bc but no concentration blocks",
                    self.dir.display()
                )));
            }
            self.shape(
                "Bc",
                (bc.nrows(), mc),
                (nc, mc),
                &format!("one row per concentration unknown, nc = {nc} (Mc)"),
            )?;
        }
        let p = self.sizes().p;
        if let Some(cz) = &self.cz {
            self.shape(
                "Cz",
                (cz.nrows(), cz.ncols()),
                (cz.nrows(), nv),
                &format!("one column per velocity unknown, nv = {nv} (Mz)"),
            )?;
        }
        if let Some(cc) = &self.cc {
            if nc == 0 {
                return Err(Error::Input(format!(
                    "{}: bundle has Cc but no concentration blocks",
                    self.dir.display()
                )));
            }
            self.shape(
                "Cc",
                (cc.nrows(), cc.ncols()),
                (p, nc),
                &if self.cz.is_some() {
                    format!("rows: the p = {p} outputs of Cz, columns: the nc = {nc} concentration unknowns (Mc)")
                } else {
                    format!("one column per concentration unknown, nc = {nc} (Mc)")
                },
            )?;
        }
        if let Some(k0) = &self.k0 {
            self.shape(
                "K0",
                (k0.nrows(), k0.ncols()),
                (m + mc, nv + nc),
                &format!("rows: the m + mc = {} inputs of Bz, Bc; columns: the nv + nc = {} unknowns of Mz, Mc", m + mc, nv + nc),
            )?;
        }
        Ok(())
    }

    /// The mass matrices: symmetric with a positive diagonal.
    fn check_masses(&self) -> Result<()> {
        let masses: Vec<(&str, &Csc)> = std::iter::once(("Mz", &self.mz))
            .chain(self.mc.as_ref().map(|m| ("Mc", m)))
            .collect();
        for (name, mm) in masses {
            if let Some((i, d)) = mm.diag().iter().enumerate().find(|(_, &d)| d <= 0.0) {
                return Err(Error::matrix(name, &self.file(name), format!("diagonal entry ({0}, {0}) = {d:e} is not positive: a mass matrix must be SPD", i + 1)));
            }
            let asym = mm.asymmetry();
            let scale = mm.max_abs();
            if asym > 1e-12 * scale {
                return Err(Error::matrix(name, &self.file(name), format!("is not symmetric: max |a_ij - a_ji| = {asym:.3e} (max |a_ij| = {scale:.3e})")));
            }
        }
        Ok(())
    }

    /// The dense matrices hold finite values only.
    fn check_finite(&self) -> Result<()> {
        for (name, b) in [
            ("Bz", Some(&self.bz)),
            ("Bc", self.bc.as_ref()),
            ("Cz", self.cz.as_ref()),
            ("Cc", self.cc.as_ref()),
            ("K0", self.k0.as_ref()),
        ] {
            if let Some(b) = b {
                if b.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
                    return Err(Error::matrix(
                        name,
                        &self.file(name),
                        "has non-finite values",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The sizes the manifest at `mp` declares against the matrices'.
    fn check_manifest_sizes(&self, mp: &Path) -> Result<()> {
        let s = self.sizes();
        let checks = [
            ("nv", self.manifest.nv, s.nv, "Mz"),
            ("np", self.manifest.np, s.np, "G"),
            ("nc", self.manifest.nc, s.nc, "Mc"),
            ("m", self.manifest.m, s.m, "Bz"),
            ("mc", self.manifest.mc, s.mc, "Bc"),
            ("p", self.manifest.p, s.p, "Cz/Cc"),
        ];
        for (key, declared, actual, from) in checks {
            if let Some(d) = declared {
                if d != actual {
                    return Err(Error::Size {
                        msg: format!(
                            "{} declares {key} = {d} but {from} gives {key} = {actual}",
                            mp.display()
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// A human-readable summary (sizes, nonzeros, symmetry, present blocks).
    /// What a user should know of a bundle that loaded: default-named
    /// matrix files in the directory that a `matrices` list leaves out (they
    /// are not used).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.manifest.matrices.is_empty() {
            return w;
        }
        for name in NAMES {
            if self.manifest.matrices.contains_key(name) {
                continue;
            }
            for cand in [format!("{name}.mtx"), format!("{name}.mtx.gz")] {
                let p = self.dir.join(&cand);
                if p.is_file() {
                    w.push(format!(
                        "{} is in the bundle directory but not in the matrices list of {MANIFEST}: {name} is not used",
                        p.display()
                    ));
                }
            }
        }
        w
    }

    pub fn summary(&self) -> String {
        let s = self.sizes();
        let mut out = String::new();
        out += &format!("bundle {}\n", self.dir.display());
        if !self.manifest.description.is_empty() {
            out += &format!("  description: {}\n", self.manifest.description);
        }
        out += &format!(
            "  sizes: nv = {}, np = {}, nc = {}, inputs m = {} (+ mc = {}), outputs p = {}; state n = nv + nc = {}\n",
            s.nv, s.np, s.nc, s.m, s.mc, s.p, s.n()
        );
        let kind = match (s.np > 0, s.nc > 0) {
            (true, true) => "index-2 DAE, coupled Navier-Stokes + concentration",
            (true, false) => "index-2 DAE, (Navier-)Stokes only",
            (false, true) => "state space (no G), coupled",
            (false, false) => "state space (no G)",
        };
        out += &format!("  kind: {kind}\n");
        let sym = |a: &Csc| {
            if a.nrows != a.ncols {
                "rectangular".to_string()
            } else {
                let r = a.asymmetry() / a.max_abs().max(f64::MIN_POSITIVE);
                if r == 0.0 {
                    "symmetric".into()
                } else if r <= 1e-12 {
                    format!("symmetric to rounding (rel. asymmetry {r:.1e})")
                } else {
                    format!("nonsymmetric (rel. asymmetry {r:.1e})")
                }
            }
        };
        let sparse: [(&str, Option<&Csc>); 6] = [
            ("Mz", Some(&self.mz)),
            ("Az", Some(&self.az)),
            ("G", self.g.as_ref()),
            ("Mc", self.mc.as_ref()),
            ("Ac", self.ac.as_ref()),
            ("Rw", self.rw.as_ref()),
        ];
        for (name, a) in sparse {
            match a {
                Some(a) => {
                    out += &format!(
                        "  {name:<3} {:>8} x {:<8} nnz {:>10}  {}\n",
                        a.nrows,
                        a.ncols,
                        a.nnz(),
                        sym(a)
                    )
                }
                None => out += &format!("  {name:<3} absent\n"),
            }
        }
        let dense: [(&str, Option<&Mat<f64>>); 5] = [
            ("Bz", Some(&self.bz)),
            ("Bc", self.bc.as_ref()),
            ("Cz", self.cz.as_ref()),
            ("Cc", self.cc.as_ref()),
            ("K0", self.k0.as_ref()),
        ];
        for (name, a) in dense {
            match a {
                Some(a) => {
                    out += &format!("  {name:<3} {:>8} x {:<8} dense\n", a.nrows(), a.ncols())
                }
                None => out += &format!("  {name:<3} absent\n"),
            }
        }
        for (k, v) in &self.manifest.parameters {
            out += &format!("  parameter {k} = {v}\n");
        }
        out
    }
}

impl Bundle {
    /// A writer for every matrix this bundle holds, under `manifest`.
    pub fn writer(&self, manifest: Manifest) -> BundleWriter<'_> {
        let mut sparse = vec![("Mz", &self.mz), ("Az", &self.az)];
        for (n, m) in [
            ("G", &self.g),
            ("Mc", &self.mc),
            ("Ac", &self.ac),
            ("Rw", &self.rw),
        ] {
            if let Some(m) = m {
                sparse.push((n, m));
            }
        }
        let mut dense = vec![("Bz", &self.bz)];
        for (n, m) in [
            ("Bc", &self.bc),
            ("Cz", &self.cz),
            ("Cc", &self.cc),
            ("K0", &self.k0),
        ] {
            if let Some(m) = m {
                dense.push((n, m));
            }
        }
        BundleWriter {
            manifest,
            sparse,
            dense,
        }
    }
}

/// Matrices to write as a bundle.
pub struct BundleWriter<'a> {
    pub manifest: Manifest,
    pub sparse: Vec<(&'a str, &'a Csc)>,
    pub dense: Vec<(&'a str, &'a Mat<f64>)>,
}

impl BundleWriter<'_> {
    /// Write all matrices (each atomically) and then the manifest, which names
    /// them; the manifest is written last, so a bundle that was interrupted has
    /// no manifest that points at half-written files.
    pub fn write(mut self, dir: &Path) -> Result<Manifest> {
        crate::format::atomic::create_dir(dir)?;
        for (name, a) in &self.sparse {
            let f = format!("{name}.mtx");
            mtx::write_sparse(&dir.join(&f), a, &format!("{name} of a {FORMAT} bundle"))?;
            self.manifest.matrices.insert(name.to_string(), f);
        }
        for (name, a) in &self.dense {
            let f = format!("{name}.mtx");
            mtx::write_dense(
                &dir.join(&f),
                a.as_ref(),
                &format!("{name} of a {FORMAT} bundle"),
            )?;
            self.manifest.matrices.insert(name.to_string(), f);
        }
        crate::format::atomic::write_bytes(
            &dir.join(MANIFEST),
            self.manifest.to_json().as_bytes(),
        )?;
        Ok(self.manifest)
    }
}
