//! Facts about the machine and this process, as reports state them: the CPU model, the
//! logical cores, the memory still available and the peak resident set size. Linux exposes
//! them under /proc (and the cgroup's limits under /sys/fs/cgroup); elsewhere, or where a
//! file cannot be read, each fact has one stated fallback.

/// The CPU model where /proc/cpuinfo names none (another OS, an architecture whose
/// cpuinfo has no `model name` line).
pub const UNKNOWN_CPU: &str = "unknown CPU";

/// The CPU model: the first `model name` of /proc/cpuinfo, or [`UNKNOWN_CPU`].
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| model_name(&t))
        .unwrap_or_else(|| UNKNOWN_CPU.into())
}

/// The value of the first `model name` line of a cpuinfo text.
fn model_name(cpuinfo: &str) -> Option<String> {
    cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
}

/// The logical cores this process may run on (its affinity mask and cgroup quota taken
/// into account), 1 where that cannot be told.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The memory this process may still allocate, bytes, and where the figure comes from: the
/// smallest of the kernel's `MemAvailable`, the cgroup's `memory.max` less its
/// `memory.current`, and the address-space limit (`ulimit -v`, RLIMIT_AS) less the
/// process's address space (`VmSize`), past which an allocation fails however much memory
/// is free. None where none can be read.
pub fn available_memory() -> Option<(u64, String)> {
    let mut best: Option<(u64, String)> = None;
    let mut consider = |bytes: u64, what: &str| {
        if best.as_ref().is_none_or(|(b, _)| bytes < *b) {
            best = Some((bytes, what.to_string()));
        }
    };
    if let Some(kib) = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| kib_field(&t, "MemAvailable:"))
    {
        consider(kib * 1024, "available memory (MemAvailable, /proc/meminfo)");
    }
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| t.trim().parse::<u64>().ok())
    };
    if let (Some(max), Some(cur)) = (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) {
        consider(
            max.saturating_sub(cur),
            "memory left in the cgroup (/sys/fs/cgroup/memory.max)",
        );
    }
    let status = std::fs::read_to_string("/proc/self/status").ok();
    if let (Some(limit), Some(kib)) = (
        std::fs::read_to_string("/proc/self/limits")
            .ok()
            .and_then(|t| address_space_limit(&t)),
        status.as_deref().and_then(|t| kib_field(t, "VmSize:")),
    ) {
        consider(
            limit.saturating_sub(kib * 1024),
            "address space left (ulimit -v, /proc/self/limits)",
        );
    }
    best
}

/// The soft limit of `Max address space` in a /proc/PID/limits text, bytes; None where it
/// is unlimited or absent.
fn address_space_limit(limits: &str) -> Option<u64> {
    limits
        .lines()
        .find_map(|l| l.strip_prefix("Max address space"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse::<u64>().ok())
}

/// Peak resident set size of this process (`VmHWM` of /proc/self/status), bytes; 0 where
/// /proc is unavailable.
pub fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| kib_field(&t, "VmHWM:"))
        .map_or(0, |kib| kib * 1024)
}

/// The number of the line `key  N kB` of a /proc text (meminfo, status), in KiB.
fn kib_field(text: &str, key: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proc_fields_are_read_in_kib() {
        let status = "Name:\tpenumbra\nVmPeak:\t  20000 kB\nVmHWM:\t    1234 kB\n";
        assert_eq!(kib_field(status, "VmHWM:"), Some(1234));
        assert_eq!(kib_field(status, "VmRSS:"), None);
        let meminfo = "MemTotal:       24000000 kB\nMemAvailable:   12345678 kB\n";
        assert_eq!(kib_field(meminfo, "MemAvailable:"), Some(12_345_678));
    }

    #[test]
    fn the_address_space_limit_is_the_soft_one() {
        let head =
            "Limit                     Soft Limit           Hard Limit           Units     \n";
        let limited = format!(
            "{head}Max data size             unlimited            unlimited            bytes     \n\
             Max address space         3072000000           unlimited            bytes     \n"
        );
        assert_eq!(address_space_limit(&limited), Some(3_072_000_000));
        let unlimited = format!(
            "{head}Max address space         unlimited            unlimited            bytes\n"
        );
        assert_eq!(address_space_limit(&unlimited), None);
        assert_eq!(address_space_limit(head), None);
    }

    #[test]
    fn the_first_model_name_is_the_cpu() {
        let info = "processor\t: 0\nmodel name\t: Some CPU @ 3.00GHz\n\nprocessor\t: 1\nmodel name\t: Other\n";
        assert_eq!(model_name(info).as_deref(), Some("Some CPU @ 3.00GHz"));
        assert_eq!(model_name("processor\t: 0\nBogoMIPS\t: 50.00\n"), None);
    }

    #[test]
    fn facts_of_this_machine_are_plausible() {
        assert!(cores() >= 1);
        assert!(!cpu_model().is_empty());
        if std::path::Path::new("/proc/self/status").exists() {
            // The test binary itself is resident: its peak is more than a page.
            assert!(peak_rss() > 4096);
        }
    }
}
