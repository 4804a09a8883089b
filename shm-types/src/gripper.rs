//! The grippers, in one vocabulary for every layer: the `Grasp::gripper` message field, the
//! candidate store's gripper column, the cell file, the network contract, the selector's
//! mask and the command-line options.

/// A gripper. Its code is `Grasp::gripper`'s wire value (`include/pinpoint.h`:
/// `PINPOINT_GRIPPER_*`), the candidate store's gripper byte, and the bit `1 << code` of
/// [`Grippers::mask`].
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Gripper {
    /// Suction cup; approach along the grasp frame's z axis.
    Suction = 1,
    /// Parallel jaw; the jaws close along the grasp frame's x axis.
    ParallelJaw = 2,
}

/// `Grasp::gripper` of an empty slot: no grasp.
pub const NO_GRIPPER: u32 = 0;

impl Gripper {
    /// Every gripper, in code order.
    pub const ALL: [Self; 2] = [Self::Suction, Self::ParallelJaw];

    /// The code (store byte, message value).
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The message value (`Grasp::gripper`).
    pub fn wire(self) -> u32 {
        u32::from(self.code())
    }

    /// Its bit in a gripper mask ([`Grippers::mask`], the selector's filter): `1 << code`.
    pub fn bit(self) -> u32 {
        1 << self.code()
    }

    /// The gripper of a code; `None` for [`NO_GRIPPER`] and unknown codes.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|g| g.wire() == code)
    }

    /// Name in data files and JSON (`suction`, `parallel_jaw`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Suction => "suction",
            Self::ParallelJaw => "parallel_jaw",
        }
    }

    /// The gripper named `name` as [`Gripper::name`] spells it.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|g| g.name() == name)
    }

    /// Name in options, the cell file and the network contract (`suction`,
    /// `parallel-jaw`).
    pub fn option_name(self) -> &'static str {
        match self {
            Self::Suction => "suction",
            Self::ParallelJaw => "parallel-jaw",
        }
    }

    /// The gripper named `name` as [`Gripper::option_name`] spells it.
    pub fn from_option_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|g| g.option_name() == name)
    }
}

/// Which grippers a part gets candidates for, or a cell allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Grippers {
    /// Suction cup only.
    #[default]
    Suction,
    /// Parallel jaw only.
    ParallelJaw,
    /// Both; each candidate says which it is for.
    Both,
}

impl Grippers {
    /// Every set, in the order options list them.
    pub const ALL: [Self; 3] = [Self::Suction, Self::ParallelJaw, Self::Both];

    /// Parses `suction`, `parallel-jaw` or `both` (the spelling of options and the cell
    /// file).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|g| g.name() == name)
    }

    /// The name [`Grippers::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Suction => Gripper::Suction.option_name(),
            Self::ParallelJaw => Gripper::ParallelJaw.option_name(),
            Self::Both => "both",
        }
    }

    /// Whether `gripper` is in the set.
    pub fn contains(self, gripper: Gripper) -> bool {
        match self {
            Self::Suction => gripper == Gripper::Suction,
            Self::ParallelJaw => gripper == Gripper::ParallelJaw,
            Self::Both => true,
        }
    }

    /// Whether suction is in the set.
    pub fn suction(self) -> bool {
        self.contains(Gripper::Suction)
    }

    /// Whether the parallel jaw is in the set.
    pub fn parallel_jaw(self) -> bool {
        self.contains(Gripper::ParallelJaw)
    }

    /// The set as a bit mask, bit `1 << code` per gripper (the selector's filter).
    pub fn mask(self) -> u32 {
        Gripper::ALL
            .into_iter()
            .filter(|&g| self.contains(g))
            .fold(0, |mask, g| mask | g.bit())
    }

    /// The set of a mask; `None` when it names no gripper or an unknown one.
    pub fn from_mask(mask: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|g| g.mask() == mask)
    }
}

impl From<Gripper> for Grippers {
    /// The set holding `gripper` alone.
    fn from(gripper: Gripper) -> Self {
        match gripper {
            Gripper::Suction => Self::Suction,
            Gripper::ParallelJaw => Self::ParallelJaw,
        }
    }
}

/// Options name a gripper as [`Gripper::option_name`] spells it.
#[cfg(feature = "clap")]
impl clap::ValueEnum for Gripper {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.option_name()))
    }
}

/// Options name a set as [`Grippers::name`] spells it.
#[cfg(feature = "clap")]
impl clap::ValueEnum for Grippers {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_names_and_masks_are_one_vocabulary() {
        // Pinned: the store format and include/pinpoint.h use these codes.
        assert_eq!(Gripper::Suction.code(), 1);
        assert_eq!(Gripper::ParallelJaw.code(), 2);
        assert_eq!(Gripper::from_code(NO_GRIPPER), None);
        assert_eq!(Gripper::from_code(3), None);
        for g in Gripper::ALL {
            assert_eq!(Gripper::from_code(g.wire()), Some(g));
            assert_eq!(Gripper::from_name(g.name()), Some(g));
            assert_eq!(Gripper::from_option_name(g.option_name()), Some(g));
        }
        assert_eq!(Gripper::Suction.bit(), 1 << 1);
        assert_eq!(Gripper::ParallelJaw.bit(), 1 << 2);
        assert_eq!(Grippers::Suction.mask(), 1 << 1);
        assert_eq!(Grippers::ParallelJaw.mask(), 1 << 2);
        assert_eq!(Grippers::Both.mask(), (1 << 1) | (1 << 2));
        for set in Grippers::ALL {
            assert_eq!(Grippers::parse(set.name()), Some(set));
            assert_eq!(Grippers::from_mask(set.mask()), Some(set));
        }
        assert_eq!(Grippers::from_mask(0), None);
        assert_eq!(Grippers::from_mask(1), None);
        assert_eq!(Grippers::parse("laser"), None);
        for g in Gripper::ALL {
            assert!(Grippers::from(g).contains(g));
            assert_eq!(Grippers::from(g).mask(), g.bit());
        }
    }
}
