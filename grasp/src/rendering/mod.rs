//! Rendering and views: virtual cameras on rings around the part ([`views`]), depth images
//! ([`depth_image`]) rendered by ray casting ([`render`]), a depth image's surface as a
//! mesh ([`depth_mesh`]) and its normals at a scale ([`image_normals`]), and how much of a
//! part's sealing surface the views reach ([`coverage`]).

pub(crate) mod coverage;
pub(crate) mod depth_image;
pub(crate) mod depth_mesh;
pub(crate) mod image_normals;
pub(crate) mod render;
pub(crate) mod views;
