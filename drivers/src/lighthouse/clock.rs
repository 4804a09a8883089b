//! Time: unwrapping the deck's 24-bit 24 MHz timestamp and mapping it to host time.

/// Frequency of the deck timestamp (Hz).
pub(crate) const TIMESTAMP_HZ: u64 = 24_000_000;

/// Width of the deck timestamp (bits); it wraps every 2^24 / 24 MHz ≈ 0.699 s.
pub(crate) const TIMESTAMP_BITS: u32 = 24;

const TIMESTAMP_MASK: u32 = (1 << TIMESTAMP_BITS) - 1;

/// Nanoseconds of `CLOCK_MONOTONIC` now (the only place in this crate that reads a clock;
/// cores take time as an argument).
pub fn monotonic_ns() -> u64 {
    let now = nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
        .map(|ts| ts.tv_sec() as u64 * 1_000_000_000 + ts.tv_nsec() as u64);
    // CLOCK_MONOTONIC cannot fail on Linux; 0 keeps the signature infallible.
    now.unwrap_or(0)
}

/// Extends the 24-bit timestamp to 64 bits, assuming successive frames are less than half a
/// wrap (0.35 s) apart.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct TimestampUnwrapper {
    last_raw: Option<u32>,
    extended: u64,
}

impl TimestampUnwrapper {
    /// A fresh unwrapper; the first timestamp maps to itself.
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// Unwraps one raw 24-bit timestamp (ticks of 24 MHz).
    pub(crate) fn unwrap(&mut self, raw: u32) -> u64 {
        let raw = raw & TIMESTAMP_MASK;
        match self.last_raw {
            None => self.extended = u64::from(raw),
            Some(last) => {
                let delta = raw.wrapping_sub(last) & TIMESTAMP_MASK;
                if delta < (1 << (TIMESTAMP_BITS - 1)) {
                    self.extended += u64::from(delta);
                } else {
                    // Slightly out of order: step back instead of jumping a whole wrap.
                    let back = u64::from((1 << TIMESTAMP_BITS) - delta);
                    self.extended = self.extended.saturating_sub(back);
                }
            }
        }
        self.last_raw = Some(raw);
        self.extended
    }
}

/// Converts 24 MHz ticks to nanoseconds.
pub(crate) fn ticks_to_ns(ticks: u64) -> u64 {
    ticks * 125 / 3
}

/// Maps device time to host time by the lower envelope of `t_host − t_device`.
///
/// Each observation is a device time and the host time at which its bytes were received;
/// the smallest difference seen is the best estimate of the clock offset (transport delay
/// only adds). The estimate creeps up by `drift` (dimensionless, e.g. 100 ppm) of elapsed
/// time so a device clock slower than the host's is followed too.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HostClockMap {
    offset_ns: Option<i128>,
    last_host_ns: u64,
    drift: f64,
    /// An observation far below the estimate, waiting for a second one to confirm it.
    unconfirmed_ns: Option<i128>,
}

/// A drop of the offset estimate larger than this (ns) needs a second observation that
/// agrees within [`CONFIRM_NS`]: a frame whose timestamp was damaged on the wire (no check
/// can tell every such frame) would otherwise pull every later light time up to 87 ms into
/// the past, for as long as the drift allowance takes to creep back (minutes).
const DROP_TO_CONFIRM_NS: i128 = 500_000;

/// Agreement (ns) of the observation that confirms a large drop.
const CONFIRM_NS: i128 = 200_000;

impl HostClockMap {
    /// A map with the given drift allowance (dimensionless, 1e-4 = 100 ppm).
    pub(crate) fn new(drift: f64) -> Self {
        Self {
            offset_ns: None,
            last_host_ns: 0,
            drift,
            unconfirmed_ns: None,
        }
    }

    /// Records that device time `t_device_ns` was received at host time `t_host_ns`.
    pub(crate) fn observe(&mut self, t_device_ns: u64, t_host_ns: u64) {
        let observed = i128::from(t_host_ns) - i128::from(t_device_ns);
        let crept = self.offset_ns.map(|offset| {
            let elapsed = t_host_ns.saturating_sub(self.last_host_ns) as f64;
            offset + (elapsed * self.drift) as i128
        });
        self.offset_ns = Some(match crept {
            None => observed,
            Some(c) if observed >= c - DROP_TO_CONFIRM_NS => {
                self.unconfirmed_ns = None;
                c.min(observed)
            }
            Some(c) => match self.unconfirmed_ns.take() {
                Some(first) if (observed - first).abs() <= CONFIRM_NS => first.max(observed),
                _ => {
                    self.unconfirmed_ns = Some(observed);
                    c
                }
            },
        });
        self.last_host_ns = t_host_ns;
    }

    /// Host time (ns) of device time `t_device_ns`; `None` before any observation.
    pub(crate) fn to_host(self, t_device_ns: u64) -> Option<u64> {
        let offset = self.offset_ns?;
        u64::try_from(i128::from(t_device_ns) + offset).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwraps_across_the_24_bit_wrap() {
        let mut u = TimestampUnwrapper::new();
        assert_eq!(u.unwrap(0xFF_FFF0), 0xFF_FFF0);
        assert_eq!(u.unwrap(0x10), 0x100_0010);
        assert_eq!(u.unwrap(0x8), 0x100_0008);
        assert_eq!(u.unwrap(0x7F_0000), 0x17F_0000);
    }

    #[test]
    fn ticks_convert_exactly() {
        assert_eq!(ticks_to_ns(24_000_000), 1_000_000_000);
        assert_eq!(ticks_to_ns(3), 125);
    }

    #[test]
    fn clock_map_takes_the_lower_envelope() {
        let mut map = HostClockMap::new(0.0);
        assert_eq!(map.to_host(5), None);
        // True offset 1000 ns, transport delays 300, 50, 700 ns.
        map.observe(10_000, 11_300);
        map.observe(20_000, 21_050);
        map.observe(30_000, 31_700);
        assert_eq!(map.to_host(40_000), Some(41_050));
    }

    #[test]
    fn one_damaged_timestamp_does_not_move_the_map_but_two_agreeing_drops_do() {
        let mut map = HostClockMap::new(0.0);
        // Offset 5 ms, then a timestamp damaged 12 ms forward, between good frames.
        map.observe(10_000_000, 15_000_000);
        map.observe(32_000_000, 20_000_000);
        map.observe(20_000_000, 25_000_000);
        assert_eq!(map.to_host(40_000_000), Some(45_000_000));
        // The transport really got 3 ms faster: two observations agree, the map follows.
        map.observe(50_000_000, 52_000_000);
        assert_eq!(map.to_host(60_000_000), Some(65_000_000));
        map.observe(51_000_000, 53_100_000);
        assert_eq!(map.to_host(60_000_000), Some(62_100_000));
    }

    #[test]
    fn clock_map_follows_a_slow_device_clock() {
        let mut map = HostClockMap::new(1e-3);
        map.observe(0, 1_000);
        // 1 s later the device has lagged by 500 µs (500 ppm); the estimate had crept up by
        // 1 ms, so the drop waits for a second observation.
        map.observe(1_000_000_000, 1_000_501_000);
        map.observe(1_001_000_000, 1_001_501_100);
        let host = map.to_host(1_000_000_000).unwrap();
        assert!((host as i64 - 1_000_501_000).abs() <= 1_000, "{host}");
    }
}
