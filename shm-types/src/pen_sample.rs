//! `PenSample`: one solved pose of the lighthouse pen, published by the driver.

use iceoryx2::prelude::ZeroCopySend;

/// Outcome of one pose solve (`PenSample::status`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PenStatus {
    /// Pose and tip are valid.
    Ok = 0,
    /// Too few sensors were hit in this sweep (pen occluded).
    Occluded = 1,
    /// Sensors were hit but by too few stations or sensors to solve the pose.
    TooFewSensors = 2,
    /// The solver did not converge or its residual is implausible.
    Diverged = 3,
    /// The byte source (serial device) is gone; the driver is reconnecting.
    Disconnected = 4,
    /// The sensors seen cannot fix the pose unambiguously (coplanar sensors seen by one
    /// station, or a near-singular fit); no pose is given rather than a possibly wrong one.
    Degenerate = 5,
}

impl PenStatus {
    /// Decodes the wire value; `None` for an unknown code.
    pub fn from_u32(value: u32) -> Option<Self> {
        Some(match value {
            0 => Self::Ok,
            1 => Self::Occluded,
            2 => Self::TooFewSensors,
            3 => Self::Diverged,
            4 => Self::Disconnected,
            5 => Self::Degenerate,
            _ => return None,
        })
    }

    /// Lower-case name used in logs and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Occluded => "occluded",
            Self::TooFewSensors => "too_few_sensors",
            Self::Diverged => "diverged",
            Self::Disconnected => "disconnected",
            Self::Degenerate => "degenerate",
        }
    }
}

/// One pen pose solved from a lighthouse sweep, in the tracker frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pinpoint::PenSample")]
pub struct PenSample {
    /// Layout version, [`crate::MESSAGE_VERSION`].
    pub version: u32,
    /// [`PenStatus`] as `u32`.
    pub status: u32,
    /// Sample counter of this driver run, starting at 0, +1 per published sample.
    pub seq: u64,
    /// Light time of the newest hit used, mapped to the host's `CLOCK_MONOTONIC` (ns).
    pub t_sample_ns: u64,
    /// Host time (ns) at which the driver's read returned the bytes completing the sweep.
    pub t_receive_ns: u64,
    /// Host time (ns) just before the sample was published.
    pub t_publish_ns: u64,
    /// Translation of `tracker_from_pen` (m, tracker frame).
    pub position_in_tracker: [f64; 3],
    /// Rotation of `tracker_from_pen`, unit quaternion `[x, y, z, w]`.
    pub quaternion_tracker_from_pen: [f64; 4],
    /// Pen tip in the tracker frame (m).
    pub tip_in_tracker: [f64; 3],
    /// RMS angle residual (rad): of the motion filter, the innovations of this sweep's
    /// angles (measured − predicted before each update); of a per-sweep solve, the fit's
    /// residuals.
    pub rms_residual_rad: f64,
    /// Bit `s` set when sensor `s` contributed.
    pub sensor_mask: u32,
    /// Bit `k` set when station `k` (LH2: channel − 1) contributed: of the motion filter,
    /// this sweep's station when its angles updated the pose.
    pub station_mask: u32,
    /// Measurements used: of the motion filter, this sweep's single angles that updated the
    /// pose; of a per-sweep solve, its (station, sensor) angle pairs.
    pub sweeps_used: u32,
    /// Pen button bits (bit 0 = commit button), 0 when the pen has none.
    pub buttons: u32,
    /// Standard deviation of the tip's position (m, over the three axes), from the motion
    /// filter's covariance or the solve's; 0 when the status is not `Ok` (version 6).
    pub tip_sigma_m: f64,
    /// The station whose sweep produced this sample (LH2: channel − 1; version 6).
    pub sweep_station: u32,
    /// Angles of this sweep the motion filter's gate rejected as outliers (version 6).
    pub angles_rejected: u32,
}

impl PenSample {
    /// The sample's status, `None` when the code is unknown.
    pub fn pen_status(&self) -> Option<PenStatus> {
        PenStatus::from_u32(self.status)
    }
}

impl Default for PenSample {
    fn default() -> Self {
        Self {
            version: crate::MESSAGE_VERSION,
            status: PenStatus::Occluded as u32,
            seq: 0,
            t_sample_ns: 0,
            t_receive_ns: 0,
            t_publish_ns: 0,
            position_in_tracker: [0.0; 3],
            quaternion_tracker_from_pen: [0.0, 0.0, 0.0, 1.0],
            tip_in_tracker: [0.0; 3],
            rms_residual_rad: 0.0,
            sensor_mask: 0,
            station_mask: 0,
            sweeps_used: 0,
            buttons: 0,
            tip_sigma_m: 0.0,
            sweep_station: 0,
            angles_rejected: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    const _: () = assert!(size_of::<PenSample>() == 160);
    const _: () = assert!(align_of::<PenSample>() == 8);

    #[test]
    fn offsets_are_packed_without_gaps() {
        assert_eq!(offset_of!(PenSample, seq), 8);
        assert_eq!(offset_of!(PenSample, position_in_tracker), 40);
        assert_eq!(offset_of!(PenSample, quaternion_tracker_from_pen), 64);
        assert_eq!(offset_of!(PenSample, tip_in_tracker), 96);
        assert_eq!(offset_of!(PenSample, rms_residual_rad), 120);
        assert_eq!(offset_of!(PenSample, buttons), 140);
        assert_eq!(offset_of!(PenSample, tip_sigma_m), 144);
        assert_eq!(offset_of!(PenSample, angles_rejected), 156);
    }

    #[test]
    fn status_round_trips() {
        for code in 0..6 {
            assert_eq!(PenStatus::from_u32(code).map(|s| s as u32), Some(code));
        }
        assert_eq!(PenStatus::from_u32(6), None);
    }
}
