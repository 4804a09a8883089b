//! Lighthouse pen hardware, from bytes on a serial port to a solved pen pose.
//!
//! A pen sample flows through one module per stage:
//! [`uart`] (12-byte deck frames) → [`lh2_assembler`] (frames → blocks → per-station rotor
//! turns) → [`lh2`] (offsets → plane angles) →
//! [`clock`] (24 MHz light time → host time) → [`solver`] (angles → `tracker_from_pen`, tip).
//! [`sim`] produces the same byte stream from a known trajectory; [`serial`] holds the thin
//! I/O edges (serial port reader, pseudo-terminals). Nothing here knows about grasps or IPC.

#![deny(missing_docs)]

pub mod accuracy;
pub mod calibration;
pub mod clock;
pub mod decoder;
pub mod health;
pub mod lfsr;
pub mod lh1;
pub mod lh2;
pub mod lh2_assembler;
pub mod ootx;
pub mod pen;
pub mod pivot;
pub mod pose_refine;
pub mod rigid_fit;
pub mod serial;
pub mod sim;
pub mod single_view;
pub mod smoothing;
pub mod solver;
pub mod station_bundle;
pub mod station_survey;
pub mod stations;
pub mod tracker;
pub mod uart;
