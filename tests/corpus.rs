//! The corpus of bad inputs: every file and bundle under tests/bad_* must be
//! refused with one line that names the file and says what is wrong.
use flowlqr::bundle::Bundle;
use std::path::Path;

fn expectations(dir: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (a, b) = l.split_once(" | ").unwrap();
            (a.trim().to_string(), b.trim().to_string())
        })
        .collect()
}

#[test]
fn every_bad_matrix_file_gets_its_one_line_error() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_mtx");
    let exp = expectations(&dir);
    let listed: std::collections::BTreeSet<_> = exp.iter().map(|e| e.0.clone()).collect();
    for f in std::fs::read_dir(&dir).unwrap() {
        let name = f.unwrap().file_name().into_string().unwrap();
        if name != "expected.txt" {
            assert!(
                listed.contains(&name),
                "{name} has no expectation in expected.txt"
            );
        }
    }
    for (file, want) in exp {
        let path = dir.join(&file);
        let err = flowlqr::mtx::read(&path).expect_err(&file).to_string();
        assert!(!err.contains('\n'), "{file}: error is not one line: {err}");
        assert!(
            err.contains(&file),
            "{file}: error does not name the file: {err}"
        );
        assert!(err.contains(&want), "{file}: error '{err}' lacks '{want}'");
    }
}

#[test]
fn every_bad_bundle_gets_its_one_line_error() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_bundles");
    let exp = expectations(&dir);
    assert!(exp.len() >= 15);
    for (name, want) in exp {
        let err = Bundle::load(&dir.join(&name)).expect_err(&name).to_string();
        assert!(!err.contains('\n'), "{name}: error is not one line: {err}");
        assert!(
            err.contains(&name),
            "{name}: error does not name the bundle's file: {err}"
        );
        assert!(err.contains(&want), "{name}: error '{err}' lacks '{want}'");
    }
}

#[test]
fn random_corruptions_never_panic() {
    // a cheap in-suite stand-in for the fuzzer (fuzz/ has the real target)
    let base = b"%%MatrixMarket matrix coordinate real symmetric\n% c\n3 3 4\n1 1 2.5\n2 1 -1e-3\n3 2 7\n3 3 1\n".to_vec();
    let mut s: u64 = 0x9e3779b97f4a7c15;
    for _ in 0..20000 {
        let mut b = base.clone();
        for _ in 0..(s % 4 + 1) {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            if b.is_empty() {
                break;
            }
            let pos = (s >> 33) as usize % b.len();
            match (s >> 20) % 3 {
                0 => b[pos] = (s >> 40) as u8,
                1 => {
                    b.remove(pos);
                }
                _ => b.insert(pos, b"0123456789 .-e\n%"[((s >> 44) % 16) as usize]),
            }
        }
        let _ = flowlqr::mtx::parse(Path::new("x.mtx"), &b);
    }
}
