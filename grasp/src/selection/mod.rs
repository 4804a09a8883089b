//! Selection: the User Grasp Metric ([`ugm`]) and the spatial index that re-scores the
//! candidates near the pen tip ([`index`], with the brute-force reference).

pub(crate) mod index;
pub(crate) mod ugm;
