//! Pinpoint's bridge to other machines and to ROS 2: the standard ROS 2 messages written as
//! CDR ([`cdr`], [`ros2`]) and the zenoh session that carries them ([`session`]), as
//! `zenoh-bridge-ros2dds` and `rmw_zenoh` expect (key = the topic without its leading
//! slash, payload = the message in CDR). No IPC here: the daemon's `bridge` process wires
//! the shared-memory services to it.

#![deny(missing_docs)]
#![warn(unreachable_pub)]

pub mod cdr;
pub mod ros2;
pub mod session;

pub use cdr::{CdrError, CdrReader, CdrWriter};
pub use ros2::{Header, Pose, Time, TransformStamped};
pub use session::{SessionError, SessionOptions};
pub use zenoh;
