//! The Pinpoint daemon's processes, wired from the library crates.
//!
//! `pinpoint` is one binary with subcommands ([`cli`]); the `cmd` modules parse arguments
//! and call what the other modules provide, never each other. Each long-running subcommand is
//! a process of the data flow (DESIGN §1): the driver (`driver_loop`: serial bytes →
//! `PenSample`), the selector (`selector_service` around [`selector`]: `PenSample` →
//! `GraspPreview`, commit → `TaughtGrasp` in the [`library`]), the viewer (`preview_watch`),
//! and `demo`, which runs them all on the bundled part ([`children`], [`pen_player`],
//! [`parts`]).
//!
//! Offline: [`offline`] (mesh, views, quality, candidate store), `evaluation_run` (the
//! paper's experiment), `calibration_capture` and `point_pairs` (what the calibrations
//! read and fit), `decode_listing` (bring-up), `soak` (the fault-injection run). Shared:
//! [`ipc`] (the iceoryx2 contract), [`cell`] (work-cell frames), `options`,
//! `output_paths`, [`atomic_file`], `private_dir`, `prefix_lock`, `progress`.
//!
//! Only what the end-to-end tests and the binary use is public; the rest is `pub(crate)`.

#![warn(unreachable_pub)]

pub mod atomic_file;
mod calibration_capture;
pub mod cell;
pub mod children;
pub mod cli;
mod closed_output;
mod cmd;
mod command_client;
mod cpu_affinity;
mod decode_listing;
mod driver_loop;
mod evaluation_run;
mod hop_floor;
mod interrupt;
pub use pinpoint_ipc as ipc;
pub mod library;
mod message_json;
pub mod offline;
mod options;
mod output_paths;
mod part_mesh;
pub mod parts;
pub mod pen_input;
pub mod pen_player;
mod pen_window;
mod point_pairs;
mod prefix_lock;
mod preview_watch;
mod private_dir;
mod progress;
mod ros_bridge;
pub mod selector;
mod selector_service;
mod soak;
mod tracking_report;
mod view;
mod wait_loop;
