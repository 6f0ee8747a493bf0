//! VTK XML unstructured grids (`.vtu`, ASCII) for ParaView.

use crate::mesh::Mesh;
use flowlqr::Result;
use std::io::Write;
use std::path::Path;

/// VTK cell types used here.
pub const VTK_LINE: u8 = 3;
pub const VTK_TRIANGLE: u8 = 5;
pub const VTK_QUADRATIC_TRIANGLE: u8 = 22;
pub const VTK_TETRA: u8 = 10;
/// Ten nodes: the vertices, then the edges (0,1), (1,2), (0,2), (0,3),
/// (1,3), (2,3) (the order of [`crate::tetrahedra::EDGES`]).
pub const VTK_QUADRATIC_TETRA: u8 = 24;

/// The points of a grid: in the plane (written with z = 0) or in space.
#[derive(Clone, Copy)]
pub enum Points<'a> {
    Plane(&'a [[f64; 2]]),
    Space(&'a [[f64; 3]]),
}

impl Points<'_> {
    fn len(&self) -> usize {
        match self {
            Points::Plane(p) => p.len(),
            Points::Space(p) => p.len(),
        }
    }
}

/// A data array on points or cells.
#[derive(Clone, Copy)]
pub enum Data<'a> {
    Scalar(&'a [f64]),
    Vector(&'a [[f64; 2]]),
    Vector3(&'a [[f64; 3]]),
    Int(&'a [i32]),
}

impl Data<'_> {
    fn len(&self) -> usize {
        match self {
            Data::Scalar(v) => v.len(),
            Data::Vector(v) => v.len(),
            Data::Vector3(v) => v.len(),
            Data::Int(v) => v.len(),
        }
    }
}

/// An unstructured grid: points, cells of mixed type, data.
pub struct Grid<'a> {
    pub points: Points<'a>,
    /// (VTK type, point indices)
    pub cells: Vec<(u8, Vec<usize>)>,
    pub point_data: Vec<(&'a str, Data<'a>)>,
    pub cell_data: Vec<(&'a str, Data<'a>)>,
}

fn write_array(w: &mut dyn Write, name: &str, d: &Data) -> std::io::Result<()> {
    match d {
        Data::Scalar(v) => {
            writeln!(
                w,
                "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
            )?;
            for x in *v {
                writeln!(w, "{x:e}")?;
            }
        }
        Data::Vector(v) => {
            writeln!(
                w,
                "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
            )?;
            for x in *v {
                writeln!(w, "{:e} {:e} 0", x[0], x[1])?;
            }
        }
        Data::Vector3(v) => {
            writeln!(
                w,
                "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
            )?;
            for x in *v {
                writeln!(w, "{:e} {:e} {:e}", x[0], x[1], x[2])?;
            }
        }
        Data::Int(v) => {
            writeln!(
                w,
                "<DataArray type=\"Int32\" Name=\"{name}\" format=\"ascii\">"
            )?;
            for x in *v {
                writeln!(w, "{x}")?;
            }
        }
    }
    writeln!(w, "</DataArray>")
}

impl Grid<'_> {
    /// Write atomically to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        for (name, d) in &self.point_data {
            assert_eq!(d.len(), self.points.len(), "point data {name}");
        }
        for (name, d) in &self.cell_data {
            assert_eq!(d.len(), self.cells.len(), "cell data {name}");
        }
        flowlqr::atomic::write_with(path, |w| {
            writeln!(w, "<?xml version=\"1.0\"?>")?;
            writeln!(
                w,
                "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">"
            )?;
            writeln!(w, "<UnstructuredGrid>")?;
            writeln!(
                w,
                "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
                self.points.len(),
                self.cells.len()
            )?;
            writeln!(w, "<Points>")?;
            writeln!(
                w,
                "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
            )?;
            match self.points {
                Points::Plane(pts) => {
                    for p in pts {
                        writeln!(w, "{} {} 0", p[0], p[1])?;
                    }
                }
                Points::Space(pts) => {
                    for p in pts {
                        writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
                    }
                }
            }
            writeln!(w, "</DataArray>\n</Points>\n<Cells>")?;
            writeln!(
                w,
                "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
            )?;
            for (_, c) in &self.cells {
                let s: Vec<String> = c.iter().map(|v| v.to_string()).collect();
                writeln!(w, "{}", s.join(" "))?;
            }
            writeln!(w, "</DataArray>")?;
            writeln!(
                w,
                "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
            )?;
            let mut off = 0;
            for (_, c) in &self.cells {
                off += c.len();
                writeln!(w, "{off}")?;
            }
            writeln!(w, "</DataArray>")?;
            writeln!(
                w,
                "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">"
            )?;
            for (t, _) in &self.cells {
                writeln!(w, "{t}")?;
            }
            writeln!(w, "</DataArray>\n</Cells>")?;
            if !self.point_data.is_empty() {
                writeln!(w, "<PointData>")?;
                for (name, d) in &self.point_data {
                    write_array(w, name, d)?;
                }
                writeln!(w, "</PointData>")?;
            }
            if !self.cell_data.is_empty() {
                writeln!(w, "<CellData>")?;
                for (name, d) in &self.cell_data {
                    write_array(w, name, d)?;
                }
                writeln!(w, "</CellData>")?;
            }
            writeln!(w, "</Piece>\n</UnstructuredGrid>\n</VTKFile>")
        })
    }
}

/// The mesh with the refinement level (generation) of each triangle and the
/// boundary tags (as line cells: `boundary` = 1 inflow, 2 wall, 3 outflow,
/// 4 obstacle, 0 on triangles; `control` = control segment or 0).
pub fn write_mesh(mesh: &Mesh, path: &Path) -> Result<()> {
    let mut cells: Vec<(u8, Vec<usize>)> = mesh
        .triangles
        .iter()
        .map(|t| (VTK_TRIANGLE, t.to_vec()))
        .collect();
    cells.extend(mesh.boundary.iter().map(|(e, _)| (VTK_LINE, e.to_vec())));
    let nt = mesh.triangles.len();
    let mut generation: Vec<i32> = mesh.generation.iter().map(|&g| g as i32).collect();
    generation.extend(std::iter::repeat(-1).take(mesh.boundary.len()));
    let mut boundary = vec![0i32; nt];
    boundary.extend(mesh.boundary.iter().map(|(_, t)| t.kind.id() as i32));
    let mut control = vec![0i32; nt];
    control.extend(
        mesh.boundary
            .iter()
            .map(|(_, t)| t.control.map(|c| c as i32).unwrap_or(0)),
    );
    Grid {
        points: Points::Plane(&mesh.vertices),
        cells,
        point_data: vec![],
        cell_data: vec![
            ("generation", Data::Int(&generation)),
            ("boundary", Data::Int(&boundary)),
            ("control", Data::Int(&control)),
        ],
    }
    .write(path)
}

/// A tetrahedral domain for ParaView: the tetrahedra and the boundary faces
/// (as triangle cells), with `boundary` (1 inflow, 2 wall, 3 outflow,
/// 4 obstacle, 0 on tetrahedra) and `control` (patch number or 0).
pub fn write_tet_mesh(d: &crate::tet_domain::TetDomain, path: &Path) -> Result<()> {
    let mut cells: Vec<(u8, Vec<usize>)> = d
        .mesh
        .tets
        .iter()
        .map(|t| (VTK_TETRA, t.to_vec()))
        .collect();
    cells.extend(d.faces.iter().map(|(f, _)| (VTK_TRIANGLE, f.to_vec())));
    let nt = d.mesh.tets.len();
    let mut boundary = vec![0i32; nt];
    boundary.extend(d.faces.iter().map(|(_, t)| t.kind.id() as i32));
    let mut control = vec![0i32; nt];
    control.extend(
        d.faces
            .iter()
            .map(|(_, t)| t.control.map_or(0, |c| c as i32)),
    );
    Grid {
        points: Points::Space(&d.mesh.vertices),
        cells,
        point_data: vec![],
        cell_data: vec![
            ("boundary", Data::Int(&boundary)),
            ("control", Data::Int(&control)),
        ],
    }
    .write(path)
}
