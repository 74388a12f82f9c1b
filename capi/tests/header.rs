//! The checked-in header `capi/include/poxel.h` is what cbindgen makes from `src/lib.rs` (and
//! the modules it declares, which cbindgen follows) with `cbindgen.toml` now.
//! `POXEL_BLESS=1 cargo test -p poxel-capi --test header` rewrites it.

use std::path::Path;

#[test]
fn the_checked_in_header_is_what_cbindgen_generates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen parses src/lib.rs");
    let mut made = Vec::new();
    bindings.write(&mut made);
    let path = dir.join("include/poxel.h");
    if std::env::var_os("POXEL_BLESS").is_some() {
        std::fs::write(&path, &made).expect("write include/poxel.h");
        return;
    }
    let checked_in = std::fs::read(&path).unwrap_or_default();
    assert!(
        checked_in == made,
        "capi/include/poxel.h is out of date with src/: run \
         `POXEL_BLESS=1 cargo test -p poxel-capi --test header` and commit the header"
    );
}
