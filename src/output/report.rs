//! What the reports of both binaries share: timestamps and memory figures
//! (peak and current resident set, the machine's RAM).

/// Current UTC time as RFC 3339 (`2026-12-13T09:30:00Z`), without a date crate.
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // civil-from-days (H. Hinnant)
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

// the memory probes live in crate::machine; these paths stay
pub use crate::machine::{peak_rss_bytes, rss_bytes, total_memory_bytes};

/// What every report of a bundle begins with (flattened into its keys
/// `tool`, `version`, `date`, `command`, `bundle`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Header {
    /// The program, e.g. `flowlqr solve spectrum`.
    pub tool: String,
    pub version: String,
    /// When the report was made (RFC 3339, UTC).
    pub date: String,
    /// The command line (empty for a library call unless set).
    pub command: String,
    /// The bundle's directory.
    pub bundle: String,
}

impl Header {
    /// The header of `tool` (at `version`) run as `command` on `bundle`, now.
    pub fn new(tool: &str, version: &str, command: &str, bundle: &std::path::Path) -> Header {
        Header {
            tool: tool.into(),
            version: version.into(),
            date: now_rfc3339(),
            command: command.into(),
            bundle: bundle.display().to_string(),
        }
    }
}
