//! Evaluation and figures: the paper's virtual experiment ([`experiment`]) and its
//! statistics ([`stats`]), the pictures ([`figures`], [`guess_figure`]) and the agreement of
//! the analytic quality with a reference network ([`agreement`]).

pub(crate) mod agreement;
pub(crate) mod experiment;
pub(crate) mod figures;
pub(crate) mod guess_figure;
pub(crate) mod stats;
