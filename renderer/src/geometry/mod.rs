//! Geometry: the scene's [`Triangle`]s ([`triangle`]) and the BVH over them with its ray
//! queries ([`bvh`]), traversed in the 4-wide layout of [`wide`].

pub mod bvh;
pub mod triangle;
pub mod wide;

pub use bvh::{offset_origin, CwBvhReference, Geometry, Hit, OFFSET_RELATIVE, RAY_NANOS};
pub use triangle::{Triangle, TRIANGLE_BYTES};
