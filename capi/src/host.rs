//! Host callbacks: the services a C renderer gives a run (`PxlHost`), the adapter that
//! offers them to the VM as a [`Host`], and `pxl_run`.

use crate::check::check_ptr;
use crate::handles::{program_of, with_packet, PxlPacket, PxlProgram};
use crate::program::ProgramObject;
use crate::status::{fail, guard, Failure, Outcome, PxlStatus};
use poxel_embed::{Host, HostCall, LaneMask, Vec3Lanes, Vec3LanesMut, Vm};
use std::cell::Cell;
use std::ffi::c_void;
use std::mem::offset_of;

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

/// Filtered RGBA lookup of texture slot `texture` at `(u[i], v[i])`, footprint `width[i]`.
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

/// Shadow rays: returns the lanes of `active` where nothing blocks the segment from `p` along
/// the unit direction `l` up to distance `dist` (bit `i` for lane `i`).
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

/// Secondary rays: radiance arriving at `o` from direction `dir`, into `out`.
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

/// The radiosity solution at `p` with normal `n` (for `radiosity_indirect`: its indirect
/// part, the light that arrived after at least one reflection), into `out`.
pub type PxlRadiosityFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        p: PxlLanes3,
        n: PxlLanes3,
        out: PxlLanes3Mut,
    ),
>;

/// The number of lights the light loop visits (at most the session's light-loop bound,
/// `PXL_DEFAULT_LIGHT_LOOP_BOUND` unless set).
pub type PxlLightCountFn = Option<unsafe extern "C" fn(user_data: *mut c_void) -> u32>;

/// Samples light `index[i]` (an integer-valued float) from `p` with normal `n`: the unit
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

/// Samples one light drawn from all of them for choice `index[i]` (0, 1, … of the shading
/// point; an integer-valued float), with a probability that follows the lights' importance at
/// `p` with normal `n`: what `light_sample` writes for the drawn light, with `cl` divided by
/// the probability of the draw and `pdf` multiplied by it.
pub type PxlLightPickFn = PxlLightSampleFn;

/// A secondary ray the shader sampled: radiance arriving at `o` from direction `dir`, drawn
/// with solid-angle density `pdf[i]` about the normal `n`, into `out` (a host with light
/// sampling weights the light the ray finds on emitters against it; one without traces it as
/// `trace` does).
pub type PxlBounceFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        o: PxlLanes3,
        dir: PxlLanes3,
        n: PxlLanes3,
        pdf: *const f32,
        out: PxlLanes3Mut,
    ),
>;

/// The solid-angle density with which light sampling, from the origin of the ray that hit
/// the shaded point, picks that point (0 where the point is on no light), into `out`.
pub type PxlLightPdfFn =
    Option<unsafe extern "C" fn(user_data: *mut c_void, active: u64, lanes: usize, out: *mut f32)>;

/// Dimensions `dim[i]`, `dim[i] + 1` and `dim[i] + 2` of lane `i`'s sample: numbers in
/// `[0, 1)`, the same whenever the same dimension is asked for, into `out`.
pub type PxlSampleFn = Option<
    unsafe extern "C" fn(
        user_data: *mut c_void,
        active: u64,
        lanes: usize,
        dim: *const f32,
        out: PxlLanes3Mut,
    ),
>;

/// The services a C renderer provides to a run: one callback per method of the Rust `Host`
/// trait. Set `struct_size` to `sizeof(PxlHost)`: a host compiled against an older, smaller
/// `PxlHost` (without the callbacks added at its end since) still works, the callbacks beyond
/// its `struct_size` counting as NULL.
///
/// Each callback gets `user_data`, the active lanes as a bitmask and `lanes`, the length of
/// every array (the packet's width); it writes the outputs of the active lanes (the others are
/// ignored). A NULL callback is a service the host does not provide: `pxl_run` refuses
/// (`PXL_STATUS_MISSING_SERVICE`, naming the callback) a program that calls it, instead of
/// answering for the host. The callbacks a program may call follow from its services
/// (`pxl_program_services`): `PXL_SERVICE_TEXTURE` texture; `PXL_SERVICE_VISIBLE` visible;
/// `PXL_SERVICE_TRACE` trace and bounce; `PXL_SERVICE_RADIOSITY` radiosity and
/// radiosity_indirect; `PXL_SERVICE_LIGHTS` light_count, light_sample and light_pdf;
/// `PXL_SERVICE_SAMPLER` sample; `PXL_SERVICE_LIGHT_SELECTION` light_pick
/// (`pxl_program_check_host` tells before a run). A renderer without a service compiles at
/// `-O2`/`-O3` with `PxlFacts.services` leaving it out: the program then answers it as an
/// empty scene in its own code (black, nothing occludes, no lights, the middle of the unit
/// cube for `sample`) and does not call it. Callbacks must not unwind (no C++ exception, no
/// `longjmp` out of them).
#[repr(C)]
#[derive(Copy, Clone, Debug)]
pub struct PxlHost {
    /// `sizeof(PxlHost)` as the caller was compiled with (at least the size of `struct_size`
    /// and `user_data`, at most 4096: anything else is `PXL_STATUS_OUT_OF_RANGE`).
    pub struct_size: usize,
    /// Passed to every callback.
    pub user_data: *mut c_void,
    /// `texture`, or NULL.
    pub texture: PxlTextureFn,
    /// `visible`, or NULL.
    pub visible: PxlVisibleFn,
    /// `trace`, or NULL.
    pub trace: PxlTraceFn,
    /// `radiosity`, or NULL.
    pub radiosity: PxlRadiosityFn,
    /// `light_count`, or NULL.
    pub light_count: PxlLightCountFn,
    /// `light_sample`, or NULL.
    pub light_sample: PxlLightSampleFn,
    /// `light_pick`, or NULL.
    pub light_pick: PxlLightPickFn,
    /// `bounce`, or NULL.
    pub bounce: PxlBounceFn,
    /// `light_pdf`, or NULL.
    pub light_pdf: PxlLightPdfFn,
    /// `sample`, or NULL.
    pub sample: PxlSampleFn,
    /// `radiosity_indirect`, or NULL.
    pub radiosity_indirect: PxlRadiosityFn,
}

impl PxlHost {
    /// A host with no callback (what a NULL `host` is).
    const NONE: PxlHost = PxlHost {
        struct_size: size_of::<PxlHost>(),
        user_data: std::ptr::null_mut(),
        texture: None,
        visible: None,
        trace: None,
        radiosity: None,
        light_count: None,
        light_sample: None,
        light_pick: None,
        bounce: None,
        light_pdf: None,
        sample: None,
        radiosity_indirect: None,
    };

    /// Whether the callback for `call` is there.
    fn provides(&self, call: HostCall) -> bool {
        match call {
            HostCall::Texture => self.texture.is_some(),
            HostCall::Visible => self.visible.is_some(),
            HostCall::Trace => self.trace.is_some(),
            HostCall::Radiosity => self.radiosity.is_some(),
            HostCall::LightCount => self.light_count.is_some(),
            HostCall::LightSample => self.light_sample.is_some(),
            HostCall::LightPick => self.light_pick.is_some(),
            HostCall::Bounce => self.bounce.is_some(),
            HostCall::LightPdf => self.light_pdf.is_some(),
            HostCall::Sample => self.sample.is_some(),
            HostCall::RadiosityIndirect => self.radiosity_indirect.is_some(),
        }
    }
}

/// The largest `struct_size` taken: room for hundreds of callbacks to come, while a pointer or
/// garbage where the size belongs (a host that does not set it) is refused.
const MAX_HOST_SIZE: usize = 4096;

/// The caller's host, as far as its `struct_size` reaches: the callbacks past it (a host
/// compiled against an older, smaller `PxlHost`) are NULL. NULL `ptr`: no callback.
///
/// # Safety
/// A non-null aligned `ptr` must point to `struct_size` readable bytes of a `PxlHost`.
unsafe fn read_host(ptr: *const PxlHost) -> Result<PxlHost, Failure> {
    if ptr.is_null() {
        return Ok(PxlHost::NONE);
    }
    check_ptr(ptr, "host")?;
    // Safety: aligned and non-null (checked); `struct_size` is the first field of every
    // version of the struct, so reading it reads no more than the caller has.
    let size = unsafe { ptr.cast::<usize>().read() };
    let smallest = offset_of!(PxlHost, texture);
    if !(smallest..=MAX_HOST_SIZE).contains(&size) {
        return fail(
            PxlStatus::OutOfRange,
            format!(
                "host->struct_size is {size}: set it to sizeof(PxlHost) ({}; at least {smallest}, \
                 at most {MAX_HOST_SIZE})",
                size_of::<PxlHost>()
            ),
        );
    }
    // Every field after `struct_size` is one pointer wide: copy whole fields only, so that no
    // callback is read in part.
    let field = size_of::<usize>();
    let bytes = size.min(size_of::<PxlHost>()) / field * field;
    let mut host = PxlHost::NONE;
    // Safety: `bytes` ≤ the caller's `struct_size` and ≤ our size; a field of the caller's
    // struct is a field of ours at the same offset (fields are only ever added at the end),
    // and an all-zero or copied pointer is a valid `Option<fn>`.
    unsafe {
        std::ptr::copy_nonoverlapping(
            ptr.cast::<u8>(),
            (&mut host as *mut PxlHost).cast::<u8>(),
            bytes,
        )
    };
    host.struct_size = size;
    Ok(host)
}

/// `Ok` if `host` has a callback for every host method `program` calls, else
/// `PXL_STATUS_MISSING_SERVICE` naming the first one missing.
fn check_host(program: &ProgramObject, host: &PxlHost) -> Outcome {
    let missing = program
        .shader
        .host_calls()
        .iter()
        .find(|c| !host.provides(**c));
    let Some(call) = missing else {
        return Ok(());
    };
    let service = format!(
        "PXL_SERVICE_{}",
        call.service().names().concat().to_uppercase()
    );
    let why = if host.struct_size < size_of::<PxlHost>() {
        format!(
            " (or past the host's struct_size {}; this library's PxlHost has {} bytes)",
            host.struct_size,
            size_of::<PxlHost>()
        )
    } else {
        String::new()
    };
    fail(
        PxlStatus::MissingService,
        format!(
            "program `{}` calls `{}` ({service}), but the host's `{}` callback is NULL{why}: \
             provide it, or compile with facts whose services leave {service} out",
            program.shader.material(),
            call.name(),
            call.name()
        ),
    )
}

/// The [`Host`] a run gets: the C callbacks. `pxl_run` has checked that every callback the
/// program calls is there; one that is not (a bug) answers as the `Host` defaults do.
struct CHost {
    host: PxlHost,
}

/// The `Host` defaults.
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

// Safety (every callback below): each array has the `lanes` lanes the callback is told, and
// the callback is of the documented type by the caller's contract.
impl CHost {
    /// `light_sample` or `light_pick` (the same arguments) through `f`, or the zeros of the
    /// `Host` defaults without it.
    #[allow(clippy::too_many_arguments)]
    fn light(
        &self,
        f: PxlLightSampleFn,
        active: LaneMask,
        which: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        [l, cl]: [Vec3LanesMut; 2],
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let Some(f) = f else {
            return EmptyScene.light_sample(active, which, p, n, l, cl, dist, pdf);
        };
        let (user, lanes) = (self.host.user_data, which.len());
        let (p, n, l, cl) = (lanes3(p), lanes3(n), lanes3_mut(l), lanes3_mut(cl));
        let (which, dist, pdf) = (which.as_ptr(), dist.as_mut_ptr(), pdf.as_mut_ptr());
        // Safety: see above.
        unsafe { f(user, active.bits(), lanes, which, p, n, l, cl, dist, pdf) }
    }

    /// `radiosity` or `radiosity_indirect` (the same arguments) through `f`, or the black of
    /// the `Host` defaults without it.
    fn radiosity_of(
        &self,
        f: PxlRadiosityFn,
        active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        let Some(f) = f else {
            return EmptyScene.radiosity(active, p, n, out);
        };
        let (user, lanes) = (self.host.user_data, p[0].len());
        let (p, n, out) = (lanes3(p), lanes3(n), lanes3_mut(out));
        // Safety: see above.
        unsafe { f(user, active.bits(), lanes, p, n, out) }
    }
}

impl Host for CHost {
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
        let (user, lanes, bits) = (self.host.user_data, width.len(), active.bits());
        let (u, v, w) = (uv[0].as_ptr(), uv[1].as_ptr(), width.as_ptr());
        // Safety: see above.
        unsafe { f(user, tex, bits, lanes, u, v, w, out) }
    }

    fn visible(&mut self, active: LaneMask, p: Vec3Lanes, l: Vec3Lanes, dist: &[f32]) -> LaneMask {
        let Some(f) = self.host.visible else {
            return EmptyScene.visible(active, p, l, dist);
        };
        let (user, lanes) = (self.host.user_data, dist.len());
        let (p, l, dist) = (lanes3(p), lanes3(l), dist.as_ptr());
        // Safety: see above.
        LaneMask::from_bits(unsafe { f(user, active.bits(), lanes, p, l, dist) })
    }

    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        let Some(f) = self.host.trace else {
            return EmptyScene.trace(active, o, dir, out);
        };
        let (user, lanes) = (self.host.user_data, o[0].len());
        let (o, dir, out) = (lanes3(o), lanes3(dir), lanes3_mut(out));
        // Safety: see above.
        unsafe { f(user, active.bits(), lanes, o, dir, out) }
    }

    fn radiosity(&mut self, active: LaneMask, p: Vec3Lanes, n: Vec3Lanes, out: Vec3LanesMut) {
        self.radiosity_of(self.host.radiosity, active, p, n, out)
    }

    fn light_count(&mut self) -> u32 {
        match self.host.light_count {
            // Safety: see above.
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
        let f = self.host.light_sample;
        self.light(f, active, index, p, n, [l, cl], dist, pdf)
    }

    fn light_pick(
        &mut self,
        active: LaneMask,
        slot: &[f32],
        p: Vec3Lanes,
        n: Vec3Lanes,
        l: Vec3LanesMut,
        cl: Vec3LanesMut,
        dist: &mut [f32],
        pdf: &mut [f32],
    ) {
        let f = self.host.light_pick;
        self.light(f, active, slot, p, n, [l, cl], dist, pdf)
    }

    fn bounce(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        n: Vec3Lanes,
        pdf: &[f32],
        out: Vec3LanesMut,
    ) {
        let Some(f) = self.host.bounce else {
            return EmptyScene.bounce(active, o, dir, n, pdf, out);
        };
        let (user, lanes) = (self.host.user_data, pdf.len());
        let (o, dir, n, out) = (lanes3(o), lanes3(dir), lanes3(n), lanes3_mut(out));
        // Safety: see above.
        unsafe { f(user, active.bits(), lanes, o, dir, n, pdf.as_ptr(), out) }
    }

    fn light_pdf(&mut self, active: LaneMask, out: &mut [f32]) {
        let Some(f) = self.host.light_pdf else {
            return EmptyScene.light_pdf(active, out);
        };
        let (user, lanes) = (self.host.user_data, out.len());
        // Safety: see above.
        unsafe { f(user, active.bits(), lanes, out.as_mut_ptr()) }
    }

    fn sample(&mut self, active: LaneMask, dim: &[f32], out: Vec3LanesMut) {
        let Some(f) = self.host.sample else {
            return EmptyScene.sample(active, dim, out);
        };
        let (user, lanes) = (self.host.user_data, dim.len());
        // Safety: see above.
        unsafe { f(user, active.bits(), lanes, dim.as_ptr(), lanes3_mut(out)) }
    }

    fn radiosity_indirect(
        &mut self,
        active: LaneMask,
        p: Vec3Lanes,
        n: Vec3Lanes,
        out: Vec3LanesMut,
    ) {
        self.radiosity_of(self.host.radiosity_indirect, active, p, n, out)
    }
}

thread_local! {
    /// This thread's interpreter, reused across runs (its scratch memory). A run inside a
    /// callback of another run (a renderer shading secondary rays) finds it taken and uses a
    /// fresh one.
    static VM: Cell<Option<Box<Vm>>> = const { Cell::new(None) };
}

/// Checks that `host` (NULL: no callback) has every callback `program` calls, as
/// [`pxl_run`] does before it runs: `PXL_STATUS_MISSING_SERVICE` naming the first one missing,
/// `PXL_STATUS_OUT_OF_RANGE` for a `struct_size` too small to hold `user_data`.
///
/// # Safety
/// `host` must be NULL or point to `host->struct_size` readable bytes of a `PxlHost`.
#[no_mangle]
pub unsafe extern "C" fn pxl_program_check_host(
    program: *const PxlProgram,
    host: *const PxlHost,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: by the caller's contract.
        check_host(&p, &unsafe { read_host(host)? })
    })
}

/// Runs `program` over the first `len` lanes of `packet` (made by this program), calling
/// `host`'s callbacks for services. A program that calls a callback the host does not have
/// (NULL, past its `struct_size`, or `host` NULL) is refused before it runs:
/// `PXL_STATUS_MISSING_SERVICE` names the callback. Callbacks may run other packets (shading
/// secondary rays), not this one.
///
/// # Safety
/// `host` must be NULL or point to `host->struct_size` readable bytes of a `PxlHost`, valid
/// for the call, its callbacks of the documented types.
#[no_mangle]
pub unsafe extern "C" fn pxl_run(
    program: *const PxlProgram,
    packet: *mut PxlPacket,
    host: *const PxlHost,
) -> PxlStatus {
    guard(|| {
        let p = program_of(program)?;
        // Safety: by the caller's contract.
        let host = unsafe { read_host(host)? };
        check_host(&p, &host)?;
        with_packet(packet, |packet| {
            let mut vm = VM.take().unwrap_or_default();
            let result = p.shader.run(&mut vm, packet, &mut CHost { host });
            VM.set(Some(vm));
            Ok(result?)
        })
    })
}
