//! What the process knows of the machine it runs on: memory probes (peak
//! and current resident set, the machine's RAM) and the counting allocator
//! that sizes factorizations exactly ([`allocated`]). The lowest layer: the
//! algebra, the operator and the reports use it, it uses nothing of theirs.

pub mod allocated;

/// Independent computations to run at once by default: 2 where the machine
/// has two cores or more, else 1 (the spectra's and Penzl's lanes).
pub fn default_lanes() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Threads of this process doing their own long computation beside the
/// main one (the search region's thread of `solve`): while any runs, a
/// solve keeps to one core ([`beside`]).
static BESIDE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Marks a long computation on a thread of its own for as long as the
/// guard lives.
pub struct Beside(());

impl Beside {
    pub fn start() -> Beside {
        BESIDE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Beside(())
    }
}

impl Drop for Beside {
    fn drop(&mut self) {
        BESIDE.fetch_sub(1, std::sync::atomic::Ordering::Relaxed);
    }
}

/// Whether a computation marked by [`Beside`] runs now (its core is then
/// taken).
pub fn beside() -> bool {
    BESIDE.load(std::sync::atomic::Ordering::Relaxed) > 0
}

/// Peak resident memory of this process in bytes (VmHWM), where the OS tells.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Current resident memory in bytes (VmRSS).
pub fn rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Total physical memory in bytes (MemTotal), where the OS tells.
pub fn total_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The memory this process may use: the machine's RAM or, where smaller,
/// the control group's limit (`memory.max`, a container's).
pub fn usable_memory_bytes() -> Option<u64> {
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok());
    match (total_memory_bytes(), cgroup) {
        (Some(t), Some(c)) => Some(t.min(c)),
        (t, c) => t.or(c),
    }
}

/// Of [`usable_memory_bytes`], the share the process's live allocations
/// may reach before the caches of factorizations give up entries: the
/// rest is for the work spaces of a factorization under way (not counted
/// before it starts), the allocator's own fragmentation and the system. On
/// 2026-12-24 the 221 945-unknown 3-D wake was killed by the kernel at
/// 24.4 GB of 25.1 GB with a cache plan that knew nothing of the rest of
/// the process; its solve with `--memory-budget 3x` peaked at 19.66 GiB.
pub const MEMORY_CEILING: f64 = 0.75;

/// The environment variable that sets another ceiling: bytes (`8G`,
/// `512M`, `100000`, binary units) or a share of the machine's memory
/// (`50%`).
pub const MEMORY_CEILING_VAR: &str = "FLOWLQR_MEMORY_CEILING";

/// The ceiling [`MEMORY_CEILING_VAR`] sets, if it is set; an error naming
/// it when it cannot be read.
pub fn memory_ceiling_from_env() -> Result<Option<usize>, String> {
    let Ok(s) = std::env::var(MEMORY_CEILING_VAR) else {
        return Ok(None);
    };
    let bad = || {
        format!("{MEMORY_CEILING_VAR}={s}: cannot read it (bytes such as 8G, 512M, or a share of the memory such as 50%)")
    };
    if let Some(p) = s.trim().strip_suffix('%') {
        let share = p
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| *v > 0.0 && *v <= 100.0);
        let total = usable_memory_bytes();
        return match (share, total) {
            (Some(v), Some(t)) => Ok(Some((t as f64 * v / 100.0) as usize)),
            (Some(_), None) => Err(format!(
                "{MEMORY_CEILING_VAR}={s}: the machine does not tell its memory, give bytes (e.g. 8G)"
            )),
            _ => Err(bad()),
        };
    }
    parse_bytes(&s).map(Some).ok_or_else(bad)
}

/// A size in bytes as the options take it: `8G`, `512M`, `1.5GiB`,
/// `4096K`, `100000` (binary units); `None` unless positive and finite.
pub fn parse_bytes(s: &str) -> Option<usize> {
    let t = s.trim().to_ascii_uppercase();
    let t = t.trim_end_matches('B').trim_end_matches('I');
    let (num, mult) = match t.chars().last() {
        Some('K') => (&t[..t.len() - 1], 1u64 << 10),
        Some('M') => (&t[..t.len() - 1], 1 << 20),
        Some('G') => (&t[..t.len() - 1], 1 << 30),
        Some('T') => (&t[..t.len() - 1], 1 << 40),
        _ => (t, 1),
    };
    num.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| *v > 0.0 && v.is_finite())
        .map(|v| (v * mult as f64) as usize)
}

/// Whether the process may keep a spare block of `bytes` (storage a
/// computation dropped, for the next one of the same size) outside every
/// budget: while the whole process holds at most [`SPARE_ROOM_SHARE`] of
/// the memory ceiling ([`memory_ceiling_bytes`], as the counting allocator
/// measures it: [`allocated::live_bytes`]; the block, still allocated when
/// asked, counted) and the block is at most [`SPARE_SHARE`] of it. `false`
/// without the counting allocator. On this kind of machine memory touched
/// afresh costs page faults that a spare saves (docs/benchmarks.md, "Spare
/// factors kept where the machine has room").
pub fn spare_fits(bytes: usize) -> bool {
    // without the counting allocator, no reading of the machine's memory
    let Some(live) = allocated::live_bytes() else {
        return false;
    };
    memory_ceiling_bytes().is_some_and(|ceiling| {
        let ceiling = ceiling as f64;
        live as f64 <= SPARE_ROOM_SHARE * ceiling && bytes as f64 <= SPARE_SHARE * ceiling
    })
}

/// See [`spare_fits`]: on the 38 318-unknown 3-D bundle (spares of 0.26
/// and 0.52 GB, a ceiling of 19 GB) they are kept; at the 221 945-unknown
/// level (factors of 2.3 and 4.7 GB, a live set of 12-19 GB once the
/// cache fills) they are not.
pub const SPARE_ROOM_SHARE: f64 = 1.0 / 3.0;

/// See [`spare_fits`].
pub const SPARE_SHARE: f64 = 1.0 / 16.0;

/// The ceiling on the process's live allocations: [`MEMORY_CEILING_VAR`]
/// where set (a value it cannot read counts as unset here; the binaries
/// refuse it at start), else [`MEMORY_CEILING`] of [`usable_memory_bytes`],
/// when the OS tells.
pub fn memory_ceiling_bytes() -> Option<usize> {
    memory_ceiling_from_env()
        .ok()
        .flatten()
        .or_else(|| usable_memory_bytes().map(|b| (b as f64 * MEMORY_CEILING) as usize))
}
