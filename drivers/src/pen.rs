//! Pen profiles: where the photodiodes and the tip are in the pen frame.

use nalgebra::{Point3, Vector3};

/// Geometry of a tracked pen, in the pen frame (m).
#[derive(Debug, Clone, PartialEq)]
pub struct PenProfile {
    /// Profile name.
    pub name: String,
    /// Photodiode positions, index = deck sensor id (m, pen frame).
    pub sensors_in_pen: Vec<Point3<f64>>,
    /// Photodiode normals (unit, pen frame); a sensor sees a station in front of it.
    pub normals_in_pen: Vec<Vector3<f64>>,
    /// Tip position (m, pen frame), from pivot calibration.
    pub tip_in_pen: Point3<f64>,
}

impl PenProfile {
    /// The built-in `lighthouse-deck` profile (DESIGN §4): four sensors on a 30 × 15 mm
    /// rectangle facing +z. The tip 100 mm below the board is a nominal value until a
    /// pivot calibration replaces it.
    pub fn lighthouse_deck() -> Self {
        let sensors_in_pen = vec![
            Point3::new(-0.015, 0.0075, 0.0),
            Point3::new(-0.015, -0.0075, 0.0),
            Point3::new(0.015, 0.0075, 0.0),
            Point3::new(0.015, -0.0075, 0.0),
        ];
        Self {
            name: "lighthouse-deck".to_string(),
            normals_in_pen: vec![Vector3::z(); sensors_in_pen.len()],
            sensors_in_pen,
            tip_in_pen: Point3::new(0.0, 0.0, -0.100),
        }
    }

    /// Looks up a built-in profile by name.
    pub fn builtin(name: &str) -> Option<Self> {
        (name == "lighthouse-deck").then(Self::lighthouse_deck)
    }

    /// Bit mask with one bit per sensor.
    pub fn sensor_mask(&self) -> u32 {
        (1u32 << self.sensors_in_pen.len()) - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deck_profile_matches_design() {
        let deck = PenProfile::builtin("lighthouse-deck").unwrap();
        assert_eq!(deck.sensors_in_pen[1], Point3::new(-0.015, -0.0075, 0.0));
        assert_eq!(deck.sensor_mask(), 0b1111);
        assert!(PenProfile::builtin("nope").is_none());
    }
}
