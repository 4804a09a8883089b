//! Lighthouse pen hardware, from bytes on a serial port to a solved pen pose. Nothing here
//! knows about grasps or IPC.
//!
//! One folder per stage, the types a user needs re-exported here:
//! - `lighthouse/`: deck UART frames → LH2 blocks and rotor turns → plane angles, the OOTX
//!   broadcast and calibrations, light time → host time;
//! - `pose/`: the pen and the stations, the solver (angles → `tracker_from_pen`, tip), the
//!   motion filter (every angle at its own light time), the tracker with its health, and
//!   the calibrations (pivot, station survey,
//!   station geometry);
//! - `device/`: the thin I/O edges (serial port reader, pseudo-terminals);
//! - `sim/`: the same byte stream from a known trajectory, and the accuracy study.

#![deny(missing_docs)]
#![warn(unreachable_pub)]

mod device;
mod lighthouse;
mod pose;
mod sim;

pub use device::serial::{
    read_source, ByteSource, Pty, SerialSettings, SourceEnd, SourceEvent, DECK_BAUD,
};
pub use device::serial_floor::{pty_one_way_ns, SerialFloorError};
pub use lighthouse::calibration::{Generation, StationCalibration};
pub use lighthouse::clock::monotonic_ns;
pub use lighthouse::decoder::{DecodedEvent, DecoderCounters, LighthouseDecoder, FRAME_GAP_NS};
pub use lighthouse::lh2::{
    azimuth_elevation, ideal_plane_angles, period_6mhz, StationSweep, CHANNELS, MAX_SENSORS,
};
pub use lighthouse::ootx::{calibrations_differ, encode_frame, BaseStationInfo, OotxDecoder};
pub use lighthouse::uart::{PulseFrame, UartCounters, UartDecoder, FRAME_LEN, REALIGN_FRAMES};
pub use pose::health::{sensor_mask, StationSummary, StatusCounts, TrackingHealth};
pub use pose::motion_filter::{
    FilterConfig, FilterCounters, MotionFilter, PlaneAngle, MAX_TURN_ANGLES,
};
pub use pose::pen::{PenProfile, MAX_PEN_SENSORS};
pub use pose::pivot::{fit_pivot, PivotMethod};
pub use pose::rigid_fit::{fit_rigid, fit_rigid_robust, RobustRigidFit};
pub use pose::solver::{Observation, PenSolution, PenSolver, SolveMethod, SolverConfig};
pub use pose::station_bundle::{refine_geometry, BundleConfig, MIN_PLACES_PER_STATION};
pub use pose::station_survey::{
    resolve_with_motion, Resolved, StationEstimate, StationSurvey, CLEAR_RATIO,
};
pub use pose::stations::{StationSet, StationsError, MAX_STATION_DISTANCE_M};
pub use pose::tracker::{PenTracker, TrackedSample};
pub use sim::accuracy::{run_accuracy_study, AccuracyReport, AccuracyStudy};
pub use sim::pen_sim::{DeckEffects, Faults, HoverPath, PenSimulator, PivotPath, SimConfig};
