//! Pen profiles: where the photodiodes and the tip are in the pen frame, built in or read
//! from a TOML file:
//!
//! ```toml
//! name = "my-pen"
//! tip_in_pen = [0.0, 0.0, -0.12]      # m, from pivot calibration
//! [[sensors]]                         # in sensor-id order, 3 to 8 (the deck reports ids 0–3)
//! position = [-0.015, 0.0075, 0.0]    # m, pen frame
//! normal = [0.0, 0.0, 1.0]            # unit, pen frame
//! ```

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Most sensors a pen profile may have (the deck's UART addresses four of them).
pub const MAX_PEN_SENSORS: usize = 8;

/// Farthest a pen profile's tip or sensor may be from the pen's origin (m): a hand-held pen
/// or a deck on a drone is well within it; 1e300 is a typo.
pub(crate) const MAX_PEN_EXTENT_M: f64 = 1.0;

/// Errors reading a pen profile file; each names the file and field.
pub(crate) type PenProfileError = files::ConfigError;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntry {
    position: [f64; 3],
    normal: [f64; 3],
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    name: String,
    tip_in_pen: [f64; 3],
    sensors: Vec<SensorEntry>,
}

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

    /// The built-in `crazyflie` profile: the deck's sensors with the tracked point at the
    /// deck's centre, as on a Crazyflie (whose position its firmware reports; the real
    /// recordings of the positioning dataset are of one).
    pub fn crazyflie() -> Self {
        Self {
            name: "crazyflie".to_string(),
            tip_in_pen: Point3::origin(),
            ..Self::lighthouse_deck()
        }
    }

    /// Names of the built-in profiles.
    pub const BUILTIN_NAMES: [&'static str; 2] = ["lighthouse-deck", "crazyflie"];

    /// Looks up a built-in profile by name.
    pub fn builtin(name: &str) -> Option<Self> {
        match name {
            "lighthouse-deck" => Some(Self::lighthouse_deck()),
            "crazyflie" => Some(Self::crazyflie()),
            _ => None,
        }
    }

    /// Reads a profile from a TOML file.
    pub fn load(path: &Path) -> Result<Self, PenProfileError> {
        let name = path.display().to_string();
        let text = files::read_text_bounded(path, files::CONFIG_LIMIT).map_err(|source| {
            PenProfileError::Io {
                path: name.clone(),
                source,
            }
        })?;
        Self::parse(&text, &name)
    }

    /// A built-in profile by name, or else a TOML file at that path.
    pub fn builtin_or_file(name_or_path: &str) -> Result<Self, PenProfileError> {
        Self::builtin(name_or_path).map_or_else(|| Self::load(Path::new(name_or_path)), Ok)
    }

    /// Parses and validates profile TOML; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> Result<Self, PenProfileError> {
        let file: ProfileFile = toml::from_str(text).map_err(|e| PenProfileError::Syntax {
            path: name.to_string(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        let invalid = |field: String, message: String| PenProfileError::Invalid {
            path: name.to_string(),
            field,
            message,
        };
        if !(3..=MAX_PEN_SENSORS).contains(&file.sensors.len()) {
            return Err(invalid(
                "sensors".into(),
                format!(
                    "has {} entries; a pen has 3 to {} sensors (the deck reports the first {})",
                    file.sensors.len(),
                    MAX_PEN_SENSORS,
                    crate::lighthouse::lh2::MAX_SENSORS
                ),
            ));
        }
        if file.tip_in_pen.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                "tip_in_pen".into(),
                "must be finite numbers (m)".into(),
            ));
        }
        let tip_m = Vector3::from(file.tip_in_pen).norm();
        if tip_m > MAX_PEN_EXTENT_M {
            return Err(invalid(
                "tip_in_pen".into(),
                format!(
                    "{tip_m} m from the pen's origin; a pen's tip is within {MAX_PEN_EXTENT_M} m"
                ),
            ));
        }
        let mut sensors_in_pen = Vec::new();
        let mut normals_in_pen = Vec::new();
        for (i, s) in file.sensors.iter().enumerate() {
            if s.position.iter().chain(&s.normal).any(|v| !v.is_finite()) {
                return Err(invalid(
                    format!("sensors[{i}]"),
                    "position and normal must be finite numbers".into(),
                ));
            }
            let extent_m = Vector3::from(s.position).norm();
            if extent_m > MAX_PEN_EXTENT_M {
                return Err(invalid(
                    format!("sensors[{i}].position"),
                    format!("{extent_m} m from the pen's origin; a pen's sensors are within {MAX_PEN_EXTENT_M} m"),
                ));
            }
            let normal = Vector3::from(s.normal);
            if (normal.norm() - 1.0).abs() > 1e-3 {
                return Err(invalid(
                    format!("sensors[{i}].normal"),
                    format!("has length {}; it must be a unit vector", normal.norm()),
                ));
            }
            let p = Point3::from(s.position);
            if sensors_in_pen
                .iter()
                .any(|q: &Point3<f64>| (q - p).norm() < 1e-4)
            {
                return Err(invalid(
                    format!("sensors[{i}].position"),
                    "repeats another sensor (closer than 0.1 mm)".into(),
                ));
            }
            sensors_in_pen.push(p);
            normals_in_pen.push(normal.normalize());
        }
        Ok(Self {
            name: file.name,
            sensors_in_pen,
            normals_in_pen,
            tip_in_pen: Point3::from(file.tip_in_pen),
        })
    }

    /// The profile as TOML.
    pub fn to_toml(&self) -> String {
        let file = ProfileFile {
            name: self.name.clone(),
            tip_in_pen: self.tip_in_pen.coords.into(),
            sensors: self
                .sensors_in_pen
                .iter()
                .zip(&self.normals_in_pen)
                .map(|(p, n)| SensorEntry {
                    position: p.coords.into(),
                    normal: (*n).into(),
                })
                .collect(),
        };
        toml::to_string(&file).unwrap_or_default()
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
    fn toml_round_trips_and_errors_name_the_field() {
        let deck = PenProfile::lighthouse_deck();
        let back = PenProfile::parse(&deck.to_toml(), "deck.toml").unwrap();
        assert_eq!(back, deck);
        let e = PenProfile::parse(
            &deck
                .to_toml()
                .replacen("normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, 2.0]", 1),
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("p.toml") && e.contains("sensors[0].normal"),
            "{e}"
        );
        let e = PenProfile::parse(
            &deck.to_toml().replace(
                "tip_in_pen = [0.0, 0.0, -0.1]",
                "tip_in_pen = [0.0, nan, -0.1]",
            ),
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("tip_in_pen"), "{e}");
        let e = PenProfile::parse(
            "name = \"x\"\ntip_in_pen = [0.0, 0.0, 0.0]\nsensors = []\n",
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("sensors"), "{e}");
    }

    #[test]
    fn deck_profile_matches_design() {
        let deck = PenProfile::builtin("lighthouse-deck").unwrap();
        assert_eq!(deck.sensors_in_pen[1], Point3::new(-0.015, -0.0075, 0.0));
        assert_eq!(deck.sensor_mask(), 0b1111);
        assert!(PenProfile::builtin("nope").is_none());
    }
}
