//! The standard library: `.pxl` sources embedded in the binary and loaded by every
//! [`Session`](crate::Session), in dependency order.

/// `(file name, source)` of every std file, in load order.
pub const FILES: &[(&str, &str)] = &[
    ("<std>/lighting.pxl", include_str!("../std/lighting.pxl")),
    ("<std>/raytrace.pxl", include_str!("../std/raytrace.pxl")),
    ("<std>/texture.pxl", include_str!("../std/texture.pxl")),
    (
        "<std>/procedural.pxl",
        include_str!("../std/procedural.pxl"),
    ),
    ("<std>/mtl.pxl", include_str!("../std/mtl.pxl")),
    ("<std>/pathtrace.pxl", include_str!("../std/pathtrace.pxl")),
    ("<std>/openpbr.pxl", include_str!("../std/openpbr.pxl")),
];
