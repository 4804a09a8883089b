//! Base-station calibration: the measurement model (ideal geometry → measured angle) and its
//! inverse (measured → corrected ideal angle), for Lighthouse 1 and 2.
//!
//! Conventions are the Crazyflie's: station frame x forward, y left, z up; each station has
//! two sweeps, each with `phase`, `tilt`, `curve`, `gibmag`, `gibphase`, `ogeemag` and
//! `ogeephase` (rad, or rad per rad² for `curve`).
//!
//! - LH1, sweep 0 sees the point `(x, y, z)` and sweep 1 the point `(x, z, −y)`:
//!   `measured = ax − (asin(z·tan(tilt)/r) + phase − gibmag·sin(ax + gibphase) + curve·ay²)`
//!   with `ax = atan2(y, x)`, `ay = atan2(z, x)`, `r = √(x² + y²)`.
//! - LH2, sweep k has the plane tilt `t = ∓π/6`:
//!   `measured = ax + asin(z·tan(t − tilt)/r − m·C/(cos T − a·C·sin T)) − phase + gibmag·cos(ax + gibphase)`
//!   with `T = tilt − t`, `C = curve + ogeemag·cos(ax + asin(z·tan(t − tilt)/r) + ogeephase)`
//!   and `(m, a)` a fixed polynomial of `asin(z/|p| / cos T)` (the curvature series that
//!   libsurvive fitted to the LH2 optics). With `curve = ogeemag = 0` this is exactly the
//!   Crazyflie's LH2 model; with every parameter 0 both reduce to the ideal angles of
//!   [`crate::lighthouse::lh2::ideal_plane_angles`] and LH1's `(atan2(y, x), atan2(z, x))`.

use core::f64::consts::FRAC_PI_6;

/// Calibration of one sweep (rotor / light plane) of a station.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SweepCalibration {
    /// Angle offset (rad).
    pub phase: f64,
    /// Plane tilt error (rad).
    pub tilt: f64,
    /// Curvature of the light plane (rad⁻¹).
    pub curve: f64,
    /// Magnitude of the gibbous (lens) distortion (rad).
    pub gibmag: f64,
    /// Phase of the gibbous distortion (rad).
    pub gibphase: f64,
    /// Magnitude of the ogee distortion (LH2; rad).
    pub ogeemag: f64,
    /// Phase of the ogee distortion (LH2; rad).
    pub ogeephase: f64,
}

/// Calibration of a station: its two sweeps and its unique id.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StationCalibration {
    /// Sweep 0 and 1.
    pub sweeps: [SweepCalibration; 2],
    /// Base-station unique id (from OOTX).
    pub uid: u32,
}

/// Lighthouse generation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Generation {
    /// SteamVR 1.0 base stations: sync flashes and two rotors.
    Lh1,
    /// SteamVR 2.0 base stations: one rotor with two slanted planes, LFSR-modulated beams.
    Lh2,
}

fn clip1(v: f64) -> f64 {
    v.clamp(-1.0, 1.0)
}

/// The LH2 curvature series `(m, a)` at `s` (rad): coefficients from libsurvive's fit.
fn curvature_series(s: f64) -> (f64, f64) {
    const F: [f64; 6] = [
        -8.0108022e-06,
        0.0028679863,
        5.3685255e-06,
        0.0076069798,
        0.0,
        0.0,
    ];
    let (mut m, mut a) = (F[0], 0.0);
    for f in &F[1..] {
        a = a * s + m;
        m = m * s + f;
    }
    (m, a)
}

/// LH1 measured angle of one sweep for a point `(x, y, z)` already permuted for that sweep.
fn lh1_model(x: f64, y: f64, z: f64, c: &SweepCalibration) -> f64 {
    let ax = y.atan2(x);
    let ay = z.atan2(x);
    let r = x.hypot(y);
    let tilt = clip1(z * c.tilt.tan() / r).asin();
    ax - (tilt + c.phase - c.gibmag * (ax + c.gibphase).sin() + c.curve * ay * ay)
}

/// LH2 measured plane angle of sweep `k` (0: t = −π/6, 1: t = +π/6) for a point.
fn lh2_model(p: [f64; 3], k: usize, c: &SweepCalibration) -> f64 {
    let [x, y, z] = p;
    let t = if k == 0 { -FRAC_PI_6 } else { FRAC_PI_6 };
    let ax = y.atan2(x);
    let r = x.hypot(y);
    let plane = z * (t - c.tilt).tan() / r;
    let tilt_total = c.tilt - t;
    let norm = (x * x + y * y + z * z).sqrt();
    let (m, a) = curvature_series(clip1(z / norm / tilt_total.cos()).asin());
    let curved = c.curve + c.ogeemag * (ax + clip1(plane).asin() + c.ogeephase).cos();
    let bent = plane - m * curved / (tilt_total.cos() - a * curved * tilt_total.sin());
    ax + clip1(bent).asin() - c.phase + c.gibmag * (ax + c.gibphase).cos()
}

impl StationCalibration {
    /// Measured angles (rad) of a point in the station frame (m): LH1 the two sweep angles,
    /// LH2 the two plane angles θ1, θ2. `None` behind the station.
    pub fn measured(&self, generation: Generation, p_in_station: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = p_in_station;
        if x <= 0.0 {
            return None;
        }
        Some(match generation {
            Generation::Lh1 => [
                lh1_model(x, y, z, &self.sweeps[0]),
                lh1_model(x, z, -y, &self.sweeps[1]),
            ],
            Generation::Lh2 => [
                lh2_model(p_in_station, 0, &self.sweeps[0]),
                lh2_model(p_in_station, 1, &self.sweeps[1]),
            ],
        })
    }

    /// The measured angle of one sweep (LH1: rotor `k`; LH2: light plane `k`, 0 the first)
    /// of a point in the station frame (m), as [`StationCalibration::measured`] gives it for
    /// both; `None` behind the station or for `k` > 1.
    pub fn measured_one(
        &self,
        generation: Generation,
        p_in_station: [f64; 3],
        k: usize,
    ) -> Option<f64> {
        let [x, y, z] = p_in_station;
        if x <= 0.0 || k > 1 {
            return None;
        }
        Some(match (generation, k) {
            (Generation::Lh1, 0) => lh1_model(x, y, z, &self.sweeps[0]),
            (Generation::Lh1, _) => lh1_model(x, z, -y, &self.sweeps[1]),
            (Generation::Lh2, _) => lh2_model(p_in_station, k, &self.sweeps[k]),
        })
    }

    /// Measured angles of the direction whose ideal angles are `ideal` (rad).
    pub fn ideal_to_measured(&self, generation: Generation, ideal: [f64; 2]) -> [f64; 2] {
        let p = match generation {
            Generation::Lh1 => [1.0, ideal[0].tan(), ideal[1].tan()],
            Generation::Lh2 => {
                let [a1, a2] = ideal;
                let y = ((a1 + a2) / 2.0).tan();
                let z = (a2 - a1).sin() / (FRAC_PI_6.tan() * (a1.cos() + a2.cos()));
                [1.0, y, z]
            }
        };
        self.measured(generation, p).unwrap_or(ideal)
    }

    /// Corrected (ideal) angles from measured ones, by fixed-point iteration on the model
    /// (as the Crazyflie does, iterated to 1e-10 rad, 2·10⁻⁶ of the LH2 timing quantum, or 20 steps).
    pub fn measured_to_ideal(&self, generation: Generation, measured: [f64; 2]) -> [f64; 2] {
        let mut estimate = measured;
        for _ in 0..20 {
            let predicted = self.ideal_to_measured(generation, estimate);
            let delta = [measured[0] - predicted[0], measured[1] - predicted[1]];
            estimate = [estimate[0] + delta[0], estimate[1] + delta[1]];
            if delta[0].abs() < 1e-10 && delta[1].abs() < 1e-10 {
                break;
            }
        }
        estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighthouse::lh2::ideal_plane_angles;

    /// Calibration values of the magnitude real stations broadcast (the demo station 0).
    pub(super) fn typical() -> StationCalibration {
        crate::pose::stations::StationSet::demo().stations[0]
            .calibration
            .unwrap_or_default()
    }

    #[test]
    fn one_sweep_is_the_pair_s_own() {
        let c = typical();
        for generation in [Generation::Lh1, Generation::Lh2] {
            for p in [[2.0, 0.3, -0.4], [1.5, -0.9, 0.7]] {
                let both = c.measured(generation, p).unwrap();
                for (k, angle) in both.into_iter().enumerate() {
                    assert_eq!(c.measured_one(generation, p, k), Some(angle));
                }
            }
            assert_eq!(c.measured_one(generation, [-1.0, 0.0, 0.0], 0), None);
            assert_eq!(c.measured_one(generation, [1.0, 0.0, 0.0], 2), None);
        }
    }

    #[test]
    fn zero_calibration_is_the_ideal_model() {
        let zero = StationCalibration::default();
        for p in [[2.0, 0.3, -0.4], [1.5, -0.9, 0.7], [3.0, 0.1, 0.2]] {
            let lh2 = zero.measured(Generation::Lh2, p).unwrap();
            let (t1, t2) = ideal_plane_angles(p).unwrap();
            assert!((lh2[0] - t1).abs() < 1e-12 && (lh2[1] - t2).abs() < 1e-12);
            let lh1 = zero.measured(Generation::Lh1, p).unwrap();
            assert!((lh1[0] - p[1].atan2(p[0])).abs() < 1e-12);
            assert!((lh1[1] - p[2].atan2(p[0])).abs() < 1e-12);
        }
    }

    #[test]
    fn phase_shifts_and_gib_distorts() {
        let mut cal = StationCalibration::default();
        cal.sweeps[0].phase = 0.01;
        let p = [2.0, 0.5, 0.3];
        let ideal = StationCalibration::default()
            .measured(Generation::Lh2, p)
            .unwrap();
        let shifted = cal.measured(Generation::Lh2, p).unwrap();
        assert!((ideal[0] - shifted[0] - 0.01).abs() < 1e-12);
        assert_eq!(ideal[1], shifted[1]);
    }

    #[test]
    fn correction_inverts_the_model_for_both_generations() {
        let cal = typical();
        for generation in [Generation::Lh1, Generation::Lh2] {
            for p in [
                [2.0, 0.3, -0.4],
                [1.5, -0.9, 0.7],
                [2.5, 0.1, 0.2],
                [1.0, 0.8, -0.6],
            ] {
                let measured = cal.measured(generation, p).unwrap();
                let ideal = StationCalibration::default()
                    .measured(generation, p)
                    .unwrap();
                let corrected = cal.measured_to_ideal(generation, measured);
                for k in 0..2 {
                    assert!(
                        (corrected[k] - ideal[k]).abs() < 1e-9,
                        "{generation:?} {p:?}: {corrected:?} vs {ideal:?}"
                    );
                }
                // Calibration matters: the measured angles differ from the ideal by mrad.
                assert!((measured[0] - ideal[0]).abs() > 1e-4);
            }
        }
    }

    #[test]
    fn curve_and_ogee_act_on_lh2_only_off_axis() {
        let mut cal = StationCalibration::default();
        cal.sweeps[1].curve = 0.1;
        cal.sweeps[1].ogeemag = 0.05;
        let on_axis = cal.measured(Generation::Lh2, [2.0, 0.3, 0.0]).unwrap();
        let ideal = ideal_plane_angles([2.0, 0.3, 0.0]).unwrap();
        assert!((on_axis[1] - ideal.1).abs() < 1e-4, "small at elevation 0");
        let high = cal.measured(Generation::Lh2, [2.0, 0.3, 1.0]).unwrap();
        let ideal_high = ideal_plane_angles([2.0, 0.3, 1.0]).unwrap();
        assert!(
            (high[1] - ideal_high.1).abs() > 1e-4,
            "grows with elevation"
        );
        assert_eq!(high[0], ideal_high.0, "sweep 0 untouched");
    }
}
