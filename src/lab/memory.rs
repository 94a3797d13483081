//! The process's peak resident memory, as the kernel counts it.

/// Peak resident set size of this process in bytes (Linux: `VmHWM` of
/// `/proc/self/status`); `None` where the kernel does not say.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    vm_hwm_bytes(&status)
}

/// The `VmHWM` line of a `/proc/<pid>/status` text in bytes (the kernel writes kB,
/// 1024 bytes).
pub fn vm_hwm_bytes(status: &str) -> Option<u64> {
    let value = status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?;
    match value.split_whitespace().collect::<Vec<_>>()[..] {
        [kb, "kB"] => kb.parse::<u64>().ok()?.checked_mul(1024),
        _ => None,
    }
}

/// `bytes` in MiB for a table, or "unavailable".
pub fn describe(bytes: Option<u64>) -> String {
    match bytes {
        Some(b) => format!("{:.1} MiB", b as f64 / (1024.0 * 1024.0)),
        None => "unavailable".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STATUS: &str = "Name:\tsplash\nVmPeak:\t  812340 kB\nVmSize:\t  812340 kB\n\
                          VmLck:\t       0 kB\nVmHWM:\t   46212 kB\nVmRSS:\t   45100 kB\n";

    #[test]
    fn the_high_water_mark_is_read_in_bytes() {
        assert_eq!(vm_hwm_bytes(STATUS), Some(46_212 * 1024));
    }

    #[test]
    fn a_status_without_a_readable_high_water_mark_says_none() {
        assert_eq!(vm_hwm_bytes("Name:\tsplash\nVmRSS:\t 45100 kB\n"), None);
        assert_eq!(vm_hwm_bytes("VmHWM:\t many kB\n"), None);
        assert_eq!(vm_hwm_bytes("VmHWM:\t 46212 MB\n"), None);
    }

    #[test]
    #[cfg_attr(
        not(target_os = "linux"),
        ignore = "reads /proc/self/status, which only Linux has"
    )]
    fn this_process_has_a_peak_on_linux() {
        assert!(peak_rss_bytes().is_some_and(|b| b > 0));
    }

    #[test]
    fn a_peak_is_described_in_mib() {
        assert_eq!(describe(Some(46_212 * 1024)), "45.1 MiB");
        assert_eq!(describe(None), "unavailable");
    }
}
