//! Tracking health, per station: what cfclient's station grid shows (sweeps per second,
//! sensors seen, how many sweeps solved, the residual). Fixed-size, so a driver can keep it
//! for days without growing.

use crate::lighthouse::clock::TIMESTAMP_HZ;
use crate::lighthouse::lh2::CHANNELS;
use crate::pose::tracker::TrackedSample;
use shm_types::PenStatus;

/// Samples counted by solve status (every status has its own counter).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StatusCounts {
    /// Pose and tip valid.
    pub ok: u64,
    /// Nothing seen.
    pub occluded: u64,
    /// Too few sensors or angles.
    pub too_few_sensors: u64,
    /// Fit did not converge or residual too high.
    pub diverged: u64,
    /// Ambiguous geometry.
    pub degenerate: u64,
    /// The byte source was gone.
    pub disconnected: u64,
}

impl StatusCounts {
    /// Counts one sample of `status`.
    pub fn add(&mut self, status: PenStatus) {
        let counter = match status {
            PenStatus::Ok => &mut self.ok,
            PenStatus::Occluded => &mut self.occluded,
            PenStatus::TooFewSensors => &mut self.too_few_sensors,
            PenStatus::Diverged => &mut self.diverged,
            PenStatus::Degenerate => &mut self.degenerate,
            PenStatus::Disconnected => &mut self.disconnected,
        };
        *counter += 1;
    }

    /// All samples counted.
    pub fn total(&self) -> u64 {
        self.ok
            + self.occluded
            + self.too_few_sensors
            + self.diverged
            + self.degenerate
            + self.disconnected
    }
}

/// Bit mask of the sensors whose flag is set, in sensor order.
pub fn sensor_mask(seen: impl IntoIterator<Item = bool>) -> u32 {
    seen.into_iter()
        .enumerate()
        .filter(|(_, seen)| *seen)
        .fold(0, |mask, (i, _)| mask | (1 << i))
}

/// Bins of the residual histogram: log-spaced from [`RMS_MIN_RAD`], 50 per decade.
const RMS_BINS: usize = 300;
/// Lower edge of the residual histogram (rad); smaller residuals fall in the first bin.
const RMS_MIN_RAD: f64 = 1e-7;
const RMS_BINS_PER_DECADE: f64 = 50.0;

/// What one station contributed.
#[derive(Debug, Clone, Copy)]
struct StationHealth {
    sweeps: u64,
    solved: u64,
    /// Sweeps whose angles updated the published pose (any status).
    used: u64,
    /// Sum over used sweeps of their squared RMS residual (rad²).
    residual_sq_sum: f64,
    /// Angles the motion filter's gate rejected.
    angles_rejected: u64,
    sensors_seen: u32,
    first_ticks: Option<u64>,
    last_ticks: u64,
    rms_histogram: [u32; RMS_BINS],
}

impl Default for StationHealth {
    fn default() -> Self {
        Self {
            sweeps: 0,
            solved: 0,
            used: 0,
            residual_sq_sum: 0.0,
            angles_rejected: 0,
            sensors_seen: 0,
            first_ticks: None,
            last_ticks: 0,
            rms_histogram: [0; RMS_BINS],
        }
    }
}

/// One station's figures, for a summary line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationSummary {
    /// Station id (LH2: channel − 1).
    pub station: u8,
    /// Sweeps (LH2 rotor turns) seen.
    pub sweeps: u64,
    /// Sweeps per second of deck time (0 with fewer than two sweeps).
    pub sweeps_per_s: f64,
    /// Bit per sensor that saw this station at least once.
    pub sensors_seen: u32,
    /// Fraction of this station's sweeps whose solve was `ok` (`None` without solves).
    pub solved_fraction: Option<f64>,
    /// Median RMS angle residual of those `ok` solves (rad), to 5 % (histogram bins).
    pub median_rms_rad: Option<f64>,
    /// Fraction of this station's sweeps whose angles updated the published pose (the
    /// motion filter: some angle passed its gate; `None` without solves).
    pub used_fraction: Option<f64>,
    /// RMS over those sweeps of their RMS residual (rad): the motion filter's innovations,
    /// how well it predicted this station's angles (`None` when none was used).
    pub residual_rms_rad: Option<f64>,
    /// Angles of this station the motion filter's gate rejected.
    pub angles_rejected: u64,
}

/// Per-station tracking health.
#[derive(Debug, Clone)]
pub struct TrackingHealth {
    stations: [StationHealth; CHANNELS],
    /// Stations whose sweeps were solved (`add_sample`), not only decoded (`add_sweep`).
    solves_counted: bool,
}

impl Default for TrackingHealth {
    fn default() -> Self {
        Self {
            stations: [StationHealth::default(); CHANNELS],
            solves_counted: false,
        }
    }
}

impl TrackingHealth {
    /// An empty record.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts a decoded sweep of `station` at `t_ticks` (unwrapped 24 MHz) that
    /// `sensor_mask`'s sensors saw.
    pub fn add_sweep(&mut self, station: u8, t_ticks: u64, sensor_mask: u32) {
        let Some(s) = self.stations.get_mut(station as usize) else {
            return;
        };
        s.sweeps += 1;
        s.sensors_seen |= sensor_mask;
        s.first_ticks.get_or_insert(t_ticks);
        s.last_ticks = s.last_ticks.max(t_ticks);
    }

    /// Counts a solved sample: the sweep that triggered it and, when `ok`, its residual.
    pub fn add_sample(&mut self, sample: &TrackedSample) {
        let observation = &sample.observation;
        let seen = sensor_mask(observation.sensors.iter().map(Option::is_some));
        self.add_sweep(observation.station, observation.t_ticks, seen);
        self.solves_counted = true;
        let Some(s) = self.stations.get_mut(observation.station as usize) else {
            return;
        };
        let published = &sample.published;
        if published.status == PenStatus::Ok {
            s.solved += 1;
            s.rms_histogram[rms_bin(published.rms_residual_rad)] += 1;
        }
        if published.sweeps_used > 0 && published.rms_residual_rad.is_finite() {
            s.used += 1;
            s.residual_sq_sum += published.rms_residual_rad * published.rms_residual_rad;
        }
        s.angles_rejected += u64::from(published.outliers);
    }

    /// The stations that were seen, in id order.
    pub fn summaries(&self) -> impl Iterator<Item = StationSummary> + '_ {
        self.stations
            .iter()
            .enumerate()
            .filter(|(_, s)| s.sweeps > 0)
            .map(|(i, s)| {
                let span_s = s.first_ticks.map_or(0.0, |first| {
                    (s.last_ticks - first) as f64 / TIMESTAMP_HZ as f64
                });
                StationSummary {
                    station: i as u8,
                    sweeps: s.sweeps,
                    sweeps_per_s: if s.sweeps > 1 && span_s > 0.0 {
                        (s.sweeps - 1) as f64 / span_s
                    } else {
                        0.0
                    },
                    sensors_seen: s.sensors_seen,
                    solved_fraction: self
                        .solves_counted
                        .then(|| s.solved as f64 / s.sweeps as f64),
                    median_rms_rad: median_of_histogram(&s.rms_histogram),
                    used_fraction: self.solves_counted.then(|| s.used as f64 / s.sweeps as f64),
                    residual_rms_rad: (s.used > 0)
                        .then(|| (s.residual_sq_sum / s.used as f64).sqrt()),
                    angles_rejected: s.angles_rejected,
                }
            })
    }
}

fn rms_bin(rms_rad: f64) -> usize {
    // NaN and anything below the first edge land in the first bin.
    if rms_rad.is_nan() || rms_rad <= RMS_MIN_RAD {
        return 0;
    }
    let bin = ((rms_rad / RMS_MIN_RAD).log10() * RMS_BINS_PER_DECADE) as usize;
    bin.min(RMS_BINS - 1)
}

/// The centre (geometric) of the bin holding the median count.
fn median_of_histogram(histogram: &[u32; RMS_BINS]) -> Option<f64> {
    let total: u64 = histogram.iter().map(|&c| u64::from(c)).sum();
    if total == 0 {
        return None;
    }
    let mut below = 0u64;
    for (bin, &count) in histogram.iter().enumerate() {
        below += u64::from(count);
        if 2 * below >= total {
            return Some(RMS_MIN_RAD * 10f64.powf((bin as f64 + 0.5) / RMS_BINS_PER_DECADE));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_has_its_own_count() {
        let mut counts = StatusCounts::default();
        let statuses = [
            (PenStatus::Ok, 1),
            (PenStatus::Occluded, 2),
            (PenStatus::TooFewSensors, 3),
            (PenStatus::Diverged, 4),
            (PenStatus::Degenerate, 5),
            (PenStatus::Disconnected, 6),
        ];
        for (status, n) in statuses {
            for _ in 0..n {
                counts.add(status);
            }
        }
        assert_eq!(
            counts,
            StatusCounts {
                ok: 1,
                occluded: 2,
                too_few_sensors: 3,
                diverged: 4,
                degenerate: 5,
                disconnected: 6,
            }
        );
        assert_eq!(counts.total(), 21);
    }

    #[test]
    fn median_residual_is_within_a_bin() {
        let mut histogram = [0u32; RMS_BINS];
        for rms in [1e-5, 2e-5, 3e-5, 4e-5, 5e-5] {
            histogram[rms_bin(rms)] += 1;
        }
        let median = median_of_histogram(&histogram).unwrap();
        assert!((median / 3e-5 - 1.0).abs() < 0.05, "{median}");
        assert_eq!(rms_bin(0.0), 0);
        assert_eq!(rms_bin(f64::NAN), 0);
        assert_eq!(rms_bin(10.0), RMS_BINS - 1);
    }

    #[test]
    fn sweep_rate_and_sensors_per_station() {
        let mut health = TrackingHealth::new();
        // Station 1: 51 sweeps 20 ms apart (480 000 ticks), sensors 0 and 2.
        for k in 0..51u64 {
            health.add_sweep(1, 1_000 + k * 480_000, 0b101);
        }
        let summary: Vec<_> = health.summaries().collect();
        assert_eq!(summary.len(), 1);
        assert_eq!(summary[0].station, 1);
        assert_eq!(summary[0].sweeps, 51);
        assert!((summary[0].sweeps_per_s - 50.0).abs() < 1e-9);
        assert_eq!(summary[0].sensors_seen, 0b101);
        assert_eq!(summary[0].solved_fraction, None);
        assert_eq!(summary[0].used_fraction, None);
        assert_eq!(summary[0].residual_rms_rad, None);
    }
}
