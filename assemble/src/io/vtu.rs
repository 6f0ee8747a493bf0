//! VTK XML unstructured grids (`.vtu`, ASCII) for ParaView.

use crate::mesh::Mesh;
use flowlqr::Result;
use std::io::Write;
use std::path::Path;

/// VTK cell types used here.
pub const VTK_LINE: u8 = 3;
pub const VTK_TRIANGLE: u8 = 5;
pub const VTK_QUADRATIC_TRIANGLE: u8 = 22;

/// A data array on points or cells.
#[derive(Clone, Copy)]
pub enum Data<'a> {
    Scalar(&'a [f64]),
    Vector(&'a [[f64; 2]]),
    Int(&'a [i32]),
}

impl Data<'_> {
    fn len(&self) -> usize {
        match self {
            Data::Scalar(v) => v.len(),
            Data::Vector(v) => v.len(),
            Data::Int(v) => v.len(),
        }
    }
}

/// An unstructured grid: points in the plane, cells of mixed type, data.
pub struct Grid<'a> {
    pub points: &'a [[f64; 2]],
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
            for p in self.points {
                writeln!(w, "{} {} 0", p[0], p[1])?;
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
        points: &mesh.vertices,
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
