//! The listing of `pinpoint decode`, the hardware bring-up tool: the decoded deck frames
//! and, per station, sensor and sweep, the measured and calibration-corrected angles, then
//! the counters.

use crate::tracking_report::{counters_json, station_json};
use anyhow::{Context, Result};
use drivers::calibrations_differ;
use drivers::StationSet;
use drivers::{read_source, ByteSource, SourceEnd, SourceEvent};
use drivers::{sensor_mask, TrackingHealth};
use drivers::{DecodedEvent, DecoderCounters, LighthouseDecoder};
use drivers::{Generation, StationCalibration};
use drivers::{CHANNELS, MAX_SENSORS};
use serde_json::json;
use std::io::Write;
use std::ops::ControlFlow;

/// Decoding state beyond the stream decoder: calibrations and the latest LH1 angles.
struct Printer {
    json: bool,
    file: [Option<StationCalibration>; CHANNELS],
    broadcast: [Option<StationCalibration>; CHANNELS],
    /// LH1: latest measured angle per station, axis, sensor.
    lh1_latest: [[[Option<f64>; MAX_SENSORS]; 2]; 2],
    /// Sweeps, rate and sensors per station, for the closing `stations` list.
    health: TrackingHealth,
    out: std::io::BufWriter<std::io::Stdout>,
}

impl Printer {
    fn calibration(&self, station: u8) -> Option<StationCalibration> {
        let i = station as usize;
        self.file
            .get(i)
            .copied()
            .flatten()
            .or(self.broadcast.get(i).copied().flatten())
    }

    /// One angle: `t_ticks` the sweep's newest frame, `light_ticks` this hit's own light
    /// time (LH2; fractional ticks), both unwrapped 24 MHz.
    #[allow(clippy::too_many_arguments)]
    fn sweep_line(
        &mut self,
        t_ticks: u64,
        light_ticks: Option<f64>,
        station: u8,
        sensor: usize,
        sweep: usize,
        angle: f64,
        corrected: Option<f64>,
    ) -> std::io::Result<()> {
        let t_s = t_ticks as f64 / 24e6;
        if self.json {
            let mut line = json!({"t_s": t_s, "station": station, "sensor": sensor, "sweep": sweep, "angle": angle, "corrected": corrected});
            if let Some(light) = light_ticks {
                line["t_light_s"] = json!(light / 24e6);
            }
            writeln!(self.out, "{line}")
        } else {
            let corrected = corrected.map_or("-".to_string(), |c| format!("{c:+.6}"));
            writeln!(self.out, "  t {t_s:10.6} s  station {station:2}  sensor {sensor}  sweep {sweep}: angle {angle:+.6} rad  corrected {corrected} rad")
        }
    }

    fn event(&mut self, event: DecodedEvent) -> std::io::Result<()> {
        match event {
            DecodedEvent::Frame(f, t_ticks) => {
                if !self.json {
                    let kind = f.channel().map_or("LH1".to_string(), |c| {
                        format!("ch {c:2} slow {}", f.slow_bit())
                    });
                    writeln!(
                        self.out,
                        "frame sensor {} {kind} width {:#06x} offset {:6} beam {:#07x} ts {:#08x} (t {:.6} s)",
                        f.sensor,
                        f.width,
                        f.offset,
                        f.beam_word,
                        f.timestamp,
                        t_ticks as f64 / 24e6
                    )?;
                }
            }
            DecodedEvent::TimeReset => {}
            DecodedEvent::Lh2(turn) => {
                let station = turn.channel - 1;
                let seen = sensor_mask(turn.sensors.iter().map(|a| a.has[0] || a.has[1]));
                self.health.add_sweep(station, turn.t_last_ticks, seen);
                let calibration = self.calibration(station);
                for (sensor, a) in turn.sensors.iter().enumerate() {
                    let corrected = (a.is_complete()).then(|| {
                        calibration
                            .map_or(a.theta, |c| c.measured_to_ideal(Generation::Lh2, a.theta))
                    });
                    for sweep in 0..2 {
                        if a.has[sweep] {
                            self.sweep_line(
                                turn.t_last_ticks,
                                Some(a.t_ticks[sweep]),
                                station,
                                sensor,
                                sweep,
                                a.theta[sweep],
                                corrected.map(|c| c[sweep]),
                            )?;
                        }
                    }
                }
            }
            DecodedEvent::Lh1(s) => {
                let seen = sensor_mask(s.angles.iter().map(Option::is_some));
                self.health.add_sweep(s.station, s.t_last_ticks, seen);
                let calibration = self.calibration(s.station);
                for (sensor, angle) in s.angles.iter().enumerate() {
                    let Some(angle) = *angle else { continue };
                    let (st, axis) = (s.station as usize % 2, s.axis as usize % 2);
                    self.lh1_latest[st][axis][sensor] = Some(angle);
                    let other = self.lh1_latest[st][1 - axis][sensor];
                    let corrected = other.map(|o| {
                        let measured = if axis == 0 { [angle, o] } else { [o, angle] };
                        calibration
                            .map_or(measured, |c| c.measured_to_ideal(Generation::Lh1, measured))
                            [axis]
                    });
                    self.sweep_line(
                        s.t_last_ticks,
                        None,
                        s.station,
                        sensor,
                        axis,
                        angle,
                        corrected,
                    )?;
                }
            }
            DecodedEvent::Ootx { station, result } => match result {
                Ok(info) => {
                    if let Some(slot) = self.broadcast.get_mut(station as usize) {
                        *slot = Some(info.calibration);
                    }
                    let differs = self
                        .file
                        .get(station as usize)
                        .copied()
                        .flatten()
                        .map(|f| calibrations_differ(&f, &info.calibration));
                    if differs == Some(true) {
                        eprintln!("station {station}: broadcast calibration (uid {:#010x}) DIFFERS from the stations file", info.id);
                    }
                    if !self.json {
                        writeln!(
                            self.out,
                            "station {station}: OOTX calibration received, uid {:#010x}{}",
                            info.id,
                            if differs == Some(true) {
                                " (differs from the file)"
                            } else {
                                ""
                            }
                        )?;
                    }
                }
                Err(e) => {
                    if !self.json {
                        writeln!(self.out, "station {station}: OOTX frame rejected: {e}")?;
                    }
                }
            },
        }
        Ok(())
    }

    fn finish(&mut self, counters: &DecoderCounters) -> std::io::Result<()> {
        let stations: Vec<_> = self
            .health
            .summaries()
            .map(|summary| {
                let i = summary.station as usize;
                let mut v = station_json(&summary);
                let (source, broadcast) = match (self.file[i], self.broadcast[i]) {
                    (Some(_), b) => ("file", b),
                    (None, Some(b)) => ("broadcast", Some(b)),
                    (None, None) => ("none", None),
                };
                v["calibration"] = json!(source);
                if let Some(b) = broadcast {
                    v["uid"] = json!(b.uid);
                    v["differs_from_file"] =
                        json!(self.file[i].is_some_and(|f| calibrations_differ(&f, &b)));
                }
                v
            })
            .collect();
        let counters = counters_json(counters);
        let summary = json!({"counters": counters, "stations": stations});
        if self.json {
            writeln!(self.out, "{summary}")?;
        } else {
            writeln!(self.out, "counters: {summary}")?;
        }
        self.out.flush()
    }
}

/// Decodes `source` until it ends (or SIGINT/SIGTERM), listing on stdout every frame and
/// sweep with its angles, corrected by `stations`' calibrations where given (else by the
/// stations' broadcast once received), one JSON object per line with `json`; ends with the
/// counters.
pub(crate) fn list_decoded(
    source: ByteSource,
    stations: Option<&StationSet>,
    json: bool,
) -> Result<()> {
    let mut file = [None; CHANNELS];
    let mut channels = Vec::new();
    let mut generation = None;
    if let Some(set) = stations {
        generation = Some(set.generation);
        for s in &set.stations {
            if let Some(slot) = file.get_mut(s.id as usize) {
                *slot = s.calibration;
            }
            channels.push(s.channel());
        }
    }
    crate::interrupt::install();
    let mut decoder = LighthouseDecoder::new(0b1111, generation, &channels);
    let mut printer = Printer {
        json,
        file,
        broadcast: [None; CHANNELS],
        lh1_latest: [[[None; MAX_SENSORS]; 2]; 2],
        health: TrackingHealth::new(),
        out: std::io::BufWriter::new(std::io::stdout()),
    };
    let mut failure = None;
    let end = read_source(&source, crate::interrupt::requested, |event| {
        if let SourceEvent::Bytes { bytes, .. } = event {
            decoder.feed(bytes, |event| {
                if failure.is_none() {
                    failure = printer.event(event).err();
                }
            });
        }
        if failure.is_some() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    if failure.is_none() && end == SourceEnd::Ended {
        decoder.finish(|event| {
            if failure.is_none() {
                failure = printer.event(event).err();
            }
        });
    }
    if let Some(e) = failure {
        // A closed pipe (`| head`) is a normal way to stop reading.
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            return Err(e).context("cannot write to stdout");
        }
        return Ok(());
    }
    printer
        .finish(&decoder.counters())
        .context("cannot write to stdout")?;
    Ok(())
}
