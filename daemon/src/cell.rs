//! The work cell: fixed frames between tracker, robot and camera, and the selector's knobs,
//! read from a TOML cell file.
//!
//! The chain (DESIGN §2): `object_from_tracker = object_from_camera · camera_from_robot ·
//! robot_from_tracker`; a grasp goes to the robot as `robot_from_camera · camera_from_object`.
//!
//! ```toml
//! object_id = 1                    # the candidate store must carry the same
//! mesh_hash = "9f2c…"              # optional: refuse stores of another mesh (16 hex digits)
//! epsilon_m = 0.05                 # radius of the largest graspable size (m)
//! gripper = "suction"              # suction | parallel-jaw | both
//! gripper_config = "gripper.toml"  # optional: the gripper file (relative to this file);
//!                                  # stores of another gripper are refused
//! alternatives = 4                 # alternatives published besides the best (0..=4)
//! approach_distance_m = 0.10       # pre-grasp: this far behind the grasp on its approach (m)
//! retreat_distance_m = 0.10        # retreat: this far back along the approach (m)
//! preferred_tool_orientation = [0.0, 1.0, 0.0, 0.0]  # optional: robot_from_tool [x, y, z, w]
//!                                  # the wrist likes; of a grasp's symmetric copies the
//!                                  # selector previews the one closest to it
//! part_mesh = "part.obj"           # optional: the part's mesh (relative to this file), so
//!                                  # the approach check refuses grasps the tool would reach
//!                                  # through the part; it must be the store's mesh
//! [table]                          # optional: the table plane, robot frame
//! point_in_robot = [0.55, 0.0, 0.0]
//! normal_in_robot = [0.0, 0.0, 1.0]  # towards the free side
//! [bin]                            # optional: a bin the part lies in
//! inner_size_m = [0.16, 0.12, 0.06]  # inner length (x), width (y), depth (m)
//! wall_thickness_m = 0.005
//! [bin.robot_from_bin]             # origin at the inner floor's centre, z up out of the bin
//! translation = [0.55, 0.0, 0.0]
//! quaternion = [0.0, 0.0, 0.0, 1.0]
//! [robot_from_tracker]             # each pose: translation (m) and quaternion [x, y, z, w]
//! translation = [0.55, 0.0, 0.0]
//! quaternion = [0.0, 0.0, 1.0, 0.0]
//! [robot_from_camera]
//! …
//! [default_camera_from_object]     # used until a pose detector publishes ObjectPose
//! …
//! [camera]                         # work-cell camera intrinsics (px)
//! fx = 552.5
//! fy = 552.5
//! cx = 255.5
//! cy = 191.75
//! width = 516
//! height = 386
//! ```

use crate::library::ApproachRetreat;
use base::frames::{pose_from_parts, pose_to_parts, Pose};
use grasp::DEFAULT_EPSILON_M;
use grasp::{BinBox, CellObstacles, TablePlane};
use grasp::{GripperModel, Intrinsics};
use nalgebra::{Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use shm_types::{Gripper, Grippers, MAX_ALTERNATIVES};
use std::path::Path;

/// A work cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Part identifier the candidate store must carry.
    pub object_id: u32,
    /// Mesh hash the candidate store must carry, when the cell names one.
    pub mesh_hash: Option<u64>,
    /// Tracker (lighthouse world) frame in the robot base frame.
    pub robot_from_tracker: Pose,
    /// Work-cell camera in the robot base frame.
    pub robot_from_camera: Pose,
    /// Part in the camera frame until an `ObjectPose` arrives.
    pub default_camera_from_object: Pose,
    /// Work-cell camera intrinsics (px).
    pub camera: Intrinsics,
    /// ε (m): radius of the largest graspable size.
    pub epsilon_m: f64,
    /// Allowed grippers.
    pub grippers: Grippers,
    /// Alternatives published besides the best grasp (≤ `MAX_ALTERNATIVES`).
    pub alternatives: usize,
    /// Distances of every grasp's pre-grasp and retreat positions behind it (m).
    pub approach_retreat: ApproachRetreat,
    /// The gripper file the cell names, as written there (relative to the cell file).
    pub gripper_config: Option<String>,
    /// The gripper: from `gripper_config`, or the built-in one.
    pub gripper: GripperModel,
    /// The part's mesh file the cell names, as written there (relative to the cell file).
    pub part_mesh: Option<String>,
    /// The table and the bin, robot frame.
    pub obstacles: CellObstacles,
    /// The tool orientation (`robot_from_tool`) the wrist likes: of a grasp's symmetric
    /// copies the selector previews the one closest to it; `None` keeps the stored one.
    pub preferred_tool_orientation: Option<UnitQuaternion<f64>>,
}

/// Errors reading a cell file; each names the file and the field.
pub type CellError = files::ConfigError;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseEntry {
    translation: [f64; 3],
    quaternion: [f64; 4],
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraEntry {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableEntry {
    point_in_robot: [f64; 3],
    normal_in_robot: [f64; 3],
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BinEntry {
    inner_size_m: [f64; 3],
    wall_thickness_m: f64,
    robot_from_bin: PoseEntry,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CellFile {
    object_id: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mesh_hash: Option<String>,
    #[serde(default = "default_epsilon")]
    epsilon_m: f64,
    #[serde(default = "default_gripper")]
    gripper: String,
    #[serde(default = "default_alternatives")]
    alternatives: usize,
    #[serde(default = "default_approach_distance")]
    approach_distance_m: f64,
    #[serde(default = "default_retreat_distance")]
    retreat_distance_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gripper_config: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    preferred_tool_orientation: Option<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    part_mesh: Option<String>,
    robot_from_tracker: PoseEntry,
    robot_from_camera: PoseEntry,
    default_camera_from_object: PoseEntry,
    camera: CameraEntry,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    table: Option<TableEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bin: Option<BinEntry>,
}

fn default_epsilon() -> f64 {
    DEFAULT_EPSILON_M
}

fn default_gripper() -> String {
    "suction".into()
}

fn default_alternatives() -> usize {
    MAX_ALTERNATIVES
}

fn default_approach_distance() -> f64 {
    ApproachRetreat::default().approach_m
}

fn default_retreat_distance() -> f64 {
    ApproachRetreat::default().retreat_m
}

fn pose_entry(pose: &Pose) -> PoseEntry {
    let (translation, quaternion) = pose_to_parts(pose);
    PoseEntry {
        translation,
        quaternion,
    }
}

impl Cell {
    /// The demo cell: tracker origin at the table centre (z up); the part lies there turned
    /// 20° about z; the robot base stands 0.55 m away on the tracker's +x axis facing the
    /// table; the camera looks straight down from 0.75 m.
    pub fn demo() -> Self {
        let tracker_from_object = Pose::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 20f64.to_radians()),
        );
        let tracker_from_robot = Pose::from_parts(
            Translation3::new(0.55, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), core::f64::consts::PI),
        );
        let camera_axes =
            Rotation3::from_basis_unchecked(&[Vector3::x(), -Vector3::y(), -Vector3::z()]);
        let tracker_from_camera = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.75),
            UnitQuaternion::from_rotation_matrix(&camera_axes),
        );
        let robot_from_tracker = tracker_from_robot.inverse();
        Self {
            object_id: 1,
            mesh_hash: None,
            robot_from_tracker,
            robot_from_camera: robot_from_tracker * tracker_from_camera,
            default_camera_from_object: tracker_from_camera.inverse() * tracker_from_object,
            camera: Intrinsics::PHOXI,
            epsilon_m: DEFAULT_EPSILON_M,
            grippers: Grippers::Suction,
            alternatives: MAX_ALTERNATIVES,
            approach_retreat: ApproachRetreat::default(),
            gripper_config: None,
            gripper: GripperModel::default(),
            part_mesh: None,
            obstacles: CellObstacles::default(),
            preferred_tool_orientation: None,
        }
    }

    /// The demo cell with the demo's table (the tracker's z = 0 plane) and a bin on it,
    /// 200 × 100 mm inside and 125 mm deep with 5 mm walls, turned with the part, which has
    /// slid against the bin's −x end: 5 mm between the test block's chamfered end and the
    /// wall, 35 mm at each side. Over a grasp on the 40 mm high top face the suction tool's
    /// flange (25 mm radius) sits 120–130 mm above the floor, across the rim: it meets that
    /// wall over the top face's last 20 mm.
    pub fn demo_with_bin() -> Self {
        let cell = Self::demo();
        let robot_from_part = cell.robot_from_camera * cell.default_camera_from_object;
        let robot_from_bin = robot_from_part * Translation3::new(0.0575, 0.0, 0.0);
        Self {
            obstacles: CellObstacles {
                table: Some(TablePlane {
                    point_in_robot: Point3::from(robot_from_part.translation.vector),
                    normal_in_robot: robot_from_part.rotation * Vector3::z(),
                }),
                bin: Some(BinBox {
                    robot_from_bin,
                    inner_size_m: [0.2, 0.1, 0.125],
                    wall_thickness_m: 0.005,
                }),
            },
            ..cell
        }
    }

    /// `tracker_from_object` for a given `camera_from_object`.
    pub fn tracker_from_object(&self, camera_from_object: &Pose) -> Pose {
        self.robot_from_tracker.inverse() * self.robot_from_camera * camera_from_object
    }

    /// Reads and validates a cell file.
    pub fn load(path: &Path) -> Result<Self, CellError> {
        let name = path.display().to_string();
        let text = files::read_text_bounded(path, files::CONFIG_LIMIT).map_err(|source| {
            CellError::Io {
                path: name.clone(),
                source,
            }
        })?;
        Self::parse(&text, &name)
    }

    /// Parses and validates cell TOML; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> Result<Self, CellError> {
        let file: CellFile = toml::from_str(text).map_err(|e| CellError::Syntax {
            path: name.to_string(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        let invalid = |field: &str, message: String| CellError::Invalid {
            path: name.to_string(),
            field: field.to_string(),
            message,
        };
        let pose = |field: &str, entry: &PoseEntry| -> Result<Pose, CellError> {
            if entry
                .translation
                .iter()
                .chain(&entry.quaternion)
                .any(|v| !v.is_finite())
            {
                return Err(invalid(
                    field,
                    "translation and quaternion must be finite numbers".into(),
                ));
            }
            let norm = entry.quaternion.iter().map(|v| v * v).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > 1e-6 {
                return Err(invalid(
                    &format!("{field}.quaternion"),
                    format!("has norm {norm}; it must be a unit quaternion [x, y, z, w]"),
                ));
            }
            Ok(pose_from_parts(entry.translation, entry.quaternion))
        };
        if !(file.epsilon_m.is_finite() && file.epsilon_m > 0.0 && file.epsilon_m <= 1.0) {
            return Err(invalid(
                "epsilon_m",
                format!("is {}; it must lie in (0, 1] m", file.epsilon_m),
            ));
        }
        let grippers = Grippers::parse(&file.gripper).ok_or_else(|| {
            invalid(
                "gripper",
                format!(
                    "is `{}`; expected suction, parallel-jaw or both",
                    file.gripper
                ),
            )
        })?;
        if file.alternatives > MAX_ALTERNATIVES {
            return Err(invalid(
                "alternatives",
                format!("is {}; at most {MAX_ALTERNATIVES}", file.alternatives),
            ));
        }
        for (field, value) in [
            ("approach_distance_m", file.approach_distance_m),
            ("retreat_distance_m", file.retreat_distance_m),
        ] {
            if !ApproachRetreat::RANGE_M.contains(&value) {
                return Err(invalid(
                    field,
                    format!("is {value}; it must lie in [0, 1] m"),
                ));
            }
        }
        let mesh_hash = match &file.mesh_hash {
            None => None,
            Some(hex) => Some(u64::from_str_radix(hex, 16).map_err(|_| {
                invalid("mesh_hash", format!("`{hex}` is not 16 hexadecimal digits"))
            })?),
        };
        let c = &file.camera;
        let camera = Intrinsics {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
        };
        if ![c.fx, c.fy, c.cx, c.cy].iter().all(|v| v.is_finite())
            || c.fx <= 0.0
            || c.fy <= 0.0
            || c.width == 0
            || c.height == 0
        {
            return Err(invalid(
                "camera",
                "fx, fy must be positive, cx, cy finite, width and height non-zero".into(),
            ));
        }
        let gripper = match &file.gripper_config {
            None => GripperModel::default(),
            Some(relative) => {
                let folder = Path::new(name).parent().unwrap_or(Path::new(""));
                GripperModel::load(&folder.join(relative))
                    .map_err(|e| invalid("gripper_config", e.to_string()))?
            }
        };
        let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
        let table = match &file.table {
            None => None,
            Some(t) => {
                let normal = Vector3::from(t.normal_in_robot);
                if !finite(&t.point_in_robot) || !finite(&t.normal_in_robot) || normal.norm() < 1e-9
                {
                    return Err(invalid(
                        "table",
                        "point_in_robot must be finite and normal_in_robot a finite non-zero vector".into(),
                    ));
                }
                Some(TablePlane {
                    point_in_robot: Point3::from(t.point_in_robot),
                    normal_in_robot: normal.normalize(),
                })
            }
        };
        let bin = match &file.bin {
            None => None,
            Some(b) => {
                if !(finite(&b.inner_size_m) && b.inner_size_m.iter().all(|&v| v > 0.0)) {
                    return Err(invalid(
                        "bin.inner_size_m",
                        format!(
                            "is {:?}; each size must be finite and > 0 m",
                            b.inner_size_m
                        ),
                    ));
                }
                if !(b.wall_thickness_m.is_finite() && b.wall_thickness_m > 0.0) {
                    return Err(invalid(
                        "bin.wall_thickness_m",
                        format!("is {}; it must be finite and > 0 m", b.wall_thickness_m),
                    ));
                }
                Some(BinBox {
                    robot_from_bin: pose("bin.robot_from_bin", &b.robot_from_bin)?,
                    inner_size_m: b.inner_size_m,
                    wall_thickness_m: b.wall_thickness_m,
                })
            }
        };
        let preferred_tool_orientation = match file.preferred_tool_orientation {
            None => None,
            Some(q) => {
                let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                if !q.iter().all(|v| v.is_finite()) || (norm - 1.0).abs() > 1e-6 {
                    return Err(invalid(
                        "preferred_tool_orientation",
                        format!("is {q:?}; it must be a unit quaternion [x, y, z, w]"),
                    ));
                }
                Some(pose_from_parts([0.0; 3], q).rotation)
            }
        };
        Ok(Self {
            object_id: file.object_id,
            mesh_hash,
            robot_from_tracker: pose("robot_from_tracker", &file.robot_from_tracker)?,
            robot_from_camera: pose("robot_from_camera", &file.robot_from_camera)?,
            default_camera_from_object: pose(
                "default_camera_from_object",
                &file.default_camera_from_object,
            )?,
            camera,
            epsilon_m: file.epsilon_m,
            grippers,
            alternatives: file.alternatives,
            approach_retreat: ApproachRetreat {
                approach_m: file.approach_distance_m,
                retreat_m: file.retreat_distance_m,
            },
            gripper_config: file.gripper_config,
            gripper,
            part_mesh: file.part_mesh,
            obstacles: CellObstacles { table, bin },
            preferred_tool_orientation,
        })
    }

    /// The cell as TOML.
    pub fn to_toml(&self) -> String {
        let k = &self.camera;
        let file = CellFile {
            object_id: self.object_id,
            mesh_hash: self.mesh_hash.map(|h| format!("{h:016x}")),
            epsilon_m: self.epsilon_m,
            gripper: self.grippers.name().into(),
            alternatives: self.alternatives,
            approach_distance_m: self.approach_retreat.approach_m,
            retreat_distance_m: self.approach_retreat.retreat_m,
            gripper_config: self.gripper_config.clone(),
            preferred_tool_orientation: self.preferred_tool_orientation.map(|q| {
                let (_, xyzw) = pose_to_parts(&Pose::from_parts(Default::default(), q));
                xyzw
            }),
            part_mesh: self.part_mesh.clone(),
            robot_from_tracker: pose_entry(&self.robot_from_tracker),
            robot_from_camera: pose_entry(&self.robot_from_camera),
            default_camera_from_object: pose_entry(&self.default_camera_from_object),
            camera: CameraEntry {
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
                width: k.width,
                height: k.height,
            },
            table: self.obstacles.table.map(|t| TableEntry {
                point_in_robot: t.point_in_robot.into(),
                normal_in_robot: t.normal_in_robot.into(),
            }),
            bin: self.obstacles.bin.map(|b| BinEntry {
                inner_size_m: b.inner_size_m,
                wall_thickness_m: b.wall_thickness_m,
                robot_from_bin: pose_entry(&b.robot_from_bin),
            }),
        };
        format!(
            "# Pinpoint work cell (see daemon/src/cell.rs for every field)\n{}",
            toml::to_string(&file).unwrap_or_default()
        )
    }

    /// Rewrites the cell file text `text` (named `name` in errors) with `robot_from_tracker`
    /// replaced, keeping every other line and comment; the result is validated.
    pub fn with_robot_from_tracker(
        text: &str,
        name: &str,
        robot_from_tracker: &Pose,
    ) -> Result<String, CellError> {
        let mut document: toml_edit::DocumentMut =
            text.parse()
                .map_err(|e: toml_edit::TomlError| CellError::Syntax {
                    path: name.to_string(),
                    message: e.to_string().trim_end().replace('\n', " "),
                })?;
        let (translation, quaternion) = pose_to_parts(robot_from_tracker);
        let array = |values: &[f64]| {
            let mut a = toml_edit::Array::new();
            for v in values {
                a.push(*v);
            }
            toml_edit::value(a)
        };
        let entry = document
            .entry("robot_from_tracker")
            .or_insert(toml_edit::table());
        let Some(table) = entry.as_table_like_mut() else {
            return Err(CellError::Invalid {
                path: name.to_string(),
                field: "robot_from_tracker".into(),
                message: "is not a table".into(),
            });
        };
        table.insert("translation", array(&translation));
        table.insert("quaternion", array(&quaternion));
        let updated = document.to_string();
        Self::parse(&updated, name)?;
        Ok(updated)
    }

    /// The part's mesh file the cell names, resolved against the cell file at `cell_path`.
    pub fn part_mesh_path(&self, cell_path: &Path) -> Option<std::path::PathBuf> {
        let folder = cell_path.parent().unwrap_or(Path::new(""));
        self.part_mesh
            .as_ref()
            .map(|relative| folder.join(relative))
    }

    /// Checks that a candidate store belongs to this cell's part (id, and mesh when named).
    pub fn check_store(&self, store_object_id: u32, store_mesh_hash: u64) -> Result<(), String> {
        if store_object_id != self.object_id {
            return Err(format!(
                "the candidates are of part {store_object_id}, but the cell holds part {}",
                self.object_id
            ));
        }
        if let Some(hash) = self.mesh_hash {
            if hash != store_mesh_hash {
                return Err(format!("the candidates were computed from mesh {store_mesh_hash:016x}, but the cell's part has mesh {hash:016x}; re-run `pinpoint precompute` on the right mesh"));
            }
        }
        Ok(())
    }

    /// Checks that the store was computed for the cell's gripper (the same
    /// [`GripperModel::hash`]).
    pub fn check_gripper(&self, store_gripper: &GripperModel) -> Result<(), String> {
        if store_gripper.hash() == self.gripper.hash() {
            return Ok(());
        }
        let describe = |g: &GripperModel| {
            format!(
                "cup radius {:.1} mm, vacuum {:.0} kPa, jaw opening {:.1} mm, hash {:016x}",
                g.cup.radius_m * 1e3,
                g.cup.vacuum_pa * 1e-3,
                g.jaw.max_width_m * 1e3,
                g.hash()
            )
        };
        let source = match &self.gripper_config {
            Some(file) => format!("`{file}`"),
            None => "the built-in gripper (the cell names no gripper_config)".into(),
        };
        Err(format!(
            "the store was computed for another gripper ({}) than the cell's {source} ({}); re-run `pinpoint precompute` with `--gripper-config` for the cell's gripper",
            describe(store_gripper),
            describe(&self.gripper)
        ))
    }

    /// Checks that the store's candidates (their grippers, one per candidate) include one
    /// the cell allows; else every preview would be empty.
    pub fn check_grippers(&self, grippers: &[Gripper]) -> Result<(), String> {
        let held = grippers.iter().fold(0u32, |mask, g| mask | g.bit());
        if held & self.grippers.mask() == 0 {
            let name = |set: Option<Grippers>| match set {
                None => "no",
                Some(Grippers::Both) => "suction and parallel-jaw",
                Some(set) => set.name(),
            };
            return Err(format!(
                "the cell's gripper is {} but the store holds {} candidates: no preview could ever have a grasp; precompute with `--gripper` for it, or change the cell",
                name(Some(self.grippers)),
                name(Grippers::from_mask(held))
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn demo_chain_puts_the_part_at_the_tracker_origin() {
        let cell = Cell::demo();
        let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
        assert!(tracker_from_object.translation.vector.norm() < 1e-12);
        assert!((tracker_from_object.rotation.angle() - 20f64.to_radians()).abs() < 1e-12);
        // The robot sees the part 0.55 m in front of it.
        let p = cell.robot_from_camera * cell.default_camera_from_object * Point3::origin();
        assert!((p - Point3::new(0.55, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn toml_round_trips() {
        let mut cell = Cell::demo();
        cell.mesh_hash = Some(0xfeed_beef_0000_1234);
        cell.alternatives = 2;
        cell.approach_retreat = ApproachRetreat {
            approach_m: 0.05,
            retreat_m: 0.25,
        };
        let back = Cell::parse(&cell.to_toml(), "cell.toml").unwrap();
        assert_eq!(back.approach_retreat, cell.approach_retreat);
        assert_eq!(back.object_id, cell.object_id);
        assert_eq!(back.mesh_hash, cell.mesh_hash);
        assert_eq!(back.alternatives, 2);
        assert_eq!(back.grippers, cell.grippers);
        for (a, b) in [
            (&back.robot_from_camera, &cell.robot_from_camera),
            (&back.robot_from_tracker, &cell.robot_from_tracker),
            (
                &back.default_camera_from_object,
                &cell.default_camera_from_object,
            ),
        ] {
            assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        }
    }

    #[test]
    fn the_bin_the_table_and_the_part_mesh_round_trip_and_bad_ones_are_named() {
        let mut cell = Cell::demo_with_bin();
        cell.part_mesh = Some("part.obj".into());
        cell.preferred_tool_orientation = Some(UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            core::f64::consts::PI,
        ));
        let text = cell.to_toml();
        let back = Cell::parse(&text, "cells/bin.toml").unwrap();
        let turn = back.preferred_tool_orientation.unwrap();
        assert!(turn.angle_to(&cell.preferred_tool_orientation.unwrap()) < 1e-9);
        let e = Cell::parse(
            &text.replace(
                "preferred_tool_orientation = [",
                "preferred_tool_orientation = [0.5, ",
            ),
            "q.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("preferred_tool_orientation"), "{e}");
        assert_eq!(back.part_mesh.as_deref(), Some("part.obj"));
        assert_eq!(
            back.part_mesh_path(Path::new("cells/bin.toml")),
            Some(std::path::PathBuf::from("cells/part.obj"))
        );
        let (bin, want) = (back.obstacles.bin.unwrap(), cell.obstacles.bin.unwrap());
        assert_eq!(bin.inner_size_m, want.inner_size_m);
        assert_eq!(bin.wall_thickness_m, want.wall_thickness_m);
        let offset = bin.robot_from_bin.translation.vector - want.robot_from_bin.translation.vector;
        assert!(offset.norm() < 1e-12);
        assert!(
            bin.robot_from_bin
                .rotation
                .angle_to(&want.robot_from_bin.rotation)
                < 1e-9
        );
        let table = back.obstacles.table.unwrap();
        assert!((table.normal_in_robot - Vector3::z()).norm() < 1e-9);
        // The demo's part rests on the table: the tracker's origin in the robot frame.
        assert!((table.point_in_robot - Point3::new(0.55, 0.0, 0.0)).norm() < 1e-9);
        // Bad values name their field.
        for (from, to, field) in [
            (
                "wall_thickness_m = 0.005",
                "wall_thickness_m = 0.0",
                "bin.wall_thickness_m",
            ),
            (
                "inner_size_m = [0.2, 0.1, 0.125]",
                "inner_size_m = [0.2, -0.1, 0.125]",
                "bin.inner_size_m",
            ),
            (
                "normal_in_robot = [0.0, 0.0, 1.0]",
                "normal_in_robot = [0.0, 0.0, 0.0]",
                "table",
            ),
        ] {
            assert!(text.contains(from), "{from} not in\n{text}");
            let e = Cell::parse(&text.replace(from, to), "bin.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains("bin.toml") && e.contains(field), "{e}");
        }
    }

    #[test]
    fn errors_name_the_field() {
        let good = Cell::demo().to_toml();
        let cases = [
            (
                good.replace("epsilon_m = 0.05", "epsilon_m = -1.0"),
                "epsilon_m",
            ),
            (
                good.replace("gripper = \"suction\"", "gripper = \"magnet\""),
                "gripper",
            ),
            (
                good.replace("alternatives = 4", "alternatives = 9"),
                "alternatives",
            ),
            (good.replace("fx = 552.5", "fx = nan"), "camera"),
            (
                good.replace("approach_distance_m = 0.1", "approach_distance_m = -0.1"),
                "approach_distance_m",
            ),
            (
                good.replace("retreat_distance_m = 0.1", "retreat_distance_m = 2.0"),
                "retreat_distance_m",
            ),
        ];
        assert!(good.contains("approach_distance_m = 0.1\n"), "{good}");
        for (text, field) in cases {
            let e = Cell::parse(&text, "cell.toml").unwrap_err().to_string();
            assert!(e.starts_with("cell.toml:") && e.contains(field), "{e}");
        }
        let bad_quaternion = good.replacen("quaternion = [", "quaternion = [0.5, ", 1);
        let e = Cell::parse(&bad_quaternion, "cell.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cell.toml"), "{e}");
        let missing = good.replace("object_id = 1\n", "");
        let e = Cell::parse(&missing, "cell.toml").unwrap_err().to_string();
        assert!(e.contains("object_id"), "{e}");
    }

    #[test]
    fn a_cell_names_its_gripper_file_and_refuses_stores_of_another_gripper() {
        let dir =
            std::env::temp_dir().join(format!("pinpoint-cell-gripper-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("cup.toml"), "[suction]\ncup_radius_m = 0.0075\n").unwrap();
        let mut cell = Cell::demo();
        cell.gripper_config = Some("cup.toml".into());
        let path = dir.join("cell.toml");
        std::fs::write(&path, cell.to_toml()).unwrap();
        // Resolved beside the cell file, wherever the process runs.
        let loaded = Cell::load(&path).unwrap();
        assert_eq!(loaded.gripper.cup.radius_m, 0.0075);
        assert_eq!(loaded.gripper_config.as_deref(), Some("cup.toml"));
        assert!(loaded.check_gripper(&loaded.gripper).is_ok());
        let e = loaded.check_gripper(&GripperModel::default()).unwrap_err();
        assert!(
            e.contains("cup radius 10.0 mm")
                && e.contains("cup radius 7.5 mm")
                && e.contains("`cup.toml`"),
            "{e}"
        );
        // The built-in gripper refuses a store of the 7.5 mm cup, naming where it looked.
        let e = Cell::demo().check_gripper(&loaded.gripper).unwrap_err();
        assert!(e.contains("built-in gripper"), "{e}");
        // A gripper file that is not there or not right: the cell's field is named.
        std::fs::write(dir.join("cup.toml"), "[suction]\ncup_radius_m = -1\n").unwrap();
        let e = Cell::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("gripper_config") && e.contains("cup_radius_m"),
            "{e}"
        );
        std::fs::remove_file(dir.join("cup.toml")).unwrap();
        let e = Cell::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("gripper_config") && e.contains("cup.toml"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn stores_of_another_part_are_refused() {
        let mut cell = Cell::demo();
        assert!(cell.check_store(1, 42).is_ok());
        assert!(cell.check_store(2, 42).unwrap_err().contains("part 2"));
        cell.mesh_hash = Some(7);
        assert!(cell.check_store(1, 42).unwrap_err().contains("mesh"));
    }
}
