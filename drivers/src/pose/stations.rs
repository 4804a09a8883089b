//! Base stations: where each one is in the tracker frame and how it is calibrated, read
//! from (and written as) the cfclient "lighthouse system configuration" YAML, as is.
//!
//! ```yaml
//! type: lighthouse_system_configuration
//! version: '1'
//! systemType: 2          # 1 = LH1, 2 = LH2
//! geos:                  # per station id: tracker_from_station
//!   0: {origin: [x, y, z], rotation: [[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]]}
//! calibs:                # per station id: two sweeps and the uid
//!   0: {sweeps: [{phase, tilt, curve, gibmag, gibphase, ogeemag, ogeephase}, {…}], uid: 123}
//! ```
//! Station ids are cfclient's: for LH2 the id is the channel − 1; for LH1, 0 and 1.

use crate::lighthouse::calibration::{Generation, StationCalibration, SweepCalibration};
use base::frames::{look_at_x_forward, Pose};
use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One base station.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    /// Station id (LH2: channel − 1; LH1: 0 or 1).
    pub id: u8,
    /// Pose of the station in the tracker frame (Crazyflie station frame: x forward).
    pub tracker_from_station: Pose,
    /// Calibration, when known (file or OOTX).
    pub calibration: Option<StationCalibration>,
}

impl Station {
    /// LH2 channel 1..=16 of this station.
    pub fn channel(&self) -> u8 {
        self.id + 1
    }
}

/// Farthest a station may be from the tracker origin (m): LH2 covers up to 10 m × 10 m, so
/// 100 m is surely a typo or a unit error.
pub const MAX_STATION_DISTANCE_M: f64 = 100.0;

/// Longest line a stations file may have (bytes).
const MAX_LINE_BYTES: usize = 4096;

/// The base stations of a tracking volume.
#[derive(Debug, Clone, PartialEq)]
pub struct StationSet {
    /// Base-station generation.
    pub generation: Generation,
    /// Stations, ordered by id.
    pub stations: Vec<Station>,
}

/// Errors reading a stations file; each names the file and line.
#[derive(Debug, thiserror::Error)]
pub enum StationsError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// YAML syntax or a field of the wrong type or missing.
    #[error(
        "{path}:{line}: {message} (cfclient writes this field; re-export the system configuration)"
    )]
    Syntax {
        /// File path.
        path: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// The parser's message, with the field path.
        message: String,
    },
    /// A value that parses but makes no sense.
    #[error("{path}: {field}: {message}")]
    Invalid {
        /// File path.
        path: String,
        /// Field path, e.g. `geos.1.rotation`.
        field: String,
        /// What is wrong.
        message: String,
    },
}

#[derive(Debug, Serialize, Deserialize)]
struct SweepEntry {
    curve: f64,
    gibmag: f64,
    gibphase: f64,
    ogeemag: f64,
    ogeephase: f64,
    phase: f64,
    tilt: f64,
}

#[derive(Debug, Serialize, Deserialize)]
struct CalibEntry {
    sweeps: Vec<SweepEntry>,
    uid: u32,
}

#[derive(Debug, Serialize, Deserialize)]
struct GeoEntry {
    origin: [f64; 3],
    rotation: [[f64; 3]; 3],
}

#[derive(Debug, Serialize, Deserialize)]
struct SystemFile {
    #[serde(default)]
    calibs: BTreeMap<u8, CalibEntry>,
    #[serde(default)]
    geos: BTreeMap<u8, GeoEntry>,
    #[serde(rename = "systemType")]
    system_type: u8,
    #[serde(rename = "type")]
    kind: String,
    version: String,
}

fn sweep_from(e: &SweepEntry) -> SweepCalibration {
    SweepCalibration {
        phase: e.phase,
        tilt: e.tilt,
        curve: e.curve,
        gibmag: e.gibmag,
        gibphase: e.gibphase,
        ogeemag: e.ogeemag,
        ogeephase: e.ogeephase,
    }
}

fn sweep_to(s: &SweepCalibration) -> SweepEntry {
    SweepEntry {
        curve: s.curve,
        gibmag: s.gibmag,
        gibphase: s.gibphase,
        ogeemag: s.ogeemag,
        ogeephase: s.ogeephase,
        phase: s.phase,
        tilt: s.tilt,
    }
}

impl StationSet {
    /// The demo cell: two LH2 stations (ids 0 and 1, channels 1 and 2) 2.3–2.6 m from the
    /// table centre, 1.5–1.6 m above it, looking down at the work area, calibrated with
    /// values of the size real stations broadcast.
    pub fn demo() -> Self {
        let target = Point3::new(0.0, 0.0, 0.0);
        let sweep = |phase, tilt, curve, gibmag, gibphase, ogeemag, ogeephase| SweepCalibration {
            phase,
            tilt,
            curve,
            gibmag,
            gibphase,
            ogeemag,
            ogeephase,
        };
        let calibrations = [
            StationCalibration {
                sweeps: [
                    sweep(-0.0048, -0.047, 0.052, -0.0039, 2.088, -0.049, 0.433),
                    sweep(0.0053, 0.048, 0.122, -0.0039, 2.098, -0.035, 0.632),
                ],
                uid: 0x1A2B_3C4D,
            },
            StationCalibration {
                sweeps: [
                    sweep(0.0021, -0.038, -0.009, 0.0031, -1.63, 0.021, -0.77),
                    sweep(-0.0032, 0.041, 0.017, 0.0027, -1.58, 0.018, 1.04),
                ],
                uid: 0x5E6F_7081,
            },
        ];
        let mount = |id: u8, eye: Point3<f64>| Station {
            id,
            tracker_from_station: look_at_x_forward(eye, target, Vector3::z()),
            calibration: Some(calibrations[id as usize]),
        };
        Self {
            generation: Generation::Lh2,
            stations: vec![
                mount(0, Point3::new(-1.4, -1.6, 1.6)),
                mount(1, Point3::new(1.7, -1.2, 1.5)),
            ],
        }
    }

    /// The station with `id`, if any.
    pub fn by_id(&self, id: u8) -> Option<&Station> {
        self.stations.iter().find(|s| s.id == id)
    }

    /// Reads a cfclient system configuration file.
    pub fn load(path: &Path) -> Result<Self, StationsError> {
        let name = path.display().to_string();
        let text = files::read_text_bounded(path, files::CONFIG_LIMIT).map_err(|source| {
            StationsError::Io {
                path: name.clone(),
                source,
            }
        })?;
        Self::parse(&text, &name)
    }

    /// Parses the YAML text; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> Result<Self, StationsError> {
        // cfclient writes short lines; a very long one (deep flow nesting, `a: a: a: …`)
        // would only make the YAML scanner work for minutes before failing.
        if let Some((i, line)) = text
            .lines()
            .enumerate()
            .find(|(_, l)| l.len() > MAX_LINE_BYTES)
        {
            return Err(StationsError::Syntax {
                path: name.to_string(),
                line: i + 1,
                message: format!(
                    "line of {} bytes; a stations file's lines are under {MAX_LINE_BYTES}",
                    line.len()
                ),
            });
        }
        let file: SystemFile = serde_norway::from_str(text).map_err(|e| StationsError::Syntax {
            path: name.to_string(),
            line: e.location().map_or(0, |l| l.line()),
            message: e.to_string(),
        })?;
        let invalid = |field: String, message: String| StationsError::Invalid {
            path: name.to_string(),
            field,
            message,
        };
        if file.kind != "lighthouse_system_configuration" {
            return Err(invalid(
                "type".into(),
                format!(
                    "is `{}`, expected `lighthouse_system_configuration`",
                    file.kind
                ),
            ));
        }
        if file.version != "1" {
            return Err(invalid(
                "version".into(),
                format!("is `{}`, this reader knows version '1'", file.version),
            ));
        }
        let generation = match file.system_type {
            1 => Generation::Lh1,
            2 => Generation::Lh2,
            other => {
                return Err(invalid(
                    "systemType".into(),
                    format!("is {other}, expected 1 (LH1) or 2 (LH2)"),
                ))
            }
        };
        let max_id = if generation == Generation::Lh1 { 1 } else { 15 };
        let mut stations = Vec::new();
        for (&id, geo) in &file.geos {
            if id > max_id {
                return Err(invalid(
                    format!("geos.{id}"),
                    format!("station id {id} is out of range 0..={max_id}"),
                ));
            }
            let values = geo.origin.iter().chain(geo.rotation.iter().flatten());
            if values.clone().any(|v| !v.is_finite()) {
                return Err(invalid(
                    format!("geos.{id}"),
                    "origin and rotation must be finite numbers".into(),
                ));
            }
            let distance_m = Vector3::from(geo.origin).norm();
            if distance_m > MAX_STATION_DISTANCE_M {
                return Err(invalid(
                    format!("geos.{id}.origin"),
                    format!("{distance_m} m from the tracker origin; lighthouse stations reach {MAX_STATION_DISTANCE_M} m at most"),
                ));
            }
            let r = Matrix3::from_fn(|i, j| geo.rotation[i][j]);
            let orthonormal = (r * r.transpose() - Matrix3::identity()).abs().max() < 1e-3
                && (r.determinant() - 1.0).abs() < 1e-3;
            if !orthonormal {
                return Err(invalid(
                    format!("geos.{id}.rotation"),
                    "is not a rotation matrix (orthonormal, determinant 1)".into(),
                ));
            }
            let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
            let calibration = match file.calibs.get(&id) {
                None => None,
                Some(c) => {
                    if c.sweeps.len() != 2 {
                        return Err(invalid(
                            format!("calibs.{id}.sweeps"),
                            format!("has {} entries, expected 2", c.sweeps.len()),
                        ));
                    }
                    let sweeps = [sweep_from(&c.sweeps[0]), sweep_from(&c.sweeps[1])];
                    let finite = c.sweeps.iter().all(|s| {
                        [
                            s.phase,
                            s.tilt,
                            s.curve,
                            s.gibmag,
                            s.gibphase,
                            s.ogeemag,
                            s.ogeephase,
                        ]
                        .iter()
                        .all(|v| v.is_finite())
                    });
                    if !finite {
                        return Err(invalid(
                            format!("calibs.{id}.sweeps"),
                            "values must be finite numbers".into(),
                        ));
                    }
                    Some(StationCalibration { sweeps, uid: c.uid })
                }
            };
            stations.push(Station {
                id,
                tracker_from_station: Pose::from_parts(
                    Translation3::new(geo.origin[0], geo.origin[1], geo.origin[2]),
                    rotation,
                ),
                calibration,
            });
        }
        Ok(Self {
            generation,
            stations,
        })
    }

    /// The set as cfclient YAML.
    pub fn to_yaml(&self) -> String {
        let mut file = SystemFile {
            calibs: BTreeMap::new(),
            geos: BTreeMap::new(),
            system_type: if self.generation == Generation::Lh1 {
                1
            } else {
                2
            },
            kind: "lighthouse_system_configuration".into(),
            version: "1".into(),
        };
        for s in &self.stations {
            let t = s.tracker_from_station.translation.vector;
            let r = s.tracker_from_station.rotation.to_rotation_matrix();
            file.geos.insert(
                s.id,
                GeoEntry {
                    origin: [t.x, t.y, t.z],
                    rotation: core::array::from_fn(|i| core::array::from_fn(|j| r[(i, j)])),
                },
            );
            if let Some(c) = &s.calibration {
                file.calibs.insert(
                    s.id,
                    CalibEntry {
                        sweeps: c.sweeps.iter().map(sweep_to).collect(),
                        uid: c.uid,
                    },
                );
            }
        }
        serde_norway::to_string(&file).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CFCLIENT: &str = "calibs:
  0:
    sweeps:
    - curve: 0.052215
      gibmag: -0.003913
      gibphase: 2.08789
      ogeemag: -0.049285
      ogeephase: 0.433105
      phase: 0.0
      tilt: -0.047058
    - curve: 0.122375
      gibmag: -0.003883
      gibphase: 2.097656
      ogeemag: -0.034851
      ogeephase: 0.631835
      phase: -0.005336
      tilt: 0.048065
    uid: 3216312117
geos:
  0:
    origin:
    - -1.958483
    - 0.542299
    - 3.152727
    rotation:
    - - 0.79721498
      - -0.004274
      - 0.60368103
    - - 0.0
      - 0.99997503
      - 0.00708
    - - -0.60369599
      - -0.005645
      - 0.79719502
systemType: 2
type: lighthouse_system_configuration
version: '1'
";

    #[test]
    fn reads_a_cfclient_file() {
        let set = StationSet::parse(CFCLIENT, "s.yaml").unwrap();
        assert_eq!(set.generation, Generation::Lh2);
        let s = &set.stations[0];
        assert_eq!(s.id, 0);
        assert_eq!(s.channel(), 1);
        assert_eq!(
            s.tracker_from_station.translation.vector,
            Vector3::new(-1.958483, 0.542299, 3.152727)
        );
        let c = s.calibration.unwrap();
        assert_eq!(c.uid, 3216312117);
        assert_eq!(c.sweeps[1].tilt, 0.048065);
        assert_eq!(c.sweeps[0].ogeephase, 0.433105);
        let m = s.tracker_from_station.rotation.to_rotation_matrix();
        assert!((m[(0, 2)] - 0.60368103).abs() < 1e-5);
    }

    #[test]
    fn round_trips_through_yaml() {
        let set = StationSet::demo();
        let back = StationSet::parse(&set.to_yaml(), "demo.yaml").unwrap();
        assert_eq!(back.stations.len(), 2);
        for (a, b) in set.stations.iter().zip(&back.stations) {
            assert_eq!(a.calibration, b.calibration);
            assert!(
                (a.tracker_from_station.translation.vector
                    - b.tracker_from_station.translation.vector)
                    .norm()
                    < 1e-12
            );
            assert!(
                a.tracker_from_station
                    .rotation
                    .angle_to(&b.tracker_from_station.rotation)
                    < 1e-9
            );
        }
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let missing = CFCLIENT.replace("      tilt: 0.048065\n", "");
        let e = StationSet::parse(&missing, "stations.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("stations.yaml:"), "{e}");
        assert!(e.contains("tilt") && e.contains("calibs"), "{e}");
        let line: usize = e.split(':').nth(1).unwrap().parse().unwrap();
        assert!((9..=16).contains(&line), "line {line}: {e}");
        let bad = CFCLIENT.replace("      - 0.99997503", "      - 0.5");
        let e = StationSet::parse(&bad, "stations.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("geos.0.rotation"), "{e}");
        let e = StationSet::parse(
            &CFCLIENT.replace("systemType: 2", "systemType: 3"),
            "s.yaml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("systemType"), "{e}");
        let e = StationSet::parse(&CFCLIENT.replace("- 3.152727", "- .nan"), "s.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("finite"), "{e}");
    }

    #[test]
    fn deep_nesting_and_huge_text_end_in_errors() {
        let deep = format!("calibs: {}{}", "[".repeat(10_000), "]".repeat(10_000));
        assert!(StationSet::parse(&deep, "deep.yaml").is_err());
        let deep_maps = "a: ".repeat(2_000) + "1";
        assert!(StationSet::parse(&deep_maps, "maps.yaml").is_err());
        // A megabyte of it on one line is refused by its length, at once.
        let long = "a: ".repeat(350_000) + "1";
        let e = StationSet::parse(&long, "long.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("long.yaml:1") && e.contains("bytes"), "{e}");
    }
}
