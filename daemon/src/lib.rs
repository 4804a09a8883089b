//! The Pinpoint daemon's processes, wired from the library crates.
//!
//! `pinpoint` is one binary with subcommands ([`cli`]); each long-running subcommand is a
//! process of the data flow (DESIGN §1): `driver` in [`cmd::track`] (serial bytes → `PenSample`),
//! [`cmd::select`] (`PenSample` → `GraspPreview`, commit → `TaughtGrasp`), [`cmd::watch`]
//! (prints previews), and [`cmd::demo`] which runs them all on the bundled part.
//! The `cmd` modules parse arguments and call what they share, never each other (the
//! driver is `track --publish`): [`ipc`] (the iceoryx2 contract), [`offline`] (mesh, views,
//! quality, candidate store), [`pen_player`] (the simulated pen on a pty), [`children`]
//! (owned child processes), [`parts`] (bundled meshes), [`cell`] (work-cell frames),
//! [`selector`] (the re-scoring loop's state), [`library`] (taught grasps on disk),
//! [`options`], [`output_paths`], [`atomic_file`], [`private_dir`], [`prefix_lock`].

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
