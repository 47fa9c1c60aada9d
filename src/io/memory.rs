//! The memory this process may use, read from the system (Linux: `/proc`, `getrlimit`, the cgroup files
//! under `/sys/fs/cgroup`; elsewhere nothing is known and no limit applies).
//!
//! Each limit is given as the most memory the whole process may hold at its peak (resident bytes): the free
//! memory plus what the process holds now, the address-space limit less the address space that is mapped but
//! not resident (and what the thread pool's allocator arenas will reserve), the cgroup's limit less what the
//! rest of the cgroup holds. [`crate::budget`] compares estimates with them.

use crate::budget::MemoryLimit;

/// Address space that glibc reserves for each thread's malloc arena (64 MiB) and its stack (2 MiB): it counts
/// against `ulimit -v` without being resident.
const THREAD_RESERVE: u64 = 66 << 20;

/// Every limit that applies to this process now, smallest first; empty when none is known.
pub fn memory_limits() -> Vec<MemoryLimit> {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let rss = kib_field(&status, "VmRSS:").unwrap_or(0);
    let size = kib_field(&status, "VmSize:").unwrap_or(rss);
    let mut limits = Vec::new();
    if let Some(free) =
        std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| kib_field(&t, "MemAvailable:"))
    {
        limits.push(MemoryLimit::new(free + rss, "the free memory (MemAvailable in /proc/meminfo)"));
    }
    if let Some(cap) = address_space_limit() {
        let threads = rayon::current_num_threads() as u64;
        let reserved = size.saturating_sub(rss) + threads * THREAD_RESERVE;
        limits.push(MemoryLimit::new(
            cap.saturating_sub(reserved),
            "the address-space limit (ulimit -v), less the address space reserved but not in use",
        ));
    }
    if let Some((limit, usage)) = cgroup_memory() {
        limits.push(MemoryLimit::new(
            limit.saturating_sub(usage) + rss,
            "the memory limit of this process's cgroup",
        ));
    }
    limits.sort_by_key(|l| l.bytes);
    limits
}

/// The process's peak resident memory so far (`VmHWM` of `/proc/self/status`), in bytes.
pub fn peak_resident_bytes() -> Option<u64> {
    kib_field(&std::fs::read_to_string("/proc/self/status").ok()?, "VmHWM:")
}

/// A `NAME:  N kB` line of `/proc/self/status` or `/proc/meminfo`, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kib: u64 = line[name.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib * 1024)
}

/// The soft `RLIMIT_AS` in bytes, `None` when unlimited.
fn address_space_limit() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let mut limit = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
        // SAFETY: `getrlimit` writes one `rlimit` into the struct it is given, which lives on this stack.
        let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) } == 0;
        if ok && limit.rlim_cur != libc::RLIM_INFINITY {
            return Some(limit.rlim_cur);
        }
    }
    None
}

/// Values at or above this (cgroup v1 writes 2⁶³ rounded to pages for "no limit") are no limit.
const UNLIMITED: u64 = 1 << 62;

/// The tightest `(limit, usage)` of this process's memory cgroup and its ancestors, in bytes: cgroup v2's
/// `memory.max` and `memory.current`, or v1's `memory.limit_in_bytes` and `memory.usage_in_bytes`.
fn cgroup_memory() -> Option<(u64, u64)> {
    let table = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let mut best: Option<(u64, u64)> = None;
    for (root, path, files) in cgroup_dirs(&table) {
        // The cgroup's own folder, its ancestors, and the mount's root (where a namespace shows it).
        let mut dirs = Vec::new();
        let mut p = std::path::PathBuf::from(path.trim_start_matches('/'));
        loop {
            dirs.push(std::path::Path::new(root).join(&p));
            if !p.pop() {
                break;
            }
        }
        for dir in dirs {
            let read = |name: &str| std::fs::read_to_string(dir.join(name)).ok();
            let limit = read(files.0).and_then(|t| t.trim().parse::<u64>().ok()).filter(|&l| l < UNLIMITED);
            let usage = read(files.1).and_then(|t| t.trim().parse::<u64>().ok());
            if let (Some(limit), Some(usage)) = (limit, usage)
                && best.is_none_or(|(l, u)| limit.saturating_sub(usage) < l.saturating_sub(u))
            {
                best = Some((limit, usage));
            }
        }
    }
    best
}

/// The memory cgroups of `/proc/self/cgroup`: mount root, path, and the (limit, usage) file names.
fn cgroup_dirs(table: &str) -> Vec<(&'static str, &str, (&'static str, &'static str))> {
    let mut out = Vec::new();
    for line in table.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(id), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        if id == "0" && controllers.is_empty() {
            for root in ["/sys/fs/cgroup", "/sys/fs/cgroup/unified"] {
                out.push((root, path, ("memory.max", "memory.current")));
            }
        } else if controllers.split(',').any(|c| c == "memory") {
            out.push(("/sys/fs/cgroup/memory", path, ("memory.limit_in_bytes", "memory.usage_in_bytes")));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_fields_are_read_in_bytes() {
        let text = "Name:\thollowface\nVmPeak:\t  283000 kB\nVmSize:\t  12000 kB\nVmRSS:\t    7456 kB\n";
        assert_eq!(kib_field(text, "VmRSS:"), Some(7456 * 1024));
        assert_eq!(kib_field(text, "VmSize:"), Some(12000 * 1024));
        assert_eq!(kib_field(text, "VmSwap:"), None);
        assert_eq!(kib_field("MemAvailable:   23000000 kB\n", "MemAvailable:"), Some(23_000_000 * 1024));
    }

    #[test]
    fn cgroup_tables_name_v1_and_v2_memory_controllers() {
        let v1 = "5:devices:/\n4:memory:/box/run\n0::/\n";
        let dirs = cgroup_dirs(v1);
        assert!(dirs.contains(&(
            "/sys/fs/cgroup/memory",
            "/box/run",
            ("memory.limit_in_bytes", "memory.usage_in_bytes")
        )));
        assert!(dirs.contains(&("/sys/fs/cgroup", "/", ("memory.max", "memory.current"))));
        assert!(cgroup_dirs("3:cpu,cpuacct:/x\n").is_empty());
    }

    #[test]
    fn limits_are_positive_and_sorted() {
        let limits = memory_limits();
        assert!(limits.windows(2).all(|w| w[0].bytes <= w[1].bytes));
        if cfg!(target_os = "linux") {
            assert!(limits.iter().any(|l| l.source.contains("MemAvailable")), "{limits:?}");
        }
    }
}
