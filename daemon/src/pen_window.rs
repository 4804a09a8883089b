//! The tracking health of one window of pen samples, per base station: the view's and the
//! bridge's `health` share it. Each sample counts for the station whose sweep produced it
//! (`PenSample::sweep_station`), so each station's rate and residual are its own. Fixed
//! size; time is passed in.

use serde_json::{json, Value};
use shm_types::PenSample;

/// Stations reported (LH2 channels 1–16).
pub(crate) const STATIONS: usize = 16;

#[derive(Debug, Default, Clone, Copy)]
struct StationWindow {
    /// Sweeps of this station.
    sweeps: u32,
    /// Of those, the ones whose angles updated the pose.
    used: u32,
    /// Sensors that contributed, summed over the used sweeps.
    sensors: u32,
    /// Squared RMS residual (the motion filter's innovations), summed over the used sweeps.
    residual_sq_sum_rad2: f64,
    /// Angles used and rejected as outliers.
    angles_used: u32,
    angles_rejected: u32,
}

/// Per-station figures of the samples of one window.
#[derive(Debug, Clone)]
pub(crate) struct StationWindows {
    stations: [StationWindow; STATIONS],
}

impl Default for StationWindows {
    fn default() -> Self {
        Self {
            stations: [StationWindow::default(); STATIONS],
        }
    }
}

impl StationWindows {
    /// Counts one pen sample for its sweep's station (a disconnection has none).
    pub(crate) fn add(&mut self, sample: &PenSample) {
        let Some(s) = self.stations.get_mut(sample.sweep_station as usize) else {
            return;
        };
        if sample.pen_status() == Some(shm_types::PenStatus::Disconnected) {
            return;
        }
        s.sweeps += 1;
        s.angles_used += sample.sweeps_used;
        s.angles_rejected += sample.angles_rejected;
        if sample.sweeps_used > 0 {
            s.used += 1;
            s.sensors += sample.sensor_mask.count_ones();
            s.residual_sq_sum_rad2 += sample.rms_residual_rad * sample.rms_residual_rad;
        }
    }

    /// The stations seen in a window of `seconds`: sweeps per second, the share of sweeps
    /// used, sensors per used sweep, the RMS of the residuals (rad; the motion filter's
    /// innovations), angles used and rejected.
    pub(crate) fn report(&self, seconds: f64) -> Vec<Value> {
        let seconds = seconds.max(1e-3);
        self.stations
            .iter()
            .enumerate()
            .filter(|(_, s)| s.sweeps > 0)
            .map(|(k, s)| {
                let used = f64::from(s.used.max(1));
                json!({
                    "station": k,
                    "sweeps_per_s": f64::from(s.sweeps) / seconds,
                    "used_share": f64::from(s.used) / f64::from(s.sweeps),
                    "sensors_seen": f64::from(s.sensors) / used,
                    "rms_residual_rad": (s.residual_sq_sum_rad2 / used).sqrt(),
                    "angles_used": s.angles_used,
                    "angles_rejected": s.angles_rejected,
                })
            })
            .collect()
    }

    /// Starts a new window.
    pub(crate) fn clear(&mut self) {
        self.stations = [StationWindow::default(); STATIONS];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::PenStatus;

    fn sample(station: u32, used: u32, rejected: u32, rms: f64) -> PenSample {
        PenSample {
            status: if used > 0 {
                PenStatus::Ok
            } else {
                PenStatus::Diverged
            } as u32,
            sweep_station: station,
            station_mask: if used > 0 { 1 << station } else { 0 },
            sensor_mask: if used > 0 { 0b1111 } else { 0 },
            sweeps_used: used,
            angles_rejected: rejected,
            rms_residual_rad: rms,
            ..PenSample::default()
        }
    }

    #[test]
    fn each_station_reports_its_own_sweeps_share_and_innovations() {
        let mut w = StationWindows::default();
        // One second: station 0 50 sweeps all used; station 1 40 sweeps, 10 all rejected.
        for _ in 0..50 {
            w.add(&sample(0, 8, 0, 1e-4));
        }
        for i in 0..40 {
            if i % 4 == 0 {
                w.add(&sample(1, 0, 8, 0.0));
            } else {
                w.add(&sample(1, 7, 1, 3e-4));
            }
        }
        let r = w.report(1.0);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0]["sweeps_per_s"], 50.0);
        assert_eq!(r[0]["used_share"], 1.0);
        assert!((r[0]["rms_residual_rad"].as_f64().unwrap() - 1e-4).abs() < 1e-15);
        assert_eq!(r[1]["sweeps_per_s"], 40.0);
        assert_eq!(r[1]["used_share"], 0.75);
        assert_eq!(r[1]["sensors_seen"], 4.0);
        assert!((r[1]["rms_residual_rad"].as_f64().unwrap() - 3e-4).abs() < 1e-15);
        assert_eq!(r[1]["angles_used"], 30 * 7);
        assert_eq!(r[1]["angles_rejected"], 10 * 8 + 30);
        w.clear();
        assert!(w.report(1.0).is_empty());
    }
}
