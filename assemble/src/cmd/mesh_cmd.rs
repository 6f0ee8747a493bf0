//! `assemble mesh`: build, refine, describe and write meshes.

use assemble::cylinder::{self, Cylinder};
use assemble::geometry::Reactor;
use assemble::gmsh::{self, Version};
use assemble::levels::{self, LEVELS};
use assemble::mesh::Mesh;
use assemble::numbering;
use assemble::refinement::{refine_by_rules, refine_by_rules_with, refine_uniform};
use clap::Args;
use flowlqr::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

/// Geometry of the reactor, --geometry reactor only (defaults: see `assemble::geometry`).
#[derive(Args, Debug, Clone)]
pub struct GeometryArgs {
    /// Reactor: length of the inflow and outflow channels
    #[arg(long, conflicts_with = "mesh", default_value_t = 3.0)]
    pub channel_length: f64,
    /// Reactor: width of both channels
    #[arg(long, conflicts_with = "mesh", default_value_t = 1.0)]
    pub channel_width: f64,
    /// Reactor: length of the chamber in the flow direction (x)
    #[arg(long, conflicts_with = "mesh", default_value_t = 7.0)]
    pub chamber_length: f64,
    /// Reactor: height of the chamber (y)
    #[arg(long, conflicts_with = "mesh", default_value_t = 5.0)]
    pub chamber_height: f64,
    /// Reactor: lower edge of the channels above the chamber's bottom wall
    #[arg(long, conflicts_with = "mesh", default_value_t = 2.0)]
    pub channel_y: f64,
    /// Reactor: side of the square obstacle
    #[arg(long, conflicts_with = "mesh", default_value_t = 1.5)]
    pub obstacle_size: f64,
    /// Reactor: obstacle's lower-left corner from the chamber's lower-left corner, x
    #[arg(long, conflicts_with = "mesh", default_value_t = 2.75)]
    pub obstacle_x: f64,
    /// Reactor: obstacle's lower-left corner from the chamber's lower-left corner, y
    #[arg(long, conflicts_with = "mesh", default_value_t = 2.5)]
    pub obstacle_y: f64,
    /// Reactor: number of control segments on the inflow boundary
    #[arg(long, conflicts_with = "mesh", default_value_t = 2)]
    pub controls: usize,
    /// Reactor: longest edge of a coarse cell
    #[arg(long, conflicts_with = "mesh", default_value_t = 1.0)]
    pub hmax: f64,
}

impl GeometryArgs {
    pub fn reactor(&self) -> Reactor {
        Reactor {
            channel_length: self.channel_length,
            channel_width: self.channel_width,
            chamber_length: self.chamber_length,
            chamber_height: self.chamber_height,
            channel_y: self.channel_y,
            obstacle_size: self.obstacle_size,
            obstacle_x: self.obstacle_x,
            obstacle_y: self.obstacle_y,
            controls: self.controls,
            hmax: self.hmax,
        }
    }
}

/// The built-in geometries.
#[derive(Clone, Copy, Debug, PartialEq, clap::ValueEnum)]
pub enum GeometryKind {
    /// The reactor of the seed paper (channels, chamber, square obstacle)
    Reactor,
    /// The Schäfer-Turek channel with a cylinder (DFG benchmark; --re is U_mean D / ν with ν = 1e-3)
    Cylinder,
    /// The DFG 3-D channel with a cylinder spanning it (3D-1Z/3D-2Z; --re is U_mean D / ν, U_mean = 4/9 U_peak)
    Cylinder3d,
}

/// A mesh of either dimension, with its level name.
pub enum Built {
    Plane(Mesh, String),
    Space(assemble::tet_domain::TetDomain, String),
}

/// Build the mesh the arguments describe, in the dimension of the built-in
/// geometry or of the file (a file with tetrahedra is 3-D).
pub fn build_any(src: &MeshSource, renumber: bool) -> Result<Built> {
    if let Some(path) = src.mesh.as_deref() {
        if assemble::gmsh3d::dimension_of(path)? == 3 {
            if src.refine > 0 {
                return Err(Error::Input(format!(
                    "--refine: {} is a 3-D mesh; refinement is for triangle meshes (refine 3-D meshes in Gmsh)",
                    path.display()
                )));
            }
            let f = assemble::gmsh3d::read(path)?;
            let d = assemble::tet_domain::TetDomain::from_file(path, f)?;
            return Ok(Built::Space(d, path.display().to_string()));
        }
    } else if src.geometry == GeometryKind::Cylinder3d {
        let l = src.level.as_deref().ok_or_else(|| {
            Error::Input("assemble mesh: give --level NAME (see --list) or --mesh FILE.msh".into())
        })?;
        let lv = assemble::cylinder3d::level(l)?;
        let d = assemble::cylinder3d::build(&lv, src.shape.controls)?;
        let name = format!(
            "cylinder3d {} (section {} x {} layers)",
            lv.name,
            lv.section_name(),
            lv.nz
        );
        return Ok(Built::Space(d, name));
    }
    let (m, name) = build(src, renumber)?;
    Ok(Built::Plane(m, name))
}

/// Where a mesh comes from: a level of a built-in geometry or a user's file.
#[derive(Args, Debug, Clone)]
pub struct MeshSource {
    /// Built-in geometry of --level (`assemble mesh --list --geometry G` lists its levels)
    #[arg(long, value_enum, default_value_t = GeometryKind::Reactor, conflicts_with = "mesh")]
    pub geometry: GeometryKind,
    /// Refinement level of the built-in geometry (`assemble mesh --list [--geometry cylinder]`; reactor: `paper` is 3 / 9 / 11, G/O/R for custom counts)
    #[arg(long)]
    pub level: Option<String>,
    /// A user's Gmsh mesh (.msh 2.2 or 4.1) with physical groups inflow, wall, outflow, obstacle, control*
    #[arg(long, conflicts_with = "level")]
    pub mesh: Option<PathBuf>,
    /// With --mesh: bisect every triangle this many times (newest-vertex bisection; files not written by us get the longest-edge labelling first)
    #[arg(long, conflicts_with = "level", default_value_t = 0)]
    pub refine: u32,
    #[command(flatten)]
    pub shape: GeometryArgs,
}

#[derive(Args, Debug)]
pub struct MeshArgs {
    #[command(flatten)]
    pub source: MeshSource,
    /// Output mesh: .msh (Gmsh) or .vtu (ParaView), by the extension
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// .msh version of the output
    #[arg(long, default_value = "4.1",
          value_parser = clap::builder::TypedValueParser::map(
              clap::builder::PossibleValuesParser::new(["4.1", "2.2"]),
              |s| s.parse::<Version>().expect("a listed version")))]
    pub format: Version,
    /// Also write the mesh for ParaView (.vtu, with boundary tags and refinement level)
    #[arg(long)]
    pub vtu: Option<PathBuf>,
    /// Keep the numbering of the bisection instead of reverse Cuthill-McKee
    #[arg(long)]
    pub no_renumber: bool,
    /// Print the statistics as JSON
    #[arg(long)]
    pub json: bool,
    /// List the level names
    #[arg(long)]
    pub list: bool,
    /// Print nothing (the statistics are also in --json)
    #[arg(long, short, conflicts_with = "json")]
    pub quiet: bool,
}

/// Build the mesh the arguments describe; returns it with its level name.
pub fn build(src: &MeshSource, renumber: bool) -> Result<(Mesh, String)> {
    let (refine, geometry) = (src.refine, &src.shape);
    let (mut m, name) = match (src.level.as_deref(), src.mesh.as_deref()) {
        (_, Some(path)) => {
            let f = gmsh::read_file(path)?;
            let mut m = f.mesh;
            if refine > 0 {
                if !f.labelled {
                    m.label_longest_edge();
                }
                refine_uniform(&mut m, refine);
            }
            (m, format!("{} refined {refine}x", path.display()))
        }
        (Some(l), None) if src.geometry == GeometryKind::Cylinder => {
            let lv = cylinder::level(l)?;
            let c = Cylinder {
                controls: geometry.controls,
                ..Default::default()
            };
            let mut m = c.coarse_mesh()?;
            refine_by_rules_with(&mut m, &cylinder::rules(&lv), &mut cylinder::snap_to_circle);
            (
                m,
                format!(
                    "cylinder {} ({}/{}/{})",
                    lv.name, lv.global, lv.outflow, lv.obstacle
                ),
            )
        }
        (Some(l), None) => {
            let lv = levels::level(l)?;
            let r = geometry.reactor();
            let mut m = r.coarse_mesh()?;
            refine_by_rules(&mut m, &lv.rules(&r));
            (
                m,
                format!("{} ({}/{}/{})", lv.name, lv.global, lv.outflow, lv.obstacle),
            )
        }
        (None, None) => {
            return Err(Error::Input(
                "assemble mesh: give --level NAME (see --list) or --mesh FILE.msh".into(),
            ))
        }
    };
    if renumber {
        numbering::renumber(&mut m);
    }
    Ok((m, name))
}

pub fn run(a: &MeshArgs) -> Result<()> {
    if a.list && a.source.geometry == GeometryKind::Cylinder3d {
        return list3();
    }
    if a.list {
        out!(
            "{:<8} {:>6} {:>7} {:>8}  note",
            "level",
            "global",
            "outflow",
            "obstacle"
        );
        let levels: &[levels::Level] = match a.source.geometry {
            GeometryKind::Reactor => &LEVELS,
            GeometryKind::Cylinder => &cylinder::LEVELS,
            GeometryKind::Cylinder3d => return list3(),
        };
        for l in levels {
            out!(
                "{:<8} {:>6} {:>7} {:>8}  {}",
                l.name,
                l.global,
                l.outflow,
                l.obstacle,
                l.note
            );
        }
        return Ok(());
    }
    // the format of --out follows its extension: .msh (Gmsh) or .vtu (ParaView)
    let out_vtu = match &a.out {
        Some(out) => match out.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("msh") => false,
            Some(e) if e.eq_ignore_ascii_case("vtu") => true,
            _ => {
                return Err(flowlqr::Error::Input(format!(
                    "--out {}: the format follows the extension, .msh (Gmsh) or .vtu (ParaView)",
                    out.display()
                )))
            }
        },
        None => false,
    };
    if let Some(dir) = a.out.as_deref().and_then(std::path::Path::parent) {
        let dir = if dir.as_os_str().is_empty() {
            std::path::Path::new(".")
        } else {
            dir
        };
        flowlqr::atomic::check_writable(dir)?;
    }
    let t0 = Instant::now();
    let (m, name) = match build_any(&a.source, !a.no_renumber)? {
        Built::Plane(m, name) => (m, name),
        Built::Space(d, name) => return run3(a, &d, &name, out_vtu, t0),
    };
    let t_build = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    match &a.out {
        Some(out) if out_vtu => assemble::vtu::write_mesh(&m, out)?,
        Some(out) => gmsh::write(&m, out, a.format)?,
        None => {}
    }
    if let Some(v) = &a.vtu {
        assemble::vtu::write_mesh(&m, v)?;
    }
    let t_write = t1.elapsed().as_secs_f64();
    let c = m.counts();
    let q = m.quality();
    let max_gen = m.generation.iter().copied().max().unwrap_or(0);
    let bw = numbering::bandwidth(&m);
    if a.json {
        let j = serde_json::json!({
            "level": name, "counts": c, "min_angle": q.min_angle, "max_angle": q.max_angle,
            "max_generation": max_gen, "bandwidth": bw, "area": m.area(),
            "time_build_s": t_build, "time_write_s": t_write,
            "peak_rss_bytes": flowlqr::report::peak_rss_bytes(),
            "seconds": { "build": t_build, "write": t_write, "total": t0.elapsed().as_secs_f64() },
            "peak_memory_bytes": flowlqr::report::peak_rss_bytes(),
        });
        out!("{}", serde_json::to_string_pretty(&j).unwrap());
    } else if !a.quiet {
        out!("level          {name}");
        out!("vertices       {}", c.vertices);
        out!("triangles      {}", c.triangles);
        out!("edges          {}", c.edges);
        out!("P2 velocity    {} ({} free: nv)", c.p2_velocity, c.nv);
        out!("P1 pressure    {} (np)", c.np);
        out!("P1 conc.       {} ({} free: nc)", c.vertices, c.nc);
        out!(
            "angles         {:.2} .. {:.2} degrees",
            q.min_angle,
            q.max_angle
        );
        out!("generations    0 .. {max_gen}");
        out!("bandwidth      {bw} (P1 vertex graph)");
        out!(
            "time           {:.3} s build, {:.3} s write; peak memory {:.1} MiB",
            t_build,
            t_write,
            flowlqr::report::peak_rss_bytes().unwrap_or(0) as f64 / 1048576.0
        );
        if let Some(out) = &a.out {
            out!("wrote          {}", out.display());
        }
    }
    Ok(())
}

/// `assemble mesh --geometry cylinder3d --list`.
fn list3() -> Result<()> {
    out!("{:<8} {:>8} {:>7}  note", "level", "section", "layers");
    for l in &assemble::cylinder3d::LEVELS {
        out!(
            "{:<8} {:>8} {:>7}  {}",
            l.name,
            l.section_name(),
            l.nz,
            l.note
        );
    }
    out!("(G/W/C/NZ for others: the cross-section's bisections everywhere, in the wake, at the cylinder, and NZ >= 2 layers in z)");
    Ok(())
}

/// `assemble mesh` on a 3-D domain: write it and print its statistics.
fn run3(
    a: &MeshArgs,
    d: &assemble::tet_domain::TetDomain,
    name: &str,
    out_vtu: bool,
    t0: Instant,
) -> Result<()> {
    let t_build = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    match &a.out {
        Some(out) if out_vtu => assemble::vtu::write_tet_mesh(d, out)?,
        Some(out) => {
            if a.format != Version::V41 {
                return Err(Error::Input(
                    "--format 2.2: 3-D meshes are written as Gmsh 4.1".into(),
                ));
            }
            assemble::gmsh3d::write(d, out)?
        }
        None => {}
    }
    if let Some(v) = &a.vtu {
        assemble::vtu::write_tet_mesh(d, v)?;
    }
    let t_write = t1.elapsed().as_secs_f64();
    let c = d.counts();
    let vol = d.volume();
    if a.json {
        let j = serde_json::json!({
            "level": name, "counts": c, "volume": vol, "controls": d.controls(),
            "seconds": { "build": t_build, "write": t_write, "total": t0.elapsed().as_secs_f64() },
            "peak_memory_bytes": flowlqr::report::peak_rss_bytes(),
        });
        out!("{}", serde_json::to_string_pretty(&j).unwrap());
    } else if !a.quiet {
        out!("level          {name}");
        out!("vertices       {}", c.vertices);
        out!("tetrahedra     {}", c.tetrahedra);
        out!("edges          {}", c.edges);
        out!("boundary faces {}", c.boundary_faces);
        out!(
            "P2 velocity    {} (all unknowns, 3 per node)",
            c.p2_velocity
        );
        out!("P1 pressure    {} (np)", c.vertices);
        out!("controls       {}", d.controls());
        out!("volume         {vol:.6}");
        out!(
            "time           {:.3} s build, {:.3} s write; peak memory {:.1} MiB",
            t_build,
            t_write,
            flowlqr::report::peak_rss_bytes().unwrap_or(0) as f64 / 1048576.0
        );
        if let Some(out) = &a.out {
            out!("wrote          {}", out.display());
        }
    }
    Ok(())
}
