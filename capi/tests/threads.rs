//! The C API's threading rules, exercised from Rust through the exported functions: a program
//! shared by threads gives every thread the same bits, a generic program shared by threads
//! takes each thread's parameter values on its own packets, and a packet already in use (here:
//! by the run whose callback touches it) is refused with `PXL_STATUS_BUSY`.

use poxel::*;
use std::ffi::{c_void, CStr};
use std::ptr::null;

fn ok(status: PxlStatus) {
    assert_eq!(status, PxlStatus::Ok, "{:?}", unsafe {
        CStr::from_ptr(pxl_last_error())
    });
}

/// A program compiled from a std material, and its session freed.
fn program() -> usize {
    compile(false, None)
}

/// The program of `program()` compiled generic or specialized, with the checker's first
/// colour `a` (None: its default).
fn compile(generic: bool, a: Option<[f32; 3]>) -> usize {
    let param = a.map(|value| PxlParam {
        name: c"a".as_ptr(),
        ty: PxlType::Color as u32,
        value,
        string: null(),
    });
    let (params, count) = match &param {
        Some(p) => (p as *const PxlParam, 1),
        None => (null(), 0),
    };
    let mut session = std::ptr::null_mut();
    let mut program = std::ptr::null_mut();
    unsafe {
        ok(pxl_session_new(&mut session));
        ok(pxl_session_add_source(
            session,
            c"t.pxl".as_ptr(),
            c"material m = checker(3.0) >> shadowed(lambert());".as_ptr(),
        ));
        let compile = if generic {
            pxl_compile_generic
        } else {
            pxl_compile
        };
        ok(compile(
            session,
            c"m".as_ptr(),
            2,
            params,
            count,
            null(),
            &mut program,
        ));
        ok(pxl_session_free(session));
    }
    program as usize
}

unsafe extern "C" fn one_light(_: *mut c_void) -> u32 {
    1
}

unsafe extern "C" fn overhead_light(
    _: *mut c_void,
    active: u64,
    lanes: usize,
    _index: *const f32,
    p: PxlLanes3,
    _n: PxlLanes3,
    l: PxlLanes3Mut,
    cl: PxlLanes3Mut,
    dist: *mut f32,
    pdf: *mut f32,
) {
    for i in (0..lanes).filter(|i| active >> i & 1 != 0) {
        unsafe {
            let d = 4.0 - *p.y.add(i);
            *l.x.add(i) = 0.0;
            *l.y.add(i) = 1.0;
            *l.z.add(i) = 0.0;
            for c in [cl.x, cl.y, cl.z] {
                *c.add(i) = 10.0 / (d * d);
            }
            *dist.add(i) = d;
            *pdf.add(i) = f32::INFINITY;
        }
    }
}

unsafe extern "C" fn nothing_occludes(
    _: *mut c_void,
    active: u64,
    _lanes: usize,
    _p: PxlLanes3,
    _l: PxlLanes3,
    _dist: *const f32,
) -> u64 {
    active
}

/// The services the program calls: one light overhead, nothing in the way.
fn host(user_data: *mut c_void) -> PxlHost {
    PxlHost {
        struct_size: size_of::<PxlHost>(),
        user_data,
        texture: None,
        visible: Some(nothing_occludes),
        trace: None,
        radiosity: None,
        light_count: Some(one_light),
        light_sample: Some(overhead_light),
        light_pick: None,
        bounce: None,
        light_pdf: None,
        sample: None,
        radiosity_indirect: None,
    }
}

/// Shades 64 lanes with `program` on a packet of this thread; the red channel's bits.
fn shade(program: usize) -> Vec<u32> {
    shade_with(program, None)
}

/// As `shade`, the packet's parameter `a` set to `a` first (if given).
fn shade_with(program: usize, a: Option<[f32; 3]>) -> Vec<u32> {
    let program = program as *const PxlProgram;
    let mut packet = std::ptr::null_mut();
    let xs: Vec<f32> = (0..64).map(|i| i as f32 / 64.0).collect();
    let up = [1.0f32; 64];
    let mut red = [0.0f32; 64];
    unsafe {
        ok(pxl_packet_new(program, 64, &mut packet));
        if let Some(a) = a {
            ok(pxl_packet_set_param(packet, c"a".as_ptr(), a.as_ptr(), 3));
        }
        for (field, c, v) in [
            (c"uv", 0, &xs[..]),
            (c"uv", 1, &xs[..]),
            (c"N", 1, &up[..]),
            (c"P", 0, &xs[..]),
        ] {
            ok(pxl_packet_set_lanes(
                packet,
                field.as_ptr(),
                c,
                v.as_ptr(),
                64,
            ));
        }
        ok(pxl_run(program, packet, &host(std::ptr::null_mut())));
        ok(pxl_packet_get_lanes(
            packet,
            c"C".as_ptr(),
            0,
            red.as_mut_ptr(),
            64,
        ));
        ok(pxl_packet_free(packet));
    }
    red.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_program_shared_by_threads_gives_each_the_same_bits() {
    let program = program();
    let alone = shade(program);
    assert!(alone.iter().any(|&b| f32::from_bits(b) > 0.0));
    let threads: Vec<_> = (0..4)
        .map(|_| std::thread::spawn(move || (0..50).map(|_| shade(program)).collect::<Vec<_>>()))
        .collect();
    for t in threads {
        for run in t.join().expect("no thread panics") {
            assert_eq!(run, alone);
        }
    }
    unsafe { ok(pxl_program_free(program as *mut PxlProgram)) };
}

#[test]
fn threads_sharing_a_generic_program_each_get_their_own_parameter_values() {
    let generic = compile(true, None);
    let colours: Vec<[f32; 3]> = (0..4).map(|t| [0.2 + 0.2 * t as f32, 0.5, 0.1]).collect();
    let expected: Vec<Vec<u32>> = colours
        .iter()
        .map(|&a| {
            let own = compile(false, Some(a));
            let bits = shade(own);
            unsafe { ok(pxl_program_free(own as *mut PxlProgram)) };
            bits
        })
        .collect();
    assert!(
        expected.windows(2).all(|w| w[0] != w[1]),
        "the colours matter"
    );
    let threads: Vec<_> = colours
        .iter()
        .map(|&a| {
            std::thread::spawn(move || {
                (0..50)
                    .map(|_| shade_with(generic, Some(a)))
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    for (t, want) in threads.into_iter().zip(&expected) {
        for run in t.join().expect("no thread panics") {
            assert_eq!(&run, want);
        }
    }
    // The program itself is unchanged: a new packet has the default.
    let specialized = program();
    assert_eq!(shade(generic), shade(specialized));
    unsafe {
        ok(pxl_program_free(generic as *mut PxlProgram));
        ok(pxl_program_free(specialized as *mut PxlProgram));
    }
}

/// The packet of the running call, for the callback below.
unsafe extern "C" fn touch_own_packet(user_data: *mut c_void) -> u32 {
    let status = unsafe { pxl_packet_set_len(user_data.cast(), 1) };
    assert_eq!(status, PxlStatus::Busy);
    1
}

#[test]
fn a_packet_in_use_is_busy() {
    let program = program() as *const PxlProgram;
    let mut packet = std::ptr::null_mut();
    unsafe {
        ok(pxl_packet_new(program, 8, &mut packet));
        let mut h = host(packet.cast());
        h.light_count = Some(touch_own_packet);
        ok(pxl_run(program, packet, &h));
        let message = CStr::from_ptr(pxl_last_error()).to_string_lossy();
        assert!(message.contains("in use"), "{message}");
        ok(pxl_packet_free(packet));
        ok(pxl_program_free(program as *mut PxlProgram));
    }
}
