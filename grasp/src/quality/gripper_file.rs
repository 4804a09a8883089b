//! The gripper file: the user's suction cup and parallel jaw, in TOML (README, "Gripper
//! file"). Every key is optional; a missing key keeps today's default, an unknown key or a
//! value out of range is an error that names the file and the key.
//!
//! ```toml
//! [suction]
//! cup_radius_m = 0.010            # lip radius
//! cup_height_m = 0.010            # cone height above the lip
//! vacuum_pa = 60000.0             # pressure difference across the sealed cup
//! cup_stiffness_n_per_m = 100.0   # each spring of the compliant cup (Dex-Net 3.0)
//! max_lip_stretch_m = 0.0015      # how far one spring may stretch and the cup still seal
//! friction = 0.5                  # lip on part
//! material_limit_n = 4.2441       # κ: bending torque limit (√2/2)·π·r·κ
//!
//! [parallel_jaw]
//! max_opening_m = 0.05
//! min_opening_m = 0.002
//! finger_length_m = 0.04
//! finger_width_m = 0.01           # pad extent across the closing axis
//! finger_thickness_m = 0.005      # along the closing axis
//! fingertip_below_centre_m = 0.005
//! pad_radius_m = 0.005            # contact patch; its torsion radius is ⅔ of it
//! grip_force_n = 20.0
//! friction = 0.5
//! palm_width_m = 0.05             # palm extent across the closing axis
//!
//! [tool]                          # the collision shape the approach check uses
//! bellows_radius_m = 0.008        # suction: bellows above the cup,
//! bellows_length_m = 0.010
//! shaft_radius_m = 0.005          #   then the shaft up to the flange
//! shaft_length_m = 0.060
//! palm_thickness_m = 0.020        # parallel jaw: palm behind the fingers
//! flange_radius_m = 0.025         # both: the robot's tool flange (ISO 9409-1-50),
//! flange_thickness_m = 0.010
//! tool_radius_m = 0.035           #   and a cylinder standing for the wrist behind it
//! tool_length_m = 0.080
//! contact_clearance_m = 0.002     # gap kept by the cup's body and the open jaws' pads
//! ```
//!
//! A store records the gripper it was computed for ([`GripperModel::values`] and
//! [`GripperModel::hash`]), so the selector can refuse a store of another gripper. The
//! `[tool]` section is not part of them: it changes which grasps the selector may preview,
//! not any candidate's quality.

use crate::collision::tool_shape::ToolGeometry;
use crate::quality::jaw_gripper::JawConfig;
use crate::quality::suction_cup::SuctionCup;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Numbers a gripper is recorded as ([`GripperModel::values`]).
pub const GRIPPER_VALUES: usize = 19;

/// The largest dimension (m) a gripper file may give: larger is a typo or a unit slip
/// (`max_opening_m = 1e9` found no jaw candidate on any part, without a word).
const MAX_DIMENSION_M: f64 = 1.0;

/// The grippers' physical model: the suction cup and the parallel jaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GripperModel {
    /// The suction cup.
    pub cup: SuctionCup,
    /// The parallel-jaw gripper.
    pub jaw: JawConfig,
    /// The rest of the tool's collision shape (shaft, palm, flange, wrist).
    pub tool: ToolGeometry,
}

/// Why a gripper file was refused; each names the file and, for a value out of range, the
/// key (`suction.cup_radius_m`).
pub type GripperFileError = files::ConfigError;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuctionSection {
    cup_radius_m: Option<f64>,
    cup_height_m: Option<f64>,
    vacuum_pa: Option<f64>,
    cup_stiffness_n_per_m: Option<f64>,
    max_lip_stretch_m: Option<f64>,
    friction: Option<f64>,
    material_limit_n: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JawSection {
    max_opening_m: Option<f64>,
    min_opening_m: Option<f64>,
    finger_length_m: Option<f64>,
    finger_width_m: Option<f64>,
    finger_thickness_m: Option<f64>,
    fingertip_below_centre_m: Option<f64>,
    pad_radius_m: Option<f64>,
    grip_force_n: Option<f64>,
    friction: Option<f64>,
    palm_width_m: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ToolSection {
    bellows_radius_m: Option<f64>,
    bellows_length_m: Option<f64>,
    shaft_radius_m: Option<f64>,
    shaft_length_m: Option<f64>,
    palm_thickness_m: Option<f64>,
    flange_radius_m: Option<f64>,
    flange_thickness_m: Option<f64>,
    tool_radius_m: Option<f64>,
    tool_length_m: Option<f64>,
    contact_clearance_m: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GripperFile {
    suction: Option<SuctionSection>,
    parallel_jaw: Option<JawSection>,
    tool: Option<ToolSection>,
}

/// Torsion radius of a uniform disc patch over its radius: the mean distance from its
/// centre, ⅔.
const TORSION_PER_PAD_RADIUS: f64 = 2.0 / 3.0;

impl GripperModel {
    /// Reads a gripper file.
    pub fn load(path: &Path) -> Result<Self, GripperFileError> {
        let text = files::read_text_bounded(path, files::CONFIG_LIMIT).map_err(|source| {
            GripperFileError::Io {
                path: path.display().to_string(),
                source,
            }
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses gripper TOML; `name` is used in errors.
    pub fn parse(text: &str, name: &str) -> Result<Self, GripperFileError> {
        let file: GripperFile = toml::from_str(text).map_err(|e| GripperFileError::Syntax {
            path: name.into(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        let mut model = Self::default();
        let positive = "must be finite and > 0";
        let size = "must be finite, > 0 and at most 1 m (a gripper's dimension)";
        let is_size = |v: f64| v > 0.0 && v <= MAX_DIMENSION_M;
        let invalid =
            |section: &str, key: &str, value: f64, reason: &str| GripperFileError::Invalid {
                path: name.into(),
                field: format!("{section}.{key}"),
                message: format!("is {value}; it {reason}"),
            };
        let check = |section: &str, key: &str, value: f64, ok: bool, reason: &str| {
            if value.is_finite() && ok {
                Ok(value)
            } else {
                Err(invalid(section, key, value, reason))
            }
        };
        if let Some(s) = file.suction {
            let cup = &mut model.cup;
            let sec = "suction";
            if let Some(v) = s.cup_radius_m {
                cup.radius_m = check(sec, "cup_radius_m", v, is_size(v), size)?;
            }
            if let Some(v) = s.cup_height_m {
                cup.height_m = check(sec, "cup_height_m", v, is_size(v), size)?;
            }
            if let Some(v) = s.vacuum_pa {
                cup.vacuum_pa = check(sec, "vacuum_pa", v, v > 0.0, positive)?;
            }
            if let Some(v) = s.friction {
                cup.friction = check(sec, "friction", v, v >= 0.0, "must be finite and ≥ 0")?;
            }
            if let Some(v) = s.material_limit_n {
                cup.material_limit_n = check(sec, "material_limit_n", v, v > 0.0, positive)?;
            }
            let stretch = match s.max_lip_stretch_m {
                Some(v) => check(sec, "max_lip_stretch_m", v, is_size(v), size)?,
                None => cup.max_stretch_m(),
            };
            let stiffness = match s.cup_stiffness_n_per_m {
                Some(v) => check(sec, "cup_stiffness_n_per_m", v, v > 0.0, positive)?,
                None => cup.cone_stiffness_n_per_m,
            };
            cup.perimeter_stiffness_n_per_m = stiffness;
            cup.flexion_stiffness_n_per_m = stiffness;
            cup.cone_stiffness_n_per_m = stiffness;
            cup.seal_energy_j = 0.5 * stiffness * stretch * stretch;
        }
        if let Some(j) = file.parallel_jaw {
            let jaw = &mut model.jaw;
            let sec = "parallel_jaw";
            let fields: [(&'static str, Option<f64>, &mut f64); 9] = [
                ("max_opening_m", j.max_opening_m, &mut jaw.max_width_m),
                ("min_opening_m", j.min_opening_m, &mut jaw.min_width_m),
                (
                    "finger_length_m",
                    j.finger_length_m,
                    &mut jaw.finger_length_m,
                ),
                ("finger_width_m", j.finger_width_m, &mut jaw.finger_width_m),
                (
                    "finger_thickness_m",
                    j.finger_thickness_m,
                    &mut jaw.finger_thickness_m,
                ),
                (
                    "fingertip_below_centre_m",
                    j.fingertip_below_centre_m,
                    &mut jaw.tip_below_centre_m,
                ),
                ("grip_force_n", j.grip_force_n, &mut jaw.grip_force_n),
                ("friction", j.friction, &mut jaw.friction),
                ("palm_width_m", j.palm_width_m, &mut jaw.palm_width_m),
            ];
            for (key, value, field) in fields {
                if let Some(v) = value {
                    *field = if key.ends_with("_m") {
                        check(sec, key, v, is_size(v), size)?
                    } else {
                        check(sec, key, v, v > 0.0, positive)?
                    };
                }
            }
            if let Some(v) = j.pad_radius_m {
                jaw.pad_torsion_radius_m =
                    TORSION_PER_PAD_RADIUS * check(sec, "pad_radius_m", v, is_size(v), size)?;
            }
            if jaw.min_width_m >= jaw.max_width_m {
                return Err(invalid(
                    sec,
                    "min_opening_m",
                    jaw.min_width_m,
                    "must be below max_opening_m",
                ));
            }
        }
        if let Some(t) = file.tool {
            let tool = &mut model.tool;
            let fields: [(&'static str, Option<f64>, &mut f64); 9] = [
                (
                    "bellows_radius_m",
                    t.bellows_radius_m,
                    &mut tool.bellows_radius_m,
                ),
                (
                    "bellows_length_m",
                    t.bellows_length_m,
                    &mut tool.bellows_length_m,
                ),
                ("shaft_radius_m", t.shaft_radius_m, &mut tool.shaft_radius_m),
                ("shaft_length_m", t.shaft_length_m, &mut tool.shaft_length_m),
                (
                    "palm_thickness_m",
                    t.palm_thickness_m,
                    &mut tool.palm_thickness_m,
                ),
                (
                    "flange_radius_m",
                    t.flange_radius_m,
                    &mut tool.flange_radius_m,
                ),
                (
                    "flange_thickness_m",
                    t.flange_thickness_m,
                    &mut tool.flange_thickness_m,
                ),
                ("tool_radius_m", t.tool_radius_m, &mut tool.tool_radius_m),
                ("tool_length_m", t.tool_length_m, &mut tool.tool_length_m),
            ];
            for (key, value, field) in fields {
                if let Some(v) = value {
                    *field = check("tool", key, v, is_size(v), size)?;
                }
            }
            if let Some(v) = t.contact_clearance_m {
                tool.contact_clearance_m = check(
                    "tool",
                    "contact_clearance_m",
                    v,
                    (0.0..=MAX_DIMENSION_M).contains(&v),
                    "must be finite, ≥ 0 and at most 1 m",
                )?;
            }
        }
        Ok(model)
    }

    /// The model as a gripper file, every key written; the `[tool]` section only when it
    /// is not the built-in tool.
    pub fn to_toml(&self) -> String {
        let (cup, jaw) = (&self.cup, &self.jaw);
        let file = GripperFile {
            suction: Some(SuctionSection {
                cup_radius_m: Some(cup.radius_m),
                cup_height_m: Some(cup.height_m),
                vacuum_pa: Some(cup.vacuum_pa),
                cup_stiffness_n_per_m: Some(cup.cone_stiffness_n_per_m),
                max_lip_stretch_m: Some(cup.max_stretch_m()),
                friction: Some(cup.friction),
                material_limit_n: Some(cup.material_limit_n),
            }),
            parallel_jaw: Some(JawSection {
                max_opening_m: Some(jaw.max_width_m),
                min_opening_m: Some(jaw.min_width_m),
                finger_length_m: Some(jaw.finger_length_m),
                finger_width_m: Some(jaw.finger_width_m),
                finger_thickness_m: Some(jaw.finger_thickness_m),
                fingertip_below_centre_m: Some(jaw.tip_below_centre_m),
                pad_radius_m: Some(jaw.pad_torsion_radius_m / TORSION_PER_PAD_RADIUS),
                grip_force_n: Some(jaw.grip_force_n),
                friction: Some(jaw.friction),
                palm_width_m: Some(jaw.palm_width_m),
            }),
            // A store records no `[tool]` (it is not in the hash): the built-in one is left
            // out rather than written as if it had been recorded.
            tool: (self.tool != ToolGeometry::default()).then_some(ToolSection {
                bellows_radius_m: Some(self.tool.bellows_radius_m),
                bellows_length_m: Some(self.tool.bellows_length_m),
                shaft_radius_m: Some(self.tool.shaft_radius_m),
                shaft_length_m: Some(self.tool.shaft_length_m),
                palm_thickness_m: Some(self.tool.palm_thickness_m),
                flange_radius_m: Some(self.tool.flange_radius_m),
                flange_thickness_m: Some(self.tool.flange_thickness_m),
                tool_radius_m: Some(self.tool.tool_radius_m),
                tool_length_m: Some(self.tool.tool_length_m),
                contact_clearance_m: Some(self.tool.contact_clearance_m),
            }),
        };
        toml::to_string(&file).unwrap_or_default()
    }

    /// The model's numbers in a fixed order (SI units): the cup's radius, height, vacuum,
    /// friction, material limit, perimeter, flexion and cone stiffness and seal energy, then
    /// the jaw's maximum and minimum opening, finger length, width and thickness, fingertip
    /// depth, friction, grip force, pad torsion radius and palm width.
    pub fn values(&self) -> [f64; GRIPPER_VALUES] {
        let (c, j) = (&self.cup, &self.jaw);
        [
            c.radius_m,
            c.height_m,
            c.vacuum_pa,
            c.friction,
            c.material_limit_n,
            c.perimeter_stiffness_n_per_m,
            c.flexion_stiffness_n_per_m,
            c.cone_stiffness_n_per_m,
            c.seal_energy_j,
            j.max_width_m,
            j.min_width_m,
            j.finger_length_m,
            j.finger_width_m,
            j.finger_thickness_m,
            j.tip_below_centre_m,
            j.friction,
            j.grip_force_n,
            j.pad_torsion_radius_m,
            j.palm_width_m,
        ]
    }

    /// The model of `values` ([`GripperModel::values`]'s order); the jaw's safety factor
    /// and depths and the `[tool]` section are the defaults.
    pub fn from_values(v: &[f64; GRIPPER_VALUES]) -> Self {
        Self {
            cup: SuctionCup {
                radius_m: v[0],
                height_m: v[1],
                vacuum_pa: v[2],
                friction: v[3],
                material_limit_n: v[4],
                perimeter_stiffness_n_per_m: v[5],
                flexion_stiffness_n_per_m: v[6],
                cone_stiffness_n_per_m: v[7],
                seal_energy_j: v[8],
            },
            jaw: JawConfig {
                max_width_m: v[9],
                min_width_m: v[10],
                finger_length_m: v[11],
                finger_width_m: v[12],
                finger_thickness_m: v[13],
                tip_below_centre_m: v[14],
                friction: v[15],
                grip_force_n: v[16],
                pad_torsion_radius_m: v[17],
                palm_width_m: v[18],
                ..JawConfig::default()
            },
            tool: ToolGeometry::default(),
        }
    }

    /// FNV-1a hash of [`GripperModel::values`]' little-endian bytes: equal hashes, the same
    /// gripper.
    pub fn hash(&self) -> u64 {
        let mut hasher = base::hash::Fnv1a::default();
        for v in self.values() {
            hasher.write(&v.to_le_bytes());
        }
        hasher.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_is_todays_gripper() {
        let model = GripperModel::parse("", "empty.toml").unwrap();
        assert_eq!(model, GripperModel::default());
        assert_eq!(model.hash(), GripperModel::default().hash());
    }

    #[test]
    fn the_file_round_trips_and_its_values_too() {
        let text = "[suction]\ncup_radius_m = 0.0075\nvacuum_pa = 80000\ncup_stiffness_n_per_m = 50\nmax_lip_stretch_m = 0.002\n\n[parallel_jaw]\nmax_opening_m = 0.08\npad_radius_m = 0.006\npalm_width_m = 0.03\n";
        let model = GripperModel::parse(text, "mine.toml").unwrap();
        assert_eq!(model.cup.radius_m, 0.0075);
        assert_eq!(model.cup.vacuum_pa, 80_000.0);
        assert_eq!(model.cup.cone_stiffness_n_per_m, 50.0);
        assert!((model.cup.max_stretch_m() - 0.002).abs() < 1e-12);
        assert_eq!(model.jaw.max_width_m, 0.08);
        assert!((model.jaw.pad_torsion_radius_m - 0.004).abs() < 1e-12);
        assert_eq!(model.jaw.palm_width_m, 0.03);
        // Untouched keys keep their defaults.
        assert_eq!(model.cup.height_m, SuctionCup::default().height_m);
        assert_eq!(model.jaw.grip_force_n, JawConfig::default().grip_force_n);
        let back = GripperModel::parse(&model.to_toml(), "written.toml").unwrap();
        for (a, b) in back.values().iter().zip(model.values()) {
            assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
        }
        assert_eq!(GripperModel::from_values(&model.values()), model);
        assert_ne!(model.hash(), GripperModel::default().hash());
    }

    #[test]
    fn the_shipped_dexnet_cup_is_the_default_cup_at_dexnets_radius() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/grippers/dexnet_suction.toml");
        let model = GripperModel::load(&path).unwrap();
        // 15 mm across, the cup of the Dex-Net 3.0 dataset's labels; nothing else changed.
        assert_eq!(model.cup.radius_m, 0.0075);
        let default_cup = SuctionCup {
            radius_m: 0.0075,
            ..SuctionCup::default()
        };
        assert_eq!(model.cup, default_cup);
        assert_eq!(model.jaw, JawConfig::default());
        assert_ne!(model.hash(), GripperModel::default().hash());
    }

    #[test]
    fn the_tool_section_shapes_the_collision_check_but_not_the_hash() {
        let text = "[tool]\nshaft_length_m = 0.12\ntool_radius_m = 0.05\ncontact_clearance_m = 0\n";
        let model = GripperModel::parse(text, "tool.toml").unwrap();
        assert_eq!(model.tool.shaft_length_m, 0.12);
        assert_eq!(model.tool.tool_radius_m, 0.05);
        assert_eq!(model.tool.contact_clearance_m, 0.0);
        assert_eq!(
            model.tool.flange_radius_m,
            ToolGeometry::default().flange_radius_m
        );
        assert_eq!(model.hash(), GripperModel::default().hash());
        let back = GripperModel::parse(&model.to_toml(), "written.toml").unwrap();
        assert_eq!(back.tool, model.tool);
        let e = GripperModel::parse("[tool]\nshaft_radius_m = 0\n", "zero.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("zero.toml") && e.contains("tool.shaft_radius_m"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_the_file_and_the_key() {
        let e = GripperModel::parse("[suction]\ncup_radious_m = 0.01\n", "typo.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("typo.toml") && e.contains("cup_radious_m"),
            "{e}"
        );
        let e = GripperModel::parse("[suction]\nvacuum_pa = -5\n", "neg.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("neg.toml: field `suction.vacuum_pa`: is -5"),
            "{e}"
        );
        let e = GripperModel::parse("[parallel_jaw]\nmin_opening_m = 0.06\n", "jaw.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("min_opening_m") && e.contains("below max_opening_m"),
            "{e}"
        );
        let e = GripperModel::parse("[suction]\ncup_radius_m = \"big\"\n", "type.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("type.toml") && e.contains("cup_radius_m"), "{e}");
    }

    #[test]
    fn a_dimension_beyond_a_metre_is_refused_by_its_key() {
        for (section, key) in [
            ("parallel_jaw", "max_opening_m"),
            ("parallel_jaw", "finger_length_m"),
            ("suction", "cup_radius_m"),
            ("tool", "shaft_length_m"),
        ] {
            let text = format!("[{section}]\n{key} = 1e9\n");
            let e = GripperModel::parse(&text, "huge.toml")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("{section}.{key}")) && e.contains("at most 1 m"),
                "{e}"
            );
        }
        // A metre itself, and forces of any size, are taken.
        assert!(GripperModel::parse("[tool]\nshaft_length_m = 1.0\n", "m.toml").is_ok());
        assert!(GripperModel::parse("[parallel_jaw]\ngrip_force_n = 5000\n", "f.toml").is_ok());
    }
}
