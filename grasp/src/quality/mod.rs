//! Quality models: the part on its table as parry3d ray casts it ([`scene`]), the ray-cast candidates with the analytic suction seal
//! ([`candidates`]) of the compliant cup ([`suction_cup`]), the analytic parallel-jaw metric ([`parallel_jaw`], the gripper's
//! geometry in [`jaw_gripper`]), the user's gripper file ([`gripper_file`]), the resistance to the part's weight ([`weight`]), the
//! FC-GQ-CNN run by tract ([`gqcnn`]), the mesh's check of the candidates it rates high ([`analytic_check`]) and its training
//! data ([`dataset`]).

pub(crate) mod analytic_check;
pub(crate) mod candidates;
pub(crate) mod dataset;
pub(crate) mod gqcnn;
pub(crate) mod gripper_file;
pub(crate) mod jaw_gripper;
pub(crate) mod parallel_jaw;
pub(crate) mod scene;
pub(crate) mod suction_cup;
pub(crate) mod weight;
