//! Does the gripper, moving along its approach from the pre-grasp to the grasp, stay clear
//! of the part, the bin and the table? The fast check tests each tool piece swept along the
//! approach (the piece made longer backwards) against the part's mesh and the cell's solids;
//! [`ApproachCheck::exact_hit`] is the reference, a parry3d shape cast of each piece from
//! the pre-grasp over the approach distance.

use crate::collision::obstacles::{
    parry_pose, parry_vector, CellObstacles, PlacedObstacles, TablePlane,
};
use crate::collision::tool_shape::{jaw_tool, suction_tool, Piece, ToolGeometry, PIECES};
use crate::meshes::mesh::Mesh;
use crate::quality::gripper_file::GripperModel;
use crate::quality::scene::SceneError;
use crate::storage::store::Candidates;
use base::frames::{rotation_with_z, rotation_with_z_and_x, Pose as FramePose};
use nalgebra::{Point3, Vector3};
use parry3d::math::{Pose, Real, Vector};
use parry3d::query::{self, ShapeCastOptions};
use parry3d::shape::{Shape, TriMesh};
use shm_types::{Gripper, Obstacle};

/// A grasp as the collision check sees it: the gripper's pose and, for the jaws, the width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPlacement {
    /// The grasp frame in the object frame (z the approach, x the jaw closing axis).
    pub object_from_grasp: FramePose,
    /// The gripper.
    pub gripper: Gripper,
    /// Width between the jaw pads (m); unused for suction.
    pub width_m: f64,
}

impl GraspPlacement {
    /// A suction cup on `contact` (m, object frame) approaching against the surface's
    /// outward `normal` (unit, object frame).
    pub fn suction(contact: &Point3<f64>, normal: &Vector3<f64>) -> Self {
        Self {
            object_from_grasp: FramePose::from_parts(
                contact.coords.into(),
                rotation_with_z(&-normal),
            ),
            gripper: Gripper::Suction,
            width_m: 0.0,
        }
    }

    /// The placement of candidate `i` of `candidates`, its frame as the selector publishes
    /// it (`rotation_with_z_and_x` of the approach and the jaw axis).
    pub fn of_candidate(candidates: &Candidates, i: usize) -> Self {
        let p = candidates.position[i].map(f64::from);
        let approach = Vector3::from(candidates.approach[i].map(f64::from));
        let axis = Vector3::from(candidates.axis[i].map(f64::from));
        let rotation = if axis.norm_squared() > 0.5 {
            rotation_with_z_and_x(&approach, &axis)
        } else {
            rotation_with_z(&approach)
        };
        Self {
            object_from_grasp: FramePose::from_parts(Point3::from(p).into(), rotation),
            gripper: candidates.gripper[i],
            width_m: f64::from(candidates.width[i]),
        }
    }
}

/// Length of the approach (m) from the pre-grasp to the grasp, along the approach axis,
/// that a tool is checked over unless a cell says otherwise: 10 cm.
pub const DEFAULT_APPROACH_M: f64 = 0.10;

/// The part's mesh, the tool and the cell's solids placed in the object frame.
#[derive(Clone)]
pub struct ApproachCheck {
    /// The part's mesh; `None` checks the cell's obstacles only.
    part: Option<TriMesh>,
    /// One vertex of each connected piece of the part: a tool piece that holds one without
    /// crossing the surface holds that whole piece.
    part_points: Vec<Vector>,
    gripper: GripperModel,
    tool: ToolGeometry,
    approach_m: f64,
    suction_swept: [Piece; PIECES],
    suction_at_grasp: [Piece; PIECES],
    placed: PlacedObstacles,
}

fn piece_in_object(object_from_grasp: &Pose, piece: &Piece) -> Pose {
    *object_from_grasp * piece.grasp_from_piece
}

/// Distance from `point` to an oriented box (`pose`, half extents), 0 inside; parry3d's
/// units.
fn distance_to_box(pose: &Pose, half: Vector, point: Vector) -> Real {
    let local = pose.inverse_transform_point(point);
    (local.abs() - half).max(Vector::ZERO).length()
}

impl ApproachCheck {
    /// A check of `gripper` (its tool geometry `tool`) approaching `approach_m` (m) from the
    /// pre-grasp, against the part `mesh` (object frame); no cell obstacles until
    /// [`ApproachCheck::place_obstacles`].
    pub fn new(
        mesh: &Mesh,
        gripper: &GripperModel,
        tool: &ToolGeometry,
        approach_m: f64,
    ) -> Result<Self, SceneError> {
        let mut check = Self::without_part(gripper, tool, approach_m);
        let vertices = mesh.vertices.iter().map(|v| parry_vector(*v)).collect();
        let part = TriMesh::new(vertices, mesh.triangles.clone())
            .map_err(|e| SceneError::Mesh(format!("{e:?}")))?;
        let part_points = component_vertices(mesh)
            .into_iter()
            .map(|i| parry_vector(mesh.vertices[i]))
            .collect();
        check.part = Some(part);
        check.part_points = part_points;
        Ok(check)
    }

    /// A check of `gripper` (its own `[tool]`) approaching `approach_m` (m) against the part
    /// `mesh` and a horizontal table at height `table_z_m` (object frame, +z up), the robot
    /// frame taken as the object frame: the scene a part lying on a table is evaluated in.
    pub fn on_table(
        mesh: &Mesh,
        gripper: &GripperModel,
        approach_m: f64,
        table_z_m: f64,
    ) -> Result<Self, SceneError> {
        let mut check = Self::new(mesh, gripper, &gripper.tool, approach_m)?;
        let table = TablePlane {
            point_in_robot: Point3::new(0.0, 0.0, table_z_m),
            normal_in_robot: Vector3::z(),
        };
        let cell = CellObstacles {
            table: Some(table),
            bin: None,
        };
        check.place_obstacles(&cell, &FramePose::identity());
        Ok(check)
    }

    /// A check of the cell's obstacles only, for a cell that names no part mesh: the part
    /// itself never refuses a grasp.
    pub fn without_part(gripper: &GripperModel, tool: &ToolGeometry, approach_m: f64) -> Self {
        Self {
            part: None,
            part_points: Vec::new(),
            gripper: *gripper,
            tool: *tool,
            approach_m,
            suction_swept: suction_tool(&gripper.cup, tool, approach_m),
            suction_at_grasp: suction_tool(&gripper.cup, tool, 0.0),
            placed: PlacedObstacles::place(&CellObstacles::default(), &FramePose::identity()),
        }
    }

    /// Places the cell's `obstacles` (robot frame) for a part at `robot_from_object`.
    pub fn place_obstacles(&mut self, obstacles: &CellObstacles, robot_from_object: &FramePose) {
        self.placed = PlacedObstacles::place(obstacles, robot_from_object);
    }

    fn pieces(&self, grasp: &GraspPlacement, swept: bool) -> [Piece; PIECES] {
        let sweep = if swept { self.approach_m } else { 0.0 };
        match (grasp.gripper, swept) {
            (Gripper::Suction, true) => self.suction_swept,
            (Gripper::Suction, false) => self.suction_at_grasp,
            (Gripper::ParallelJaw, _) => {
                jaw_tool(&self.gripper.jaw, &self.tool, grasp.width_m, sweep)
            }
        }
    }

    /// The swept pieces of the tool at `grasp`, each with its pose in the object frame.
    fn swept_in_object(&self, grasp: &GraspPlacement) -> [(Pose, Piece); PIECES] {
        let object_from_grasp = parry_pose(&grasp.object_from_grasp);
        self.pieces(grasp, true)
            .map(|piece| (piece_in_object(&object_from_grasp, &piece), piece))
    }

    /// Whether a placed piece meets the part.
    fn part_hit(&self, placed: &[(Pose, Piece)]) -> bool {
        let Some(part) = &self.part else {
            return false;
        };
        placed.iter().any(|(pose, piece)| {
            self.holds_part_point(pose, piece)
                || intersects(&Pose::IDENTITY, part, pose, piece.solid.shape())
        })
    }

    /// Whether a placed piece meets the bin (a piece whose bounding sphere misses a slab
    /// skips the exact test).
    fn bin_hit(&self, placed: &[(Pose, Piece)]) -> bool {
        let Some(slabs) = &self.placed.bin else {
            return false;
        };
        placed.iter().any(|(pose, piece)| {
            slabs.iter().any(|(slab_pose, slab)| {
                distance_to_box(slab_pose, slab.half_extents, pose.translation)
                    <= piece.bounding_radius
                    && intersects(pose, piece.solid.shape(), slab_pose, slab)
            })
        })
    }

    /// Whether a placed piece reaches below the table plane.
    fn table_hit(&self, placed: &[(Pose, Piece)]) -> bool {
        let Some((plane_pose, plane)) = &self.placed.table else {
            return false;
        };
        placed
            .iter()
            .any(|(pose, piece)| intersects(pose, piece.solid.shape(), plane_pose, plane))
    }

    /// The cell obstacle the placed pieces meet: the bin before the table.
    fn cell_hit(&self, placed: &[(Pose, Piece)]) -> Option<Obstacle> {
        if self.bin_hit(placed) {
            Some(Obstacle::Bin)
        } else if self.table_hit(placed) {
            Some(Obstacle::Table)
        } else {
            None
        }
    }

    /// Whether the tool, anywhere from the pre-grasp to the grasp, meets the part.
    pub fn hits_part(&self, grasp: &GraspPlacement) -> bool {
        self.part_hit(&self.swept_in_object(grasp))
    }

    /// Whether `piece` at `pose` holds a whole connected piece of the part.
    fn holds_part_point(&self, pose: &Pose, piece: &Piece) -> bool {
        self.part_points
            .iter()
            .any(|p| piece.solid.shape().contains_point(pose, *p))
    }

    /// Whether the tool, anywhere from the pre-grasp to the grasp, meets the bin's floor or
    /// walls (false without a bin).
    pub fn hits_bin(&self, grasp: &GraspPlacement) -> bool {
        self.bin_hit(&self.swept_in_object(grasp))
    }

    /// Whether the tool, anywhere from the pre-grasp to the grasp, reaches below the table
    /// plane (false without a table).
    pub fn hits_table(&self, grasp: &GraspPlacement) -> bool {
        self.table_hit(&self.swept_in_object(grasp))
    }

    /// The cell obstacle the tool meets from the pre-grasp to the grasp: the bin before the
    /// table; `None` when it stays clear of both.
    pub fn hits_cell(&self, grasp: &GraspPlacement) -> Option<Obstacle> {
        self.cell_hit(&self.swept_in_object(grasp))
    }

    /// What the tool meets from the pre-grasp to the grasp: the part, then the bin, then
    /// the table; `None` when the approach is free.
    pub fn check(&self, grasp: &GraspPlacement) -> Option<Obstacle> {
        let placed = self.swept_in_object(grasp);
        if self.part_hit(&placed) {
            return Some(Obstacle::Part);
        }
        self.cell_hit(&placed)
    }

    /// The reference for [`ApproachCheck::check`], obstacle by obstacle (part, bin,
    /// table): the tool as it is, not swept, at `steps + 1` poses evenly spaced from the
    /// pre-grasp to the grasp, each tested with parry3d's exact intersection tests (and,
    /// for the part, whether a piece holds a whole connected piece of it). It misses only
    /// contacts shorter than one step along the approach.
    pub fn sampled_hits(&self, grasp: &GraspPlacement, steps: usize) -> [bool; 3] {
        let approach = grasp.object_from_grasp.rotation * Vector3::z();
        let pieces = self.pieces(grasp, false);
        let mut hits = [false; 3];
        for step in 0..=steps {
            let back = self.approach_m * (1.0 - step as f64 / steps.max(1) as f64);
            let object_from_tool = FramePose::from_parts(
                (grasp.object_from_grasp.translation.vector - back * approach).into(),
                grasp.object_from_grasp.rotation,
            );
            let tool = parry_pose(&object_from_tool);
            for piece in &pieces {
                let pose = piece_in_object(&tool, piece);
                let meets = |at: &Pose, shape: &dyn Shape| {
                    intersects(&pose, piece.solid.shape(), at, shape)
                };
                if let Some(part) = &self.part {
                    hits[0] |= self.holds_part_point(&pose, piece) || meets(&Pose::IDENTITY, part);
                }
                if let Some(slabs) = &self.placed.bin {
                    hits[1] |= slabs.iter().any(|(at, slab)| meets(at, slab));
                }
                if let Some((at, plane)) = &self.placed.table {
                    hits[2] |= meets(at, plane);
                }
            }
        }
        hits
    }

    /// A parry3d shape cast (time of impact) of each piece of the tool from the pre-grasp
    /// over the approach distance, obstacle by obstacle (part, bin, table): a second
    /// reference.
    pub fn cast_hits(&self, grasp: &GraspPlacement) -> [bool; 3] {
        let object_from_grasp = grasp.object_from_grasp;
        let approach = object_from_grasp.rotation * Vector3::z();
        let object_from_pre_grasp = FramePose::from_parts(
            (object_from_grasp.translation.vector - self.approach_m * approach).into(),
            object_from_grasp.rotation,
        );
        let start = parry_pose(&object_from_pre_grasp);
        let motion = approach * self.approach_m;
        let velocity = parry_vector([motion.x, motion.y, motion.z]);
        let options = ShapeCastOptions {
            max_time_of_impact: 1.0,
            target_distance: 0.0,
            stop_at_penetration: true,
            compute_impact_geometry_on_penetration: false,
        };
        let cast = |piece: &Piece, pose: &Pose, shape: &dyn Shape| {
            query::cast_shapes(
                &piece_in_object(&start, piece),
                velocity,
                piece.solid.shape(),
                pose,
                Vector::ZERO,
                shape,
                options,
            )
            .map(|hit| hit.is_some())
            .unwrap_or(true)
        };
        let pieces = self.pieces(grasp, false);
        let part = self.part.as_ref().is_some_and(|part| {
            pieces.iter().any(|p| {
                self.holds_part_point(&piece_in_object(&start, p), p)
                    || cast(p, &Pose::IDENTITY, part)
            })
        });
        let bin = self.placed.bin.as_ref().is_some_and(|slabs| {
            pieces
                .iter()
                .any(|p| slabs.iter().any(|(pose, slab)| cast(p, pose, slab)))
        });
        let table = self
            .placed
            .table
            .as_ref()
            .is_some_and(|(pose, plane)| pieces.iter().any(|p| cast(p, pose, plane)));
        [part, bin, table]
    }

    /// [`ApproachCheck::sampled_hits`] at 1 mm steps as one verdict, in
    /// [`ApproachCheck::check`]'s order.
    pub fn exact_hit(&self, grasp: &GraspPlacement) -> Option<Obstacle> {
        let steps = (self.approach_m / 0.001).ceil() as usize;
        let hits = self.sampled_hits(grasp, steps);
        Obstacle::ALL
            .into_iter()
            .zip(hits)
            .find_map(|(obstacle, hit)| hit.then_some(obstacle))
    }
}

/// Whether two placed shapes intersect; a pair parry3d cannot test counts as meeting.
fn intersects(pose1: &Pose, shape1: &dyn Shape, pose2: &Pose, shape2: &dyn Shape) -> bool {
    query::intersection_test(pose1, shape1, pose2, shape2)
        .map(|hit| hit.intersecting)
        .unwrap_or(true)
}

/// One vertex index of each connected piece of `mesh` (triangles sharing a vertex connect).
fn component_vertices(mesh: &Mesh) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..mesh.vertices.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in &mesh.triangles {
        let a = root(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let b = root(&mut parent, v as usize);
            parent[b] = a;
        }
    }
    let mut used = vec![false; mesh.vertices.len()];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut roots: Vec<usize> = (0..mesh.vertices.len())
        .filter(|&i| used[i])
        .map(|i| root(&mut parent, i))
        .collect();
    roots.sort_unstable();
    roots.dedup();
    roots
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::obstacles::{BinBox, TablePlane};
    use crate::meshes::part::extrude;
    use base::rng::XorShift64Star;
    use nalgebra::UnitQuaternion;

    /// A bin 200 × 150 × 80 mm with 5 mm walls, its inner floor at the object frame's
    /// origin, on a table 5 mm below.
    fn bin_cell() -> CellObstacles {
        CellObstacles {
            table: Some(TablePlane {
                point_in_robot: Point3::new(0.0, 0.0, -0.005),
                normal_in_robot: Vector3::z(),
            }),
            bin: Some(BinBox {
                robot_from_bin: FramePose::identity(),
                inner_size_m: [0.2, 0.15, 0.08],
                wall_thickness_m: 0.005,
            }),
        }
    }

    /// A 20 mm cube on the floor centred at (x, y).
    fn cube_at(x: f64, y: f64) -> Mesh {
        let profile = [[-0.01, 0.0], [0.01, 0.0], [0.01, 0.02], [-0.01, 0.02]];
        let mut mesh = extrude(&profile, 0.02);
        for v in &mut mesh.vertices {
            v[0] += x;
            v[1] += y;
        }
        mesh
    }

    fn check_for(mesh: &Mesh) -> ApproachCheck {
        let mut check = ApproachCheck::new(
            mesh,
            &GripperModel::default(),
            &ToolGeometry::default(),
            0.1,
        )
        .unwrap();
        check.place_obstacles(&bin_cell(), &FramePose::identity());
        check
    }

    fn placement(
        at: [f64; 3],
        approach: Vector3<f64>,
        axis: Option<Vector3<f64>>,
        width_m: f64,
    ) -> GraspPlacement {
        let (rotation, gripper) = match axis {
            Some(axis) => (
                rotation_with_z_and_x(&approach, &axis),
                Gripper::ParallelJaw,
            ),
            None => (rotation_with_z(&approach), Gripper::Suction),
        };
        GraspPlacement {
            object_from_grasp: FramePose::from_parts(Point3::from(at).into(), rotation),
            gripper,
            width_m,
        }
    }

    #[test]
    fn in_a_bin_corner_the_jaws_and_the_shaft_hit_the_wall_and_in_the_middle_they_do_not() {
        let down = -Vector3::z();
        // The cube 2 mm from the +x and +y walls, and in the middle of the bin.
        for (centre, corner) in [([0.088, 0.063], true), ([0.0, 0.0], false)] {
            let check = check_for(&cube_at(centre[0], centre[1]));
            let [x, y] = centre;
            let expect = |hit: Option<Obstacle>| {
                if corner {
                    hit == Some(Obstacle::Bin)
                } else {
                    hit.is_none()
                }
            };
            // Jaws closing across the cube towards the +x wall, from above.
            let jaw = placement([x, y, 0.012], down, Some(Vector3::x()), 0.02);
            assert!(
                expect(check.check(&jaw)),
                "jaw at {centre:?}: {:?}",
                check.check(&jaw)
            );
            assert_eq!(check.check(&jaw), check.exact_hit(&jaw));
            // A cup tilted 10° towards the +x wall on the top face: its shaft meets the wall
            // just below the rim (the lip's edge dips 1.7 mm, within the clearance).
            let lean =
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 10f64.to_radians()) * down;
            let tilted = placement([x, y, 0.02], lean, None, 0.0);
            assert!(
                expect(check.check(&tilted)),
                "tilted cup at {centre:?}: {:?}",
                check.check(&tilted)
            );
            assert_eq!(check.check(&tilted), check.exact_hit(&tilted));
            // Straight down on top the cup stays clear even in the corner: 2 mm to spare.
            let top = placement([x, y, 0.02], down, None, 0.0);
            assert_eq!(check.check(&top), None, "top cup at {centre:?}");
        }
    }

    #[test]
    fn a_grasp_under_an_overhang_of_the_part_is_refused() {
        // A C-shaped part opening to −x: a 10 mm base, a post at +x, an arm 50–60 mm up.
        let profile = [
            [-0.04, 0.0],
            [0.04, 0.0],
            [0.04, 0.06],
            [-0.04, 0.06],
            [-0.04, 0.05],
            [0.03, 0.05],
            [0.03, 0.01],
            [-0.04, 0.01],
        ];
        let mesh = extrude(&profile, 0.04);
        let part_only = ApproachCheck::new(
            &mesh,
            &GripperModel::default(),
            &ToolGeometry::default(),
            0.1,
        )
        .unwrap();
        let check = check_for(&mesh);
        let down = -Vector3::z();
        // On the base's top face under the arm, from above: the shaft runs through the arm.
        let under = placement([0.0, 0.0, 0.01], down, None, 0.0);
        assert_eq!(check.check(&under), Some(Obstacle::Part));
        assert_eq!(check.exact_hit(&under), Some(Obstacle::Part));
        // On the arm's top face the same approach is free.
        let over = placement([0.0, 0.0, 0.06], down, None, 0.0);
        assert_eq!(check.check(&over), None);
        // From the open side, horizontally onto the post's inner face: clear of the part
        // (the arm and the base leave 40 mm for the 20 mm cup), though the bin's wall is
        // in the way of the wrist.
        let inside = placement([0.03, 0.0, 0.03], Vector3::x(), None, 0.0);
        assert_eq!(part_only.check(&inside), None);
        assert_eq!(check.check(&inside), Some(Obstacle::Bin));
    }

    #[test]
    fn the_swept_check_agrees_with_exact_parry3d_queries_along_the_approach_on_random_poses() {
        let check = check_for(&cube_at(0.05, 0.03));
        let mut rng = XorShift64Star::new(7);
        let trials = 600;
        let (mut hits, mut disagreements, mut cast_disagreements) = ([0; 3], [0; 3], [0; 3]);
        for trial in 0..trials {
            // Every other pose near the cube, the rest anywhere in and above the bin.
            let at = if trial % 4 < 2 {
                [
                    rng.uniform(0.02, 0.08),
                    rng.uniform(0.0, 0.06),
                    rng.uniform(0.0, 0.05),
                ]
            } else {
                [
                    rng.uniform(-0.11, 0.11),
                    rng.uniform(-0.085, 0.085),
                    rng.uniform(0.0, 0.12),
                ]
            };
            let approach = Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 0.3),
            )
            .normalize();
            let axis = (trial % 2 == 1).then(|| {
                approach
                    .cross(&Vector3::new(rng.uniform(-1.0, 1.0), 1.0, 0.3))
                    .normalize()
            });
            let grasp = placement(at, approach, axis, rng.uniform(0.0, 0.05));
            let fast = [
                check.hits_part(&grasp),
                check.hits_bin(&grasp),
                check.hits_table(&grasp),
            ];
            let exact = check.sampled_hits(&grasp, 400);
            let cast = check.cast_hits(&grasp);
            for k in 0..3 {
                hits[k] += usize::from(exact[k]);
                disagreements[k] += usize::from(fast[k] != exact[k]);
                cast_disagreements[k] += usize::from(fast[k] != cast[k]);
            }
        }
        // Against exact intersection tests at 0.25 mm steps along the approach, and against
        // parry3d's shape cast of the tool from the pre-grasp: the same verdict, obstacle by
        // obstacle, on every pose (the sampled reference could miss a contact shorter than
        // a step; none occurs with this seed).
        assert_eq!(disagreements, [0; 3]);
        assert_eq!(cast_disagreements, [0; 3]);
        // Each obstacle is hit, and missed, often enough for the agreement to mean something.
        for h in hits {
            assert!(h > 30 && h < trials - 30, "{hits:?}");
        }
        eprintln!("hits {hits:?} (part, bin, table), disagreements {disagreements:?}, with the cast {cast_disagreements:?}");
    }
}
