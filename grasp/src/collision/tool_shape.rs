//! The tool's collision shape in the grasp frame: the suction cup, its bellows and shaft, or
//! the two fingers and the palm, then the flange and the tool cylinder (the robot's wrist)
//! behind them. Each piece is a parry3d cylinder or cuboid; a piece swept along the approach
//! is the same solid made longer backwards, so one static test covers the whole approach.
//!
//! Grasp frame: origin at the grasp point (the cup's lip centre, or the centre between the
//! jaw pads), +z the approach direction (into the part), +x the jaw closing axis. The tool
//! lies at negative z.

use crate::collision::obstacles::{parry_length, parry_vector};
use crate::quality::jaw_gripper::JawConfig;
use crate::quality::suction_cup::SuctionCup;
use parry3d::math::{Pose, Real, Rot3};
use parry3d::shape::{Cuboid, Cylinder, Shape};

/// The tool's dimensions beyond those the quality models use (m); the gripper file's
/// `[tool]` section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolGeometry {
    /// Radius of the suction cup's bellows, above the cup (m).
    pub bellows_radius_m: f64,
    /// Length of the bellows along the approach (m).
    pub bellows_length_m: f64,
    /// Radius of the suction shaft between the bellows and the flange (m).
    pub shaft_radius_m: f64,
    /// Length of the suction shaft (m).
    pub shaft_length_m: f64,
    /// Thickness of the jaw gripper's palm along the approach (m).
    pub palm_thickness_m: f64,
    /// Radius of the robot's tool flange (m); ISO 9409-1-50 is 25 mm.
    pub flange_radius_m: f64,
    /// Thickness of the flange along the approach (m).
    pub flange_thickness_m: f64,
    /// Radius of the tool cylinder standing for the robot's wrist behind the flange (m).
    pub tool_radius_m: f64,
    /// Length of the tool cylinder (m).
    pub tool_length_m: f64,
    /// Gap kept between the part and the pieces meant to touch it (m): the cup's body above
    /// its compliant lip, the open jaws' pads beside the grasped width.
    pub contact_clearance_m: f64,
}

impl Default for ToolGeometry {
    fn default() -> Self {
        Self {
            bellows_radius_m: 0.008,
            bellows_length_m: 0.010,
            shaft_radius_m: 0.005,
            shaft_length_m: 0.060,
            palm_thickness_m: 0.020,
            flange_radius_m: 0.025,
            flange_thickness_m: 0.010,
            tool_radius_m: 0.035,
            tool_length_m: 0.080,
            contact_clearance_m: 0.002,
        }
    }
}

/// The solid of one piece.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Solid {
    /// A cylinder; parry3d's axis is its local y.
    Cylinder(Cylinder),
    /// A box.
    Cuboid(Cuboid),
}

impl Solid {
    pub(crate) fn shape(&self) -> &dyn Shape {
        match self {
            Solid::Cylinder(c) => c,
            Solid::Cuboid(c) => c,
        }
    }
}

/// One piece of the tool: its solid, where it sits in the grasp frame, and a sphere that
/// bounds it (for the cheap rejection before an exact test); in parry3d's units
/// ([`crate::collision::obstacles::PARRY_PER_M`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Piece {
    pub(crate) solid: Solid,
    /// The piece's pose in the grasp frame.
    pub(crate) grasp_from_piece: Pose,
    /// Radius of the sphere about the piece's centre that holds it (m).
    pub(crate) bounding_radius: Real,
}

/// Pieces of a tool: five for either gripper.
pub(crate) const PIECES: usize = 5;

/// A slab of the tool along the approach axis: from `z_near` back to `z_far` (m, grasp
/// frame, `z_far < z_near ≤ 0` behind the grasp point).
#[derive(Debug, Clone, Copy)]
struct Slab {
    z_far: f64,
    z_near: f64,
}

impl Slab {
    fn centre(&self) -> f64 {
        0.5 * (self.z_far + self.z_near)
    }
    fn half_length(&self) -> f64 {
        0.5 * (self.z_near - self.z_far)
    }
    /// The slab `length_m` long right behind this one.
    fn behind(&self, length_m: f64) -> Self {
        Self {
            z_far: self.z_far - length_m,
            z_near: self.z_far,
        }
    }

    /// The slab reaching `sweep_m` further back.
    fn swept(self, sweep_m: f64) -> Self {
        Self {
            z_far: self.z_far - sweep_m,
            z_near: self.z_near,
        }
    }
}

fn cylinder(radius_m: f64, slab: Slab, at_x_m: f64) -> Piece {
    let half = parry_length(slab.half_length().max(1e-6));
    let radius = parry_length(radius_m);
    Piece {
        solid: Solid::Cylinder(Cylinder::new(half, radius)),
        grasp_from_piece: Pose::from_parts(
            parry_vector([at_x_m, 0.0, slab.centre()]),
            Rot3::from_rotation_x(core::f32::consts::FRAC_PI_2),
        ),
        bounding_radius: (half * half + radius * radius).sqrt(),
    }
}

fn cuboid(half_x_m: f64, half_y_m: f64, slab: Slab, at_x_m: f64) -> Piece {
    let half = parry_vector([half_x_m, half_y_m, slab.half_length().max(1e-6)]);
    Piece {
        solid: Solid::Cuboid(Cuboid::new(half)),
        grasp_from_piece: Pose::from_translation(parry_vector([at_x_m, 0.0, slab.centre()])),
        bounding_radius: half.length(),
    }
}

/// The flange and the tool cylinder behind a gripper whose back face is at `z_back`.
fn flange_and_tool(tool: &ToolGeometry, z_back: f64, sweep_m: f64) -> [Piece; 2] {
    let flange = Slab {
        z_far: z_back,
        z_near: z_back,
    }
    .behind(tool.flange_thickness_m);
    let wrist = flange.behind(tool.tool_length_m);
    [
        cylinder(tool.flange_radius_m, flange.swept(sweep_m), 0.0),
        cylinder(tool.tool_radius_m, wrist.swept(sweep_m), 0.0),
    ]
}

/// The suction tool in the grasp frame, each piece made `sweep_m` longer backwards (0: the
/// tool at the grasp; the approach distance: everything it passes through from the
/// pre-grasp on). The cup is a cylinder of the lip's radius up to the cone's height, kept
/// `contact_clearance_m` off the surface: its lip may touch, its body may not.
pub(crate) fn suction_tool(cup: &SuctionCup, tool: &ToolGeometry, sweep_m: f64) -> [Piece; PIECES] {
    let cup_slab = Slab {
        z_far: -cup.height_m.max(tool.contact_clearance_m + 1e-4),
        z_near: -tool.contact_clearance_m,
    };
    let bellows = cup_slab.behind(tool.bellows_length_m);
    let shaft = bellows.behind(tool.shaft_length_m);
    let [flange, wrist] = flange_and_tool(tool, shaft.z_far, sweep_m);
    [
        cylinder(cup.radius_m, cup_slab.swept(sweep_m), 0.0),
        cylinder(tool.bellows_radius_m, bellows.swept(sweep_m), 0.0),
        cylinder(tool.shaft_radius_m, shaft.swept(sweep_m), 0.0),
        flange,
        wrist,
    ]
}

/// The jaw gripper in the grasp frame for a grasp of `width_m` (m) between the pads: the
/// jaws open to that width plus the clearance on each side (at most the maximum opening),
/// the fingertips `tip_below_centre_m` beyond the closing plane, the palm behind the
/// fingers across the maximum opening; each piece made `sweep_m` longer backwards.
pub(crate) fn jaw_tool(
    jaw: &JawConfig,
    tool: &ToolGeometry,
    width_m: f64,
    sweep_m: f64,
) -> [Piece; PIECES] {
    let open = (width_m + 2.0 * tool.contact_clearance_m).min(jaw.max_width_m);
    let finger = Slab {
        z_far: jaw.tip_below_centre_m - jaw.finger_length_m,
        z_near: jaw.tip_below_centre_m,
    };
    let palm = finger.behind(tool.palm_thickness_m);
    let finger_x = 0.5 * (open + jaw.finger_thickness_m);
    let finger_piece = |side: f64| {
        cuboid(
            0.5 * jaw.finger_thickness_m,
            0.5 * jaw.finger_width_m,
            finger.swept(sweep_m),
            side * finger_x,
        )
    };
    let [flange, wrist] = flange_and_tool(tool, palm.z_far, sweep_m);
    [
        finger_piece(1.0),
        finger_piece(-1.0),
        cuboid(
            0.5 * jaw.max_width_m + jaw.finger_thickness_m,
            0.5 * jaw.palm_width_m,
            palm.swept(sweep_m),
            0.0,
        ),
        flange,
        wrist,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The piece's extent along the grasp's z (m).
    fn z_extent(piece: &Piece) -> (f32, f32) {
        let aabb = piece.solid.shape().compute_aabb(&piece.grasp_from_piece);
        (aabb.mins.z / 1e3, aabb.maxs.z / 1e3)
    }

    #[test]
    fn the_suction_tool_stacks_behind_the_lip_and_the_sweep_only_lengthens_it() {
        let (cup, tool) = (SuctionCup::default(), ToolGeometry::default());
        let at_grasp = suction_tool(&cup, &tool, 0.0);
        let swept = suction_tool(&cup, &tool, 0.1);
        // Cup 2 → 10 mm, bellows 10 → 20, shaft 20 → 80, flange 80 → 90, wrist 90 → 170.
        let expected = [
            (-0.010, -0.002),
            (-0.020, -0.010),
            (-0.080, -0.020),
            (-0.090, -0.080),
            (-0.170, -0.090),
        ];
        for ((piece, sweep), (far, near)) in at_grasp.iter().zip(&swept).zip(expected) {
            let (lo, hi) = z_extent(piece);
            assert!(
                (lo - far).abs() < 1e-6 && (hi - near).abs() < 1e-6,
                "{lo} {hi}"
            );
            let (lo, hi) = z_extent(sweep);
            assert!((lo - (far - 0.1)).abs() < 1e-6 && (hi - near).abs() < 1e-6);
            // The bounding sphere holds the piece: its farthest points in many directions.
            let support = piece.solid.shape().as_support_map().unwrap();
            for k in 0..64 {
                let (a, b) = (k as f32 * 0.7, k as f32 * 0.31);
                let dir = parry3d::math::Vector::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos());
                let far = support.local_support_point(dir).length();
                assert!(far <= piece.bounding_radius + 1e-3, "{far}");
            }
        }
    }

    #[test]
    fn the_jaws_open_beside_the_width_and_the_palm_spans_the_maximum_opening() {
        let (jaw, tool) = (JawConfig::default(), ToolGeometry::default());
        let pieces = jaw_tool(&jaw, &tool, 0.03, 0.0);
        let inner = |piece: &Piece| {
            let aabb = piece.solid.shape().compute_aabb(&piece.grasp_from_piece);
            aabb.mins.x.abs().min(aabb.maxs.x.abs()) / 1e3
        };
        // Pads 2 mm off a 30 mm width on each side.
        assert!((inner(&pieces[0]) - 0.017).abs() < 1e-6);
        assert!((inner(&pieces[1]) - 0.017).abs() < 1e-6);
        let (lo, hi) = z_extent(&pieces[0]);
        assert!((hi - 0.005).abs() < 1e-6 && (lo + 0.035).abs() < 1e-6);
        let palm = pieces[2]
            .solid
            .shape()
            .compute_aabb(&pieces[2].grasp_from_piece);
        assert!((palm.maxs.x - 30.0).abs() < 1e-3 && (palm.mins.z + 55.0).abs() < 1e-3);
        // A width beyond the opening leaves the jaws fully open.
        let wide = jaw_tool(&jaw, &tool, 0.049, 0.0);
        assert!((inner(&wide[0]) - 0.025).abs() < 1e-6);
    }
}
