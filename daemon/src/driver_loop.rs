//! The tracking loop of `pinpoint track` and of the driver process: the pen's byte stream
//! tracked sweep by sweep (the motion filter's pose, or the per-sweep solve), printed (one
//! JSON object per line with `json`) and/or published as `PenSample`. One thread reads the
//! serial port (or a file), decodes, solves and publishes one `PenSample` per completed
//! sweep, with no hand-off between threads; it never waits for a consumer.

use crate::ipc::{self, Outbox};
use crate::pen_input::{pen_sample, PenEvent, PenInputArgs, PenStream};
use crate::tracking_report::{counters_json, filter_json, station_json, status_json};
use anyhow::{Context, Result};
use base::frames::pose_to_parts;
use drivers::monotonic_ns;
use drivers::PenProfile;
use drivers::StationSet;
use drivers::{PenTracker, TrackedSample};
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
    /// How poses are solved.
    pub solver: drivers::SolverConfig,
    /// The motion filter's settings, when its poses are the ones published (else the
    /// per-sweep solves are).
    pub filter: Option<drivers::FilterConfig>,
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
    let mut tracker = PenTracker::with_filter(profile, stations, options.solver, options.filter);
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
                    let s = &tracked.published;
                    statuses.add(s.status);
                    health.add_sample(tracked);
                    let ok = s.status == PenStatus::Ok;
                    let mut result = Ok(());
                    if let Some(outbox) = &outbox {
                        let mut sample = pen_sample(seq, tracked);
                        sample.t_publish_ns = monotonic_ns();
                        if let Err(e) = outbox.send(&sample) {
                            tracing::warn!("publish failed: {e:#}");
                        }
                    }
                    seq += 1;
                    if print && (ok || options.all) {
                        result = print_sample(&mut out, options.json, tracked);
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
    let filter = tracker.filter_counters().map(|c| filter_json(&c));
    if options.json {
        let mut totals =
            json!({"samples": seq, "status": status_json(&statuses), "counters": counters});
        if let Some(filter) = &filter {
            totals["filter"] = filter.clone();
        }
        print_summary(&mut out, &health, totals).context("cannot write to stdout")?;
    }
    let _ = out.flush();
    let stations: Vec<String> = health
        .summaries()
        .map(|s| {
            format!(
                "station {}: {:.1} sweeps/s, {} sensors, {:.0} % ok, {:.0} % used, rms {}",
                s.station,
                s.sweeps_per_s,
                s.sensors_seen.count_ones(),
                100.0 * s.solved_fraction.unwrap_or(0.0),
                100.0 * s.used_fraction.unwrap_or(0.0),
                s.residual_rms_rad
                    .map_or("-".to_string(), |r| format!("{:.1} µrad", r * 1e6))
            )
        })
        .collect();
    tracing::info!(
        "{seq} samples: {} ok, {} occluded, {} too few sensors, {} diverged, {} degenerate; {}; counters {counters}{}",
        statuses.ok,
        statuses.occluded,
        statuses.too_few_sensors,
        statuses.diverged,
        statuses.degenerate,
        stations.join("; "),
        filter.map_or(String::new(), |f| format!("; filter {f}")),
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

/// One sample: with `json` an object (pose and σ when `ok`; with the motion filter the
/// angles it used and rejected, else the per-sweep solve's angle pairs), else a text line.
fn print_sample(out: &mut impl Write, json: bool, tracked: &TrackedSample) -> Result<()> {
    let s = &tracked.published;
    let t_s = s.t_ticks as f64 / 24e6;
    let ok = s.status == PenStatus::Ok;
    let tip = triple(&s.tip_in_tracker);
    if json {
        let mut line = json!({
            "t_s": t_s,
            "status": s.status.name(),
            "sweep_station": tracked.observation.station,
            "sensors_seen": tracked.observation.sensors.iter().flatten().count(),
            "sensors": s.sensor_mask.count_ones(),
            "stations": s.station_mask.count_ones(),
        });
        if tracked.filtered {
            line["angles"] = json!(s.sweeps_used);
            line["rejected"] = json!(s.outliers);
            line["moving"] = json!(tracked.moving_probability);
        } else {
            line["angle_pairs"] = json!(s.sweeps_used);
        }
        if ok {
            let (position, quaternion) = pose_to_parts(&s.tracker_from_pen);
            line["position"] = json!(position);
            line["quaternion"] = json!(quaternion);
            line["tip"] = json!(tip);
            line["rms_rad"] = json!(s.rms_residual_rad);
            line["position_sigma_m"] = json!(s.position_sigma_m);
            line["orientation_sigma_rad"] = json!(s.orientation_sigma_rad);
            line["tip_sigma_m"] = json!(s.tip_sigma_m);
        }
        writeln!(out, "{line}")?;
    } else if ok {
        writeln!(
            out,
            "t {t_s:10.6} s  tip ({:+8.2}, {:+8.2}, {:+8.2}) mm ± {:5.2} mm  rms {:6.1} µrad  {} sensors, {} stations",
            tip[0] * 1e3,
            tip[1] * 1e3,
            tip[2] * 1e3,
            s.tip_sigma_m * 1e3,
            s.rms_residual_rad * 1e6,
            s.sensor_mask.count_ones(),
            s.station_mask.count_ones()
        )?;
    } else {
        writeln!(out, "t {t_s:10.6} s  {}", s.status.name())?;
    }
    Ok(())
}
