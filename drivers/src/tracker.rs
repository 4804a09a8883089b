//! The whole pen path in one core: bytes → frames → sweeps → host-time-stamped poses.

use crate::clock::{ticks_to_ns, HostClockMap, TimestampUnwrapper};
use crate::lh2::{SweepAssembler, SweepCounters};
use crate::pen::PenProfile;
use crate::solver::{PenSolution, PenSolver, SolverConfig};
use crate::stations::StationSet;
use crate::uart::{UartCounters, UartDecoder};

/// Drift allowance of the device clock against the host's (dimensionless, 200 ppm).
const CLOCK_DRIFT: f64 = 2e-4;

/// A pose with the host times of its light and of the bytes that completed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedSample {
    /// The solve.
    pub solution: PenSolution,
    /// Light time of the newest hit, mapped to host `CLOCK_MONOTONIC` (ns).
    pub t_sample_ns: u64,
    /// Host time (ns) the bytes completing the sweep were received.
    pub t_receive_ns: u64,
}

/// Decoder, sweep assembler, clock map and solver of one pen.
#[derive(Debug, Clone)]
pub struct PenTracker {
    decoder: UartDecoder,
    unwrapper: TimestampUnwrapper,
    assembler: SweepAssembler,
    clock: HostClockMap,
    solver: PenSolver,
}

impl PenTracker {
    /// A tracker for `profile` in the volume of `stations`.
    pub fn new(profile: PenProfile, stations: &StationSet, config: SolverConfig) -> Self {
        Self {
            decoder: UartDecoder::new(),
            unwrapper: TimestampUnwrapper::new(),
            assembler: SweepAssembler::new(profile.sensor_mask()),
            clock: HostClockMap::new(CLOCK_DRIFT),
            solver: PenSolver::new(profile, stations, config),
        }
    }

    /// Feeds bytes received at host time `t_receive_ns`; calls `on_sample` for every sweep
    /// that completes, in order.
    pub fn feed(
        &mut self,
        bytes: &[u8],
        t_receive_ns: u64,
        mut on_sample: impl FnMut(&TrackedSample),
    ) {
        let Self {
            decoder,
            unwrapper,
            assembler,
            clock,
            solver,
        } = self;
        for frame in decoder.feed(bytes) {
            let t_ticks = unwrapper.unwrap(frame.timestamp);
            clock.observe(ticks_to_ns(t_ticks), t_receive_ns);
            let Some(sweep) = assembler.push(&frame, t_ticks) else {
                continue;
            };
            let solution = solver.solve(&sweep);
            let t_sample_ns = clock
                .to_host(ticks_to_ns(solution.t_ticks))
                .unwrap_or(t_receive_ns);
            on_sample(&TrackedSample {
                solution,
                t_sample_ns,
                t_receive_ns,
            });
        }
    }

    /// Decoder counters.
    pub fn uart_counters(&self) -> UartCounters {
        self.decoder.counters()
    }

    /// Sweep assembler counters.
    pub fn sweep_counters(&self) -> SweepCounters {
        self.assembler.counters()
    }
}
