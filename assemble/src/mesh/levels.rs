//! Named refinement levels of the reactor mesh.
//!
//! A level is a triple (global, outflow, obstacle) of bisection counts: every
//! triangle is bisected `global` times, triangles in the outflow channel
//! `outflow` times, triangles touching the obstacle boundary Γ_r `obstacle`
//! times (seed paper, Sect. 3: "threefold bisection in the whole domain,
//! ninefold bisection in the outflow channel and elevenfold bisection on the
//! boundary of the obstacle" is the level `paper`). The closure of
//! newest-vertex bisection grades the mesh between the regions.

use crate::geometry::Reactor;
use crate::mesh::{Boundary, Mesh};
use crate::numbering;
use crate::refinement::{refine_by_rules, Rule};
use flowlqr::{Error, Result};

/// A named level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    pub name: &'static str,
    pub global: u32,
    pub outflow: u32,
    pub obstacle: u32,
    pub note: &'static str,
}

/// All levels, coarsest first.
pub const LEVELS: [Level; 8] = [
    Level {
        name: "coarse",
        global: 0,
        outflow: 0,
        obstacle: 0,
        note: "the coarse mesh itself (tests)",
    },
    Level {
        name: "tiny",
        global: 1,
        outflow: 3,
        obstacle: 5,
        note: "quick end-to-end runs and CI",
    },
    Level {
        name: "small",
        global: 2,
        outflow: 5,
        obstacle: 7,
        note: "a few seconds per solve",
    },
    Level {
        name: "medium",
        global: 2,
        outflow: 7,
        obstacle: 9,
        note: "between small and paper",
    },
    Level {
        name: "paper",
        global: 3,
        outflow: 9,
        obstacle: 11,
        note: "the seed paper's configuration (3 / 9 / 11)",
    },
    Level {
        name: "fine",
        global: 5,
        outflow: 11,
        obstacle: 13,
        note: "about 125 000 velocity unknowns",
    },
    Level {
        name: "finer",
        global: 7,
        outflow: 13,
        obstacle: 15,
        note: "about 470 000 velocity unknowns",
    },
    Level {
        name: "finest",
        global: 9,
        outflow: 15,
        obstacle: 17,
        note: "about 1.8 million velocity unknowns",
    },
];

/// Look a level up by name; custom levels are written `G/O/R` (e.g. `3/9/11`).
pub fn level(name: &str) -> Result<Level> {
    if let Some(l) = LEVELS.iter().find(|l| l.name.eq_ignore_ascii_case(name)) {
        return Ok(*l);
    }
    let parts: Vec<_> = name.split('/').map(|s| s.trim().parse::<u32>()).collect();
    if let [Ok(g), Ok(o), Ok(r)] = parts[..] {
        if g.max(o).max(r) > 30 {
            return Err(Error::Input(format!("level {name}: at most 30 bisections")));
        }
        return Ok(Level {
            name: "custom",
            global: g,
            outflow: o,
            obstacle: r,
            note: "",
        });
    }
    let names: Vec<_> = LEVELS.iter().map(|l| l.name).collect();
    Err(Error::Input(format!(
        "unknown level `{name}`; levels are {} or G/O/R bisection counts such as 3/9/11",
        names.join(", ")
    )))
}

impl Level {
    /// The refinement rules of this level on a reactor.
    pub fn rules(&self, r: &Reactor) -> Vec<Rule> {
        let oc = r.outflow_channel();
        vec![
            Rule::Everywhere(self.global),
            Rule::Region {
                x0: oc.x0,
                y0: oc.y0,
                x1: oc.x1,
                y1: oc.y1,
                k: self.outflow,
            },
            Rule::Touching(Boundary::Obstacle, self.obstacle),
        ]
    }

    /// Coarse mesh, refinement, reverse Cuthill-McKee numbering.
    pub fn build(&self, r: &Reactor) -> Result<Mesh> {
        let mut m = r.coarse_mesh()?;
        refine_by_rules(&mut m, &self.rules(r));
        numbering::renumber(&mut m);
        Ok(m)
    }
}
