//! Write the prescribed-spectrum bundle of `flowlqr::spectral` (issue 24's
//! slow cluster with an unstable pair) to a directory, for trying `solve` on it:
//! `cargo run --release --example write_spectral -- DIR [stable]` (`stable`:
//! the pair mirrored into the left half plane, everything else the same).
fn main() -> flowlqr::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "spectral-bundle".into());
    let mut sp = flowlqr::spectral::Spectral::slow_cluster_with_unstable_pair();
    if std::env::args().nth(2).as_deref() == Some("stable") {
        sp.flow[0].0 = -sp.flow[0].0;
    }
    let b = sp.bundle();
    b.writer(b.manifest.clone())
        .write(std::path::Path::new(&dir))?;
    let s = b.sizes();
    println!("wrote {dir}: nv = {}, np = {}, nc = {}", s.nv, s.np, s.nc);
    Ok(())
}
