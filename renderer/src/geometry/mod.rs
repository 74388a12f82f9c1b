//! Geometry: the scene's [`Triangle`]s ([`triangle`]) and the BVH over them with its ray
//! queries ([`bvh`]).

pub mod bvh;
pub mod triangle;

pub use bvh::{offset_origin, Geometry, Hit, OFFSET_RELATIVE, RAY_NANOS};
pub use triangle::{Triangle, TRIANGLE_BYTES};
