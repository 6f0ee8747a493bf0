//! Gmsh `.msh` files, ASCII format 2.2 and 4.1.
//!
//! Boundary parts are physical groups of line elements named `inflow`, `wall`,
//! `outflow`, `obstacle` (case-insensitive); a control segment is a line that is
//! also in a group `control1`, `control2`, ... Triangles may carry any physical
//! group (we write `domain`). Nodes must lie in the plane z = 0. Quadrilaterals,
//! 3-D and second-order elements are refused with a one-line error naming the
//! file and line. The generation of each triangle (its number of bisections)
//! travels, in 4.1, in an `$ElementData` view named `generation` over every
//! element (a line carries its triangle's), which Gmsh shows as a
//! post-processing field and meshio as cell data; in 2.2 as the elementary
//! tag of each triangle (1 + generation) and in a `$FlowlqrGeneration`
//! section that Gmsh and meshio skip (meshio 5.3 cannot read `$ElementData`
//! from 2.2 files with several element types). Files without either read as
//! generation 0.
//!
//! Triangles are read in their stored vertex order (flipped to
//! counter-clockwise when needed, keeping the first vertex), so our own files
//! keep their newest-vertex labelling; call
//! [`Mesh::label_longest_edge`] before refining a mesh from elsewhere.

use crate::mesh::{key, Boundary, EdgeMap, Mesh, Tag};
use flowlqr::{Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The two ASCII versions we write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Version {
    V22,
    V41,
}

impl std::str::FromStr for Version {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "2.2" | "2" => Ok(Version::V22),
            "4.1" | "4" => Ok(Version::V41),
            _ => Err(format!("unknown .msh version `{s}` (2.2 or 4.1)")),
        }
    }
}

const DOMAIN_TAG: u32 = 100;
fn control_tag(k: u16) -> u32 {
    10 + k as u32
}

/// Physical groups of the lines of a tag.
fn groups(t: &Tag) -> Vec<u32> {
    let mut g = vec![t.kind.id()];
    if let Some(k) = t.control {
        g.push(control_tag(k));
    }
    g
}

fn physical_names(mesh: &Mesh, s: &mut String) {
    let nc = mesh.controls();
    let _ = writeln!(s, "$PhysicalNames\n{}", 4 + nc + 1);
    for b in Boundary::ALL {
        let _ = writeln!(s, "1 {} \"{}\"", b.id(), b.name());
    }
    for k in 1..=nc as u16 {
        let _ = writeln!(s, "1 {} \"control{k}\"", control_tag(k));
    }
    let _ = writeln!(s, "2 {DOMAIN_TAG} \"domain\"\n$EndPhysicalNames");
}

/// The `generation` view over every element, lines and triangles alike
/// (meshio, and ParaView through it, want cell data for every cell block): a
/// boundary line carries the generation of its triangle. `lines` are the
/// line elements in the order written, ids `1..`; triangles follow.
fn element_data(mesh: &Mesh, lines: &[[usize; 2]], s: &mut String) {
    let mut of_edge = std::collections::HashMap::with_capacity(3 * mesh.triangles.len());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            of_edge.insert(key(tri[k], tri[(k + 1) % 3]), mesh.generation[t]);
        }
    }
    let _ = writeln!(
        s,
        "$ElementData\n1\n\"generation\"\n1\n0\n3\n0\n1\n{}",
        lines.len() + mesh.triangles.len()
    );
    for (i, e) in lines.iter().enumerate() {
        let g = of_edge.get(&key(e[0], e[1])).copied().unwrap_or_default();
        let _ = writeln!(s, "{} {g}", i + 1);
    }
    for (t, g) in mesh.generation.iter().enumerate() {
        let _ = writeln!(s, "{} {g}", lines.len() + 1 + t);
    }
    let _ = writeln!(s, "$EndElementData");
}

/// The file contents (deterministic: the same mesh gives the same bytes).
pub fn to_string(mesh: &Mesh, version: Version) -> String {
    let mut s = String::with_capacity(64 * (mesh.vertices.len() + mesh.triangles.len()));
    let by_tag = lines_by_tag(mesh);
    match version {
        Version::V22 => write_v22(mesh, &by_tag, &mut s),
        Version::V41 => {
            s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
            physical_names(mesh, &mut s);
            entities_v41(mesh, &by_tag, &mut s);
            nodes_v41(mesh, &mut s);
            let written = elements_v41(mesh, &by_tag, &mut s);
            element_data(mesh, &written, &mut s);
        }
    }
    s
}

/// The boundary edges grouped by tag, in a fixed order.
fn lines_by_tag(mesh: &Mesh) -> BTreeMap<Tag, Vec<[usize; 2]>> {
    let mut by_tag: BTreeMap<Tag, Vec<[usize; 2]>> = BTreeMap::new();
    for (e, t) in &mesh.boundary {
        by_tag.entry(*t).or_default().push(*e);
    }
    for edges in by_tag.values_mut() {
        edges.sort_by_key(|e| (e[0].min(e[1]), e[0].max(e[1])));
    }
    by_tag
}

/// The whole file in the format 2.2.
fn write_v22(mesh: &Mesh, by_tag: &BTreeMap<Tag, Vec<[usize; 2]>>, s: &mut String) {
    s.push_str("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    physical_names(mesh, s);
    let _ = writeln!(s, "$Nodes\n{}", mesh.vertices.len());
    for (i, p) in mesh.vertices.iter().enumerate() {
        let _ = writeln!(s, "{} {} {} 0", i + 1, p[0], p[1]);
    }
    s.push_str("$EndNodes\n");
    // a control line is written once per group (2.2 has one physical tag per element)
    let nlines: usize = by_tag.iter().map(|(t, e)| e.len() * groups(t).len()).sum();
    let _ = writeln!(s, "$Elements\n{}", nlines + mesh.triangles.len());
    let mut id = 1;
    for (t, edges) in by_tag {
        for g in groups(t) {
            for e in edges {
                let _ = writeln!(s, "{id} 1 2 {g} {g} {} {}", e[0] + 1, e[1] + 1);
                id += 1;
            }
        }
    }
    // the elementary tag of a triangle is 1 + its generation, which
    // meshio (gmsh:geometrical) and Gmsh show; meshio 5.3 cannot read
    // $ElementData from a 2.2 file with several element types (it
    // splits the values by the length of its (type, cells) tuples,
    // also in files it writes itself), so the generation travels in
    // a section of our own that Gmsh and meshio skip
    let first = id;
    for (t, g) in mesh.triangles.iter().zip(&mesh.generation) {
        let _ = writeln!(
            s,
            "{id} 2 2 {DOMAIN_TAG} {} {} {} {}",
            1 + g,
            t[0] + 1,
            t[1] + 1,
            t[2] + 1
        );
        id += 1;
    }
    s.push_str("$EndElements\n");
    let _ = writeln!(s, "$FlowlqrGeneration\n{}", mesh.triangles.len());
    for (t, g) in mesh.generation.iter().enumerate() {
        let _ = writeln!(s, "{} {g}", first + t);
    }
    s.push_str("$EndFlowlqrGeneration\n");
}

/// `$Entities` of a 4.1 file: one curve per tag (with its bounding box and
/// physical groups) and the surface.
fn entities_v41(mesh: &Mesh, by_tag: &BTreeMap<Tag, Vec<[usize; 2]>>, s: &mut String) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &mesh.vertices {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let _ = writeln!(s, "$Entities\n0 {} 1 0", by_tag.len());
    for (c, (t, edges)) in by_tag.iter().enumerate() {
        let (mut a, mut b) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for e in edges {
            for &v in e {
                for d in 0..2 {
                    a[d] = a[d].min(mesh.vertices[v][d]);
                    b[d] = b[d].max(mesh.vertices[v][d]);
                }
            }
        }
        let g = groups(t);
        let gs: Vec<String> = g.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(
            s,
            "{} {} {} 0 {} {} 0 {} {} 0",
            c + 1,
            a[0],
            a[1],
            b[0],
            b[1],
            g.len(),
            gs.join(" ")
        );
    }
    let curves: Vec<String> = (1..=by_tag.len()).map(|c| c.to_string()).collect();
    let _ = writeln!(
        s,
        "1 {} {} 0 {} {} 0 1 {DOMAIN_TAG} {} {}\n$EndEntities",
        lo[0],
        lo[1],
        hi[0],
        hi[1],
        curves.len(),
        curves.join(" ")
    );
}

/// `$Nodes` of a 4.1 file: one block on the surface.
fn nodes_v41(mesh: &Mesh, s: &mut String) {
    let n = mesh.vertices.len();
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n2 1 0 {n}");
    for i in 0..n {
        let _ = writeln!(s, "{}", i + 1);
    }
    for p in &mesh.vertices {
        let _ = writeln!(s, "{} {} 0", p[0], p[1]);
    }
    s.push_str("$EndNodes\n");
}

/// `$Elements` of a 4.1 file: a block of lines per curve, then the
/// triangles; returns the edges in the order written.
fn elements_v41(
    mesh: &Mesh,
    by_tag: &BTreeMap<Tag, Vec<[usize; 2]>>,
    s: &mut String,
) -> Vec<[usize; 2]> {
    let ne = mesh.boundary.len() + mesh.triangles.len();
    let _ = writeln!(s, "$Elements\n{} {ne} 1 {ne}", by_tag.len() + 1);
    let mut id = 1;
    let mut written = Vec::with_capacity(mesh.boundary.len());
    for (c, (_, edges)) in by_tag.iter().enumerate() {
        let _ = writeln!(s, "1 {} 1 {}", c + 1, edges.len());
        for e in edges {
            let _ = writeln!(s, "{id} {} {}", e[0] + 1, e[1] + 1);
            written.push(*e);
            id += 1;
        }
    }
    let _ = writeln!(s, "2 1 2 {}", mesh.triangles.len());
    for t in &mesh.triangles {
        let _ = writeln!(s, "{id} {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        id += 1;
    }
    s.push_str("$EndElements\n");
    written
}

/// Write atomically.
pub fn write(mesh: &Mesh, path: &Path, version: Version) -> Result<()> {
    flowlqr::atomic::write_bytes(path, to_string(mesh, version).as_bytes())
}

// ---------------------------------------------------------------- reading

/// The lines of a .msh file with the number of the current one, for
/// errors that name it (also the 3-D reader's, [`crate::io::gmsh3d`]).
pub(crate) struct Lines<'a> {
    pub(crate) path: &'a Path,
    pub(crate) it: std::iter::Enumerate<std::str::Lines<'a>>,
    pub(crate) line: usize,
}

impl<'a> Lines<'a> {
    pub(crate) fn err(&self, msg: impl Into<String>) -> Error {
        Error::parse(self.path, self.line, msg)
    }
    pub(crate) fn unsupported(&self, msg: impl Into<String>) -> Error {
        Error::Unsupported {
            path: self.path.to_path_buf(),
            line: self.line,
            msg: msg.into(),
        }
    }
    /// Next non-empty line (trimmed), or an error naming the section.
    pub(crate) fn next(&mut self, what: &str) -> Result<&'a str> {
        for (i, l) in self.it.by_ref() {
            self.line = i + 1;
            let t = l.trim();
            if !t.is_empty() {
                return Ok(t);
            }
        }
        Err(self.err(format!("unexpected end of file in {what}")))
    }
    pub(crate) fn next_opt(&mut self) -> Option<&'a str> {
        for (i, l) in self.it.by_ref() {
            self.line = i + 1;
            let t = l.trim();
            if !t.is_empty() {
                return Some(t);
            }
        }
        None
    }
    pub(crate) fn nums<T: std::str::FromStr>(&mut self, what: &str) -> Result<Vec<T>> {
        let l = self.next(what)?;
        l.split_whitespace()
            .map(|w| {
                w.parse::<T>()
                    .map_err(|_| self.err(format!("{what}: `{w}` is not a number")))
            })
            .collect()
    }
    pub(crate) fn expect_end(&mut self, section: &str) -> Result<()> {
        let l = self.next(section)?;
        if l != format!("$End{section}") {
            return Err(self.err(format!("expected $End{section}, found `{l}`")));
        }
        Ok(())
    }
}

fn element_kind(lines: &Lines, ty: u32) -> Result<Option<usize>> {
    // Some(number of nodes) for the kinds we read, None for points (ignored)
    match ty {
        1 => Ok(Some(2)),
        2 => Ok(Some(3)),
        15 => Ok(None),
        3 => Err(lines.unsupported(
            "quadrilateral elements (type 3); only triangles and lines are supported",
        )),
        4 | 5 | 6 | 7 | 11 | 12 | 13 | 14 | 17 | 18 | 19 => Err(lines.unsupported(format!(
            "3-D element (type {ty}); the reactor is two-dimensional (triangles and lines)"
        ))),
        8 | 9 | 10 | 16 | 20..=28 => Err(lines.unsupported(format!(
            "higher-order element (type {ty}); export a first-order mesh (gmsh -order 1)"
        ))),
        _ => Err(lines.unsupported(format!("element type {ty}"))),
    }
}

#[derive(Default)]
struct Raw {
    names: BTreeMap<(u32, u32), String>,
    nodes: Vec<(u64, [f64; 2])>,
    /// (node tags, physical tags, line number)
    lines: Vec<([u64; 2], Vec<u32>, usize)>,
    /// (element tag, node tags, line number)
    triangles: Vec<(u64, [u64; 3], usize)>,
    generation: BTreeMap<u64, u32>,
}

fn node_xy(lines: &Lines, x: f64, y: f64, z: f64) -> Result<[f64; 2]> {
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        return Err(lines.err("node coordinate is not finite"));
    }
    if z.abs() > 1e-12 * (1.0 + x.abs().max(y.abs())) {
        return Err(lines.unsupported(format!(
            "node with z = {z}; the mesh must lie in the plane z = 0 (2-D)"
        )));
    }
    Ok([x, y])
}

fn read_names(l: &mut Lines, raw: &mut Raw) -> Result<()> {
    read_physical_names(l, &mut raw.names)
}

/// `$PhysicalNames` into `names` ((dimension, tag) -> name), also for the
/// 3-D reader.
pub(crate) fn read_physical_names(
    l: &mut Lines,
    names: &mut BTreeMap<(u32, u32), String>,
) -> Result<()> {
    let n: Vec<usize> = l.nums("$PhysicalNames")?;
    let n = *n.first().ok_or_else(|| l.err("missing count"))?;
    for _ in 0..n {
        let s = l.next("$PhysicalNames")?;
        let mut it = s.splitn(3, char::is_whitespace);
        let dim = it.next().and_then(|w| w.parse::<u32>().ok());
        let tag = it.next().and_then(|w| w.parse::<u32>().ok());
        let name = it.next().map(|w| w.trim().trim_matches('"').to_string());
        match (dim, tag, name) {
            (Some(d), Some(t), Some(nm)) => {
                names.insert((d, t), nm);
            }
            _ => return Err(l.err(format!("bad physical name line `{s}`"))),
        }
    }
    l.expect_end("PhysicalNames")
}

fn read_v2(l: &mut Lines, raw: &mut Raw, section: &str) -> Result<()> {
    match section {
        "$Nodes" => {
            let n: Vec<usize> = l.nums("$Nodes")?;
            for _ in 0..*n.first().ok_or_else(|| l.err("missing count"))? {
                let v: Vec<f64> = l.nums("$Nodes")?;
                if v.len() < 4 {
                    return Err(l.err("node line needs: tag x y z"));
                }
                let p = node_xy(l, v[1], v[2], v[3])?;
                raw.nodes.push((v[0] as u64, p));
            }
            l.expect_end("Nodes")
        }
        "$Elements" => {
            let n: Vec<usize> = l.nums("$Elements")?;
            for _ in 0..*n.first().ok_or_else(|| l.err("missing count"))? {
                let v: Vec<u64> = l.nums("$Elements")?;
                if v.len() < 3 || v.len() < 3 + v[2] as usize {
                    return Err(l.err("element line needs: tag type ntags tags... nodes..."));
                }
                let nt = v[2] as usize;
                let Some(nn) = element_kind(l, v[1] as u32)? else {
                    continue;
                };
                let nodes = &v[3 + nt..];
                if nodes.len() != nn {
                    return Err(l.err(format!(
                        "element of type {} needs {nn} nodes, found {}",
                        v[1],
                        nodes.len()
                    )));
                }
                let phys: Vec<u32> = v[3..3 + nt]
                    .first()
                    .map(|&p| p as u32)
                    .into_iter()
                    .filter(|&p| p != 0)
                    .collect();
                if nn == 2 {
                    raw.lines.push(([nodes[0], nodes[1]], phys, l.line));
                } else {
                    raw.triangles
                        .push((v[0], [nodes[0], nodes[1], nodes[2]], l.line));
                }
            }
            l.expect_end("Elements")
        }
        _ => unreachable!(),
    }
}

fn read_v4(
    l: &mut Lines,
    raw: &mut Raw,
    section: &str,
    entities: &mut BTreeMap<(u32, u32), Vec<u32>>,
) -> Result<()> {
    match section {
        "$Entities" => {
            let c: Vec<usize> = l.nums("$Entities")?;
            if c.len() < 4 {
                return Err(l.err("entity counts: numPoints numCurves numSurfaces numVolumes"));
            }
            for (dim, &count) in c.iter().take(4).enumerate() {
                for _ in 0..count {
                    let v: Vec<f64> = l.nums("$Entities")?;
                    // point: tag x y z nphys ...; others: tag 6 bbox values nphys ...
                    let at = if dim == 0 { 4 } else { 7 };
                    if v.len() <= at {
                        return Err(l.err("entity line too short"));
                    }
                    let np = v[at] as usize;
                    if v.len() < at + 1 + np {
                        return Err(l.err("entity line: missing physical tags"));
                    }
                    let phys = v[at + 1..at + 1 + np]
                        .iter()
                        .map(|&p| p.abs() as u32)
                        .collect();
                    entities.insert((dim as u32, v[0] as u32), phys);
                }
            }
            l.expect_end("Entities")
        }
        "$Nodes" => {
            let h: Vec<usize> = l.nums("$Nodes")?;
            if h.len() < 4 {
                return Err(l.err("node header: numEntityBlocks numNodes minNodeTag maxNodeTag"));
            }
            for _ in 0..h[0] {
                let b: Vec<usize> = l.nums("$Nodes")?;
                if b.len() < 4 {
                    return Err(l.err("node block: entityDim entityTag parametric numNodes"));
                }
                let n = b[3];
                let mut tags = Vec::with_capacity(n);
                for _ in 0..n {
                    let t: Vec<u64> = l.nums("$Nodes")?;
                    tags.push(*t.first().ok_or_else(|| l.err("missing node tag"))?);
                }
                for t in tags {
                    let v: Vec<f64> = l.nums("$Nodes")?;
                    if v.len() < 3 {
                        return Err(l.err("node coordinates: x y z"));
                    }
                    let p = node_xy(l, v[0], v[1], v[2])?;
                    raw.nodes.push((t, p));
                }
            }
            l.expect_end("Nodes")
        }
        "$Elements" => {
            let h: Vec<usize> = l.nums("$Elements")?;
            if h.len() < 4 {
                return Err(l.err("element header: numEntityBlocks numElements minTag maxTag"));
            }
            for _ in 0..h[0] {
                let b: Vec<u32> = l.nums("$Elements")?;
                if b.len() < 4 {
                    return Err(l.err("element block: entityDim entityTag elementType numElements"));
                }
                let kind = element_kind(l, b[2])?;
                let phys = entities.get(&(b[0], b[1])).cloned().unwrap_or_default();
                for _ in 0..b[3] {
                    let v: Vec<u64> = l.nums("$Elements")?;
                    let Some(nn) = kind else { continue };
                    if v.len() != nn + 1 {
                        return Err(l.err(format!(
                            "element of type {} needs a tag and {nn} nodes",
                            b[2]
                        )));
                    }
                    if nn == 2 {
                        raw.lines.push(([v[1], v[2]], phys.clone(), l.line));
                    } else {
                        raw.triangles.push((v[0], [v[1], v[2], v[3]], l.line));
                    }
                }
            }
            l.expect_end("Elements")
        }
        _ => unreachable!(),
    }
}

/// Our 2.2 files' generations: a count, then `elementTag generation` lines.
fn read_generation(l: &mut Lines, raw: &mut Raw) -> Result<()> {
    let n: Vec<usize> = l.nums("$FlowlqrGeneration")?;
    let count = *n.first().ok_or_else(|| l.err("missing count"))?;
    for _ in 0..count {
        let v: Vec<f64> = l.nums("$FlowlqrGeneration")?;
        if v.len() < 2 || !(v[1] >= 0.0 && v[1] <= 1e6 && v[1].fract() == 0.0) || !(v[0] >= 0.0) {
            return Err(l.err("generation line: elementTag generation (a non-negative integer)"));
        }
        raw.generation.insert(v[0] as u64, v[1] as u32);
    }
    l.expect_end("FlowlqrGeneration")
}

fn read_element_data(l: &mut Lines, raw: &mut Raw) -> Result<()> {
    let ns: Vec<usize> = l.nums("$ElementData")?;
    let mut name = String::new();
    for i in 0..*ns
        .first()
        .ok_or_else(|| l.err("missing string tag count"))?
    {
        let s = l.next("$ElementData")?;
        if i == 0 {
            name = s.trim_matches('"').to_string();
        }
    }
    let nr: Vec<usize> = l.nums("$ElementData")?;
    for _ in 0..*nr.first().ok_or_else(|| l.err("missing real tag count"))? {
        l.next("$ElementData")?;
    }
    let ni: Vec<usize> = l.nums("$ElementData")?;
    let mut ints = Vec::new();
    for _ in 0..*ni
        .first()
        .ok_or_else(|| l.err("missing integer tag count"))?
    {
        let v: Vec<i64> = l.nums("$ElementData")?;
        ints.push(*v.first().ok_or_else(|| l.err("missing integer tag"))?);
    }
    let count = *ints
        .get(2)
        .ok_or_else(|| l.err("$ElementData needs 3 integer tags"))? as usize;
    for _ in 0..count {
        let v: Vec<f64> = l.nums("$ElementData")?;
        if v.len() < 2 {
            return Err(l.err("element data line: elementTag value"));
        }
        if name == "generation" {
            if !(v[1] >= 0.0 && v[1] <= 1e6 && v[1].fract() == 0.0) {
                return Err(l.err("generation must be a non-negative integer"));
            }
            raw.generation.insert(v[0] as u64, v[1] as u32);
        }
    }
    l.expect_end("ElementData")
}

/// Read a `.msh` file (2.2 or 4.1, ASCII).
pub fn read(path: &Path) -> Result<Mesh> {
    Ok(read_file(path)?.mesh)
}

/// A mesh read from a file, with what the file said about it.
pub struct MshFile {
    pub mesh: Mesh,
    /// The file carried a `generation` view, i.e. it was written by us and its
    /// triangles' vertex order is a newest-vertex labelling.
    pub labelled: bool,
}

/// Read a `.msh` file and tell whether it carries our labelling.
pub fn read_file(path: &Path) -> Result<MshFile> {
    let text = std::fs::read(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let text = String::from_utf8(text)
        .map_err(|_| Error::parse(path, 0, "not a text file (binary .msh is not supported)"))?;
    parse_file(path, &text)
}

/// Parse `.msh` text; `path` is used in messages only.
pub fn parse(path: &Path, text: &str) -> Result<Mesh> {
    Ok(parse_file(path, text)?.mesh)
}

/// `$MeshFormat`: whether the file is 4.1 (else 2.2); binary files and
/// other versions are refused (also for the 3-D reader).
pub(crate) fn read_format(l: &mut Lines) -> Result<bool> {
    let first = l.next("file")?;
    if first != "$MeshFormat" {
        return Err(l.err(format!("expected $MeshFormat, found `{first}`")));
    }
    let fmt = l.next("$MeshFormat")?;
    let w: Vec<&str> = fmt.split_whitespace().collect();
    let v4 = match w.first().copied() {
        Some("2.2") | Some("2.1") | Some("2") => false,
        Some("4.1") => true,
        Some(v) => {
            return Err(l.unsupported(format!(
                "mesh format version {v}; 2.2 and 4.1 are supported"
            )))
        }
        None => return Err(l.err("missing version")),
    };
    if w.get(1) != Some(&"0") {
        return Err(
            l.unsupported("binary .msh; write ASCII (gmsh -format msh41 or msh22 without -bin)")
        );
    }
    l.expect_end("MeshFormat")?;
    Ok(v4)
}

fn parse_file(path: &Path, text: &str) -> Result<MshFile> {
    let mut l = Lines {
        path,
        it: text.lines().enumerate(),
        line: 0,
    };
    let v4 = read_format(&mut l)?;
    let mut raw = Raw::default();
    let mut entities = BTreeMap::new();
    while let Some(sec) = l.next_opt() {
        match sec {
            "$PhysicalNames" => read_names(&mut l, &mut raw)?,
            "$Nodes" | "$Elements" if !v4 => read_v2(&mut l, &mut raw, sec)?,
            "$Nodes" | "$Elements" | "$Entities" if v4 => {
                read_v4(&mut l, &mut raw, sec, &mut entities)?
            }
            "$ElementData" => read_element_data(&mut l, &mut raw)?,
            "$FlowlqrGeneration" => read_generation(&mut l, &mut raw)?,
            s if s.starts_with('$') && !s.starts_with("$End") => {
                // skip unknown sections
                let end = format!("$End{}", &s[1..]);
                loop {
                    if l.next(s)? == end {
                        break;
                    }
                }
            }
            s => return Err(l.err(format!("expected a section ($Name), found `{s}`"))),
        }
    }
    let labelled = !raw.generation.is_empty();
    Ok(MshFile {
        mesh: build(path, raw)?,
        labelled,
    })
}

fn build(path: &Path, raw: Raw) -> Result<Mesh> {
    let input = |m: String| Error::Input(format!("{}: {m}", path.display()));
    if raw.triangles.is_empty() {
        return Err(input("no triangles (2-D elements of type 2)".into()));
    }
    let (vertices, used) = used_vertices(path, &raw)?;
    let (triangles, generation) = oriented_triangles(path, &raw, &used, &vertices)?;
    let directed = directed_edges(&triangles);
    let groups = line_groups(path, &raw, &used, &directed)?;
    let boundary = tagged_boundary(path, &directed, &groups, &vertices)?;
    Mesh::new(vertices, triangles, generation, boundary).map_err(|e| input(e.to_string()))
}

/// Vertices: the nodes that triangles use, in the order of their tags, and
/// each such tag's vertex index.
fn used_vertices(path: &Path, raw: &Raw) -> Result<(Vec<[f64; 2]>, BTreeMap<u64, usize>)> {
    let node_index: BTreeMap<u64, [f64; 2]> = raw.nodes.iter().copied().collect();
    let mut used: BTreeMap<u64, usize> = BTreeMap::new();
    for (_, tri, line) in &raw.triangles {
        for n in tri {
            if !node_index.contains_key(n) {
                return Err(Error::parse(
                    path,
                    *line,
                    format!("triangle refers to unknown node {n}"),
                ));
            }
            used.insert(*n, 0);
        }
    }
    let mut vertices = Vec::with_capacity(used.len());
    for (k, (n, slot)) in used.iter_mut().enumerate() {
        *slot = k;
        vertices.push(node_index[n]);
    }
    Ok((vertices, used))
}

/// The triangles, counter-clockwise (a clockwise one is turned), and their
/// refinement generations; a degenerate one is an error at its line.
fn oriented_triangles(
    path: &Path,
    raw: &Raw,
    used: &BTreeMap<u64, usize>,
    vertices: &[[f64; 2]],
) -> Result<(Vec<[usize; 3]>, Vec<u32>)> {
    let mut triangles = Vec::with_capacity(raw.triangles.len());
    let mut generation = Vec::with_capacity(raw.triangles.len());
    for (tag, tri, line) in &raw.triangles {
        let mut t = [used[&tri[0]], used[&tri[1]], used[&tri[2]]];
        let a = crate::mesh::signed_area(vertices[t[0]], vertices[t[1]], vertices[t[2]]);
        if a == 0.0 || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(Error::parse(path, *line, "degenerate triangle (zero area)"));
        }
        if a < 0.0 {
            t.swap(1, 2);
        }
        triangles.push(t);
        generation.push(raw.generation.get(tag).copied().unwrap_or(0));
    }
    Ok((triangles, generation))
}

/// Every edge of the triangulation with its orientation in the first
/// triangle that has it (domain on the left) and how many triangles share
/// it (1: a boundary edge).
fn directed_edges(triangles: &[[usize; 3]]) -> EdgeMap<(usize, usize, u8)> {
    let mut directed: EdgeMap<(usize, usize, u8)> = EdgeMap::default();
    for t in triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            directed.entry(key(a, b)).or_insert((a, b, 0)).2 += 1;
        }
    }
    directed
}

/// Per boundary edge of the line elements: its boundary kind, its control
/// segment and the line it was read from. Lines off the boundary, unnamed
/// or unknown groups and an edge in two kinds are errors at their line.
fn line_groups(
    path: &Path,
    raw: &Raw,
    used: &BTreeMap<u64, usize>,
    directed: &EdgeMap<(usize, usize, u8)>,
) -> Result<EdgeMap<(Option<Boundary>, Option<u16>, usize)>> {
    let mut kind: EdgeMap<(Option<Boundary>, Option<u16>, usize)> = EdgeMap::default();
    if raw.names.is_empty() && !raw.lines.is_empty() {
        return Err(Error::Input(format!(
            "{}: no $PhysicalNames: boundary lines must be in physical groups named inflow, wall, outflow, obstacle (control1, ... for control segments)",
            path.display()
        )));
    }
    for (nodes, phys, line) in &raw.lines {
        let off = || {
            Error::parse(
                path,
                *line,
                "line element is not on an edge of the triangles",
            )
        };
        let (Some(&a), Some(&b)) = (used.get(&nodes[0]), used.get(&nodes[1])) else {
            return Err(off());
        };
        match directed.get(&key(a, b)) {
            Some(&(_, _, 1)) => {}
            Some(_) => {
                return Err(Error::parse(
                    path,
                    *line,
                    "line element on an interior edge; boundary groups must lie on the boundary",
                ))
            }
            None => return Err(off()),
        }
        let entry = kind.entry(key(a, b)).or_insert((None, None, *line));
        for p in phys {
            let Some(name) = raw.names.get(&(1, *p)) else {
                return Err(Error::parse(
                    path,
                    *line,
                    format!("line in physical group {p}, which has no name in $PhysicalNames"),
                ));
            };
            if let Some(bk) = Boundary::from_name(name) {
                if entry.0.is_some_and(|k| k != bk) {
                    return Err(Error::parse(
                        path,
                        *line,
                        format!(
                            "edge is in two boundary groups ({} and {name})",
                            entry.0.unwrap().name()
                        ),
                    ));
                }
                entry.0 = Some(bk);
            } else if let Some(k) = control_number(name) {
                entry.1 = Some(k);
            } else {
                return Err(Error::parse(
                    path,
                    *line,
                    format!("unknown boundary group `{name}`; the groups are inflow, wall, outflow, obstacle, control1, control2, ..."),
                ));
            }
        }
    }
    Ok(kind)
}

/// `k` for a group named `controlK` (`K >= 1`, any case).
pub(crate) fn control_number(name: &str) -> Option<u16> {
    name.to_ascii_lowercase()
        .strip_prefix("control")
        .and_then(|s| s.parse::<u16>().ok())
        .filter(|&k| k >= 1)
}

/// The boundary edges with their tags, sorted; an edge in no group (or in
/// a control segment only) is an error naming it.
fn tagged_boundary(
    path: &Path,
    directed: &EdgeMap<(usize, usize, u8)>,
    groups: &EdgeMap<(Option<Boundary>, Option<u16>, usize)>,
    vertices: &[[f64; 2]],
) -> Result<Vec<([usize; 2], Tag)>> {
    let mut boundary = Vec::new();
    let mut missing = 0usize;
    let mut example = None;
    let mut edges: Vec<(usize, usize)> = directed
        .values()
        .filter(|&&(_, _, c)| c == 1)
        .map(|&(a, b, _)| (a, b))
        .collect();
    edges.sort_unstable();
    for (a, b) in edges {
        match groups.get(&key(a, b)) {
            Some(&(Some(k), control, _)) => boundary.push(([a, b], Tag { kind: k, control })),
            Some(&(None, Some(_), line)) => return Err(Error::parse(
                path,
                line,
                "control segment edge without a boundary group (inflow, wall, outflow or obstacle)",
            )),
            _ => {
                missing += 1;
                example.get_or_insert((vertices[a], vertices[b]));
            }
        }
    }
    if let Some((p, q)) = example {
        return Err(Error::Input(format!(
            "{}: {missing} boundary edges are in no physical group (inflow, wall, outflow, obstacle), e.g. ({}, {}) - ({}, {})",
            path.display(),
            p[0], p[1], q[0], q[1]
        )));
    }
    Ok(boundary)
}
