//! The tracking loop of `pinpoint track` and of the driver process: the pen's byte stream
//! solved sample by sample, each pose optionally smoothed, printed (one JSON object per line
//! with `json`) and/or published as `PenSample`. One thread reads the serial port (or a
//! file), decodes, solves and publishes one `PenSample` per completed sweep, with no
//! hand-off between threads; it never waits for a consumer.

use crate::ipc::{self, Outbox};
use crate::pen_input::{pen_sample, PenEvent, PenInputArgs, PenStream};
use crate::tracking_report::{counters_json, station_json, status_json};
use anyhow::{Context, Result};
use base::frames::{pose_to_parts, Pose};
use drivers::monotonic_ns;
use drivers::PenProfile;
use drivers::StationSet;
use drivers::{PenTracker, TrackedSample};
use drivers::{PoseSmoother, SmootherConfig};
use drivers::{StatusCounts, TrackingHealth};
use pinpoint_ipc::ServiceNames;
use serde_json::json;
use shm_types::{PenSample, PenStatus};
use std::io::Write;
use std::ops::ControlFlow;

/// How often the driver's janitor sweeps dead peers' resources.
const JANITOR_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

/// How often (ns) the driver asks iceoryx2 whether termination was requested.
const STOP_CHECK_NS: u64 = 20_000_000;

/// What the tracking loop does with each sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TrackOptions {
    /// Print one JSON object per sample and a closing summary (else a text line).
    pub json: bool,
    /// Also print samples that did not solve.
    pub all: bool,
    /// Publish every sample as `PenSample` on `<prefix>/pen` (the driver process).
    pub publish: bool,
    /// Smooth poses with a constant-velocity Kalman filter.
    pub smooth: bool,
    /// How poses are solved.
    pub solver: drivers::SolverConfig,
}

/// Tracks the pen of `profile` with `stations` from `input` until the input ends or
/// SIGINT/SIGTERM (or, publishing, the iceoryx2 termination request).
pub(crate) fn track(
    prefix: &str,
    input: &PenInputArgs,
    profile: PenProfile,
    stations: &StationSet,
    options: TrackOptions,
) -> Result<()> {
    let tip_in_pen = profile.tip_in_pen;
    let mut tracker = PenTracker::new(profile, stations, options.solver);
    let mut smoother = options
        .smooth
        .then(|| PoseSmoother::new(SmootherConfig::default()));
    let names = ServiceNames::new(prefix);
    let node = if options.publish {
        Some(ipc::node("pinpoint-driver")?)
    } else {
        crate::interrupt::install();
        None
    };
    let outbox = match &node {
        Some(node) => Some(Outbox::<PenSample>::open(node, &names.pen)?),
        None => None,
    };
    // Dead peers' resources are swept on a thread of its own, never on this one.
    let _janitor = match &node {
        Some(_) => Some(ipc::Janitor::spawn("pinpoint-driver", JANITOR_INTERVAL)?),
        None => None,
    };
    let mut stream = PenStream::open(input)?;
    let mut out = std::io::BufWriter::new(std::io::stdout());
    let mut statuses = StatusCounts::default();
    let mut health = TrackingHealth::new();
    let (mut seq, mut last_stop_check) = (0u64, monotonic_ns());
    let mut failure: Option<anyhow::Error> = None;
    let print = options.json || !options.publish;
    stream.run(
        &mut tracker,
        || {
            let Some(node) = &node else {
                return crate::interrupt::requested();
            };
            // iceoryx2's check costs a zero-length wait (about 30 µs here): once per
            // STOP_CHECK_NS, not once per read.
            let now = monotonic_ns();
            if now.saturating_sub(last_stop_check) < STOP_CHECK_NS {
                return false;
            }
            last_stop_check = now;
            ipc::termination_requested(node)
        },
        |event| {
            let result = match event {
                PenEvent::Sample(tracked) => {
                    let s = &tracked.solution;
                    statuses.add(s.status);
                    health.add_sample(tracked);
                    let t_s = s.t_ticks as f64 / 24e6;
                    let ok = s.status == PenStatus::Ok;
                    let pose = match smoother.as_mut() {
                        Some(f) if ok => f.update(
                            t_s,
                            &s.tracker_from_pen,
                            s.position_sigma_m,
                            s.orientation_sigma_rad,
                        ),
                        _ => s.tracker_from_pen,
                    };
                    let tip = triple(&(pose * tip_in_pen));
                    let mut result = Ok(());
                    if let Some(outbox) = &outbox {
                        let mut sample = pen_sample(seq, tracked, &pose, tip);
                        sample.t_publish_ns = monotonic_ns();
                        if let Err(e) = outbox.send(&sample) {
                            tracing::warn!("publish failed: {e:#}");
                        }
                    }
                    seq += 1;
                    if print && (ok || options.all) {
                        result = print_sample(
                            &mut out,
                            options.json,
                            tracked,
                            &pose,
                            tip,
                            smoother.is_some(),
                        );
                    }
                    result
                }
                PenEvent::Disconnected => {
                    if let Some(outbox) = &outbox {
                        let now = monotonic_ns();
                        let sample = PenSample {
                            status: PenStatus::Disconnected as u32,
                            seq,
                            t_sample_ns: now,
                            t_receive_ns: now,
                            t_publish_ns: now,
                            ..PenSample::default()
                        };
                        seq += 1;
                        if let Err(e) = outbox.send(&sample) {
                            tracing::warn!("publish failed: {e:#}");
                        }
                    }
                    tracing::warn!("pen source disconnected; reconnecting");
                    Ok(())
                }
                PenEvent::Connected => {
                    tracing::debug!("pen source connected");
                    Ok(())
                }
            };
            match result {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    failure = Some(e);
                    ControlFlow::Break(())
                }
            }
        },
    )?;
    if let Some(e) = failure {
        // A closed pipe (`| head`) is a normal way to stop reading.
        if e.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
        {
            return Ok(());
        }
        return Err(e.context("cannot write to stdout"));
    }
    let counters = counters_json(&tracker.counters());
    if options.json {
        let totals =
            json!({"samples": seq, "status": status_json(&statuses), "counters": counters});
        print_summary(&mut out, &health, totals).context("cannot write to stdout")?;
    }
    let _ = out.flush();
    let stations: Vec<String> = health
        .summaries()
        .map(|s| {
            format!(
                "station {}: {:.1} sweeps/s, {} sensors, {:.0} % solved, median rms {}",
                s.station,
                s.sweeps_per_s,
                s.sensors_seen.count_ones(),
                100.0 * s.solved_fraction.unwrap_or(0.0),
                s.median_rms_rad
                    .map_or("-".to_string(), |r| format!("{:.1} µrad", r * 1e6))
            )
        })
        .collect();
    tracing::info!(
        "{seq} samples: {} ok, {} occluded, {} too few sensors, {} diverged, {} degenerate; {}; counters {counters}",
        statuses.ok,
        statuses.occluded,
        statuses.too_few_sensors,
        statuses.diverged,
        statuses.degenerate,
        stations.join("; "),
    );
    Ok(())
}

fn triple(p: &nalgebra::Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The closing summary of `--json`: one line per station, then the totals.
fn print_summary(
    out: &mut impl Write,
    health: &TrackingHealth,
    totals: serde_json::Value,
) -> std::io::Result<()> {
    for station in health.summaries() {
        writeln!(
            out,
            "{}",
            json!({ "station_summary": station_json(&station) })
        )?;
    }
    writeln!(out, "{}", json!({ "summary": totals }))
}

fn print_sample(
    out: &mut impl Write,
    json: bool,
    tracked: &TrackedSample,
    pose: &Pose,
    tip: [f64; 3],
    smoothed: bool,
) -> Result<()> {
    let s = &tracked.solution;
    let t_s = s.t_ticks as f64 / 24e6;
    let ok = s.status == PenStatus::Ok;
    let (position, quaternion) = pose_to_parts(pose);
    if json {
        let mut line = if ok {
            json!({
                "t_s": t_s,
                "position": position,
                "quaternion": quaternion,
                "tip": tip,
                "sensors": s.sensor_mask.count_ones(),
                "stations": s.station_mask.count_ones(),
                "rms_rad": s.rms_residual_rad,
                "angle_pairs": s.sweeps_used,
                "status": s.status.name(),
                "position_sigma_m": s.position_sigma_m,
                "orientation_sigma_rad": s.orientation_sigma_rad,
                "tip_sigma_m": s.tip_sigma_m,
            })
        } else {
            json!({
                "t_s": t_s,
                "sensors": s.sensor_mask.count_ones(),
                "stations": s.station_mask.count_ones(),
                "angle_pairs": s.sweeps_used,
                "status": s.status.name(),
            })
        };
        if smoothed && ok {
            let (raw_position, raw_quaternion) = pose_to_parts(&s.tracker_from_pen);
            line["raw"] = json!({
                "position": raw_position,
                "quaternion": raw_quaternion,
                "tip": triple(&s.tip_in_tracker),
            });
        }
        writeln!(out, "{line}")?;
    } else if ok {
        writeln!(
            out,
            "t {t_s:10.6} s  tip ({:+8.2}, {:+8.2}, {:+8.2}) mm  rms {:6.1} µrad  {} sensors, {} stations",
            tip[0] * 1e3,
            tip[1] * 1e3,
            tip[2] * 1e3,
            s.rms_residual_rad * 1e6,
            s.sensor_mask.count_ones(),
            s.station_mask.count_ones()
        )?;
    } else {
        writeln!(out, "t {t_s:10.6} s  {}", s.status.name())?;
    }
    Ok(())
}
