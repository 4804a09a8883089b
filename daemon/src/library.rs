//! The part's grasp library: every taught grasp, appended atomically.
//!
//! The file is one JSON document. A commit rewrites it whole into a temporary file beside
//! it, fsyncs it, renames it over the old one and fsyncs the directory, so a crash at any
//! point leaves either the old or the new library, never a torn one, and history is never
//! dropped.
//!
//! Several writers may share one library (two selectors on different prefixes, say): an
//! append takes an exclusive `flock` on the lock file beside the library (`.NAME.lock`),
//! re-reads the library under it, appends and writes, so no writer's copy overwrites
//! another's grasps.
//!
//! Every grasp has a stable id, given at its commit and never reused, and a priority: the
//! order a robot tries the grasps in, lowest first. A new grasp goes after the others
//! (order of teaching); `pinpoint grasps set-priority` changes it. Version 1 files, which
//! had neither, read as ids and priorities in teaching order and are written back as
//! version 2.

use anyhow::{bail, Context, Result};
use base::frames::pose_from_parts;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::json;
use shm_types::{Gripper, TaughtGrasp};
use std::path::Path;

/// The largest priority `grasps set-priority` gives: a new grasp gets one more than the
/// largest, so a priority of `u32::MAX` would have been inherited by every grasp taught
/// after it (they would all tie, in no order).
pub const MAX_PRIORITY: u32 = 1_000_000;

/// Format tag of the library file.
pub const FORMAT: &str = "pinpoint-grasp-library";

/// Format version this build writes (it reads this and version 1).
pub const VERSION: u32 = 2;

/// Format tag of the export document (`pinpoint grasps export`).
pub const EXPORT_FORMAT: &str = "pinpoint-grasp-export";

/// Version of the export document; its JSON schema is `schema/grasp-export.schema.json`.
pub const EXPORT_VERSION: u32 = 3;

/// Farthest a taught position may be from the part's or the robot's origin (m).
const MAX_POSITION_M: f64 = 100.0;

/// The wall clock now (s since the Unix epoch), the time a commit records; 0 if the clock
/// is before the epoch.
pub fn unix_time_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// One taught grasp, object frame unless named otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaughtEntry {
    /// Stable id: given at the commit, never reused in this library (absent in version 1).
    #[serde(default)]
    pub id: u64,
    /// Priority: lower is tried first (absent in version 1).
    #[serde(default)]
    pub priority: u32,
    /// Host time of the commit (ns, monotonic) — orders entries of one run.
    pub t_commit_ns: u64,
    /// Wall-clock time of the commit (s since the Unix epoch).
    pub unix_time_s: f64,
    /// Gripper, as [`Gripper::name`] spells it (`suction`, `parallel_jaw`).
    pub gripper: String,
    /// Contact point (m, object frame).
    pub position_in_object: [f64; 3],
    /// `object_from_grasp` quaternion [x, y, z, w].
    pub quaternion_object_from_grasp: [f64; 4],
    /// Contact point (m, robot base frame) at commit time.
    pub position_in_robot: [f64; 3],
    /// `robot_from_grasp` quaternion [x, y, z, w] at commit time.
    pub quaternion_robot_from_grasp: [f64; 4],
    /// Jaw opening (m), 0 for suction.
    pub width_m: f64,
    /// The operator's guess P, the tip in the object frame (m).
    pub guess_in_object: [f64; 3],
    /// Quality Q.
    pub quality: f64,
    /// Distance from guess to grasp (m).
    pub distance_m: f64,
    /// UGM.
    pub ugm: f64,
    /// View the candidate came from.
    pub view: u32,
    /// Pixel (u, v) in that view.
    pub pixel_uv: [f32; 2],
    /// Distance of the pre-grasp position behind the grasp at the commit (m; the cell's),
    /// absent for grasps taught before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach_distance_m: Option<f64>,
    /// Distance of the retreat position behind the grasp at the commit (m), or absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retreat_distance_m: Option<f64>,
}

impl TaughtEntry {
    /// The library entry of a commit the selector made, at wall-clock `unix_time_s`.
    pub fn from_taught(taught: &TaughtGrasp, unix_time_s: f64) -> Self {
        let g = &taught.grasp;
        Self {
            id: 0,
            priority: 0,
            t_commit_ns: taught.t_commit_ns,
            unix_time_s,
            gripper: Gripper::from_code(g.gripper)
                .map_or("unknown", Gripper::name)
                .to_string(),
            position_in_object: g.position_in_object,
            quaternion_object_from_grasp: g.quaternion_object_from_grasp,
            position_in_robot: g.position_in_robot,
            quaternion_robot_from_grasp: g.quaternion_robot_from_grasp,
            width_m: g.width_m,
            guess_in_object: taught.guess_in_object,
            quality: g.quality,
            distance_m: g.distance_m,
            ugm: g.ugm,
            view: g.view,
            pixel_uv: g.pixel_uv,
            approach_distance_m: Some(distance(g.pre_grasp_in_object, g.position_in_object)),
            retreat_distance_m: Some(distance(g.retreat_in_object, g.position_in_object)),
        }
    }

    /// The pre-grasp and retreat distances of the commit, 0.1 m where not recorded.
    pub fn approach_retreat(&self) -> ApproachRetreat {
        let default = ApproachRetreat::default();
        ApproachRetreat {
            approach_m: self.approach_distance_m.unwrap_or(default.approach_m),
            retreat_m: self.retreat_distance_m.unwrap_or(default.retreat_m),
        }
    }

    /// Checks that the entry is physically plausible: a known gripper, finite positions
    /// within 100 m, unit quaternions, quality and UGM in 0..1, a width in 0..1 m.
    pub fn check(&self) -> std::result::Result<(), String> {
        if Gripper::from_name(&self.gripper).is_none() {
            let names: Vec<&str> = Gripper::ALL.iter().map(|g| g.name()).collect();
            return Err(format!(
                "gripper `{}` is not one of {}",
                self.gripper.escape_default(),
                names.join(", ")
            ));
        }
        for (field, p) in [
            ("position_in_object", self.position_in_object),
            ("position_in_robot", self.position_in_robot),
            ("guess_in_object", self.guess_in_object),
        ] {
            let norm = p.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() || norm > MAX_POSITION_M {
                return Err(format!(
                    "{field} {p:?} is not a position within {MAX_POSITION_M} m"
                ));
            }
        }
        for (field, q) in [
            (
                "quaternion_object_from_grasp",
                self.quaternion_object_from_grasp,
            ),
            (
                "quaternion_robot_from_grasp",
                self.quaternion_robot_from_grasp,
            ),
        ] {
            let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() || (norm - 1.0).abs() > 1e-4 {
                return Err(format!(
                    "{field} {q:?} has norm {norm}; it must be a unit quaternion"
                ));
            }
        }
        for (field, v) in [("quality", self.quality), ("ugm", self.ugm)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{field} {v} is outside 0..1"));
            }
        }
        if !(0.0..=1.0).contains(&self.width_m) {
            return Err(format!("width_m {} is outside 0..1 m", self.width_m));
        }
        for (field, value) in [
            ("approach_distance_m", self.approach_distance_m),
            ("retreat_distance_m", self.retreat_distance_m),
        ] {
            if value.is_some_and(|v| !ApproachRetreat::RANGE_M.contains(&v)) {
                return Err(format!("{field} {value:?} is outside 0..1 m"));
            }
        }
        if !self.distance_m.is_finite() || self.distance_m < 0.0 {
            return Err(format!(
                "distance_m {} must be finite and ≥ 0",
                self.distance_m
            ));
        }
        Ok(())
    }
}

/// How far the gripper starts before a grasp and goes back after it, along the approach
/// (m): the pre-grasp is `approach_m` before the grasp, the retreat `retreat_m` back from
/// it, both with the grasp's orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachRetreat {
    /// Distance of the pre-grasp pose from the grasp, against the approach (m).
    pub approach_m: f64,
    /// Distance of the retreat pose from the grasp, against the approach (m).
    pub retreat_m: f64,
}

impl ApproachRetreat {
    /// The distances a cell, a library or an export may give (m).
    pub const RANGE_M: std::ops::RangeInclusive<f64> = 0.0..=1.0;

    /// The pre-grasp and the retreat position of a grasp at `at` approaching along the unit
    /// `approach` (both in one frame, m): `at` moved back along the approach by each
    /// distance.
    pub fn positions(&self, at: &Point3<f64>, approach: &Vector3<f64>) -> ([f64; 3], [f64; 3]) {
        let behind = |distance_m: f64| {
            let p = at - distance_m * approach;
            [p.x, p.y, p.z]
        };
        (behind(self.approach_m), behind(self.retreat_m))
    }
}

impl Default for ApproachRetreat {
    /// 10 cm each way.
    fn default() -> Self {
        Self {
            approach_m: grasp::DEFAULT_APPROACH_M,
            retreat_m: grasp::DEFAULT_APPROACH_M,
        }
    }
}

/// The library document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspLibrary {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version ([`VERSION`]; 1 is read and upgraded).
    pub version: u32,
    /// The id the next commit gets: above every id in the library (absent in version 1).
    #[serde(default)]
    pub next_id: u64,
    /// Part identifier.
    pub object_id: u32,
    /// Mesh hash of the part (hex).
    pub mesh_hash: String,
    /// Taught grasps, oldest first.
    pub grasps: Vec<TaughtEntry>,
}

impl GraspLibrary {
    /// The export document ([`EXPORT_FORMAT`], schema `schema/grasp-export.schema.json`):
    /// SI units, the grasps in the order a robot tries them (priority, then id), each in
    /// the object frame and in the robot frame of its commit, with its pre-grasp and retreat
    /// positions behind it on the approach at the distances of its commit
    /// ([`TaughtEntry::approach_retreat`]).
    ///
    /// With the part's `symmetries` (the candidate store's), every grasp also lists its
    /// copy under each: the grasp moved by the symmetry, in both frames, a right-handed
    /// frame again after a mirror (approach and closing axis mirrored, y their cross
    /// product).
    pub fn export_json(&self, symmetries: &[grasp::Symmetry]) -> serde_json::Value {
        let mut order: Vec<&TaughtEntry> = self.grasps.iter().collect();
        order.sort_by_key(|g| (g.priority, g.id));
        let grasps: Vec<_> = order
            .into_iter()
            .map(|g| {
                let motion = &g.approach_retreat();
                let jaw = g.gripper == Gripper::ParallelJaw.name();
                let object = frame_json(
                    g.position_in_object,
                    g.quaternion_object_from_grasp,
                    jaw,
                    motion,
                );
                let robot = frame_json(
                    g.position_in_robot,
                    g.quaternion_robot_from_grasp,
                    jaw,
                    motion,
                );
                let copies: Vec<_> = symmetries
                    .iter()
                    .enumerate()
                    .map(|(k, symmetry)| symmetric_copy_json(g, k + 1, symmetry, jaw, motion))
                    .collect();
                let mut entry = json!({
                    "id": g.id,
                    "priority": g.priority,
                    "gripper": g.gripper,
                });
                extend_with(&mut entry, object);
                let rest = json!({
                    "approach_distance_m": motion.approach_m,
                    "retreat_distance_m": motion.retreat_m,
                    "in_robot": robot,
                    "width_m": g.width_m,
                    "quality": g.quality,
                    "ugm": g.ugm,
                    "distance_m": g.distance_m,
                    "guess_m": g.guess_in_object,
                    "taught_unix_time_s": g.unix_time_s,
                    "symmetric_copies": copies,
                });
                extend_with(&mut entry, rest);
                entry
            })
            .collect();
        let symmetries: Vec<_> = symmetries
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let rows: Vec<[f64; 3]> = (0..3)
                    .map(|r| [s.linear[(r, 0)], s.linear[(r, 1)], s.linear[(r, 2)]])
                    .collect();
                json!({
                    "index": k + 1,
                    "mirror": s.is_mirror(),
                    "linear": rows,
                    "translation_m": [s.translation.x, s.translation.y, s.translation.z],
                })
            })
            .collect();
        json!({
            "format": EXPORT_FORMAT,
            "version": EXPORT_VERSION,
            "object_id": self.object_id,
            "mesh_hash": self.mesh_hash,
            "frame": "object",
            "units": {"position": "m", "orientation": "unit quaternion [x, y, z, w], z axis = approach"},
            "symmetries": symmetries,
            "grasps": grasps,
        })
    }

    /// An empty library for a part.
    pub fn new(object_id: u32, mesh_hash: u64) -> Self {
        Self {
            format: FORMAT.to_string(),
            version: VERSION,
            next_id: 0,
            object_id,
            mesh_hash: format!("{mesh_hash:016x}"),
            grasps: Vec::new(),
        }
    }

    /// Appends `entry` as a new grasp: the next id, and a priority after every other
    /// grasp's. Returns its index.
    fn push_new(&mut self, mut entry: TaughtEntry) -> usize {
        entry.id = self.next_id;
        entry.priority = self
            .grasps
            .iter()
            .map(|g| g.priority.saturating_add(1))
            .max()
            .unwrap_or(0);
        self.next_id += 1;
        self.grasps.push(entry);
        self.grasps.len() - 1
    }

    /// Reads a library; a missing file is an empty library for the part.
    pub fn load_or_new(path: &Path, object_id: u32, mesh_hash: u64) -> Result<Self> {
        if !path.exists() {
            return Ok(Self::new(object_id, mesh_hash));
        }
        let library = Self::load(path)?;
        if library.object_id != object_id || library.mesh_hash != format!("{mesh_hash:016x}") {
            bail!(
                "{}: grasp library of part {} (mesh {}), but the candidates are of part {object_id} (mesh {mesh_hash:016x}); use another --library",
                path.display(),
                library.object_id,
                library.mesh_hash
            );
        }
        Ok(library)
    }

    /// Reads and checks a library file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = files::read_text_bounded(path, files::LIBRARY_LIMIT)
            .with_context(|| format!("cannot read grasp library {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and checks library text; `name` is used in errors.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        let library: Self = serde_json::from_str(text)
            .with_context(|| format!("{name}: not a valid grasp library"))?;
        if library.format != FORMAT {
            bail!(
                "{name}: format is `{}`, expected `{FORMAT}`",
                library.format
            );
        }
        let mut library = library;
        match library.version {
            1 => library.upgrade_from_version_1(),
            VERSION => {}
            other => bail!(
                "{name}: version {other} is not one this build reads (versions 1 and {VERSION})"
            ),
        }
        let mut seen = std::collections::HashSet::new();
        for (i, g) in library.grasps.iter().enumerate() {
            g.check()
                .map_err(|e| anyhow::anyhow!("{name}: grasps[{i}]: {e}"))?;
            if !seen.insert(g.id) {
                bail!(
                    "{name}: grasps[{i}]: id {} is also an earlier grasp's",
                    g.id
                );
            }
            if g.id >= library.next_id {
                bail!(
                    "{name}: grasps[{i}]: id {} is not below next_id {}",
                    g.id,
                    library.next_id
                );
            }
        }
        Ok(library)
    }

    /// Ids and priorities in teaching order, as version 1 implied them.
    fn upgrade_from_version_1(&mut self) {
        for (i, g) in self.grasps.iter_mut().enumerate() {
            g.id = i as u64;
            g.priority = u32::try_from(i).unwrap_or(u32::MAX);
        }
        self.next_id = self.grasps.len() as u64;
        self.version = VERSION;
    }

    /// Sets the priority of grasp `id` in the library file at `path` to `priority`, under
    /// its lock and atomically. Returns the library as written; on error (no such file or
    /// grasp) the file is unchanged.
    pub fn set_priority_locked(path: &Path, id: u64, priority: u32) -> Result<Self> {
        let _lock = lock(path, LOCK_WAIT)?;
        let mut library = Self::load(path)?;
        let Some(grasp) = library.grasps.iter_mut().find(|g| g.id == id) else {
            let ids: Vec<String> = library.grasps.iter().map(|g| g.id.to_string()).collect();
            bail!(
                "{}: no grasp has id {id} (ids: {})",
                path.display(),
                if ids.is_empty() {
                    "none".to_string()
                } else {
                    ids.join(", ")
                }
            );
        };
        grasp.priority = priority;
        library.write_atomically(path)?;
        Ok(library)
    }

    /// Appends `entry` to the library file at `path` of part `object_id` / `mesh_hash`
    /// under its lock: the file is re-read, so grasps another writer appended are kept, and
    /// written whole, atomically. Returns the entry's index and the library as written. On
    /// error the file on disk is unchanged.
    pub fn append_locked(
        path: &Path,
        object_id: u32,
        mesh_hash: u64,
        entry: TaughtEntry,
    ) -> Result<(usize, Self)> {
        Self::append_locked_within(path, object_id, mesh_hash, entry, LOCK_WAIT)
    }

    /// [`GraspLibrary::append_locked`], waiting at most `wait` for the lock.
    fn append_locked_within(
        path: &Path,
        object_id: u32,
        mesh_hash: u64,
        entry: TaughtEntry,
        wait: std::time::Duration,
    ) -> Result<(usize, Self)> {
        let _lock = lock(path, wait)?;
        let mut library = Self::load_or_new(path, object_id, mesh_hash)?;
        let index = library.push_new(entry);
        library.write_atomically(path)?;
        Ok((index, library))
    }

    fn write_atomically(&self, path: &Path) -> Result<()> {
        let mut text = serde_json::to_string_pretty(self)?;
        text.push('\n');
        crate::atomic_file::write_atomically(path, text.as_bytes())
    }
}

/// Euclidean distance between two points (m).
fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (Point3::from(a) - Point3::from(b)).norm()
}

/// One grasp pose in the export: position (m), quaternion [x, y, z, w], the approach (the
/// frame's z axis), for a parallel jaw the closing axis (its x axis), and the pre-grasp and
/// retreat positions `motion` back along the approach (m).
fn frame_json(
    position_m: [f64; 3],
    quaternion_xyzw: [f64; 4],
    jaw: bool,
    motion: &ApproachRetreat,
) -> serde_json::Value {
    let rotation = pose_from_parts([0.0; 3], quaternion_xyzw).rotation;
    let approach = rotation * Vector3::z();
    let closing = rotation * Vector3::x();
    let (pre_grasp, retreat) = motion.positions(&Point3::from(position_m), &approach);
    json!({
        "position_m": position_m,
        "quaternion_xyzw": quaternion_xyzw,
        "approach": [approach.x, approach.y, approach.z],
        "closing_axis": jaw.then_some([closing.x, closing.y, closing.z]),
        "pre_grasp_position_m": pre_grasp,
        "retreat_position_m": retreat,
    })
}

/// One symmetric copy of `g` in the export: the copy in the object frame and, through the
/// part's pose at the commit (`robot_from_grasp · grasp_from_object`), in the robot frame.
fn symmetric_copy_json(
    g: &TaughtEntry,
    index: usize,
    symmetry: &grasp::Symmetry,
    jaw: bool,
    motion: &ApproachRetreat,
) -> serde_json::Value {
    let object_from_grasp = pose_from_parts(g.position_in_object, g.quaternion_object_from_grasp);
    let object_from_copy = symmetry.grasp_pose(&object_from_grasp);
    let robot_from_grasp = pose_from_parts(g.position_in_robot, g.quaternion_robot_from_grasp);
    let robot_from_object = robot_from_grasp * object_from_grasp.inverse();
    let (position, quaternion) = base::frames::pose_to_parts(&object_from_copy);
    let (robot_position, robot_quaternion) =
        base::frames::pose_to_parts(&(robot_from_object * object_from_copy));
    let mut copy = json!({ "symmetry": index });
    extend_with(&mut copy, frame_json(position, quaternion, jaw, motion));
    extend_with(
        &mut copy,
        json!({ "in_robot": frame_json(robot_position, robot_quaternion, jaw, motion) }),
    );
    copy
}

/// Appends `more`'s keys to the object `to`, in their order.
fn extend_with(to: &mut serde_json::Value, more: serde_json::Value) {
    if let (Some(to), serde_json::Value::Object(more)) = (to.as_object_mut(), more) {
        to.extend(more);
    }
}

/// Where one part's taught grasps go: the library file and the part it must belong to.
#[derive(Debug, Clone)]
pub struct LibraryFile {
    /// The library file.
    pub path: std::path::PathBuf,
    /// Part identifier of the candidate store.
    pub object_id: u32,
    /// Mesh hash of the candidate store.
    pub mesh_hash: u64,
}

impl LibraryFile {
    /// Checks that the file at `path`, if any, is a library of this part; returns it with
    /// the number of grasps it holds.
    pub fn open(path: std::path::PathBuf, object_id: u32, mesh_hash: u64) -> Result<(Self, usize)> {
        let held = GraspLibrary::load_or_new(&path, object_id, mesh_hash)?
            .grasps
            .len();
        Ok((
            Self {
                path,
                object_id,
                mesh_hash,
            },
            held,
        ))
    }

    /// Appends `entry` under the lock ([`GraspLibrary::append_locked`]); returns its index.
    pub fn append(&self, entry: TaughtEntry) -> Result<usize> {
        GraspLibrary::append_locked(&self.path, self.object_id, self.mesh_hash, entry)
            .map(|(index, _)| index)
    }
}

/// The lock file of the library at `path`: `.NAME.lock` in the same folder.
fn lock_path(path: &Path) -> std::path::PathBuf {
    let mut name = std::ffi::OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(".lock");
    path.with_file_name(name)
}

/// Longest wait for another writer's append (an append takes milliseconds; a writer that
/// holds the lock longer is stopped or hung, and the selector must not hang with it).
const LOCK_WAIT: std::time::Duration = std::time::Duration::from_secs(10);

/// Takes the exclusive lock of the library at `path`, waiting up to `wait` for another
/// writer's append to finish; released when the returned guard drops.
fn lock(path: &Path, wait: std::time::Duration) -> Result<nix::fcntl::Flock<std::fs::File>> {
    use nix::fcntl::{Flock, FlockArg};
    let lock_path = lock_path(path);
    let mut file = crate::prefix_lock::open_lock_file(&lock_path)?;
    let start = std::time::Instant::now();
    loop {
        match Flock::lock(file, FlockArg::LockExclusiveNonblock) {
            Ok(locked) => return Ok(locked),
            Err((back, nix::errno::Errno::EWOULDBLOCK)) if start.elapsed() < wait => {
                file = back;
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            Err((_, nix::errno::Errno::EWOULDBLOCK)) => bail!(
                "{}: another writer has held its lock {} for over {wait:?} (a stopped or hung process?); nothing was written",
                path.display(),
                lock_path.display()
            ),
            Err((_, errno)) => bail!("cannot lock {}: {errno}", lock_path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_is_in_the_object_frame_with_the_approach() {
        let mut lib = GraspLibrary::new(3, 0xabc);
        let approach = nalgebra::Vector3::new(0.0, -0.6, -0.8);
        let q = base::frames::rotation_with_z(&approach);
        lib.grasps.push(TaughtEntry {
            id: 0,
            priority: 0,
            t_commit_ns: 1,
            unix_time_s: 2.0,
            gripper: "suction".into(),
            position_in_object: [0.01, 0.02, 0.03],
            quaternion_object_from_grasp: [q.i, q.j, q.k, q.w],
            position_in_robot: [0.0; 3],
            quaternion_robot_from_grasp: [0.0, 0.0, 0.0, 1.0],
            width_m: 0.0,
            guess_in_object: [0.0; 3],
            quality: 0.9,
            distance_m: 0.01,
            ugm: 0.9,
            view: 1,
            pixel_uv: [0.0; 2],
            approach_distance_m: None,
            retreat_distance_m: None,
        });
        let doc = lib.export_json(&[]);
        assert_eq!(doc["frame"], "object");
        assert_eq!(doc["object_id"], 3);
        let g = &doc["grasps"][0];
        assert_eq!(g["position_m"][2], 0.03);
        for (k, want) in [0.0, -0.6, -0.8].iter().enumerate() {
            assert!((g["approach"][k].as_f64().unwrap() - want).abs() < 1e-12);
        }
    }

    #[test]
    fn symmetric_copies_map_to_each_other_under_the_symmetries() {
        // The bundled hex bar: D6h, 23 symmetries besides the identity.
        let (_, hex) = grasp::family_part(5, 7);
        let group = grasp::detect_symmetry(&hex).unwrap();
        assert_eq!(group.symmetries.len(), 23);
        let mut lib = GraspLibrary::new(1, 0xabc);
        let mut taught = entry(0);
        taught.gripper = "parallel_jaw".into();
        taught.width_m = 0.02;
        let approach = nalgebra::Vector3::new(0.3, -0.2, -0.93).normalize();
        let closing = approach.cross(&nalgebra::Vector3::x()).normalize();
        let q = base::frames::rotation_with_z_and_x(&approach, &closing);
        taught.position_in_object = [0.004, 0.011, 0.018];
        taught.quaternion_object_from_grasp = [q.i, q.j, q.k, q.w];
        // The part 0.5 m in front of the robot, turned 30° about z.
        let robot_from_object = base::frames::Pose::from_parts(
            nalgebra::Translation3::new(0.5, 0.1, 0.0),
            nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                std::f64::consts::FRAC_PI_6,
            ),
        );
        let (p, r) = base::frames::pose_to_parts(
            &(robot_from_object
                * base::frames::pose_from_parts(
                    taught.position_in_object,
                    taught.quaternion_object_from_grasp,
                )),
        );
        taught.position_in_robot = p;
        taught.quaternion_robot_from_grasp = r;
        lib.grasps.push(taught.clone());
        let doc = lib.export_json(&group.symmetries);
        assert_eq!(doc["symmetries"].as_array().unwrap().len(), 23);
        let copies = doc["grasps"][0]["symmetric_copies"].as_array().unwrap();
        assert_eq!(copies.len(), 23);
        let vec3 = |v: &serde_json::Value| {
            nalgebra::Vector3::new(
                v[0].as_f64().unwrap(),
                v[1].as_f64().unwrap(),
                v[2].as_f64().unwrap(),
            )
        };
        // The grasp and its copies as (position, approach, closing axis up to sign).
        let mut poses = vec![(
            nalgebra::Vector3::from(taught.position_in_object),
            approach,
            closing,
        )];
        for (k, copy) in copies.iter().enumerate() {
            assert_eq!(copy["symmetry"], k + 1);
            let s = &group.symmetries[k];
            let position = vec3(&copy["position_m"]);
            let moved = s.point(&nalgebra::Point3::from(taught.position_in_object));
            assert!((position - moved.coords).norm() < 1e-9);
            assert!((vec3(&copy["approach"]) - s.vector(&approach)).norm() < 1e-9);
            // In the robot frame: the same part pose carries the copy.
            let in_robot = robot_from_object * nalgebra::Point3::from(position);
            assert!((vec3(&copy["in_robot"]["position_m"]) - in_robot.coords).norm() < 1e-9);
            let pre = vec3(&copy["in_robot"]["pre_grasp_position_m"]);
            let approach_in_robot = vec3(&copy["in_robot"]["approach"]);
            assert!((pre - (in_robot.coords - 0.1 * approach_in_robot)).norm() < 1e-9);
            poses.push((
                position,
                vec3(&copy["approach"]),
                vec3(&copy["closing_axis"]),
            ));
        }
        // Every symmetry maps every copy onto one of the copies (or the grasp itself).
        for s in &group.symmetries {
            for (p, a, c) in &poses {
                let (p2, a2, c2) = (
                    s.point(&nalgebra::Point3::from(*p)).coords,
                    s.vector(a),
                    s.vector(c),
                );
                assert!(
                    poses.iter().any(|(q, b, d)| (q - p2).norm() < 1e-9
                        && (b - a2).norm() < 1e-9
                        && (d - c2).norm().min((d + c2).norm()) < 1e-9),
                    "a copy moved off the set"
                );
            }
        }
        // And the copies are right-handed frames.
        for copy in copies {
            let q = &copy["quaternion_xyzw"];
            let norm: f64 = (0..4)
                .map(|k| q[k].as_f64().unwrap().powi(2))
                .sum::<f64>()
                .sqrt();
            assert!((norm - 1.0).abs() < 1e-9);
        }
    }

    fn entry(i: u64) -> TaughtEntry {
        TaughtEntry {
            id: i,
            priority: i as u32,
            t_commit_ns: i,
            unix_time_s: 1.0,
            gripper: "suction".into(),
            position_in_object: [0.01 * i as f64, 0.0, 0.04],
            quaternion_object_from_grasp: [1.0, 0.0, 0.0, 0.0],
            position_in_robot: [0.5, 0.0, 0.04],
            quaternion_robot_from_grasp: [0.0, 1.0, 0.0, 0.0],
            width_m: 0.0,
            guess_in_object: [0.0, 0.0, 0.043],
            quality: 0.9,
            distance_m: 0.003,
            ugm: 0.9,
            view: 3,
            pixel_uv: [100.0, 120.0],
            approach_distance_m: Some(0.1),
            retreat_distance_m: None,
        }
    }

    #[test]
    fn every_float_survives_the_file_bit_for_bit() {
        // Values whose shortest decimal form a non-round-tripping parser reads 1 ULP off
        // (found by the end-to-end test: 0.042903690475206244).
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-bits-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bits.json");
        let mut e = entry(1);
        e.guess_in_object = [
            0.008649705674672537,
            -0.01595955430595762,
            0.042903690475206244,
        ];
        e.position_in_robot = [0.1 + 0.2, 1.0 / 3.0, f64::MIN_POSITIVE];
        GraspLibrary::append_locked(&path, 1, 2, e.clone()).unwrap();
        let back = GraspLibrary::load(&path).unwrap();
        assert_eq!(
            back.grasps[0].guess_in_object.map(f64::to_bits),
            e.guess_in_object.map(f64::to_bits)
        );
        assert_eq!(
            back.grasps[0].position_in_robot.map(f64::to_bits),
            e.position_in_robot.map(f64::to_bits)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn appends_survive_reload_and_keep_history() {
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("part.grasps.json");
        let _ = std::fs::remove_file(&path);
        for i in 0..3 {
            let (index, _) = GraspLibrary::append_locked(&path, 1, 0xabc, entry(i)).unwrap();
            assert_eq!(index, i as usize);
        }
        let back = GraspLibrary::load_or_new(&path, 1, 0xabc).unwrap();
        assert_eq!(back.grasps, vec![entry(0), entry(1), entry(2)]);
        assert!(
            GraspLibrary::load_or_new(&path, 2, 0xabc).is_err(),
            "another part's library is refused"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn implausible_libraries_are_refused_with_the_entry_and_field() {
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.json");
        let write = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut doc = serde_json::to_value(GraspLibrary {
                grasps: vec![entry(0), entry(1)],
                next_id: 2,
                ..GraspLibrary::new(1, 2)
            })
            .unwrap();
            edit(&mut doc);
            std::fs::write(&path, doc.to_string()).unwrap();
            GraspLibrary::load(&path)
                .map(|_| ())
                .map_err(|e| format!("{e:#}"))
        };
        assert_eq!(write(&|_| {}), Ok(()));
        let e = write(&|d| d["version"] = 99.into()).unwrap_err();
        assert!(e.contains("version 99"), "{e}");
        let e = write(&|d| d["grasps"][1]["gripper"] = "laser".into()).unwrap_err();
        assert!(e.contains("grasps[1]") && e.contains("laser"), "{e}");
        let e = write(&|d| {
            d["grasps"][0]["quaternion_object_from_grasp"] = serde_json::json!([0.0, 0.0, 0.0, 0.0])
        })
        .unwrap_err();
        assert!(e.contains("grasps[0]: quaternion_object_from_grasp"), "{e}");
        let e = write(&|d| d["grasps"][0]["position_in_robot"][0] = 1e300.into()).unwrap_err();
        assert!(e.contains("position_in_robot"), "{e}");
        let e = write(&|d| d["grasps"][1]["id"] = 0.into()).unwrap_err();
        assert!(e.contains("grasps[1]: id 0 is also"), "{e}");
        let e = write(&|d| d["next_id"] = 1.into()).unwrap_err();
        assert!(e.contains("grasps[1]: id 1 is not below next_id 1"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_version_1_library_reads_with_ids_and_priorities_in_teaching_order() {
        let mut doc = serde_json::to_value(GraspLibrary {
            grasps: vec![entry(0), entry(1), entry(2)],
            ..GraspLibrary::new(1, 2)
        })
        .unwrap();
        doc["version"] = 1.into();
        let object = doc.as_object_mut().unwrap();
        object.remove("next_id");
        for g in doc["grasps"].as_array_mut().unwrap() {
            let g = g.as_object_mut().unwrap();
            g.remove("id");
            g.remove("priority");
        }
        let read = GraspLibrary::parse(&doc.to_string(), "v1.json").unwrap();
        assert_eq!(read.version, VERSION);
        assert_eq!(read.next_id, 3);
        let ids: Vec<(u64, u32)> = read.grasps.iter().map(|g| (g.id, g.priority)).collect();
        assert_eq!(ids, vec![(0, 0), (1, 1), (2, 2)]);
        // Written back as version 2, it reads the same.
        let again = GraspLibrary::parse(&serde_json::to_string(&read).unwrap(), "v2.json");
        assert_eq!(again.unwrap(), read);
    }

    #[test]
    fn ids_stay_and_priorities_order_the_export() {
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-prio-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("prio.grasps.json");
        let _ = std::fs::remove_file(&path);
        for i in 0..3 {
            GraspLibrary::append_locked(&path, 1, 2, entry(10 + i)).unwrap();
        }
        let taught = GraspLibrary::load(&path).unwrap();
        let ids: Vec<(u64, u32, u64)> = taught
            .grasps
            .iter()
            .map(|g| (g.id, g.priority, g.t_commit_ns))
            .collect();
        assert_eq!(ids, vec![(0, 0, 10), (1, 1, 11), (2, 2, 12)]);
        // The last taught grasp first: the export follows, the ids do not move.
        let set = GraspLibrary::set_priority_locked(&path, 2, 0).unwrap();
        assert_eq!(set, GraspLibrary::load(&path).unwrap());
        let order: Vec<u64> = set.export_json(&[])["grasps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| g["id"].as_u64().unwrap())
            .collect();
        assert_eq!(
            order,
            vec![0, 2, 1],
            "priority 0 (ids 0 and 2, by id), then 1"
        );
        // A new grasp gets a new id and goes after every other.
        let (index, lib) = GraspLibrary::append_locked(&path, 1, 2, entry(13)).unwrap();
        assert_eq!((lib.grasps[index].id, lib.grasps[index].priority), (3, 2));
        // An unknown id is an error that lists the ids; the file is unchanged.
        let before = std::fs::read(&path).unwrap();
        let e = GraspLibrary::set_priority_locked(&path, 7, 1).unwrap_err();
        assert!(
            format!("{e:#}").contains("no grasp has id 7 (ids: 0, 1, 2, 3)"),
            "{e:#}"
        );
        assert_eq!(std::fs::read(&path).unwrap(), before);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn depth_and_size_limits_end_in_errors() {
        // Nesting far deeper than serde_json's recursion limit (128), where a value of any
        // type is skipped and as the whole document: an error naming the file, no overflow.
        let nest = |n: usize| format!("{}{}", "[".repeat(n), "]".repeat(n));
        for deep in [nest(100_000), format!("{{\"unknown\": {}}}", nest(100_000))] {
            let e = GraspLibrary::parse(&deep, "deep.json").unwrap_err();
            assert!(format!("{e:#}").contains("deep.json"), "{e:#}");
        }
        // A file above the library limit is refused before it is read.
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-big-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.json");
        std::fs::File::create(&big)
            .unwrap()
            .set_len(files::LIBRARY_LIMIT + 1)
            .unwrap();
        let e = GraspLibrary::load(&big).unwrap_err();
        assert!(format!("{e:#}").contains("more than the"), "{e:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_writer_that_holds_the_lock_too_long_fails_the_append_instead_of_hanging_it() {
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-held-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("held.grasps.json");
        let held = lock(&path, LOCK_WAIT).unwrap();
        let wait = std::time::Duration::from_millis(200);
        let e = GraspLibrary::append_locked_within(&path, 1, 2, entry(0), wait).unwrap_err();
        assert!(format!("{e:#}").contains("another writer"), "{e:#}");
        assert!(!path.exists(), "nothing written");
        drop(held);
        assert_eq!(
            GraspLibrary::append_locked(&path, 1, 2, entry(0))
                .unwrap()
                .0,
            0
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_append_names_the_path() {
        let path = Path::new("/nonexistent-dir-pinpoint/lib.json");
        let e = GraspLibrary::append_locked(path, 1, 1, entry(0)).unwrap_err();
        assert!(
            format!("{e:#}").contains("/nonexistent-dir-pinpoint"),
            "{e:#}"
        );
    }

    #[test]
    fn two_writers_of_one_library_keep_each_others_grasps() {
        let dir = std::env::temp_dir().join(format!("pinpoint-lib-two-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("shared.grasps.json");
        let _ = std::fs::remove_file(&path);
        // Four threads append 25 grasps each, interleaved: all 100 are kept, with distinct
        // indices 0..100.
        let threads: Vec<_> = (0..4u64)
            .map(|t| {
                let path = path.clone();
                std::thread::spawn(move || {
                    (0..25)
                        .map(|i| {
                            GraspLibrary::append_locked(&path, 1, 0xabc, entry(100 * t + i))
                                .unwrap()
                                .0
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut indices: Vec<usize> = threads
            .into_iter()
            .flat_map(|t| t.join().unwrap())
            .collect();
        indices.sort_unstable();
        assert_eq!(indices, (0..100).collect::<Vec<_>>());
        let back = GraspLibrary::load(&path).unwrap();
        assert_eq!(back.grasps.len(), 100);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    proptest::proptest! {
        /// The body of the `library_json` fuzz target, run on damaged copies of a valid
        /// library: any edit gives an error or a library that passes its checks and
        /// survives its own JSON; never a panic.
        #[test]
        fn damaged_libraries_never_panic_and_what_parses_is_valid(
            edits in proptest::collection::vec((0usize..4096, 0u8..=255, 0u8..3), 1..8)
        ) {
            let library = GraspLibrary {
                grasps: vec![entry(0), entry(1), entry(2)],
                next_id: 3,
                ..GraspLibrary::new(1, 2)
            };
            let mut bytes = serde_json::to_vec_pretty(&library).unwrap();
            for (at, byte, op) in edits {
                let at = at % (bytes.len() + 1);
                match op {
                    0 if at < bytes.len() => bytes[at] = byte,
                    1 => bytes.insert(at, byte),
                    _ if at < bytes.len() => {
                        bytes.remove(at);
                    }
                    _ => {}
                }
            }
            if let Ok(text) = std::str::from_utf8(&bytes) {
                if let Ok(parsed) = GraspLibrary::parse(text, "damaged.json") {
                    proptest::prop_assert!(parsed.grasps.iter().all(|g| g.check().is_ok()));
                    let again = serde_json::to_string(&parsed).unwrap();
                    proptest::prop_assert_eq!(GraspLibrary::parse(&again, "again.json").unwrap(), parsed);
                }
            }
        }
    }
}
