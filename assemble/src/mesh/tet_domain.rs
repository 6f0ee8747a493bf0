//! A tetrahedral flow domain: the mesh and its boundary faces, each tagged
//! with its part of the boundary and its control patch, as the 2-D meshes'
//! edges are ([`Tag`]). Built from a Gmsh file ([`TetDomain::from_file`]:
//! surface groups `inflow`, `wall`, `outflow`, `obstacle`, `control1`, ...)
//! or by a built-in geometry ([`crate::cylinder3d`]).

use crate::fem::tet_space::TetMesh;
use crate::io::gmsh3d::TetMeshFile;
use crate::mesh::{Boundary, Tag};
use flowlqr::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// A tetrahedral mesh with tagged boundary faces.
#[derive(Clone, Debug)]
pub struct TetDomain {
    pub mesh: TetMesh,
    /// Every boundary face (its three vertices) and its tag.
    pub faces: Vec<([usize; 3], Tag)>,
}

/// Sizes of a 3-D domain and of its Taylor-Hood spaces.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Counts3 {
    pub dimension: usize,
    pub vertices: usize,
    pub tetrahedra: usize,
    pub edges: usize,
    pub boundary_faces: usize,
    /// P2 velocity unknowns, all (3 per node).
    pub p2_velocity: usize,
}

impl TetDomain {
    /// The tags of a file's faces from their group names: one of `inflow`,
    /// `wall`, `outflow`, `obstacle` per face, optionally `controlK`; a face
    /// in two boundary groups, in a control group only, or in an unknown
    /// group is an error naming the group and a vertex of the face.
    pub fn from_file(path: &Path, f: TetMeshFile) -> Result<TetDomain> {
        let mut faces = Vec::with_capacity(f.faces.len());
        for (face, names) in f.faces {
            let at = f.mesh.vertices[face[0]];
            let err = |m: String| {
                Error::Input(format!(
                    "{}: boundary face at ({}, {}, {}): {m}",
                    path.display(),
                    at[0],
                    at[1],
                    at[2]
                ))
            };
            let (mut kind, mut control) = (None::<Boundary>, None);
            for name in &names {
                if let Some(b) = Boundary::from_name(name) {
                    if let Some(k) = kind.filter(|&k| k != b) {
                        return Err(err(format!(
                            "in two boundary groups ({} and {name})",
                            k.name()
                        )));
                    }
                    kind = Some(b);
                } else if let Some(k) = crate::gmsh::control_number(name) {
                    control = Some(k);
                } else {
                    return Err(err(format!("unknown surface group `{name}`; the groups are inflow, wall, outflow, obstacle, control1, control2, ...")));
                }
            }
            let kind = kind.ok_or_else(|| {
                err("in a control group but in no boundary group (inflow, wall, outflow or obstacle)".into())
            })?;
            faces.push((face, Tag { kind, control }));
        }
        Ok(TetDomain {
            mesh: f.mesh,
            faces,
        })
    }

    /// The number of control patches (the largest `controlK`).
    pub fn controls(&self) -> usize {
        self.faces
            .iter()
            .filter_map(|(_, t)| t.control)
            .max()
            .unwrap_or(0) as usize
    }

    /// Area of the faces whose tag satisfies `pred`.
    pub fn area(&self, pred: impl Fn(&Tag) -> bool) -> f64 {
        self.faces
            .iter()
            .filter(|(_, t)| pred(t))
            .map(|(f, _)| triangle_area(f.map(|v| self.mesh.vertices[v])))
            .sum()
    }

    /// Volume of the mesh.
    pub fn volume(&self) -> f64 {
        self.mesh
            .tets
            .iter()
            .map(|t| {
                crate::tetrahedra::TetGeometry::new(t.map(|v| self.mesh.vertices[v]))
                    .map_or(0.0, |g| g.volume)
            })
            .sum()
    }

    /// Sizes of the mesh and its spaces.
    pub fn counts(&self) -> Counts3 {
        let mut edges: HashMap<(usize, usize), ()> = HashMap::new();
        for t in &self.mesh.tets {
            for (i, j) in crate::tetrahedra::EDGES {
                edges.insert((t[i].min(t[j]), t[i].max(t[j])), ());
            }
        }
        let nodes = self.mesh.vertices.len() + edges.len();
        Counts3 {
            dimension: 3,
            vertices: self.mesh.vertices.len(),
            tetrahedra: self.mesh.tets.len(),
            edges: edges.len(),
            boundary_faces: self.faces.len(),
            p2_velocity: 3 * nodes,
        }
    }
}

/// Area of a triangle in space.
pub fn triangle_area(p: [[f64; 3]; 3]) -> f64 {
    let n = normal(p);
    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

/// `(p1 - p0) x (p2 - p0)`: twice the area, along the normal.
pub fn normal(p: [[f64; 3]; 3]) -> [f64; 3] {
    let a = [0, 1, 2].map(|d| p[1][d] - p[0][d]);
    let b = [0, 1, 2].map(|d| p[2][d] - p[0][d]);
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE_TET: &str = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n4\n2 1 \"inflow\"\n2 2 \"wall\"\n2 3 \"control1\"\n2 4 \"obstacle\"\n$EndPhysicalNames\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n6\n1 2 2 1 1 1 2 3\n2 2 2 2 2 1 2 4\n3 2 2 4 2 1 3 4\n4 2 2 3 3 1 3 4\n5 2 2 2 2 2 3 4\n6 4 2 3 3 1 2 3 4\n$EndElements\n";

    #[test]
    fn tags_come_from_the_group_names() {
        let p = Path::new("t.msh");
        let d = TetDomain::from_file(p, crate::gmsh3d::parse(p, ONE_TET).unwrap()).unwrap();
        assert_eq!(d.controls(), 1);
        let ctl: Vec<_> = d.faces.iter().filter(|f| f.1.control.is_some()).collect();
        assert_eq!(ctl.len(), 1);
        assert_eq!(ctl[0].1.kind, Boundary::Obstacle);
        assert!((d.area(|t| t.kind == Boundary::Inflow) - 0.5).abs() < 1e-15);
        assert!((d.volume() - 1.0 / 6.0).abs() < 1e-15);
        // two boundary kinds on one face
        let two = ONE_TET.replace("1 2 2 1 1 1 2 3\n", "1 2 2 1 1 1 2 3\n7 2 2 2 2 1 2 3\n");
        let two = two.replace("$Elements\n6\n", "$Elements\n7\n");
        let e = TetDomain::from_file(p, crate::gmsh3d::parse(p, &two).unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("two boundary groups (inflow and wall)"), "{e}");
        // a control face in no boundary group
        let only = ONE_TET.replace("3 2 2 4 2 1 3 4\n", "");
        let only = only.replace("$Elements\n6\n", "$Elements\n5\n");
        let e = TetDomain::from_file(p, crate::gmsh3d::parse(p, &only).unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("in no boundary group") && e.contains("t.msh"),
            "{e}"
        );
    }
}
