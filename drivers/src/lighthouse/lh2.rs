//! Lighthouse 2: sync offsets → plane angles → azimuth/elevation, and the grouping of deck
//! frames into one sweep (rotor turn) per station.
//!
//! Angles follow the Crazyflie convention (DESIGN §4). In the station frame (x forward out
//! of the station, y left, z up) a point `(x, y, z)` has azimuth `atan2(y, x)` and LH1-style
//! elevation `atan2(z, x)`; the two slanted light planes (tilt ∓30°, 120° apart on the
//! rotor) cross it at plane angles θ1, θ2 with
//! `θ = 2π·offset/T − π ± π/3` and `offset` in 6 MHz ticks.

use core::f64::consts::{FRAC_PI_3, FRAC_PI_6, PI, TAU};

/// Rotor periods of LH2 channels 1..=16 in 48 MHz ticks (base-station spec, DESIGN §4).
pub(crate) const ROTOR_PERIODS_48MHZ: [u32; 16] = [
    959_000, 957_000, 953_000, 949_000, 947_000, 943_000, 941_000, 939_000, 937_000, 929_000,
    919_000, 911_000, 907_000, 901_000, 893_000, 887_000,
];

/// Number of LH2 channels.
pub const CHANNELS: usize = 16;

/// Number of photodiodes a deck frame can address (2-bit sensor id).
pub const MAX_SENSORS: usize = 4;

/// Rotor period of `channel` (1..=16) in 6 MHz ticks, the unit of the sync offset.
pub fn period_6mhz(channel: u8) -> Option<f64> {
    let index = (channel as usize).checked_sub(1)?;
    ROTOR_PERIODS_48MHZ.get(index).map(|&p| f64::from(p) / 8.0)
}

#[cfg(test)]
/// Which of the two light planes produced a hit: the first plane's offsets lie in the first
/// half of the rotor period.
pub(crate) fn plane_of_offset(offset: u32, period_6mhz: f64) -> usize {
    usize::from(f64::from(offset) >= period_6mhz / 2.0)
}

/// Plane angle (rad) of an offset on plane 0 or 1 (DESIGN §4).
pub(crate) fn plane_angle(offset: f64, period_6mhz: f64, plane: usize) -> f64 {
    let base = TAU * offset / period_6mhz - PI;
    if plane == 0 {
        base + FRAC_PI_3
    } else {
        base - FRAC_PI_3
    }
}

/// Offset (6 MHz ticks, fractional) at which plane 0 or 1 sweeps plane angle `theta_rad`.
pub(crate) fn offset_of_plane_angle(theta_rad: f64, period_6mhz: f64, plane: usize) -> f64 {
    let base = if plane == 0 {
        theta_rad - FRAC_PI_3
    } else {
        theta_rad + FRAC_PI_3
    };
    (base + PI) * period_6mhz / TAU
}

/// LH1-style (azimuth, elevation) in rad from the two plane angles.
pub fn azimuth_elevation(theta1: f64, theta2: f64) -> (f64, f64) {
    let azimuth = 0.5 * (theta1 + theta2);
    let elevation = (theta2 - theta1)
        .sin()
        .atan2(FRAC_PI_6.tan() * (theta1.cos() + theta2.cos()));
    (azimuth, elevation)
}

/// Ideal plane angles (θ1, θ2) in rad of a point in the station frame (m), no calibration.
/// `None` when the point is behind the station.
pub fn ideal_plane_angles(p_in_station: [f64; 3]) -> Option<(f64, f64)> {
    let [x, y, z] = p_in_station;
    if x <= 0.0 {
        return None;
    }
    let azimuth = y.atan2(x);
    let r = x.hypot(y);
    let s = (z * FRAC_PI_6.tan() / r).clamp(-1.0, 1.0).asin();
    Some((azimuth - s, azimuth + s))
}

/// Unit direction, in the station frame, of the ray through azimuth and elevation.
pub(crate) fn ray_in_station(azimuth: f64, elevation: f64) -> [f64; 3] {
    let (x, y, z) = (1.0, azimuth.tan(), elevation.tan());
    let n = (x * x + y * y + z * z).sqrt();
    [x / n, y / n, z / n]
}

/// The plane angles one sensor saw in one rotor turn of one station.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorAngles {
    /// θ1, θ2 (rad); valid where `has` is true.
    pub theta: [f64; 2],
    /// Which of the two planes were seen.
    pub has: [bool; 2],
    /// When each plane's light hit the sensor: the turn's rotor start plus four ticks per
    /// offset tick (unwrapped 24 MHz ticks, fractional where the offset was derived); valid
    /// where `has` is true. The two planes of one turn are about a third of a rotor period
    /// (~7 ms) apart, so a moving pen is at a different place for each.
    pub t_ticks: [f64; 2],
}

impl SensorAngles {
    /// Whether both planes were seen.
    pub fn is_complete(&self) -> bool {
        self.has[0] && self.has[1]
    }
}

/// One rotor turn of one station as seen by the pen's sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationSweep {
    /// LH2 channel 1..=16; the station id is `channel − 1`.
    pub channel: u8,
    /// Unwrapped 24 MHz timestamp of the newest frame of the turn.
    pub t_last_ticks: u64,
    /// Per sensor.
    pub sensors: [SensorAngles; MAX_SENSORS],
}

impl StationSweep {
    /// A turn of `channel` in which nothing was seen yet.
    pub fn empty(channel: u8) -> Self {
        Self {
            channel,
            t_last_ticks: 0,
            sensors: [SensorAngles::default(); MAX_SENSORS],
        }
    }

    /// Bit mask of the sensors with both planes.
    pub fn complete_mask(&self) -> u32 {
        self.sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_complete())
            .fold(0, |mask, (i, _)| mask | (1 << i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_angle_vector() {
        let period = period_6mhz(1).unwrap();
        assert_eq!(period, 119_875.0);
        let t1 = plane_angle(28992.0, period, plane_of_offset(28992, period));
        let t2 = plane_angle(70714.0, period, plane_of_offset(70714, period));
        let (az, el) = azimuth_elevation(t1, t2);
        assert!(
            (az.to_degrees() - -30.285).abs() < 5e-4,
            "azimuth {}",
            az.to_degrees()
        );
        assert!(
            (el.to_degrees() - 5.295).abs() < 5e-4,
            "elevation {}",
            el.to_degrees()
        );
    }

    #[test]
    fn ideal_model_inverts_to_azimuth_elevation() {
        for p in [[2.0, 0.3, -0.4], [1.5, -0.9, 0.7], [3.0, 0.0, 0.0]] {
            let (t1, t2) = ideal_plane_angles(p).unwrap();
            let (az, el) = azimuth_elevation(t1, t2);
            assert!((az - p[1].atan2(p[0])).abs() < 1e-12);
            assert!((el - p[2].atan2(p[0])).abs() < 1e-12);
            for (plane, theta) in [(0, t1), (1, t2)] {
                let offset = offset_of_plane_angle(theta, 119_875.0, plane);
                assert_eq!(plane_of_offset(offset as u32, 119_875.0), plane);
                assert!((plane_angle(offset, 119_875.0, plane) - theta).abs() < 1e-12);
            }
        }
        assert_eq!(ideal_plane_angles([-1.0, 0.0, 0.0]), None);
    }
}
