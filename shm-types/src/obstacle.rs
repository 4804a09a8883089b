//! `Obstacle`: what the gripper would hit on its approach, the reason a candidate is refused.

/// What refused a candidate: the gripper, from the pre-grasp to the grasp, would meet it.
/// Its code is `GraspPreview::refusal`; 0 there means nothing was refused.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Obstacle {
    /// The part itself (an overhang, a wall of a pocket beside the grasp).
    Part = 1,
    /// The bin's floor or one of its walls.
    Bin = 2,
    /// The table plane.
    Table = 3,
}

impl Obstacle {
    /// Every obstacle, in code order.
    pub const ALL: [Self; 3] = [Self::Part, Self::Bin, Self::Table];

    /// The code on the wire.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The obstacle of a wire code; `None` for 0 and unknown codes.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.code() == code)
    }

    /// Its name in JSON and logs: `part`, `bin`, `table`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Part => "part",
            Self::Bin => "bin",
            Self::Table => "table",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_zero_is_none() {
        for o in Obstacle::ALL {
            assert_eq!(Obstacle::from_code(o.code()), Some(o));
        }
        assert_eq!(Obstacle::from_code(0), None);
        assert_eq!(Obstacle::from_code(4), None);
    }
}
