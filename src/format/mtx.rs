//! Matrix Market I/O.
//!
//! Reading accepts
//! * `coordinate` with field `real`, `integer` or `pattern` and symmetry
//!   `general`, `symmetric` or `skew-symmetric` (only the lower triangle may be
//!   stored for the latter two, as the format prescribes; it is mirrored);
//! * `array` with field `real` or `integer` and symmetry `general` or
//!   `symmetric` (lower triangle, column by column);
//! * comment lines (`%`) and blank lines anywhere after the header;
//! * gzip-compressed files (`.gz`, detected by content).
//!
//! **Duplicate entries of a coordinate file are summed**, as finite element
//! codes that write element contributions expect. `complex` and `hermitian`
//! files are refused with a message. Values must be finite.
//!
//! Writing produces `coordinate real general` for sparse matrices and
//! `array real general` for dense ones. Every value is printed with Rust's
//! shortest round-trip formatting, so reading back gives the same bits.

use crate::algebra::sparse::Csc;
use crate::error::{Error, Result};
use crate::format::atomic;
use faer::{Mat, MatRef};
use std::io::Read;
use std::path::Path;

/// What a Matrix Market file holds.
#[derive(Debug, Clone)]
pub enum MtxData {
    /// From a `coordinate` file.
    Sparse(Csc),
    /// From an `array` file.
    Dense(Mat<f64>),
}

impl MtxData {
    pub fn shape(&self) -> (usize, usize) {
        match self {
            MtxData::Sparse(a) => (a.nrows, a.ncols),
            MtxData::Dense(a) => (a.nrows(), a.ncols()),
        }
    }
    pub fn into_sparse(self) -> Csc {
        match self {
            MtxData::Sparse(a) => a,
            MtxData::Dense(a) => Csc::from_dense(a.as_ref()),
        }
    }
    pub fn into_dense(self) -> Mat<f64> {
        match self {
            MtxData::Sparse(a) => a.to_dense(),
            MtxData::Dense(a) => a,
        }
    }
    /// [`MtxData::into_dense`], refusing a sparse matrix whose dense form
    /// would be far larger than its file (more than 2^28 entries and 16 per
    /// stored entry).
    pub fn try_into_dense(self) -> std::result::Result<Mat<f64>, String> {
        if let MtxData::Sparse(a) = &self {
            let entries = a.nrows.checked_mul(a.ncols);
            if entries.is_none_or(|e| e > FREE_DENSE.max(a.nnz().saturating_mul(16))) {
                return Err(format!(
                    "{} x {} with {} stored entries is too large to hold densely (a dense input, output or gain matrix has few columns or rows)",
                    a.nrows,
                    a.ncols,
                    a.nnz()
                ));
            }
        }
        Ok(self.into_dense())
    }
    /// Stored entries (nonzeros of a sparse file, all entries of a dense one).
    pub fn nnz(&self) -> usize {
        match self {
            MtxData::Sparse(a) => a.nnz(),
            MtxData::Dense(a) => a.nrows() * a.ncols(),
        }
    }
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Format {
    Coordinate,
    Array,
}
#[derive(Clone, Copy, PartialEq, Debug)]
enum Field {
    Real,
    Integer,
    Pattern,
}
#[derive(Clone, Copy, PartialEq, Debug)]
enum Symmetry {
    General,
    Symmetric,
    Skew,
}

/// Largest dimension we accept, to refuse absurd size lines before allocating.
const MAX_DIM: usize = 1 << 40;

/// Dimensions a coordinate file may declare whatever its size: its
/// compressed-column form allocates one word per column (and a transpose one
/// per row), so beyond this a dimension must be backed by the file's length.
const FREE_DIM: usize = 1 << 24;

/// Entries a sparse matrix may have when made dense, beyond 16 per stored
/// entry (2 GiB of doubles).
const FREE_DENSE: usize = 1 << 28;

/// Bounds on a file's size line, checked before anything is allocated: what
/// the other matrices of a bundle allow (`usize::MAX`: no bound).
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub max_rows: usize,
    pub max_cols: usize,
}

impl Limits {
    pub const NONE: Limits = Limits {
        max_rows: usize::MAX,
        max_cols: usize::MAX,
    };
}

/// Read a Matrix Market file (plain or gzip).
pub fn read(path: &Path) -> Result<MtxData> {
    read_within(path, Limits::NONE, "")
}

/// Read a Matrix Market file whose size line must keep within `limits`
/// (`context` says where they come from, e.g. "Mz is 1852 x 1852").
pub fn read_within(path: &Path, limits: Limits, context: &str) -> Result<MtxData> {
    let raw = std::fs::read(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let bytes = if raw.len() >= 2 && raw[0] == 0x1f && raw[1] == 0x8b {
        let mut out = Vec::with_capacity(raw.len() * 4);
        flate2::read::MultiGzDecoder::new(&raw[..])
            .read_to_end(&mut out)
            .map_err(|e| Error::io(path, "cannot decompress gzip", e))?;
        out
    } else {
        raw
    };
    parse_within(path, &bytes, limits, context)
}

/// Parse the bytes of a Matrix Market file; `path` is used in messages only.
/// Never panics, whatever the input (this is the fuzzing entry point).
pub fn parse(path: &Path, bytes: &[u8]) -> Result<MtxData> {
    parse_within(path, bytes, Limits::NONE, "")
}

/// [`parse`] with bounds on the size line (see [`read_within`]).
pub fn parse_within(path: &Path, bytes: &[u8], limits: Limits, context: &str) -> Result<MtxData> {
    let mut lines = Lines {
        buf: bytes,
        pos: 0,
        line: 0,
    };
    let header = match lines.next_line() {
        Some(h) => h,
        None => {
            return Err(Error::parse(
                path,
                1,
                "empty file, expected a %%MatrixMarket header",
            ))
        }
    };
    let (format, field, symmetry) = parse_header(path, header)?;
    // size line: first line that is neither a comment nor blank
    let size_line = loop {
        match lines.next_line() {
            None => return Err(Error::parse(path, lines.line + 1, "missing size line")),
            Some(l) => {
                let t = trim(l);
                if t.is_empty() || t[0] == b'%' {
                    continue;
                }
                break t;
            }
        }
    };
    let size_no = lines.line;
    let mut toks = Tokens {
        s: size_line,
        pos: 0,
    };
    let nrows = toks.usize_tok(path, size_no, "number of rows")?;
    let ncols = toks.usize_tok(path, size_no, "number of columns")?;
    if nrows > MAX_DIM || ncols > MAX_DIM {
        return Err(Error::parse(
            path,
            size_no,
            format!("dimensions {nrows} x {ncols} are too large"),
        ));
    }
    if nrows > limits.max_rows || ncols > limits.max_cols {
        let bound = |b: usize| {
            if b == usize::MAX {
                "any".to_string()
            } else {
                b.to_string()
            }
        };
        return Err(Error::parse(
            path,
            size_no,
            format!(
                "size line declares {nrows} x {ncols}, but at most {} rows and {} columns fit ({})",
                bound(limits.max_rows),
                bound(limits.max_cols),
                context
            ),
        ));
    }
    if symmetry != Symmetry::General && nrows != ncols {
        return Err(Error::parse(
            path,
            size_no,
            format!("a symmetric matrix must be square, got {nrows} x {ncols}"),
        ));
    }
    match format {
        Format::Coordinate => {
            let nnz = toks.usize_tok(path, size_no, "number of entries")?;
            toks.end(path, size_no)?;
            // duplicates are allowed (they are summed), but not more than 2^40 entries
            if nnz > MAX_DIM {
                return Err(Error::parse(
                    path,
                    size_no,
                    format!("{nnz} entries is too many"),
                ));
            }
            let backed = FREE_DIM.max(bytes.len().saturating_mul(64));
            if nrows.max(ncols) > backed {
                return Err(Error::parse(
                    path,
                    size_no,
                    format!(
                        "size line declares {nrows} x {ncols}: a coordinate file of {} bytes \
                         cannot describe more than {backed} rows or columns",
                        bytes.len()
                    ),
                ));
            }
            read_coordinate(path, &mut lines, nrows, ncols, nnz, field, symmetry)
        }
        Format::Array => {
            toks.end(path, size_no)?;
            read_array(path, &mut lines, nrows, ncols, field, symmetry)
        }
    }
}

fn parse_header(path: &Path, header: &[u8]) -> Result<(Format, Field, Symmetry)> {
    let h = String::from_utf8_lossy(trim(header)).to_ascii_lowercase();
    let words: Vec<&str> = h.split_ascii_whitespace().collect();
    if words.first() != Some(&"%%matrixmarket") {
        return Err(Error::parse(path, 1, "missing %%MatrixMarket header"));
    }
    if words.len() != 5 {
        return Err(Error::parse(
            path,
            1,
            "header must read: %%MatrixMarket matrix <format> <field> <symmetry>",
        ));
    }
    if words[1] != "matrix" {
        return Err(Error::Unsupported {
            path: path.into(),
            line: 1,
            msg: format!("object '{}' (only 'matrix')", words[1]),
        });
    }
    let format = match words[2] {
        "coordinate" => Format::Coordinate,
        "array" => Format::Array,
        w => {
            return Err(Error::parse(
                path,
                1,
                format!("unknown format '{w}' (coordinate or array)"),
            ))
        }
    };
    let field = match words[3] {
        "real" | "double" => Field::Real,
        "integer" => Field::Integer,
        "pattern" => Field::Pattern,
        "complex" => {
            return Err(Error::Unsupported {
                path: path.into(),
                line: 1,
                msg: "complex matrices are not accepted: the bundle is real".into(),
            })
        }
        w => return Err(Error::parse(path, 1, format!("unknown field '{w}'"))),
    };
    let symmetry = match words[4] {
        "general" => Symmetry::General,
        "symmetric" => Symmetry::Symmetric,
        "skew-symmetric" => Symmetry::Skew,
        "hermitian" => {
            return Err(Error::Unsupported {
                path: path.into(),
                line: 1,
                msg: "hermitian matrices are not accepted".into(),
            })
        }
        w => return Err(Error::parse(path, 1, format!("unknown symmetry '{w}'"))),
    };
    if format == Format::Array && field == Field::Pattern {
        return Err(Error::parse(path, 1, "array format cannot be 'pattern'"));
    }
    if format == Format::Array && symmetry == Symmetry::Skew {
        return Err(Error::Unsupported {
            path: path.into(),
            line: 1,
            msg: "array skew-symmetric (use coordinate)".into(),
        });
    }
    Ok((format, field, symmetry))
}

fn read_coordinate(
    path: &Path,
    lines: &mut Lines<'_>,
    nrows: usize,
    ncols: usize,
    nnz: usize,
    field: Field,
    symmetry: Symmetry,
) -> Result<MtxData> {
    let guess = nnz.min(lines.buf.len() / 4 + 1);
    let mirror = symmetry != Symmetry::General;
    let cap = if mirror {
        guess.saturating_mul(2)
    } else {
        guess
    };
    let mut rr = Vec::with_capacity(cap);
    let mut cc = Vec::with_capacity(cap);
    let mut vv = Vec::with_capacity(cap);
    let mut seen = 0usize;
    while let Some(l) = lines.next_line() {
        let t = trim(l);
        if t.is_empty() || t[0] == b'%' {
            continue;
        }
        let no = lines.line;
        if seen == nnz {
            return Err(Error::parse(
                path,
                no,
                format!("more entries than the {nnz} the size line declares"),
            ));
        }
        let mut toks = Tokens { s: t, pos: 0 };
        let i = toks.usize_tok(path, no, "row index")?;
        let j = toks.usize_tok(path, no, "column index")?;
        if i == 0 || i > nrows {
            return Err(Error::parse(
                path,
                no,
                format!("row index {i} out of range 1..={nrows}"),
            ));
        }
        if j == 0 || j > ncols {
            return Err(Error::parse(
                path,
                no,
                format!("column index {j} out of range 1..={ncols}"),
            ));
        }
        let v = match field {
            Field::Pattern => 1.0,
            Field::Real => toks.f64_tok(path, no)?,
            Field::Integer => toks.int_tok(path, no)?,
        };
        toks.end(path, no)?;
        let (i, j) = (i - 1, j - 1);
        match symmetry {
            Symmetry::General => {}
            Symmetry::Symmetric => {
                if i < j {
                    return Err(Error::parse(
                        path,
                        no,
                        format!(
                            "entry ({}, {}) above the diagonal of a symmetric file",
                            i + 1,
                            j + 1
                        ),
                    ));
                }
            }
            Symmetry::Skew => {
                if i <= j {
                    return Err(Error::parse(
                        path,
                        no,
                        format!(
                            "entry ({}, {}) on or above the diagonal of a skew-symmetric file",
                            i + 1,
                            j + 1
                        ),
                    ));
                }
            }
        }
        rr.push(i);
        cc.push(j);
        vv.push(v);
        if mirror && i != j {
            rr.push(j);
            cc.push(i);
            vv.push(if symmetry == Symmetry::Skew { -v } else { v });
        }
        seen += 1;
    }
    if seen < nnz {
        return Err(Error::parse(
            path,
            lines.line + 1,
            format!("file ends after {seen} of {nnz} entries"),
        ));
    }
    Ok(MtxData::Sparse(Csc::from_triplets(
        nrows, ncols, &rr, &cc, &vv,
    )))
}

fn read_array(
    path: &Path,
    lines: &mut Lines<'_>,
    nrows: usize,
    ncols: usize,
    field: Field,
    symmetry: Symmetry,
) -> Result<MtxData> {
    let total = match symmetry {
        Symmetry::General => nrows.checked_mul(ncols),
        _ => nrows.checked_mul(nrows + 1).map(|x| x / 2),
    }
    .filter(|&t| t <= MAX_DIM)
    .ok_or_else(|| Error::parse(path, lines.line, "array too large"))?;
    // refuse to allocate more than the file can possibly hold (>= 2 bytes a value)
    if total > lines.buf.len() / 2 + 1 {
        return Err(Error::parse(
            path,
            lines.line,
            format!(
                "size line declares {total} values but the file is only {} bytes",
                lines.buf.len()
            ),
        ));
    }
    let mut vals = Vec::with_capacity(total);
    while let Some(l) = lines.next_line() {
        let t = trim(l);
        if t.is_empty() || t[0] == b'%' {
            continue;
        }
        let no = lines.line;
        let mut toks = Tokens { s: t, pos: 0 };
        // one value per line is the standard; several are tolerated
        while toks.more() {
            if vals.len() == total {
                return Err(Error::parse(
                    path,
                    no,
                    format!("more values than the {total} the size line declares"),
                ));
            }
            let v = match field {
                Field::Integer => toks.int_tok(path, no)?,
                _ => toks.f64_tok(path, no)?,
            };
            vals.push(v);
        }
    }
    if vals.len() < total {
        return Err(Error::parse(
            path,
            lines.line + 1,
            format!("file ends after {} of {total} values", vals.len()),
        ));
    }
    let mut a = Mat::<f64>::zeros(nrows, ncols);
    match symmetry {
        Symmetry::General => {
            let mut k = 0;
            for j in 0..ncols {
                for i in 0..nrows {
                    a[(i, j)] = vals[k];
                    k += 1;
                }
            }
        }
        _ => {
            let mut k = 0;
            for j in 0..ncols {
                for i in j..nrows {
                    a[(i, j)] = vals[k];
                    a[(j, i)] = vals[k];
                    k += 1;
                }
            }
        }
    }
    Ok(MtxData::Dense(a))
}

struct Lines<'a> {
    buf: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    #[inline]
    fn next_line(&mut self) -> Option<&'a [u8]> {
        if self.pos >= self.buf.len() {
            return None;
        }
        let rest = &self.buf[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        self.pos += end + 1;
        self.line += 1;
        Some(&rest[..end])
    }
}

#[inline]
fn is_space(b: u8) -> bool {
    b == b' ' || b == b'\t' || b == b'\r' || b == 0x0b || b == 0x0c
}

fn trim(s: &[u8]) -> &[u8] {
    let mut a = 0;
    let mut b = s.len();
    while a < b && is_space(s[a]) {
        a += 1;
    }
    while b > a && is_space(s[b - 1]) {
        b -= 1;
    }
    &s[a..b]
}

struct Tokens<'a> {
    s: &'a [u8],
    pos: usize,
}

impl<'a> Tokens<'a> {
    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        while self.pos < self.s.len() && is_space(self.s[self.pos]) {
            self.pos += 1;
        }
        if self.pos >= self.s.len() {
            return None;
        }
        let st = self.pos;
        while self.pos < self.s.len() && !is_space(self.s[self.pos]) {
            self.pos += 1;
        }
        Some(&self.s[st..self.pos])
    }
    fn more(&mut self) -> bool {
        while self.pos < self.s.len() && is_space(self.s[self.pos]) {
            self.pos += 1;
        }
        self.pos < self.s.len()
    }
    fn end(&mut self, path: &Path, no: usize) -> Result<()> {
        match self.next() {
            None => Ok(()),
            Some(t) => Err(Error::parse(
                path,
                no,
                format!("unexpected extra token '{}'", show(t)),
            )),
        }
    }
    #[inline]
    fn usize_tok(&mut self, path: &Path, no: usize, what: &str) -> Result<usize> {
        let t = self
            .next()
            .ok_or_else(|| Error::parse(path, no, format!("missing {what}")))?;
        parse_usize(t).ok_or_else(|| Error::parse(path, no, format!("bad {what} '{}'", show(t))))
    }
    #[inline]
    fn f64_tok(&mut self, path: &Path, no: usize) -> Result<f64> {
        let t = self
            .next()
            .ok_or_else(|| Error::parse(path, no, "missing value"))?;
        let v = parse_f64(t)
            .ok_or_else(|| Error::parse(path, no, format!("bad value '{}'", show(t))))?;
        if !v.is_finite() {
            return Err(Error::parse(
                path,
                no,
                format!("non-finite value '{}'", show(t)),
            ));
        }
        Ok(v)
    }
    fn int_tok(&mut self, path: &Path, no: usize) -> Result<f64> {
        let t = self
            .next()
            .ok_or_else(|| Error::parse(path, no, "missing value"))?;
        let s = std::str::from_utf8(t).ok();
        s.and_then(|s| s.parse::<i64>().ok())
            .map(|v| v as f64)
            .ok_or_else(|| Error::parse(path, no, format!("bad integer value '{}'", show(t))))
    }
}

fn show(t: &[u8]) -> String {
    let s = String::from_utf8_lossy(&t[..t.len().min(40)]).into_owned();
    s.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

#[inline]
fn parse_usize(t: &[u8]) -> Option<usize> {
    if t.is_empty() || t.len() > 19 {
        return None;
    }
    let mut v: usize = 0;
    for &b in t {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        v = v * 10 + d as usize;
    }
    Some(v)
}

/// Fast path for plain decimals (`-1.25e-3`, `0.5`, `3`) with at most 19
/// significant digits and a small exponent, where the result of one
/// multiplication or division by an exact power of ten is correctly rounded;
/// everything else goes to the standard library's correctly rounded parser.
#[inline]
fn parse_f64(t: &[u8]) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let mut p = 0;
    let n = t.len();
    let neg = match t.first() {
        Some(b'-') => {
            p += 1;
            true
        }
        Some(b'+') => {
            p += 1;
            false
        }
        _ => false,
    };
    let mut mant: u64 = 0;
    let mut digits = 0;
    let mut exp10: i32 = 0;
    let mut any = false;
    while p < n && t[p].is_ascii_digit() {
        if digits < 19 {
            mant = mant * 10 + (t[p] - b'0') as u64;
            if mant != 0 {
                digits += 1;
            }
        } else {
            return std_parse(t);
        }
        any = true;
        p += 1;
    }
    if p < n && t[p] == b'.' {
        p += 1;
        while p < n && t[p].is_ascii_digit() {
            if digits < 19 {
                mant = mant * 10 + (t[p] - b'0') as u64;
                if mant != 0 {
                    digits += 1;
                }
                exp10 -= 1;
            } else {
                return std_parse(t);
            }
            any = true;
            p += 1;
        }
    }
    if !any {
        return std_parse(t);
    }
    if p < n && (t[p] == b'e' || t[p] == b'E') {
        p += 1;
        let mut eneg = false;
        if p < n && (t[p] == b'-' || t[p] == b'+') {
            eneg = t[p] == b'-';
            p += 1;
        }
        let st = p;
        let mut e: i32 = 0;
        while p < n && t[p].is_ascii_digit() {
            if e > 100_000 {
                return std_parse(t);
            }
            e = e * 10 + (t[p] - b'0') as i32;
            p += 1;
        }
        if p == st {
            return None;
        }
        exp10 += if eneg { -e } else { e };
    }
    if p != n {
        return std_parse(t);
    }
    // exact when the mantissa fits in 53 bits and |exp| <= 22 (Clinger's fast path)
    if mant < (1u64 << 53) && (-22..=22).contains(&exp10) {
        let m = mant as f64;
        let v = if exp10 < 0 {
            m / POW10[(-exp10) as usize]
        } else {
            m * POW10[exp10 as usize]
        };
        return Some(if neg { -v } else { v });
    }
    std_parse(t)
}

#[cold]
fn std_parse(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse::<f64>().ok()
}

/// Write a sparse matrix as `coordinate real general`, atomically.
pub fn write_sparse(path: &Path, a: &Csc, comment: &str) -> Result<()> {
    if a.vals.iter().any(|x| !x.is_finite()) {
        return Err(Error::Input(format!(
            "{}: refusing to write a matrix with non-finite values",
            path.display()
        )));
    }
    atomic::write_with(path, |w| {
        writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
        for l in comment.lines() {
            writeln!(w, "% {l}")?;
        }
        writeln!(w, "{} {} {}", a.nrows, a.ncols, a.nnz())?;
        for j in 0..a.ncols {
            let (ri, vi) = a.col(j);
            for (&i, &x) in ri.iter().zip(vi) {
                writeln!(w, "{} {} {:e}", i + 1, j + 1, x)?;
            }
        }
        Ok(())
    })
}

/// Write a dense matrix as `array real general` (column major), atomically.
pub fn write_dense(path: &Path, a: MatRef<'_, f64>, comment: &str) -> Result<()> {
    if a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(Error::Input(format!(
            "{}: refusing to write a matrix with non-finite values",
            path.display()
        )));
    }
    atomic::write_with(path, |w| {
        writeln!(w, "%%MatrixMarket matrix array real general")?;
        for l in comment.lines() {
            writeln!(w, "% {l}")?;
        }
        writeln!(w, "{} {}", a.nrows(), a.ncols())?;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                writeln!(w, "{:e}", a[(i, j)])?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sparse_matrix_too_large_to_hold_densely_is_refused() {
        let big = MtxData::Sparse(Csc::zeros(40_000, 40_000));
        let err = big.try_into_dense().unwrap_err();
        assert!(err.contains("40000 x 40000"), "{err}");
        let small = MtxData::Sparse(Csc::zeros(1000, 3));
        assert_eq!(small.try_into_dense().unwrap().nrows(), 1000);
    }

    fn p(s: &str) -> Result<MtxData> {
        parse(Path::new("t.mtx"), s.as_bytes())
    }

    #[test]
    fn fast_float_matches_std() {
        for s in [
            "0",
            "-0.0",
            "1",
            "1.5",
            "-2.25e-3",
            "3.141592653589793",
            "1e22",
            "1e-22",
            "123456789012345678",
            "5e-324",
            "1.7976931348623157e308",
            "0.1",
            "2.2250738585072014e-308",
            "9007199254740993",
            "+4.5E+02",
            ".5",
            "5.",
        ] {
            assert_eq!(
                parse_f64(s.as_bytes()).map(f64::to_bits),
                s.parse::<f64>().ok().map(f64::to_bits),
                "{s}"
            );
        }
        assert!(parse_f64(b"1e").is_none());
        assert!(parse_f64(b"abc").is_none());
    }

    #[test]
    fn symmetric_is_mirrored_and_duplicates_summed() {
        let m = p("%%MatrixMarket matrix coordinate real symmetric\n% c\n\n3 3 4\n1 1 2\n2 1 -1\n2 1 -1\n3 3 1e0\n").unwrap();
        let a = m.into_sparse();
        assert_eq!(a.get(0, 1), -2.0);
        assert_eq!(a.get(1, 0), -2.0);
        assert_eq!(a.get(2, 2), 1.0);
    }

    #[test]
    fn skew_and_pattern_and_integer() {
        let a = p("%%MatrixMarket matrix coordinate integer skew-symmetric\n2 2 1\n2 1 3\n")
            .unwrap()
            .into_sparse();
        assert_eq!((a.get(1, 0), a.get(0, 1)), (3.0, -3.0));
        let b = p("%%MatrixMarket matrix coordinate pattern general\n2 2 1\n1 2\n")
            .unwrap()
            .into_sparse();
        assert_eq!(b.get(0, 1), 1.0);
        let c = p("%%MatrixMarket matrix array real symmetric\n2 2\n1\n2\n3\n")
            .unwrap()
            .into_dense();
        assert_eq!((c[(0, 1)], c[(1, 0)], c[(1, 1)]), (2.0, 2.0, 3.0));
    }

    #[test]
    fn errors_name_the_line() {
        let e = p("%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1\n3 1 1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.mtx:4:") && e.contains("row index 3"),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("complex"), "{e}");
        let e = p("%%MatrixMarket matrix coordinate real general\n1 1 1\n1 1 nan\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains(":3:") && e.contains("non-finite"), "{e}");
    }
}
