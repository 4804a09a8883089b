//! Zero-copy messages that Pinpoint's processes exchange over iceoryx2 shared memory.
//!
//! Every type is `#[repr(C)]`, holds plain arrays and integers only (no glam or nalgebra
//! types), starts with a `version: u32` field and carries an explicit iceoryx2 type name, so
//! a C or C++ process built against `include/pinpoint.h` reads the same bytes. Conventions
//! (DESIGN §2): SI units, timestamps in nanoseconds of `CLOCK_MONOTONIC`, quaternions
//! `[x, y, z, w]`, transforms named `a_from_b`, points `p_in_a`.
//!
//! Explicit `_reserved` fields fill every gap so that no implicit padding exists; the layout
//! tests in this crate and the C-header test check each offset.

#![deny(missing_docs)]
#![warn(unreachable_pub)]

mod command;
mod grasp;
mod gripper;
mod object_pose;
mod obstacle;
mod pen_sample;
mod preview;

pub use command::{Command, CommandKind, CommitStatus, TaughtGrasp};
pub use grasp::Grasp;
pub use gripper::{Gripper, Grippers, NO_GRIPPER};
pub use object_pose::ObjectPose;
pub use obstacle::Obstacle;
pub use pen_sample::{PenSample, PenStatus};
pub use preview::{GraspPreview, PreviewFlags, MAX_ALTERNATIVES};

/// Version of the message layouts in this crate; bumped on any layout change.
pub const MESSAGE_VERSION: u32 = 6;
