//! `PxlHost` from Rust, through the exported functions: a program that calls every method of
//! the Rust `Host` trait gets every C callback; each NULL callback is refused by name before
//! anything runs; a host compiled against an older, smaller `PxlHost` is read only as far as
//! its `struct_size`.

use poxel::*;
use std::ffi::{c_void, CStr};
use std::mem::offset_of;
use std::ptr::{null, null_mut};

/// Calls one host method each (`lambert` in a light loop and in `sample_lights` for the light
/// loop's and the light selection's).
const SOURCE: &str = "
shader every() {
    C += texture(\"t.png\");
    C += trace(P, N) + radiosity() + radiosity_indirect();
    C += bounce(P, N, N, 1.0) * light_pdf();
    let s = sample(0.0);
    C += color(s.x, s.y, s.z);
}
material every = every() >> each_light(if visible() then lambert()) >> sample_lights(1, lambert());
";

/// The callbacks, in `PxlHost`'s order after `user_data`.
const NAMES: [&str; 11] = [
    "texture",
    "visible",
    "trace",
    "radiosity",
    "light_count",
    "light_sample",
    "light_pick",
    "bounce",
    "light_pdf",
    "sample",
    "radiosity_indirect",
];

/// What the callbacks saw: calls per callback (in `NAMES`' order) and the lane counts given.
#[derive(Default)]
struct Seen {
    calls: [usize; 11],
    lanes: Vec<usize>,
}

/// The `Seen` behind `user_data`, counting a call of callback `i` with `lanes` lanes.
///
/// # Safety
/// `user` must be the `Seen` of the running test.
unsafe fn saw(user: *mut c_void, i: usize, lanes: usize) {
    let seen = unsafe { &mut *user.cast::<Seen>() };
    seen.calls[i] += 1;
    seen.lanes.push(lanes);
}

/// Writes `value` into the active lanes of `out`.
///
/// # Safety
/// `out` must have `lanes` writable floats per component.
unsafe fn fill(active: u64, lanes: usize, out: PxlLanes3Mut, value: f32) {
    for i in (0..lanes).filter(|i| active >> i & 1 != 0) {
        unsafe {
            *out.x.add(i) = value;
            *out.y.add(i) = value;
            *out.z.add(i) = value;
        }
    }
}

unsafe extern "C" fn texture(
    user: *mut c_void,
    _: u32,
    active: u64,
    lanes: usize,
    _: *const f32,
    _: *const f32,
    _: *const f32,
    out: PxlLanes4Mut,
) {
    unsafe {
        saw(user, 0, lanes);
        fill(
            active,
            lanes,
            PxlLanes3Mut {
                x: out.r,
                y: out.g,
                z: out.b,
            },
            0.0,
        );
        fill(
            active,
            lanes,
            PxlLanes3Mut {
                x: out.a,
                y: out.a,
                z: out.a,
            },
            1.0,
        );
    }
}

unsafe extern "C" fn visible(
    user: *mut c_void,
    active: u64,
    lanes: usize,
    _: PxlLanes3,
    _: PxlLanes3,
    _: *const f32,
) -> u64 {
    unsafe { saw(user, 1, lanes) };
    active
}

/// A callback of `trace`'s signature (also `radiosity`'s and `radiosity_indirect`'s), counted
/// as callback `$i`, answering black.
macro_rules! black {
    ($name:ident, $i:expr) => {
        unsafe extern "C" fn $name(
            user: *mut c_void,
            active: u64,
            lanes: usize,
            _: PxlLanes3,
            _: PxlLanes3,
            out: PxlLanes3Mut,
        ) {
            unsafe {
                saw(user, $i, lanes);
                fill(active, lanes, out, 0.0);
            }
        }
    };
}
black!(trace, 2);
black!(radiosity, 3);
black!(radiosity_indirect, 10);

/// A callback of `light_sample`'s signature (also `light_pick`'s), counted as callback `$i`,
/// answering a light overhead.
macro_rules! overhead_light {
    ($name:ident, $i:expr) => {
        #[allow(clippy::too_many_arguments)]
        unsafe extern "C" fn $name(
            user: *mut c_void,
            active: u64,
            lanes: usize,
            _: *const f32,
            _: PxlLanes3,
            _: PxlLanes3,
            l: PxlLanes3Mut,
            cl: PxlLanes3Mut,
            dist: *mut f32,
            pdf: *mut f32,
        ) {
            unsafe {
                saw(user, $i, lanes);
                overhead(active, lanes, l, cl, dist, pdf);
            }
        }
    };
}
overhead_light!(light_sample, 5);
overhead_light!(light_pick, 6);

unsafe extern "C" fn light_count(user: *mut c_void) -> u32 {
    unsafe { saw(user, 4, 0) };
    2
}

/// A light straight above, one unit away.
///
/// # Safety
/// Every array must have `lanes` writable floats.
unsafe fn overhead(
    active: u64,
    lanes: usize,
    l: PxlLanes3Mut,
    cl: PxlLanes3Mut,
    dist: *mut f32,
    pdf: *mut f32,
) {
    unsafe {
        fill(active, lanes, l, 0.0);
        fill(
            active,
            lanes,
            PxlLanes3Mut {
                x: l.y,
                y: l.y,
                z: l.y,
            },
            1.0,
        );
        fill(active, lanes, cl, 1.0);
        fill(
            active,
            lanes,
            PxlLanes3Mut {
                x: dist,
                y: dist,
                z: pdf,
            },
            1.0,
        );
    }
}

unsafe extern "C" fn bounce(
    user: *mut c_void,
    active: u64,
    lanes: usize,
    _: PxlLanes3,
    _: PxlLanes3,
    _: PxlLanes3,
    _: *const f32,
    out: PxlLanes3Mut,
) {
    unsafe {
        saw(user, 7, lanes);
        fill(active, lanes, out, 0.0);
    }
}

unsafe extern "C" fn light_pdf(user: *mut c_void, active: u64, lanes: usize, out: *mut f32) {
    unsafe {
        saw(user, 8, lanes);
        fill(
            active,
            lanes,
            PxlLanes3Mut {
                x: out,
                y: out,
                z: out,
            },
            0.0,
        );
    }
}

/// Lane `i`'s sample: `i / 8` in every dimension, so the lanes differ.
unsafe extern "C" fn sample(
    user: *mut c_void,
    active: u64,
    lanes: usize,
    _: *const f32,
    out: PxlLanes3Mut,
) {
    unsafe { saw(user, 9, lanes) };
    for i in (0..lanes).filter(|i| active >> i & 1 != 0) {
        let v = i as f32 / 8.0;
        unsafe {
            *out.x.add(i) = v;
            *out.y.add(i) = v;
            *out.z.add(i) = v;
        }
    }
}

/// A host with every callback, reporting to `seen`.
fn every_callback(seen: &mut Seen) -> PxlHost {
    PxlHost {
        struct_size: size_of::<PxlHost>(),
        user_data: (seen as *mut Seen).cast(),
        texture: Some(texture),
        visible: Some(visible),
        trace: Some(trace),
        radiosity: Some(radiosity),
        light_count: Some(light_count),
        light_sample: Some(light_sample),
        light_pick: Some(light_pick),
        bounce: Some(bounce),
        light_pdf: Some(light_pdf),
        sample: Some(sample),
        radiosity_indirect: Some(radiosity_indirect),
    }
}

/// `host` with callback `i` (in `NAMES`' order) NULL.
fn without(mut host: PxlHost, i: usize) -> PxlHost {
    match i {
        0 => host.texture = None,
        1 => host.visible = None,
        2 => host.trace = None,
        3 => host.radiosity = None,
        4 => host.light_count = None,
        5 => host.light_sample = None,
        6 => host.light_pick = None,
        7 => host.bounce = None,
        8 => host.light_pdf = None,
        9 => host.sample = None,
        _ => host.radiosity_indirect = None,
    }
    host
}

fn message() -> String {
    unsafe { CStr::from_ptr(pxl_last_error()) }
        .to_string_lossy()
        .into_owned()
}

fn ok(status: PxlStatus) {
    assert_eq!(status, PxlStatus::Ok, "{}", message());
}

/// The program of `SOURCE` at `-O2`.
fn program() -> *mut PxlProgram {
    let (mut session, mut program) = (null_mut(), null_mut());
    unsafe {
        ok(pxl_session_new(&mut session));
        let text = std::ffi::CString::new(SOURCE).unwrap();
        ok(pxl_session_add_source(
            session,
            c"every.pxl".as_ptr(),
            text.as_ptr(),
        ));
        ok(pxl_compile(
            session,
            c"every".as_ptr(),
            2,
            null(),
            0,
            null(),
            &mut program,
        ));
        ok(pxl_session_free(session));
    }
    program
}

/// Runs `program` on a packet of 8 lanes with `host`; the status and the red channel.
fn run(program: *mut PxlProgram, host: *const PxlHost) -> (PxlStatus, [f32; 8]) {
    let mut packet = null_mut();
    let mut red = [0.0f32; 8];
    unsafe {
        ok(pxl_packet_new(program, 8, &mut packet));
        ok(pxl_packet_set_lanes(
            packet,
            c"N".as_ptr(),
            1,
            [1.0f32; 8].as_ptr(),
            8,
        ));
        let status = pxl_run(program, packet, host);
        if status == PxlStatus::Ok {
            ok(pxl_packet_get_lanes(
                packet,
                c"C".as_ptr(),
                0,
                red.as_mut_ptr(),
                8,
            ));
        }
        ok(pxl_packet_free(packet));
        (status, red)
    }
}

#[test]
fn a_program_calling_every_service_gets_every_callback() {
    let program = program();
    let mut services = 0;
    unsafe { ok(pxl_program_services(program, &mut services)) };
    assert_eq!(services, 127, "every PXL_SERVICE_* bit");
    let mut seen = Seen::default();
    let host = every_callback(&mut seen);
    let (status, red) = run(program, &host);
    ok(status);
    for (name, calls) in NAMES.iter().zip(seen.calls) {
        assert!(calls > 0, "`{name}` was not called");
    }
    assert!(
        seen.lanes.iter().all(|&n| n == 0 || n == 8),
        "{:?}",
        seen.lanes
    );
    // The sampler's answer reaches the result: it differs by lane as `sample` does.
    assert!(red.windows(2).all(|w| w[0] != w[1]), "{red:?}");
    unsafe { ok(pxl_program_free(program)) };
}

#[test]
fn every_null_callback_is_refused_by_name_before_anything_runs() {
    let program = program();
    for (i, name) in NAMES.iter().enumerate() {
        let mut seen = Seen::default();
        let host = without(every_callback(&mut seen), i);
        assert_eq!(
            unsafe { pxl_program_check_host(program, &host) },
            PxlStatus::MissingService
        );
        assert!(
            message().contains(&format!("`{name}` callback is NULL")),
            "{name}: {}",
            message()
        );
        let (status, _) = run(program, &host);
        assert_eq!(status, PxlStatus::MissingService, "{name}");
        assert_eq!(seen.calls, [0; 11], "{name}: nothing ran");
    }
    let (status, _) = run(program, null());
    assert_eq!(status, PxlStatus::MissingService);
    assert!(message().contains("`texture`"), "{}", message());
    unsafe { ok(pxl_program_free(program)) };
}

#[test]
fn an_older_smaller_host_is_read_only_as_far_as_its_struct_size() {
    let program = program();
    // A host compiled when `PxlHost` ended after `light_sample`: the callbacks past its
    // `struct_size` (here set, as whatever memory follows a smaller struct) count as NULL.
    let mut seen = Seen::default();
    let mut host = every_callback(&mut seen);
    host.struct_size = offset_of!(PxlHost, light_pick);
    let (status, _) = run(program, &host);
    assert_eq!(status, PxlStatus::MissingService);
    let m = message();
    assert!(
        m.contains("`light_pick`") && m.contains("struct_size"),
        "{m}"
    );
    assert_eq!(seen.calls, [0; 11]);
    // A struct_size that ends inside a callback reads none of it.
    host.struct_size = offset_of!(PxlHost, light_pick) + 3;
    assert_eq!(run(program, &host).0, PxlStatus::MissingService);
    assert!(message().contains("`light_pick`"), "{}", message());
    // A newer, larger host: the callbacks this library knows are used.
    host.struct_size = size_of::<PxlHost>() + 64;
    ok(run(program, &host).0);
    // Too small to hold `user_data`: refused.
    host.struct_size = 8;
    assert_eq!(run(program, &host).0, PxlStatus::OutOfRange);
    assert!(message().contains("struct_size is 8"), "{}", message());
    // A pointer where the size belongs (a host that never set it): refused.
    host.struct_size = &seen as *const Seen as usize;
    assert_eq!(run(program, &host).0, PxlStatus::OutOfRange);
    assert!(message().contains("at most 4096"), "{}", message());
    unsafe { ok(pxl_program_free(program)) };
}
