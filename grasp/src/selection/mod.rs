//! Selection: the User Grasp Metric ([`ugm`]) and the spatial index that re-scores the
//! candidates near the pen tip ([`index`], with the brute-force reference), and the approach
//! check that refuses candidates whose gripper would collide ([`refusals`]), with its
//! verdicts shared with a background sweep ([`verdicts`]).

pub(crate) mod index;
pub(crate) mod refusals;
pub(crate) mod ugm;
pub(crate) mod verdicts;
