//! Rendering and views: virtual cameras on rings around the part ([`views`]), depth images
//! ([`depth_image`]) rendered by ray casting ([`render`]), and a depth image's surface as a
//! mesh ([`depth_mesh`]).

pub(crate) mod depth_image;
pub(crate) mod depth_mesh;
pub(crate) mod render;
pub(crate) mod views;
