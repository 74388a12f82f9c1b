//! The library's version, for a caller to compare the header it was compiled with
//! (`PXL_VERSION_*`) against the library it runs with (`pxl_version`).

/// The major version: a caller compiled against another major version may not work.
pub const PXL_VERSION_MAJOR: u32 = 0;
/// The minor version (with major version 0, minor versions may change the ABI too).
pub const PXL_VERSION_MINOR: u32 = 1;
/// The patch version.
pub const PXL_VERSION_PATCH: u32 = 0;
/// The version as one number, `(major << 16) | (minor << 8) | patch`, as `pxl_version`
/// gives it.
pub const PXL_VERSION: u32 =
    (PXL_VERSION_MAJOR << 16) | (PXL_VERSION_MINOR << 8) | PXL_VERSION_PATCH;

/// The version of the library linked, as [`PXL_VERSION`] packs it: compare it with the
/// header's `PXL_VERSION` (a library older than the header may lack what the header
/// declares). The one function that returns no `PxlStatus`.
#[no_mangle]
pub extern "C" fn pxl_version() -> u32 {
    PXL_VERSION
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_version_is_the_crates() {
        let crate_version = [
            env!("CARGO_PKG_VERSION_MAJOR"),
            env!("CARGO_PKG_VERSION_MINOR"),
            env!("CARGO_PKG_VERSION_PATCH"),
        ]
        .map(|v| v.parse::<u32>().expect("a number"));
        assert_eq!(
            [PXL_VERSION_MAJOR, PXL_VERSION_MINOR, PXL_VERSION_PATCH],
            crate_version
        );
        assert_eq!(pxl_version(), 0x00_01_00);
        assert_eq!(pxl_version(), poxel_embed::version_number());
        assert_eq!(
            poxel_embed::version_parts(),
            (PXL_VERSION_MAJOR, PXL_VERSION_MINOR, PXL_VERSION_PATCH)
        );
    }
}
