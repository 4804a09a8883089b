//! `Command` (operator → selector) and `TaughtGrasp` (selector → cell).

use crate::grasp::Grasp;
use iceoryx2::prelude::ZeroCopySend;

/// What a [`Command`] asks for (`Command::kind`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandKind {
    /// Store the current preview's best (or selected) grasp in the grasp library.
    Commit = 1,
    /// Forget the selected alternative and the last preview.
    Clear = 2,
    /// Make alternative `argument` (0-based) the one a commit stores.
    SelectAlternative = 3,
    /// Make the next grasp of the current preview the one a commit stores: the best, then
    /// each alternative in turn, then the best again.
    NextAlternative = 4,
}

impl CommandKind {
    /// Decodes the wire value; `None` for an unknown code.
    pub fn from_u32(value: u32) -> Option<Self> {
        Some(match value {
            1 => Self::Commit,
            2 => Self::Clear,
            3 => Self::SelectAlternative,
            4 => Self::NextAlternative,
            _ => return None,
        })
    }

    /// The command an operator names with `word` (`commit`, `clear` or `next`: the view's
    /// `POST /command` and the bridge's `command` topic); `None` for any other word.
    /// `SelectAlternative` has no word: it needs its argument.
    pub fn from_word(word: &str) -> Option<Self> {
        Some(match word {
            "commit" => Self::Commit,
            "clear" => Self::Clear,
            "next" => Self::NextAlternative,
            _ => return None,
        })
    }

    /// The word of [`Self::from_word`] (`select_alternative` for the one without a word).
    pub fn word(self) -> &'static str {
        match self {
            Self::Commit => "commit",
            Self::Clear => "clear",
            Self::SelectAlternative => "select_alternative",
            Self::NextAlternative => "next",
        }
    }
}

/// An operator command from a pedal, UI or the CLI.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pinpoint::Command")]
pub struct Command {
    /// Layout version, [`crate::MESSAGE_VERSION`].
    pub version: u32,
    /// [`CommandKind`] as `u32`.
    pub kind: u32,
    /// Sender's command counter.
    pub seq: u64,
    /// Host time (ns) the command was issued.
    pub t_ns: u64,
    /// Kind-specific argument (alternative index for `SelectAlternative`).
    pub argument: u32,
    /// Always 0.
    pub _reserved: u32,
}

/// A grasp the operator committed, as stored in the grasp library.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pinpoint::TaughtGrasp")]
pub struct TaughtGrasp {
    /// Layout version, [`crate::MESSAGE_VERSION`].
    pub version: u32,
    /// Part identifier.
    pub object_id: u32,
    /// Counter of taught grasps of this selector run.
    pub seq: u64,
    /// Host time (ns) of the commit.
    pub t_commit_ns: u64,
    /// `PenSample::seq` of the preview that was committed.
    pub pen_seq: u64,
    /// The operator's initial grasp guess P, the tip in the object frame (m).
    pub guess_in_object: [f64; 3],
    /// Index of the grasp in the part's grasp library file (0-based); meaningful only when
    /// `status` is [`CommitStatus::Stored`].
    pub library_index: u32,
    /// [`CommitStatus`]: whether the grasp was stored, and if not, why. (This word was
    /// reserved and always 0 before; 0 is `Stored`, so older writers read right.)
    pub status: u32,
    /// The committed grasp.
    pub grasp: Grasp,
}

impl Default for TaughtGrasp {
    /// An empty answer: no grasp, status [`CommitStatus::Stored`] until set.
    fn default() -> Self {
        Self {
            version: crate::MESSAGE_VERSION,
            object_id: 0,
            seq: 0,
            t_commit_ns: 0,
            pen_seq: 0,
            guess_in_object: [0.0; 3],
            library_index: 0,
            status: CommitStatus::Stored as u32,
            grasp: Grasp::default(),
        }
    }
}

/// Outcome of a commit, in [`TaughtGrasp::status`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommitStatus {
    /// Stored in the library at `library_index`.
    Stored = 0,
    /// Not stored: no preview with a grasp near the pen yet (`grasp` is empty).
    NoGrasp = 1,
    /// Not stored: the library could not be written (full disk, read-only folder); the
    /// selector's log says why. `grasp` is the one that was not stored.
    WriteFailed = 2,
}

impl CommitStatus {
    /// The status of a raw value, `None` for an unknown one.
    pub fn from_u32(value: u32) -> Option<Self> {
        Some(match value {
            0 => Self::Stored,
            1 => Self::NoGrasp,
            2 => Self::WriteFailed,
            _ => return None,
        })
    }

    /// What the status means, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Stored => "stored",
            Self::NoGrasp => "no grasp near the pen yet",
            Self::WriteFailed => "the library could not be written (see the selector's log)",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    const _: () = assert!(size_of::<Command>() == 32);
    const _: () = assert!(align_of::<Command>() == 8);
    const _: () = assert!(size_of::<TaughtGrasp>() == 64 + 264);
    const _: () = assert!(align_of::<TaughtGrasp>() == 8);

    #[test]
    fn offsets() {
        assert_eq!(offset_of!(Command, argument), 24);
        assert_eq!(offset_of!(TaughtGrasp, guess_in_object), 32);
        assert_eq!(offset_of!(TaughtGrasp, library_index), 56);
        assert_eq!(offset_of!(TaughtGrasp, grasp), 64);
    }

    #[test]
    fn kinds_round_trip() {
        for code in 1..5 {
            assert_eq!(CommandKind::from_u32(code).map(|k| k as u32), Some(code));
        }
        assert_eq!(CommandKind::from_u32(0), None);
        for word in ["commit", "clear", "next"] {
            assert_eq!(
                CommandKind::from_word(word).map(CommandKind::word),
                Some(word)
            );
        }
        assert_eq!(CommandKind::from_word("select_alternative"), None);
        assert_eq!(CommandKind::from_word("Commit"), None);
    }
}
