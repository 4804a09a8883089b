//! Tracking health over the last second, from the pen samples and previews the view reads:
//! per base station its sweeps, the share of them used, the sensors seen and the RMS
//! innovation ([`crate::pen_window`]); the pen's status; the latency from light to
//! preview. Time is passed in.

use crate::pen_window::StationWindows;
use serde_json::{json, Value};
use shm_types::{GraspPreview, PenSample, PenStatus};
/// Latencies kept per window; a faster pen's extra previews are not timed (1 s at 4 kHz).
const LATENCY_CAPACITY: usize = 4096;
/// Without a pen sample for this long, the pen is reported `no_samples` (ns).
const SILENT_NS: u64 = 1_000_000_000;

/// The health of one window, accumulated sample by sample; allocation only at creation.
#[derive(Debug)]
pub(crate) struct Health {
    window_start_ns: u64,
    stations: StationWindows,
    samples: u32,
    statuses: [u32; 6],
    last_status: Option<PenStatus>,
    last_sample_ns: Option<u64>,
    latencies_us: Vec<f32>,
    previews: u32,
    pen_samples_too_old: u64,
}

impl Health {
    /// An empty window starting at `t_now_ns`.
    pub(crate) fn new(t_now_ns: u64) -> Self {
        Self {
            window_start_ns: t_now_ns,
            stations: StationWindows::default(),
            samples: 0,
            statuses: [0; 6],
            last_status: None,
            last_sample_ns: None,
            latencies_us: Vec::with_capacity(LATENCY_CAPACITY),
            previews: 0,
            pen_samples_too_old: 0,
        }
    }

    /// Adds a pen sample received at `t_now_ns`.
    pub(crate) fn add_pen(&mut self, sample: &PenSample, t_now_ns: u64) {
        self.samples += 1;
        let status = sample.pen_status();
        if let Some(status) = status {
            self.statuses[status as usize] += 1;
        }
        self.last_status = status;
        self.last_sample_ns = Some(t_now_ns);
        self.stations.add(sample);
    }

    /// Adds a preview: its latency from light to the selector's publish.
    pub(crate) fn add_preview(&mut self, preview: &GraspPreview) {
        self.previews += 1;
        self.pen_samples_too_old = preview.pen_samples_too_old;
        if self.latencies_us.len() < self.latencies_us.capacity() {
            let ns = preview.t_publish_ns.saturating_sub(preview.t_sample_ns);
            self.latencies_us.push(ns as f32 / 1e3);
        }
    }

    /// Whether the window that started at its start has lasted a second at `t_now_ns`.
    pub(crate) fn window_done(&self, t_now_ns: u64) -> bool {
        t_now_ns.saturating_sub(self.window_start_ns) >= 1_000_000_000
    }

    /// The window's report as the `health` event, and a new window from `t_now_ns`.
    pub(crate) fn report(&mut self, t_now_ns: u64) -> Value {
        let seconds = (t_now_ns.saturating_sub(self.window_start_ns) as f64 / 1e9).max(1e-3);
        let stations = self.stations.report(seconds);
        let silent = self
            .last_sample_ns
            .is_none_or(|t| t_now_ns.saturating_sub(t) > SILENT_NS);
        let pen = if silent {
            "no_samples"
        } else {
            self.last_status.map_or("unknown", PenStatus::name)
        };
        self.latencies_us.sort_by(f32::total_cmp);
        let rank = |p: f64| -> Value {
            let n = self.latencies_us.len();
            if n == 0 {
                return Value::Null;
            }
            let i = ((p / 100.0 * n as f64).ceil() as usize).clamp(1, n) - 1;
            json!(self.latencies_us[i])
        };
        let statuses: serde_json::Map<String, Value> = (0..self.statuses.len() as u32)
            .filter_map(PenStatus::from_u32)
            .map(|s| (s.name().to_string(), json!(self.statuses[s as usize])))
            .collect();
        let report = json!({
            "type": "health",
            "window_s": seconds,
            "pen": pen,
            "pen_samples_per_s": f64::from(self.samples) / seconds,
            "previews_per_s": f64::from(self.previews) / seconds,
            "pen_statuses": statuses,
            "stations": stations,
            "latency_us": {"p50": rank(50.0), "p99": rank(99.0)},
            "pen_samples_too_old": self.pen_samples_too_old,
        });
        // The pen's last status and the drop count carry over to the next window.
        self.window_start_ns = t_now_ns;
        self.stations.clear();
        self.samples = 0;
        self.statuses = [0; 6];
        self.latencies_us.clear();
        self.previews = 0;
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(status: PenStatus, station: u32, sensors: u32, rms: f64) -> PenSample {
        PenSample {
            status: status as u32,
            sweep_station: station,
            station_mask: 1 << station,
            sensor_mask: sensors,
            sweeps_used: 2 * sensors.count_ones(),
            rms_residual_rad: rms,
            ..PenSample::default()
        }
    }

    #[test]
    fn a_window_reports_rates_sensors_and_residuals_per_station() {
        let mut health = Health::new(0);
        // 2 s: station 0's sweeps see 2 sensors, station 1's 4, taking turns.
        for i in 0..240u64 {
            let t = i * 2_000_000_000 / 240;
            let (station, sensors, rms) = if i % 2 == 0 {
                (0, 0b11, 1e-4)
            } else {
                (1, 0b1111, 2e-4)
            };
            health.add_pen(&sample(PenStatus::Ok, station, sensors, rms), t);
        }
        health.add_pen(&sample(PenStatus::Occluded, 0, 0, 0.0), 1_999_000_000);
        assert!(!health.window_done(999_999_999) && health.window_done(2_000_000_000));
        let r = health.report(2_000_000_000);
        assert_eq!(r["pen"], "occluded");
        assert!((r["pen_samples_per_s"].as_f64().unwrap() - 120.5).abs() < 1e-9);
        assert_eq!(r["pen_statuses"]["ok"], 240);
        assert_eq!(r["pen_statuses"]["occluded"], 1);
        let stations = r["stations"].as_array().unwrap();
        assert_eq!(stations.len(), 2);
        assert_eq!(stations[0]["sweeps_per_s"], 60.5);
        assert_eq!(stations[1]["sweeps_per_s"], 60.0);
        assert_eq!(stations[0]["used_share"], 120.0 / 121.0);
        assert_eq!(stations[0]["sensors_seen"], 2.0);
        assert_eq!(stations[1]["sensors_seen"], 4.0);
        assert!((stations[0]["rms_residual_rad"].as_f64().unwrap() - 1e-4).abs() < 1e-12);
        assert!((stations[1]["rms_residual_rad"].as_f64().unwrap() - 2e-4).abs() < 1e-12);
        // The next window starts empty; without samples for a second the pen is silent.
        let r = health.report(3_500_000_000);
        assert_eq!(r["stations"].as_array().unwrap().len(), 0);
        assert_eq!(r["pen"], "no_samples");
    }

    #[test]
    fn latency_is_light_to_preview_publish() {
        let mut health = Health::new(0);
        for us in 1..=100u64 {
            health.add_preview(&GraspPreview {
                t_sample_ns: 1_000,
                t_publish_ns: 1_000 + us * 1_000,
                ..GraspPreview::default()
            });
        }
        let r = health.report(1_000_000_000);
        assert_eq!(r["latency_us"]["p50"], 50.0);
        assert_eq!(r["latency_us"]["p99"], 99.0);
        assert_eq!(r["previews_per_s"], 100.0);
        assert_eq!(
            health.report(2_000_000_000)["latency_us"]["p50"],
            Value::Null
        );
    }
}
