//! Base stations: where each one is in the tracker frame.

use crate::geometry::{look_at_x_forward, Pose};
use nalgebra::{Point3, Vector3};

/// One LH2 base station.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    /// LH2 channel 1..=16 (station id = channel − 1, as cfclient numbers them).
    pub channel: u8,
    /// Pose of the station in the tracker frame (Crazyflie station frame: x forward).
    pub tracker_from_station: Pose,
}

/// The base stations of a tracking volume.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StationSet {
    /// Stations, any order.
    pub stations: Vec<Station>,
}

impl StationSet {
    /// The demo cell: two LH2 stations (channels 1 and 2) 2.3–2.6 m from the table centre,
    /// mounted 1.6 m above it and looking down at the work area.
    pub fn demo() -> Self {
        let target = Point3::new(0.0, 0.0, 0.0);
        let mount = |channel: u8, eye: Point3<f64>| Station {
            channel,
            tracker_from_station: look_at_x_forward(eye, target, Vector3::z()),
        };
        Self {
            stations: vec![
                mount(1, Point3::new(-1.4, -1.6, 1.6)),
                mount(2, Point3::new(1.7, -1.2, 1.5)),
            ],
        }
    }

    /// The station on `channel`, if any.
    pub fn by_channel(&self, channel: u8) -> Option<&Station> {
        self.stations.iter().find(|s| s.channel == channel)
    }
}
