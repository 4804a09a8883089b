//! The Pinpoint daemon's processes, wired from the library crates.
//!
//! `pinpoint` is one binary with subcommands ([`cli`]); each long-running subcommand is a
//! process of the data flow (DESIGN §1): [`cmd::driver`] (serial bytes → `PenSample`),
//! [`cmd::select`] (`PenSample` → `GraspPreview`, commit → `TaughtGrasp`), [`cmd::watch`]
//! (prints previews), and [`cmd::demo`] which runs them all on the bundled part.
//! The logic they share is small: [`ipc`] (iceoryx2 endpoints), [`cell`] (work-cell
//! frames), [`selector`] (the re-scoring loop's state), [`library`] (taught grasps on disk).

pub mod atomic_file;
pub mod cell;
pub mod children;
pub mod cli;
pub mod cmd;
pub mod interrupt;
pub use pinpoint_ipc as ipc;
pub mod library;
pub mod message_json;
pub mod offline;
pub mod options;
pub mod output_paths;
pub mod parts;
pub mod pen_input;
pub mod pen_player;
pub mod point_pairs;
pub mod prefix_lock;
pub mod private_dir;
pub mod selector;
pub mod tracking_report;
