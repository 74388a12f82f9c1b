//! Host callbacks: the services a C renderer gives a run (`PxlHost`), the adapter that
//! offers them to the VM as a [`Host`], and `pxl_run`.

use crate::check::read_ptr;
use crate::handles::{program_of, with_packet, PxlPacket, PxlProgram};
use crate::status::{guard, PxlStatus};
use poxel_embed::{Host, LaneMask, Vec3Lanes, Vec3LanesMut, Vm};
use std::cell::Cell;
use std::ffi::c_void;

/// Three lane arrays, one per component of a vector (`x[i]`, `y[i]`, `z[i]` for lane `i`).
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlLanes3 {
    /// First components.
    pub x: *const f32,
    /// Second components.
    pub y: *const f32,
    /// Third components.
    pub z: *const f32,
}

/// Three lane arrays to write, one per component of a vector.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlLanes3Mut {
    /// First components.
    pub x: *mut f32,
    /// Second components.
    pub y: *mut f32,
    /// Third components.
    pub z: *mut f32,
}

/// Four lane arrays to write: an RGBA colour per lane.
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlLanes4Mut {
    /// Red.
    pub r: *mut f32,
    /// Green.
    pub g: *mut f32,
    /// Blue.
    pub b: *mut f32,
    /// Alpha.
    pub a: *mut f32,
}

/// (NULL: black.) Filtered RGBA lookup of texture slot `texture` at `(u[i], v[i])`, footprint `width[i]`.
pub type PxlTextureFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        texture: u32,
        active: u64,
        lanes: usize,
        u: *const f32,
        v: *const f32,
        width: *const f32,
        out: PxlLanes4Mut,
    ),
>;

/// (NULL: nothing occludes.) Shadow rays: returns the lanes of `active` where nothing blocks the segment from `p`
/// along the unit direction `l` up to distance `dist` (bit `i` for lane `i`).
pub type PxlVisibleFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        p: PxlLanes3,
        l: PxlLanes3,
        dist: *const f32,
    ) -> u64,
>;

/// (NULL: black.) Secondary rays: radiance arriving at `o` from direction `dir`, into `out`.
pub type PxlTraceFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        o: PxlLanes3,
        dir: PxlLanes3,
        out: PxlLanes3Mut,
    ),
>;

/// (NULL: no lights.) The number of lights the light loop visits.
pub type PxlLightCountFn = Option<unsafe extern "C" fn(user_data: *mut c_void) -> u32>;

/// (NULL: zeros.) Samples light `index[i]` (an integer-valued float) from `p` with normal `n`: the unit
/// direction to the light `l`, the light arriving `cl`, the distance `dist` and the
/// solid-angle density `pdf` of the direction (`INFINITY` for point lights).
pub type PxlLightSampleFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        index: *const f32,
        p: PxlLanes3,
        n: PxlLanes3,
        l: PxlLanes3Mut,
        cl: PxlLanes3Mut,
        dist: *mut f32,
        pdf: *mut f32,
    ),
>;

/// The services a C renderer provides to a run. Each callback gets `user_data`, the active
/// lanes as a bitmask and `lanes`, the length of every array (the packet's width); it writes
/// the outputs of the active lanes (the others are ignored). A NULL callback answers as an
/// empty scene: black textures and traces, nothing occludes, no lights. Services not listed
/// here (radiosity, the sampler, bounce densities) answer as an empty scene too. Callbacks
/// must not unwind (no C++ exception, no `longjmp` out of them).
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlHost {
    /// Passed to every callback.
    pub user_data: *mut c_void,
    /// `texture`, or NULL.
    pub texture: PxlTextureFn,
    /// `visible`, or NULL.
    pub visible: PxlVisibleFn,
    /// `trace` (and `bounce`), or NULL.
    pub trace: PxlTraceFn,
    /// `light_count`, or NULL.
    pub light_count: PxlLightCountFn,
    /// `light_sample`, or NULL.
    pub light_sample: PxlLightSampleFn,
}

/// The [`Host`] a run gets: the C callbacks, an empty scene where one is NULL.
struct CHost<'a> {
    host: &'a PxlHost,
}

/// The `Host` defaults: what a NULL callback answers.
struct EmptyScene;

impl Host for EmptyScene {}

fn lanes3(v: Vec3Lanes) -> PxlLanes3 {
    PxlLanes3 {
        x: v[0].as_ptr(),
        y: v[1].as_ptr(),
        z: v[2].as_ptr(),
    }
}

fn lanes3_mut(v: Vec3LanesMut) -> PxlLanes3Mut {
    let [x, y, z] = v;
    PxlLanes3Mut {
        x: x.as_mut_ptr(),
        y: y.as_mut_ptr(),
        z: z.as_mut_ptr(),
    }
}

impl Host for CHost<'_> {
    fn texture(
        &mut self,
        tex: u32,
        active: LaneMask,
        uv: [&[f32]; 2],
        width: &[f32],
        out: [&mut [f32]; 4],
    ) {
        let Some(f) = self.host.texture else {
            return EmptyScene.texture(tex, active, uv, width, out);
        };
        let [r, g, b, a] = out;
        let out = PxlLanes4Mut {
            r: r.as_mut_ptr(),
            g: g.as_mut_ptr(),
            b: b.as_mut_ptr(),
            a: a.as_mut_ptr(),
        };
        // Safety: every array has `width.len()` lanes, as the callback is told.
        unsafe {
            f(
                self.host.user_data,
                tex,
                active.bits(),
                width.len(),
                uv[0].as_ptr(),
                uv[1].as_ptr(),
                width.as_ptr(),
                out,
            )
        }
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let Some(f) = self.host.visible else {
            return EmptyScene.visible(active, p, l, dist);
        };
        // Safety: every array has `dist.len()` lanes, as the callback is told.
        let bits = unsafe {
            f(
                self.host.user_data,
                active.bits(),
                dist.len(),
                lanes3(p),
                lanes3(l),
                dist.as_ptr(),
            )
        };
        LaneMask::from_bits(bits)
    }

    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let Some(f) = self.host.trace else {
            return EmptyScene.trace(active, o, dir, out);
        };
        let lanes = o[0].len();
        // Safety: every array has `lanes` lanes, as the callback is told.
        unsafe {
            f(
                self.host.user_data,
                active.bits(),
                lanes,
                lanes3(o),
                lanes3(dir),
                lanes3_mut(out),
            )
        }
    }

    fn light_count(&mut self) -> u32 {
        match self.host.light_count {
            // Safety: a callback of the documented type.
            Some(f) => unsafe { f(self.host.user_data) },
            None => EmptyScene.light_count(),
        }
    }

    fn light_sample(
        &mut self,
        active: LaneMask,
        index: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let Some(f) = self.host.light_sample else {
            return EmptyScene.light_sample(active, index, p, n, l, cl, dist, pdf);
        };
        // Safety: every array has `index.len()` lanes, as the callback is told.
        unsafe {
            f(
                self.host.user_data,
                active.bits(),
                index.len(),
                index.as_ptr(),
                lanes3(p),
                lanes3(n),
                lanes3_mut(l),
                lanes3_mut(cl),
                dist.as_mut_ptr(),
                pdf.as_mut_ptr(),
            )
        }
    }
}

thread_local! {
    /// This thread's interpreter, reused across runs (its scratch memory). A run inside a
    /// callback of another run (a renderer shading secondary rays) finds it taken and uses a
    /// fresh one.
    static VM: Cell<Option<Box<Vm>>> = const { Cell::new(None) };
}

/// Runs `program` over the first `len` lanes of `packet` (made by this program), calling
/// `host`'s callbacks for services (`host` NULL: an empty scene). Callbacks may run other
/// packets (shading secondary rays), not this one.
///
/// # Safety
/// `host` must be NULL or valid for the call, its callbacks of the documented types.
#[no_mangle]
pub unsafe extern "C" fn pxl_run(
    program: *const PxlProgram,
    packet: *mut PxlPacket,
    host: *const PxlHost,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        let empty = PxlHost {
            user_data: std::ptr::null_mut(),
            texture: None,
            visible: None,
            trace: None,
            light_count: None,
            light_sample: None,
        };
        let host = if host.is_null() {
            &empty
        } else {
            // Safety: non-null, alignment checked in `read_ptr`; valid by contract.
            unsafe { read_ptr(host, "host")? }
        };
        with_packet(packet, |packet| {
            let mut vm = VM.take().unwrap_or_default();
            let result = p.shader.run(&mut vm, packet, &mut CHost { host });
            VM.set(Some(vm));
            Ok(result?)
        })
    })
}
