//! Size arguments checked against the machine's memory before anything is allocated, so a
//! huge `num_envs` or `t_len` is a clear error instead of an allocation abort or a machine
//! swapping to a halt.
//!
//! The limit is the memory the kernel reports as available (`MemAvailable` of
//! `/proc/meminfo`), else, off Linux, 2^46 bytes (64 TiB: only absurd sizes are refused).

/// Bytes of memory available to this process now.
pub fn available_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kib| kib.parse::<u64>().ok())
                .map(|kib| kib.saturating_mul(1024))
        })
        .unwrap_or(1 << 46)
}

/// Human-readable bytes (`12.3 GiB`).
pub fn human(bytes: u128) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    format!("{v:.1} {}", units[u])
}

/// `Err(reason)` when `count` items of `per_item` bytes (plus `fixed`) exceed the available
/// memory; the reason states the footprint, the total and the limit.
pub fn check(count: u128, per_item: u128, fixed: u128, item: &str) -> Result<(), String> {
    let need = count.saturating_mul(per_item).saturating_add(fixed);
    let have = u128::from(available_bytes());
    if need <= have {
        return Ok(());
    }
    Err(format!(
        "needs about {} ({} per {item}), more than the {} of memory available",
        human(need),
        human(per_item),
        human(have)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_fits_huge_does_not() {
        assert!(check(10, 1024, 0, "env").is_ok());
        let e = check(1 << 40, 600 * 1024, 0, "env").unwrap_err();
        assert!(e.contains("600.0 KiB per env") && e.contains("600.0 PiB"), "{e}");
        assert!(check(u128::MAX, u128::MAX, 1, "env").is_err());
        assert_eq!(human(1536), "1.5 KiB");
    }
}
