//! One module per subcommand.

pub(crate) mod bridge;
pub(crate) mod calibrate;
pub(crate) mod commit;
pub(crate) mod dataset;
pub(crate) mod decode;
pub(crate) mod demo;
pub(crate) mod evaluate;
pub(crate) mod grasps;
pub(crate) mod hop_echo;
pub(crate) mod inspect;
pub(crate) mod part;
pub(crate) mod precompute;
pub(crate) mod select;
pub(crate) mod simulate;
pub(crate) mod soak;
pub(crate) mod track;
pub(crate) mod view;
pub(crate) mod watch;
