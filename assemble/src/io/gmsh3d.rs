//! Reading 3-D Gmsh meshes (ASCII 4.1 and 2.2): linear tetrahedra (element
//! type 4) in a volume group, and the boundary as triangles (type 2) in
//! named surface groups (`inflow`, `wall`, `outflow`, `obstacle`,
//! `control1`, ...; a face may be in a control group and a boundary group).
//! The first layer of `assemble --mesh` for 3-D meshes (issue "Three
//! dimensions"); the 3-D bundle builds on it.
//!
//! Errors are one line naming the file and the line: a binary file, an
//! element type other than points, lines, triangles and tetrahedra, a face
//! that is not on the boundary, a boundary face in no named group, a
//! triangle in an unnamed group, a degenerate tetrahedron.

use crate::fem::tet_space::TetMesh;
use crate::fem::tetrahedra::TetGeometry;
use crate::io::gmsh::{read_format, read_physical_names, Lines};
use crate::mesh::{Boundary, Tag};
use crate::tet_domain::TetDomain;
use flowlqr::{Error, Result};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// A 3-D mesh as read: the tetrahedra and the boundary faces with the
/// names of their groups.
#[derive(Clone, Debug)]
pub struct TetMeshFile {
    pub mesh: TetMesh,
    /// Each boundary face (vertex indices) and the names of its groups.
    pub faces: Vec<([usize; 3], Vec<String>)>,
}

#[derive(Default)]
struct Raw3 {
    names: BTreeMap<(u32, u32), String>,
    nodes: Vec<(u64, [f64; 3])>,
    /// (node tags, physical tags, line)
    triangles: Vec<([u64; 3], Vec<u32>, usize)>,
    tets: Vec<([u64; 4], usize)>,
}

/// Read `path`.
pub fn read(path: &Path) -> Result<TetMeshFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
    parse(path, &text)
}

/// Parse the text of a .msh file (`path` for the messages).
pub fn parse(path: &Path, text: &str) -> Result<TetMeshFile> {
    let mut l = Lines {
        path,
        it: text.lines().enumerate(),
        line: 0,
    };
    let v4 = read_format(&mut l)?;
    let mut raw = Raw3::default();
    // 4.1: physical tags of each (dimension, entity)
    let mut entities: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    while let Some(sec) = l.next_opt() {
        match sec {
            "$PhysicalNames" => read_physical_names(&mut l, &mut raw.names)?,
            "$Entities" if v4 => read_entities(&mut l, &mut entities)?,
            "$Nodes" if v4 => read_nodes_v4(&mut l, &mut raw)?,
            "$Elements" if v4 => read_elements_v4(&mut l, &mut raw, &entities)?,
            "$Nodes" => {
                let n: Vec<usize> = l.nums("$Nodes")?;
                for _ in 0..n.first().copied().unwrap_or(0) {
                    let v: Vec<f64> = l.nums("$Nodes")?;
                    if v.len() < 4 {
                        return Err(l.err("node: expected `tag x y z`"));
                    }
                    raw.nodes.push((v[0] as u64, [v[1], v[2], v[3]]));
                }
                l.expect_end("Nodes")?;
            }
            "$Elements" => {
                let n: Vec<usize> = l.nums("$Elements")?;
                for _ in 0..n.first().copied().unwrap_or(0) {
                    let v: Vec<u64> = l.nums("$Elements")?;
                    let (ty, ntags) = (v.get(1).copied(), v.get(2).copied().unwrap_or(0) as usize);
                    let nodes = v.get(3 + ntags..).unwrap_or(&[]);
                    let phys = v.get(3).map(|&p| vec![p as u32]).unwrap_or_default();
                    add_element(&l, &mut raw, ty.unwrap_or(0) as u32, nodes, phys)?;
                }
                l.expect_end("Elements")?;
            }
            s if s.starts_with('$') && !s.starts_with("$End") => {
                let end = format!("$End{}", &s[1..]);
                while let Some(t) = l.next_opt() {
                    if t == end {
                        break;
                    }
                }
            }
            other => return Err(l.err(format!("unexpected line `{other}`"))),
        }
    }
    build(path, raw)
}

fn read_entities(l: &mut Lines, entities: &mut HashMap<(u32, u32), Vec<u32>>) -> Result<()> {
    let counts: Vec<usize> = l.nums("$Entities")?;
    if counts.len() < 4 {
        return Err(l.err("$Entities: expected four counts"));
    }
    for (dim, &count) in counts.iter().take(4).enumerate() {
        for _ in 0..count {
            let v: Vec<f64> = l.nums("$Entities")?;
            // points: tag x y z nphys ...; others: tag 6 box values nphys ...
            let at = if dim == 0 { 4 } else { 7 };
            let np = v.get(at).copied().unwrap_or(0.0) as usize;
            let phys = v
                .get(at + 1..at + 1 + np)
                .ok_or_else(|| l.err("$Entities: fewer physical tags than announced"))?;
            entities.insert(
                (dim as u32, v[0] as u32),
                phys.iter().map(|&p| p.abs() as u32).collect(),
            );
        }
    }
    l.expect_end("Entities")
}

fn read_nodes_v4(l: &mut Lines, raw: &mut Raw3) -> Result<()> {
    let head: Vec<usize> = l.nums("$Nodes")?;
    for _ in 0..head.first().copied().unwrap_or(0) {
        let b: Vec<usize> = l.nums("$Nodes")?;
        let (parametric, n) = (
            b.get(2).copied().unwrap_or(0),
            b.get(3).copied().unwrap_or(0),
        );
        let mut tags = Vec::with_capacity(n);
        for _ in 0..n {
            tags.push(l.nums::<u64>("$Nodes")?[0]);
        }
        for t in tags {
            let x: Vec<f64> = l.nums("$Nodes")?;
            if x.len() < 3 || (parametric != 0 && x.len() < 4) {
                return Err(l.err("node: expected x y z"));
            }
            raw.nodes.push((t, [x[0], x[1], x[2]]));
        }
    }
    l.expect_end("Nodes")
}

fn read_elements_v4(
    l: &mut Lines,
    raw: &mut Raw3,
    entities: &HashMap<(u32, u32), Vec<u32>>,
) -> Result<()> {
    let head: Vec<usize> = l.nums("$Elements")?;
    for _ in 0..head.first().copied().unwrap_or(0) {
        let b: Vec<u32> = l.nums("$Elements")?;
        if b.len() < 4 {
            return Err(l.err("$Elements: expected `dim entity type count`"));
        }
        let (dim, entity, ty, n) = (b[0], b[1], b[2], b[3] as usize);
        let phys = entities.get(&(dim, entity)).cloned().unwrap_or_default();
        for _ in 0..n {
            let v: Vec<u64> = l.nums("$Elements")?;
            add_element(l, raw, ty, v.get(1..).unwrap_or(&[]), phys.clone())?;
        }
    }
    l.expect_end("Elements")
}

fn add_element(l: &Lines, raw: &mut Raw3, ty: u32, nodes: &[u64], phys: Vec<u32>) -> Result<()> {
    let need = match ty {
        15 | 1 => return Ok(()), // points and lines: not needed in 3-D
        2 => 3,
        4 => 4,
        11 => {
            return Err(l.unsupported(
                "element type 11 (10-node tetrahedron); give linear tetrahedra (gmsh -order 1)",
            ))
        }
        t => {
            return Err(l.unsupported(format!(
                "element type {t}; a 3-D mesh needs tetrahedra (4) with boundary triangles (2)"
            )))
        }
    };
    if nodes.len() < need {
        return Err(l.err(format!("element of type {ty} with {} nodes", nodes.len())));
    }
    if ty == 2 {
        raw.triangles
            .push(([nodes[0], nodes[1], nodes[2]], phys, l.line));
    } else {
        raw.tets
            .push(([nodes[0], nodes[1], nodes[2], nodes[3]], l.line));
    }
    Ok(())
}

fn build(path: &Path, raw: Raw3) -> Result<TetMeshFile> {
    let input = |m: String| Error::Input(format!("{}: {m}", path.display()));
    if raw.tets.is_empty() {
        return Err(input("no tetrahedra (3-D elements of type 4)".into()));
    }
    let coords: HashMap<u64, [f64; 3]> = raw.nodes.iter().copied().collect();
    let mut index: BTreeMap<u64, usize> = BTreeMap::new();
    for (t, line) in &raw.tets {
        for n in t {
            if !coords.contains_key(n) {
                return Err(Error::parse(
                    path,
                    *line,
                    format!("tetrahedron refers to unknown node {n}"),
                ));
            }
            index.insert(*n, 0);
        }
    }
    let mut vertices = Vec::with_capacity(index.len());
    for (k, (n, slot)) in index.iter_mut().enumerate() {
        *slot = k;
        vertices.push(coords[n]);
    }
    let tets: Vec<[usize; 4]> = raw.tets.iter().map(|(t, _)| t.map(|n| index[&n])).collect();
    for (t, (_, line)) in tets.iter().zip(&raw.tets) {
        if TetGeometry::new(t.map(|v| vertices[v])).is_none() {
            return Err(Error::parse(
                path,
                *line,
                "degenerate tetrahedron (zero volume)",
            ));
        }
    }
    let mut mesh = TetMesh { vertices, tets };
    mesh.orient();
    // faces of exactly one tetrahedron: the boundary
    let mut count: HashMap<[usize; 3], usize> = HashMap::new();
    for t in &mesh.tets {
        for skip in 0..4 {
            let mut f = [0usize; 3];
            let mut k = 0;
            for (i, &v) in t.iter().enumerate() {
                if i != skip {
                    f[k] = v;
                    k += 1;
                }
            }
            f.sort_unstable();
            *count.entry(f).or_default() += 1;
        }
    }
    let mut groups: HashMap<[usize; 3], Vec<String>> = HashMap::new();
    for (nodes, phys, line) in &raw.triangles {
        let mut f = [0usize; 3];
        for (k, n) in nodes.iter().enumerate() {
            f[k] = *index.get(n).ok_or_else(|| {
                Error::parse(path, *line, "triangle is not a face of the tetrahedra")
            })?;
        }
        f.sort_unstable();
        match count.get(&f) {
            Some(1) => {}
            Some(_) => {
                return Err(Error::parse(
                    path,
                    *line,
                    "triangle on an interior face; surface groups must lie on the boundary",
                ))
            }
            None => {
                return Err(Error::parse(
                    path,
                    *line,
                    "triangle is not a face of the tetrahedra",
                ))
            }
        }
        for p in phys {
            let name = raw.names.get(&(2, *p)).ok_or_else(|| {
                Error::parse(
                    path,
                    *line,
                    format!("triangle in physical group {p}, which has no name in $PhysicalNames"),
                )
            })?;
            let g = groups.entry(f).or_default();
            if !g.contains(name) {
                g.push(name.clone());
            }
        }
    }
    let mut faces = Vec::new();
    let mut missing = 0;
    let mut boundary: Vec<[usize; 3]> = count
        .iter()
        .filter(|(_, &c)| c == 1)
        .map(|(f, _)| *f)
        .collect();
    boundary.sort_unstable();
    for f in boundary {
        match groups.remove(&f) {
            Some(g) if !g.is_empty() => faces.push((f, g)),
            _ => missing += 1,
        }
    }
    if missing > 0 {
        return Err(input(format!(
            "{missing} boundary faces are in no named surface group (inflow, wall, outflow, obstacle, control1, ...)"
        )));
    }
    Ok(TetMeshFile { mesh, faces })
}

/// The dimension of the mesh in a .msh file: 3 if it has tetrahedra
/// (element types 4 or 11), else 2; a file that cannot be read is an error.
pub fn dimension_of(path: &Path) -> Result<usize> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let v4 = text
        .lines()
        .skip_while(|l| l.trim() != "$MeshFormat")
        .nth(1)
        .is_some_and(|l| l.trim_start().starts_with('4'));
    let mut lines = text.lines().skip_while(|l| l.trim() != "$Elements").skip(2);
    let mut is_3d = false;
    if v4 {
        // blocks: `dim entity type count`, then count element lines
        while let Some(l) = lines.next() {
            let b: Vec<usize> = l
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            if l.trim() == "$EndElements" || b.len() < 4 {
                break;
            }
            is_3d |= b[0] == 3;
            for _ in 0..b[3] {
                lines.next();
            }
        }
    } else {
        for l in lines {
            if l.trim() == "$EndElements" {
                break;
            }
            let ty = l.split_whitespace().nth(1);
            is_3d |= matches!(ty, Some("4") | Some("11"));
        }
    }
    Ok(if is_3d { 3 } else { 2 })
}

/// The physical tag of a boundary kind (1..4), of control patch k (10 + k)
/// and of the volume (100) in the files [`write`] writes.
fn physical_tag(t: &Tag) -> Vec<u32> {
    let mut v = vec![t.kind.id()];
    if let Some(k) = t.control {
        v.push(10 + k as u32);
    }
    v
}

/// Write a tetrahedral domain as Gmsh 4.1 (ASCII): one surface entity per
/// tag with its physical groups (`inflow`, `wall`, `outflow`, `obstacle`,
/// `controlK`), the tetrahedra in one volume entity of the group `fluid`.
/// [`read`] gives the same domain back; Gmsh and meshio read it.
pub fn write(d: &TetDomain, path: &Path) -> Result<()> {
    use std::fmt::Write as _;
    let mut by_tag: BTreeMap<Tag, Vec<[usize; 3]>> = BTreeMap::new();
    for (f, t) in &d.faces {
        by_tag.entry(*t).or_default().push(*f);
    }
    let mut s = String::new();
    let _ = writeln!(s, "$MeshFormat\n4.1 0 8\n$EndMeshFormat");
    let kinds: Vec<Boundary> = Boundary::ALL
        .into_iter()
        .filter(|b| by_tag.keys().any(|t| t.kind == *b))
        .collect();
    let controls = d.controls();
    let _ = writeln!(s, "$PhysicalNames\n{}", kinds.len() + controls + 1);
    for b in &kinds {
        let _ = writeln!(s, "2 {} \"{}\"", b.id(), b.name());
    }
    for k in 1..=controls {
        let _ = writeln!(s, "2 {} \"control{k}\"", 10 + k);
    }
    let _ = writeln!(s, "3 100 \"fluid\"\n$EndPhysicalNames");
    let (lo, hi) = d.mesh.vertices.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        },
    );
    let bbox = format!(
        "{} {} {} {} {} {}",
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    );
    let _ = writeln!(s, "$Entities\n0 0 {} 1", by_tag.len());
    for (e, t) in by_tag.keys().enumerate() {
        let p = physical_tag(t);
        let tags: Vec<String> = p.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(s, "{} {bbox} {} {} 0", e + 1, p.len(), tags.join(" "));
    }
    let _ = writeln!(s, "1 {bbox} 1 100 0\n$EndEntities");
    let nv = d.mesh.vertices.len();
    let _ = writeln!(s, "$Nodes\n1 {nv} 1 {nv}\n3 1 0 {nv}");
    for v in 1..=nv {
        let _ = writeln!(s, "{v}");
    }
    for p in &d.mesh.vertices {
        let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "$EndNodes");
    let total = d.faces.len() + d.mesh.tets.len();
    let _ = writeln!(s, "$Elements\n{} {total} 1 {total}", by_tag.len() + 1);
    let mut id = 1;
    for (e, faces) in by_tag.values().enumerate() {
        let _ = writeln!(s, "2 {} 2 {}", e + 1, faces.len());
        for f in faces {
            let _ = writeln!(s, "{id} {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
            id += 1;
        }
    }
    let _ = writeln!(s, "3 1 4 {}", d.mesh.tets.len());
    for t in &d.mesh.tets {
        let _ = writeln!(
            s,
            "{id} {} {} {} {}",
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        );
        id += 1;
    }
    let _ = writeln!(s, "$EndElements");
    flowlqr::atomic::write_bytes(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One tetrahedron whose four faces are in named groups, as Gmsh 4.1
    /// writes it (entities with physical tags).
    const ONE_TET_41: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n3\n2 1 \"inflow\"\n2 2 \"wall\"\n3 3 \"fluid\"\n$EndPhysicalNames\n$Entities\n0 0 2 1\n1 0 0 0 1 1 0 1 1 0\n2 0 0 0 1 1 1 1 2 0\n1 0 0 0 1 1 1 1 3 2 1 2\n$EndEntities\n$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n$Elements\n3 5 1 5\n2 1 2 1\n1 1 2 3\n2 2 2 3\n2 1 2 4\n3 1 3 4\n4 2 3 4\n3 1 4 1\n5 1 2 3 4\n$EndElements\n";

    #[test]
    fn a_tetrahedron_with_named_faces_reads_from_4_1_and_2_2() {
        let m = parse(Path::new("t.msh"), ONE_TET_41).unwrap();
        assert_eq!(
            (m.mesh.vertices.len(), m.mesh.tets.len(), m.faces.len()),
            (4, 1, 4)
        );
        let inflow: Vec<_> = m.faces.iter().filter(|f| f.1 == ["inflow"]).collect();
        assert_eq!(inflow.len(), 1);
        // the face in the plane z = 0
        assert!(inflow[0].0.iter().all(|&v| m.mesh.vertices[v][2] == 0.0));
        let v22 = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"inflow\"\n2 2 \"wall\"\n$EndPhysicalNames\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n5\n1 2 2 1 1 1 2 3\n2 2 2 2 2 1 2 4\n3 2 2 2 2 1 3 4\n4 2 2 2 2 2 3 4\n5 4 2 3 3 1 2 3 4\n$EndElements\n";
        let m2 = parse(Path::new("t.msh"), v22).unwrap();
        assert_eq!(m2.faces.len(), 4);
        assert_eq!(m2.faces.iter().filter(|f| f.1 == ["wall"]).count(), 3);
    }

    #[test]
    fn what_a_3d_mesh_lacks_is_named() {
        // a face in no group
        let no_group = ONE_TET_41.replace("2 0 0 0 1 1 1 1 2 0\n", "2 0 0 0 1 1 1 0 0\n");
        let e = parse(Path::new("t.msh"), &no_group)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("3 boundary faces are in no named surface group"),
            "{e}"
        );
        // quadratic tetrahedra
        let quad = ONE_TET_41.replace("3 1 4 1\n5 1 2 3 4", "3 1 11 1\n5 1 2 3 4 1 1 1 1 1 1");
        let e = parse(Path::new("t.msh"), &quad).unwrap_err().to_string();
        assert!(e.contains("element type 11") && e.contains("t.msh"), "{e}");
        // a flat tetrahedron (its fourth vertex in the plane of the others)
        let flat_tet = ONE_TET_41.replace("0 0 1\n$EndNodes", "1 1 0\n$EndNodes");
        let e = parse(Path::new("t.msh"), &flat_tet)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("degenerate tetrahedron") && e.contains("t.msh:"),
            "{e}"
        );
        // a 2-D mesh
        let flat = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 0\n2 1 0 0\n3 0 1 0\n$EndNodes\n$Elements\n1\n1 2 2 0 1 1 2 3\n$EndElements\n";
        let e = parse(Path::new("t.msh"), flat).unwrap_err().to_string();
        assert!(e.contains("no tetrahedra"), "{e}");
    }

    #[test]
    fn a_written_domain_reads_back_the_same() {
        let d = crate::cylinder3d::build(&crate::cylinder3d::level("tiny").unwrap(), 2).unwrap();
        let dir = std::env::temp_dir().join(format!("flowlqr-gmsh3d-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.msh");
        write(&d, &path).unwrap();
        let back = TetDomain::from_file(&path, read(&path).unwrap()).unwrap();
        assert_eq!(back.mesh.vertices, d.mesh.vertices);
        assert_eq!(back.mesh.tets, d.mesh.tets);
        assert_eq!(back.faces, d.faces);
        std::fs::remove_dir_all(&dir).ok();
    }
}
