#![no_main]
//! Structure-aware fuzzing of bundle loading: a small valid bundle with one
//! matrix file replaced by a generated one (header variants, size lines from
//! exact to absurd, entries in and out of range) and an optional manifest
//! with generated keys and values. `Bundle::load` must never panic and never
//! allocate what no file backs (libFuzzer's malloc limit reports that).
use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use std::fmt::Write as _;

#[derive(Arbitrary, Debug)]
enum Size {
    Exact,
    Small(u8),
    Huge(u64),
    Max,
    Text(String),
}

#[derive(Arbitrary, Debug)]
enum Header {
    CoordinateReal,
    CoordinatePattern,
    CoordinateSymmetric,
    ArrayReal,
    ArraySymmetric,
    Raw(String),
}

#[derive(Arbitrary, Debug)]
struct MatrixCase {
    /// Which of the bundle's matrices is replaced.
    which: u8,
    header: Header,
    rows: Size,
    cols: Size,
    nnz: Size,
    entries: Vec<(u8, u8, f64)>,
    trailer: Option<String>,
}

#[derive(Arbitrary, Debug)]
struct ManifestCase {
    keys: Vec<(String, ManifestValue)>,
    matrices: Vec<(u8, String)>,
}

#[derive(Arbitrary, Debug)]
enum ManifestValue {
    Int(i64),
    Float(f64),
    Text(String),
    Bool(bool),
}

#[derive(Arbitrary, Debug)]
struct Case {
    matrix: MatrixCase,
    manifest: Option<ManifestCase>,
}

const NAMES: [&str; 8] = ["Mz", "Az", "G", "Bz", "Cz", "K0", "Mc", "Rw"];
const KEYS: [&str; 8] = [
    "format", "version", "matrices", "parameters", "nv", "np", "description", "matrics",
];

fn base() -> Vec<(&'static str, String)> {
    let sp = |e: &[(usize, usize, f64)], n: usize, m: usize| {
        let mut s = format!("%%MatrixMarket matrix coordinate real general\n{n} {m} {}\n", e.len());
        for (i, j, v) in e {
            let _ = writeln!(s, "{i} {j} {v:?}");
        }
        s
    };
    vec![
        ("Mz", sp(&[(1, 1, 2.0), (2, 2, 2.0), (3, 3, 2.0)], 3, 3)),
        ("Az", sp(&[(1, 1, -1.0), (2, 2, -1.0), (3, 3, -1.0), (1, 2, 0.3)], 3, 3)),
        ("G", sp(&[(1, 1, 1.0), (2, 1, -1.0)], 3, 1)),
        ("Bz", "%%MatrixMarket matrix array real general\n3 1\n1\n0\n0\n".into()),
        ("Cz", "%%MatrixMarket matrix array real general\n1 3\n1\n1\n0\n".into()),
    ]
}

fn size(s: &Size, exact: usize) -> String {
    match s {
        Size::Exact => exact.to_string(),
        Size::Small(v) => v.to_string(),
        Size::Huge(v) => v.to_string(),
        Size::Max => u64::MAX.to_string(),
        Size::Text(t) => t.chars().take(24).filter(|c| *c != '\n').collect(),
    }
}

fn matrix(c: &MatrixCase) -> String {
    let header = match &c.header {
        Header::CoordinateReal => "%%MatrixMarket matrix coordinate real general".to_string(),
        Header::CoordinatePattern => "%%MatrixMarket matrix coordinate pattern general".into(),
        Header::CoordinateSymmetric => "%%MatrixMarket matrix coordinate real symmetric".into(),
        Header::ArrayReal => "%%MatrixMarket matrix array real general".into(),
        Header::ArraySymmetric => "%%MatrixMarket matrix array real symmetric".into(),
        Header::Raw(t) => t.chars().take(80).filter(|c| *c != '\n').collect(),
    };
    let array = header.contains("array");
    let entries: Vec<_> = c.entries.iter().take(64).collect();
    let mut s = format!("{header}\n{} {}", size(&c.rows, 3), size(&c.cols, 3));
    if !array {
        let _ = write!(s, " {}", size(&c.nnz, entries.len()));
    }
    s.push('\n');
    for (i, j, v) in entries {
        if array {
            let _ = writeln!(s, "{v:?}");
        } else {
            let _ = writeln!(s, "{} {} {v:?}", i % 5, j % 5);
        }
    }
    if let Some(t) = &c.trailer {
        s.extend(t.chars().take(200));
    }
    s
}

fn manifest(m: &ManifestCase) -> String {
    let mut obj = serde_json::Map::new();
    obj.insert("format".into(), "flowlqr-bundle".into());
    obj.insert("version".into(), 1.into());
    for (k, v) in m.keys.iter().take(8) {
        let key = KEYS.get(k.len() % 9).map(|s| s.to_string()).unwrap_or_else(|| k.clone());
        let val = match v {
            ManifestValue::Int(i) => serde_json::Value::from(*i),
            ManifestValue::Float(f) => serde_json::Number::from_f64(*f)
                .map(serde_json::Value::Number)
                .unwrap_or(serde_json::Value::Null),
            ManifestValue::Text(t) => serde_json::Value::from(t.clone()),
            ManifestValue::Bool(b) => serde_json::Value::from(*b),
        };
        obj.insert(key, val);
    }
    if !m.matrices.is_empty() {
        let mut mats = serde_json::Map::new();
        for (w, f) in m.matrices.iter().take(8) {
            let name = NAMES[*w as usize % NAMES.len()];
            let file: String = f.chars().filter(|c| c.is_ascii_alphanumeric() || *c == '.').take(20).collect();
            mats.insert(name.into(), file.into());
        }
        obj.insert("matrices".into(), mats.into());
    }
    serde_json::Value::Object(obj).to_string()
}

fuzz_target!(|case: Case| {
    let dir = std::env::temp_dir().join(format!("flowlqr-fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let which = NAMES[case.matrix.which as usize % NAMES.len()];
    for (name, text) in base() {
        std::fs::write(dir.join(format!("{name}.mtx")), text).unwrap();
    }
    std::fs::write(dir.join(format!("{which}.mtx")), matrix(&case.matrix)).unwrap();
    if let Some(m) = &case.manifest {
        std::fs::write(dir.join("problem.json"), manifest(m)).unwrap();
    }
    if let Ok(b) = flowlqr::bundle::Bundle::load(&dir) {
        // whatever loads must be usable by the summary code without panicking
        let _ = b.sizes();
    }
});
