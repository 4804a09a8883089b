//! Pose and calibration: the pen's geometry ([`pen`]), the stations ([`stations`]), the
//! solver ([`solver`] with [`pose_refine`], [`single_view`] and [`rigid_fit`]), the motion
//! filter that fuses every angle at its own time ([`motion_filter`], with its two motion
//! models [`motion_mixture`] of [`motion_model`]), the tracker that runs them per sample
//! ([`tracker`]) with its health ([`health`]), and the calibrations: pivot ([`pivot`]),
//! station survey ([`station_survey`]) and station geometry ([`station_bundle`]).

pub(crate) mod health;
pub(crate) mod motion_filter;
pub(crate) mod motion_mixture;
pub(crate) mod motion_model;
pub(crate) mod pen;
pub(crate) mod pivot;
pub(crate) mod pose_refine;
pub(crate) mod rigid_fit;
pub(crate) mod single_view;
pub(crate) mod solver;
pub(crate) mod station_bundle;
pub(crate) mod station_survey;
pub(crate) mod stations;
pub(crate) mod tracker;
