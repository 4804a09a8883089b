//! The work cell's fixed obstacles, the table plane and a bin, as the cell file declares
//! them (in the robot base frame), and as parry3d solids placed in the object frame.

use base::frames::Pose as FramePose;
use nalgebra::{Point3, Vector3};
use parry3d::math::{Pose, Real, Rot3, Vector};
use parry3d::shape::{Cuboid, HalfSpace};

/// The table: a plane and the side the tool may be on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePlane {
    /// A point of the plane (m, robot frame).
    pub point_in_robot: Point3<f64>,
    /// Unit normal pointing away from the table, towards the free side (robot frame).
    pub normal_in_robot: Vector3<f64>,
}

/// An open box the parts lie in: a floor and four walls around an inner space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinBox {
    /// The bin in the robot frame: origin at the centre of the inner floor, +z up out of
    /// the bin, x and y along the walls.
    pub robot_from_bin: FramePose,
    /// Inner length (x), width (y) and depth (z, floor to rim) (m).
    pub inner_size_m: [f64; 3],
    /// Thickness of the floor and of each wall (m).
    pub wall_thickness_m: f64,
}

/// The obstacles a cell declares; either may be absent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CellObstacles {
    /// The table plane.
    pub table: Option<TablePlane>,
    /// The bin.
    pub bin: Option<BinBox>,
}

/// The bin's floor and walls: five boxes.
pub(crate) const BIN_SLABS: usize = 5;

/// parry3d lengths per metre. The collision solids are built in millimetres: parry3d's GJK
/// (single precision, absolute tolerances) misjudges contacts between centimetre-sized
/// shapes given in metres, by millimetres (a cup 5 mm clear of a triangle called touching).
pub(crate) const PARRY_PER_M: f64 = 1000.0;

/// A length (m) in parry3d's units.
pub(crate) fn parry_length(metres: f64) -> Real {
    (metres * PARRY_PER_M) as Real
}

/// A point or vector (m) in parry3d's units.
pub(crate) fn parry_vector(metres: [f64; 3]) -> Vector {
    Vector::new(
        parry_length(metres[0]),
        parry_length(metres[1]),
        parry_length(metres[2]),
    )
}

/// A parry3d pose (parry3d's units) from an nalgebra one (m).
pub(crate) fn parry_pose(pose: &FramePose) -> Pose {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    Pose::from_parts(
        parry_vector([t.x, t.y, t.z]),
        Rot3::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
    )
}

impl BinBox {
    /// The floor and the four walls as boxes, each with its pose in the bin frame. The
    /// walls stand on the floor's outer edge up to the rim.
    pub(crate) fn slabs(&self) -> [(FramePose, Cuboid); BIN_SLABS] {
        let [lx, ly, depth] = self.inner_size_m;
        let t = self.wall_thickness_m;
        let slab = |centre: [f64; 3], half: [f64; 3]| {
            (
                FramePose::translation(centre[0], centre[1], centre[2]),
                Cuboid::new(parry_vector(half)),
            )
        };
        let wall_z = 0.5 * (depth - t);
        let wall_half_z = 0.5 * (depth + t);
        [
            slab([0.0, 0.0, -0.5 * t], [0.5 * lx + t, 0.5 * ly + t, 0.5 * t]),
            slab(
                [0.5 * (lx + t), 0.0, wall_z],
                [0.5 * t, 0.5 * ly + t, wall_half_z],
            ),
            slab(
                [-0.5 * (lx + t), 0.0, wall_z],
                [0.5 * t, 0.5 * ly + t, wall_half_z],
            ),
            slab(
                [0.0, 0.5 * (ly + t), wall_z],
                [0.5 * lx, 0.5 * t, wall_half_z],
            ),
            slab(
                [0.0, -0.5 * (ly + t), wall_z],
                [0.5 * lx, 0.5 * t, wall_half_z],
            ),
        ]
    }
}

/// The obstacles placed in the object frame, ready for parry3d.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlacedObstacles {
    /// The table's half-space: its pose puts the plane through the origin with the solid
    /// below (parry3d's half-space is `normal · x ≤ 0`).
    pub(crate) table: Option<(Pose, HalfSpace)>,
    /// The bin's boxes, `None` without a bin.
    pub(crate) bin: Option<[(Pose, Cuboid); BIN_SLABS]>,
}

impl PlacedObstacles {
    /// `obstacles` for a part at `robot_from_object`.
    pub(crate) fn place(obstacles: &CellObstacles, robot_from_object: &FramePose) -> Self {
        let object_from_robot = robot_from_object.inverse();
        let table = obstacles.table.map(|table| {
            let point = object_from_robot * table.point_in_robot;
            let normal = (object_from_robot.rotation * table.normal_in_robot).normalize();
            (
                Pose::from_translation(parry_vector([point.x, point.y, point.z])),
                HalfSpace::new(Vector::new(
                    normal.x as Real,
                    normal.y as Real,
                    normal.z as Real,
                )),
            )
        });
        let bin = obstacles.bin.map(|bin| {
            let object_from_bin = object_from_robot * bin.robot_from_bin;
            bin.slabs()
                .map(|(bin_from_slab, slab)| (parry_pose(&(object_from_bin * bin_from_slab)), slab))
        });
        Self { table, bin }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::query::PointQuery;

    #[test]
    fn the_bin_is_closed_around_its_inner_space_and_open_at_the_top() {
        let bin = BinBox {
            robot_from_bin: FramePose::translation(0.5, 0.0, 0.1),
            inner_size_m: [0.3, 0.2, 0.1],
            wall_thickness_m: 0.01,
        };
        let placed = PlacedObstacles::place(
            &CellObstacles {
                table: None,
                bin: Some(bin),
            },
            &FramePose::translation(0.5, 0.0, 0.1),
        );
        let slabs = placed.bin.unwrap();
        let inside = |p: [f64; 3]| {
            slabs
                .iter()
                .any(|(pose, slab)| slab.contains_point(pose, parry_vector(p)))
        };
        // In the inner space, above the rim: free. In the floor, each wall, an outer corner: solid.
        for free in [[0.0, 0.0, 0.05], [0.145, 0.095, 0.001], [0.0, 0.0, 0.11]] {
            assert!(!inside(free), "{free:?}");
        }
        for solid in [
            [0.0, 0.0, -0.005],
            [0.155, 0.0, 0.05],
            [-0.155, 0.0, 0.05],
            [0.0, 0.105, 0.099],
            [0.0, -0.105, 0.0],
            [0.159, 0.109, -0.009],
        ] {
            assert!(inside(solid), "{solid:?}");
        }
    }
}
