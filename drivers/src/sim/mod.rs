//! Simulation: the deck's byte stream from a known trajectory ([`pen_sim`]) and the
//! accuracy study over simulated poses ([`accuracy`]).

pub(crate) mod accuracy;
pub(crate) mod pen_sim;
