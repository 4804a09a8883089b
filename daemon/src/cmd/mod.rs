//! One module per subcommand.

pub mod calibrate;
pub mod commit;
pub mod dataset;
pub mod decode;
pub mod demo;
pub mod evaluate;
pub mod grasps;
pub mod hop_echo;
pub mod inspect;
pub mod part;
pub mod precompute;
pub mod select;
pub mod simulate;
pub mod soak;
pub mod track;
pub mod watch;
