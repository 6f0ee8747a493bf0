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
