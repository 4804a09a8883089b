//! The Pinpoint daemon's processes, wired from the library crates.
//!
//! `pinpoint` is one binary with subcommands ([`cli`]); the [`cmd`] modules parse arguments
//! and call what the other modules provide, never each other. Each long-running subcommand is
//! a process of the data flow (DESIGN §1): the driver ([`driver_loop`]: serial bytes →
//! `PenSample`), the selector ([`selector_service`] around [`selector`]: `PenSample` →
//! `GraspPreview`, commit → `TaughtGrasp` in the [`library`]), the viewer ([`preview_watch`]),
//! and `demo`, which runs them all on the bundled part ([`children`], [`pen_player`],
//! [`parts`]).
//!
//! Offline: [`offline`] (mesh, views, quality, candidate store), [`evaluation_run`] (the
//! paper's experiment), [`calibration_capture`] and [`point_pairs`] (what the calibrations
//! read and fit), [`decode_listing`] (bring-up), [`soak`] (the fault-injection run). Shared:
//! [`ipc`] (the iceoryx2 contract), [`cell`] (work-cell frames), [`options`],
//! [`output_paths`], [`atomic_file`], [`private_dir`], [`prefix_lock`], [`progress`].

pub mod atomic_file;
pub mod calibration_capture;
pub mod cell;
pub mod children;
pub mod cli;
pub mod cmd;
pub mod decode_listing;
pub mod driver_loop;
pub mod evaluation_run;
pub mod hop_floor;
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
pub mod preview_watch;
pub mod private_dir;
pub mod progress;
pub mod selector;
pub mod selector_service;
pub mod soak;
pub mod tracking_report;
pub mod wait_loop;
