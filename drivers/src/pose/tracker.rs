//! The whole pen path in one core: bytes → decoded sweeps → calibration-corrected station
//! observations → host-time-stamped poses. Every sweep gives two poses: the per-sweep
//! solver's, which takes the sweep's angles as simultaneous, and the motion filter's, which
//! fuses each angle at its own light time and is what a moving pen needs
//! ([`crate::pose::motion_filter`]). Also collects the stations' OOTX broadcasts and
//! reports stations whose broadcast calibration differs from the stations file.

use crate::lighthouse::calibration::{Generation, StationCalibration};
use crate::lighthouse::clock::{ticks_to_ns, HostClockMap};
use crate::lighthouse::decoder::{DecodedEvent, DecoderCounters, LighthouseDecoder};
use crate::lighthouse::lh1::Lh1Sweep;
use crate::lighthouse::lh2::{azimuth_elevation, StationSweep, CHANNELS, MAX_SENSORS};
use crate::lighthouse::ootx::calibrations_differ;
use crate::pose::motion_filter::{
    FilterConfig, FilterCounters, MotionFilter, PlaneAngle, MAX_TURN_ANGLES,
};
use crate::pose::pen::PenProfile;
use crate::pose::pen::MAX_PEN_SENSORS;
use crate::pose::solver::{Observation, PenSolution, PenSolver, SolverConfig};
use crate::pose::stations::StationSet;

/// Drift allowance of the device clock against the host's (dimensionless, 200 ppm).
const CLOCK_DRIFT: f64 = 2e-4;

/// LH1: the two axes of a station pair up if at most this far apart (24 MHz ticks, 3 cycles).
const LH1_AXIS_PAIR_TICKS: u64 = 600_000;

/// A pose with the host times of its light and of the bytes that completed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedSample {
    /// The per-sweep solve: this sweep's angles and the other stations' latest, taken as
    /// simultaneous (the raw solution; `track --method full`).
    pub solution: PenSolution,
    /// The pose to publish: with the motion filter on (the default), the filter's pose at
    /// the light time of the newest angle, this sweep's angles fused each at its own time
    /// (its residual is their RMS innovation, its station mask this sweep's station, its
    /// `outliers` the angles the gate rejected); with it off, the per-sweep solve.
    pub published: PenSolution,
    /// Whether `published` is the motion filter's (else the per-sweep solve).
    pub filtered: bool,
    /// The motion filter's probability that the pen is moving, after this sweep (`None`
    /// without the filter or while it holds no estimate).
    pub moving_probability: Option<f64>,
    /// The station sweep that triggered it (ideal angles, rad).
    pub observation: Observation,
    /// Whether a calibration (file or broadcast) corrected its angles; until a station's
    /// OOTX broadcast is complete, one without a file calibration is uncorrected.
    pub corrected: bool,
    /// Light time of the published pose (its newest angle), mapped to host
    /// `CLOCK_MONOTONIC` (ns).
    pub t_sample_ns: u64,
    /// Host time (ns) the bytes completing the sweep were received.
    pub t_receive_ns: u64,
}

/// What the tracker knows of a station's broadcast calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationReport {
    /// Station id.
    pub station: u8,
    /// Calibration decoded from OOTX.
    pub broadcast: StationCalibration,
    /// Whether it differs from the stations file's (beyond float16 rounding).
    pub differs_from_file: bool,
}

/// Decoder, corrections, clock map and solver of one pen.
#[derive(Debug, Clone)]
pub struct PenTracker {
    decoder: LighthouseDecoder,
    state: TrackerState,
}

/// Everything of a tracker but its decoder: what turns decoded events into samples.
#[derive(Debug, Clone)]
struct TrackerState {
    clock: HostClockMap,
    solver: PenSolver,
    /// The motion filter, when the published pose is its.
    filter: Option<MotionFilter>,
    file_calibration: [Option<StationCalibration>; CHANNELS],
    broadcast: [Option<StationCalibration>; CHANNELS],
    reported: u32,
    lh1_latest: Lh1Latest,
}

/// LH1: latest (time in 24 MHz ticks, measured angle in rad) per station, axis and sensor.
type Lh1Latest = [[[Option<(u64, f64)>; MAX_SENSORS]; 2]; 2];

impl PenTracker {
    /// A tracker for `profile` in the volume of `stations` that publishes the motion
    /// filter's poses, with its default settings.
    pub fn new(profile: PenProfile, stations: &StationSet, config: SolverConfig) -> Self {
        Self::with_filter(profile, stations, config, Some(FilterConfig::default()))
    }

    /// A tracker for `profile` in the volume of `stations` with the given solver settings
    /// that publishes the motion filter's poses (`Some`) or the per-sweep solves (`None`).
    pub fn with_filter(
        profile: PenProfile,
        stations: &StationSet,
        mut config: SolverConfig,
        filter: Option<FilterConfig>,
    ) -> Self {
        if stations.generation == Generation::Lh1 {
            config.max_partner_age_ticks = config
                .max_partner_age_ticks
                .max(4 * crate::lighthouse::lh1::CYCLE_TICKS);
        }
        let channels: Vec<u8> = match stations.generation {
            Generation::Lh2 => stations.stations.iter().map(|s| s.channel()).collect(),
            Generation::Lh1 => Vec::new(),
        };
        let mut file_calibration = [None; CHANNELS];
        for s in &stations.stations {
            if let Some(slot) = file_calibration.get_mut(s.id as usize) {
                *slot = s.calibration;
            }
        }
        let decoder =
            LighthouseDecoder::new(profile.sensor_mask(), Some(stations.generation), &channels);
        let state = TrackerState {
            clock: HostClockMap::new(CLOCK_DRIFT),
            filter: filter.map(|f| MotionFilter::new(&profile, stations, f)),
            solver: PenSolver::new(profile, stations, config),
            file_calibration,
            broadcast: [None; CHANNELS],
            reported: 0,
            lh1_latest: [[[None; MAX_SENSORS]; 2]; 2],
        };
        Self { decoder, state }
    }

    /// The calibration used to correct station `id`: the file's, else the broadcast one.
    pub fn calibration(&self, id: u8) -> Option<StationCalibration> {
        self.state.calibration(id)
    }

    /// Stations whose OOTX calibration has been received.
    pub fn station_reports(&self) -> impl Iterator<Item = StationReport> + '_ {
        let state = &self.state;
        state.broadcast.iter().enumerate().filter_map(|(i, b)| {
            let broadcast = (*b)?;
            let differs_from_file =
                state.file_calibration[i].is_some_and(|f| calibrations_differ(&f, &broadcast));
            Some(StationReport {
                station: i as u8,
                broadcast,
                differs_from_file,
            })
        })
    }

    /// Gives each station of `set` that has no calibration the one its OOTX broadcast
    /// delivered here, so a file written from `set` keeps it.
    pub fn adopt_broadcast_calibrations(&self, set: &mut StationSet) {
        for report in self.station_reports() {
            if let Some(station) = set.stations.iter_mut().find(|s| s.id == report.station) {
                station.calibration.get_or_insert(report.broadcast);
            }
        }
    }

    /// Counters of every decoding stage.
    pub fn counters(&self) -> DecoderCounters {
        self.decoder.counters()
    }

    /// What the motion filter has done so far (`None` when it is off).
    pub fn filter_counters(&self) -> Option<FilterCounters> {
        self.state.filter.as_ref().map(MotionFilter::counters)
    }

    /// Feeds bytes received at host time `t_receive_ns`; calls `on_sample` for every station
    /// observation that completes, in order.
    pub fn feed(
        &mut self,
        bytes: &[u8],
        t_receive_ns: u64,
        mut on_sample: impl FnMut(&TrackedSample),
    ) {
        let Self { decoder, state, .. } = self;
        decoder.feed_received(bytes, t_receive_ns, |event| {
            state.handle(event, t_receive_ns, &mut on_sample)
        });
    }

    /// Ends the stream (a file's end): solves what the decoder still holds.
    pub fn finish(&mut self, t_receive_ns: u64, mut on_sample: impl FnMut(&TrackedSample)) {
        let Self { decoder, state, .. } = self;
        decoder.finish(|event| state.handle(event, t_receive_ns, &mut on_sample));
    }
}

impl TrackerState {
    fn calibration(&self, id: u8) -> Option<StationCalibration> {
        let i = id as usize;
        self.file_calibration
            .get(i)
            .copied()
            .flatten()
            .or(self.broadcast.get(i).copied().flatten())
    }

    /// The plane angles of a turn, each at its light time, as measured.
    fn lh2_angles(turn: &StationSweep, angles: &mut [PlaneAngle; MAX_TURN_ANGLES]) -> usize {
        let mut len = 0;
        for (sensor, seen) in turn.sensors.iter().enumerate() {
            for plane in 0..2 {
                if seen.has[plane] && len < angles.len() {
                    angles[len] = PlaneAngle {
                        station: turn.channel - 1,
                        sensor: sensor as u8,
                        sweep: plane as u8,
                        t_ticks: seen.t_ticks[plane],
                        measured_rad: seen.theta[plane],
                    };
                    len += 1;
                }
            }
        }
        len
    }

    /// The angles of one LH1 sweep (one rotor), all at its last hit's time: the rotor
    /// crosses a pen in tens of microseconds.
    fn lh1_angles(sweep: &Lh1Sweep, angles: &mut [PlaneAngle; MAX_TURN_ANGLES]) -> usize {
        let mut len = 0;
        for (sensor, angle) in sweep.angles.iter().enumerate() {
            if let (Some(angle), true) = (angle, len < angles.len()) {
                angles[len] = PlaneAngle {
                    station: sweep.station,
                    sensor: sensor as u8,
                    sweep: sweep.axis,
                    t_ticks: sweep.t_last_ticks as f64,
                    measured_rad: *angle,
                };
                len += 1;
            }
        }
        len
    }

    fn lh2_observation(&self, turn: &StationSweep) -> Observation {
        let station = turn.channel - 1;
        let calibration = self.calibration(station);
        let mut sensors = [None; MAX_PEN_SENSORS];
        for (slot, angles) in sensors.iter_mut().zip(&turn.sensors) {
            if !angles.is_complete() {
                continue;
            }
            let ideal = calibration.map_or(angles.theta, |c| {
                c.measured_to_ideal(Generation::Lh2, angles.theta)
            });
            let (az, el) = azimuth_elevation(ideal[0], ideal[1]);
            *slot = Some([az, el]);
        }
        Observation {
            station,
            t_ticks: turn.t_last_ticks,
            sensors,
        }
    }

    fn lh1_observation(&mut self, sweep: &Lh1Sweep) -> Option<Observation> {
        let (s, axis) = (sweep.station as usize, sweep.axis as usize);
        if s >= 2 {
            return None;
        }
        for (sensor, angle) in sweep.angles.iter().enumerate() {
            self.lh1_latest[s][axis][sensor] = angle.map(|a| (sweep.t_last_ticks, a));
        }
        let calibration = self.calibration(sweep.station);
        let mut sensors = [None; MAX_PEN_SENSORS];
        for (sensor, slot) in sensors.iter_mut().enumerate().take(MAX_SENSORS) {
            let (Some((t0, a0)), Some((t1, a1))) =
                (self.lh1_latest[s][0][sensor], self.lh1_latest[s][1][sensor])
            else {
                continue;
            };
            if t0.abs_diff(t1) > LH1_AXIS_PAIR_TICKS {
                continue;
            }
            *slot = Some(
                calibration.map_or([a0, a1], |c| c.measured_to_ideal(Generation::Lh1, [a0, a1])),
            );
        }
        sensors.iter().any(Option::is_some).then_some(Observation {
            station: sweep.station,
            t_ticks: sweep.t_last_ticks,
            sensors,
        })
    }

    /// Turns one decoded event into a solved sample, if it completes an observation.
    fn handle(
        &mut self,
        event: DecodedEvent,
        t_receive_ns: u64,
        on_sample: &mut impl FnMut(&TrackedSample),
    ) {
        let mut angles = [PlaneAngle::default(); MAX_TURN_ANGLES];
        let mut angle_count = 0;
        let observation = match event {
            DecodedEvent::Frame(_, t_ticks) => {
                self.clock.observe(ticks_to_ns(t_ticks), t_receive_ns);
                None
            }
            DecodedEvent::TimeReset => {
                // The deck's ticks start from a new origin: so does their map to host time,
                // and the filter's state is of the old timeline.
                self.clock = HostClockMap::new(CLOCK_DRIFT);
                if let Some(filter) = &mut self.filter {
                    filter.reset();
                }
                None
            }
            DecodedEvent::Lh2(turn) => {
                if self.filter.is_some() {
                    angle_count = Self::lh2_angles(&turn, &mut angles);
                }
                Some(self.lh2_observation(&turn))
            }
            DecodedEvent::Lh1(sweep) => {
                if self.filter.is_some() {
                    angle_count = Self::lh1_angles(&sweep, &mut angles);
                }
                self.lh1_observation(&sweep)
            }
            DecodedEvent::Ootx {
                station,
                result: Ok(info),
            } => {
                self.on_broadcast(station, info.calibration);
                None
            }
            DecodedEvent::Ootx { .. } => None,
        };
        if let Some(observation) = observation {
            let solution = self.solver.solve(&observation);
            let published = match &mut self.filter {
                Some(filter) => filter.update(&angles[..angle_count], &solution),
                None => solution,
            };
            // Light is received before its bytes: a light time mapped past them is the
            // clock map's error.
            let t_sample_ns = self
                .clock
                .to_host(ticks_to_ns(published.t_ticks))
                .unwrap_or(t_receive_ns)
                .min(t_receive_ns);
            on_sample(&TrackedSample {
                solution,
                published,
                filtered: self.filter.is_some(),
                moving_probability: self
                    .filter
                    .as_ref()
                    .and_then(MotionFilter::moving_probability),
                corrected: self.calibration(observation.station).is_some(),
                observation,
                t_sample_ns,
                t_receive_ns,
            });
        }
    }

    fn on_broadcast(&mut self, station: u8, calibration: StationCalibration) {
        let i = station as usize;
        if i >= CHANNELS {
            return;
        }
        self.broadcast[i] = Some(calibration);
        if let (None, Some(filter)) = (self.file_calibration[i], &mut self.filter) {
            filter.set_calibration(station, calibration);
        }
        if let Some(file) = self.file_calibration[i] {
            if calibrations_differ(&file, &calibration) && self.reported & (1 << i) == 0 {
                tracing::warn!("station {station}: broadcast calibration (uid {:#010x}) differs from the stations file (uid {:#010x}); using the file's", calibration.uid, file.uid);
                self.reported |= 1 << i;
            }
        }
    }
}
