//! What runs hand to users: report helpers (time stamps, peak memory) and
//! figures (SVG and PNG).

pub mod console;
pub mod plot;
pub mod report;
