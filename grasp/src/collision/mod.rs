//! Collisions of the gripper with the part and the cell along its approach: the tool's
//! pieces in the grasp frame ([`tool_shape`]), the cell's table and bin ([`obstacles`]) and
//! the check itself ([`approach_check`]).

pub(crate) mod approach_check;
pub(crate) mod obstacles;
pub(crate) mod tool_shape;
