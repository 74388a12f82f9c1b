//! The interpreter: one `match` over [`Op`] per instruction, lane loops inside each handler.
//!
//! Dispatch is paid once per op per packet; every handler is a loop over the packet's lanes
//! that the compiler vectorizes. The loop is compiled twice — for the x86-64 baseline and with
//! AVX2+FMA — and the faster one is picked at run time. Both give bit-identical results: no
//! handler contracts `a * b + c` into an FMA except the explicit `fma` op.
//!
//! # Masks
//!
//! The *exec mask* says which lanes an op affects. `if`/`else`/`loopif` narrow it; a region
//! no lane enters is skipped, and while every lane of the packet is active ops store their
//! results unmasked. Inactive lanes keep their old register values.

// Lane loops index several arrays with one lane index; iterators would obscure that.
#![allow(clippy::needless_range_loop)]

use crate::host::Host;
use crate::math;
use crate::noise;
use crate::op::{Op, Reg, Shape};
use crate::packet::{mask_value, Packet};
use crate::verify::VerifiedProgram;

/// Which compiled version of the packet loop runs.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum Isa {
    /// AVX2+FMA when the CPU has them, else the baseline.
    #[default]
    Auto,
    /// The x86-64 (SSE2) baseline, whatever the CPU has.
    Baseline,
}

/// The interpreter. Holds scratch memory (the control stack) reused across packets.
#[derive(Debug, Default)]
pub struct Vm {
    isa: Isa,
    /// Dynamic optimization off: every region runs masked, even when no lane or every lane
    /// takes it (results are the same; for measuring what skipping saves).
    always_masked: bool,
    /// Saved exec masks and `else` masks of the control stack, `2 * width` per frame.
    masks: Vec<u32>,
    /// Remaining iterations of each loop frame.
    counters: Vec<u32>,
}

impl Vm {
    /// A VM that picks the instruction set at run time.
    pub fn new() -> Vm {
        Vm::default()
    }

    /// A VM that uses `isa`.
    pub fn with_isa(isa: Isa) -> Vm {
        Vm {
            isa,
            ..Vm::default()
        }
    }

    /// Switches dynamic optimization — skipping regions no lane enters and storing unmasked
    /// while every lane is active — on (the default) or off. Results are identical either way.
    pub fn set_dynamic(&mut self, on: bool) {
        self.always_masked = !on;
    }

    /// The instruction set this VM runs with on this CPU: `"avx2+fma"` or `"baseline"`.
    pub fn isa_name(&self) -> &'static str {
        if self.use_avx2() {
            "avx2+fma"
        } else {
            "baseline"
        }
    }

    fn use_avx2(&self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            self.isa == Isa::Auto
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// Runs `program` over the first `packet.len()` lanes of `packet`, calling `host` for
    /// services. The packet must have been bound to this program ([`Packet::new`] or
    /// [`Packet::bind`]); a packet bound to a program with fewer registers panics.
    pub fn run(&mut self, program: &VerifiedProgram, packet: &mut Packet, host: &mut dyn Host) {
        let nregs = program.program().regs.len();
        assert!(
            packet.registers().len() >= nregs * packet.width(),
            "packet is not bound to this program"
        );
        let depth = program.max_depth();
        let w = packet.width();
        self.masks.resize(2 * depth.max(1) * w, 0);
        self.counters.resize(depth.max(1), 0);
        let len = packet.len();
        match w {
            8 => self.dispatch::<8>(program, packet, len, host),
            16 => self.dispatch::<16>(program, packet, len, host),
            32 => self.dispatch::<32>(program, packet, len, host),
            64 => self.dispatch::<64>(program, packet, len, host),
            _ => unreachable!("packet widths are checked when packets are made"),
        }
    }

    fn dispatch<const W: usize>(
        &mut self,
        program: &VerifiedProgram,
        packet: &mut Packet,
        len: usize,
        host: &mut dyn Host,
    ) {
        let avx2 = self.use_avx2();
        let lanes = Lanes {
            len,
            dynamic: !self.always_masked,
        };
        let regs = packet.registers_mut().as_chunks_mut::<W>().0;
        let (masks, _) = self.masks.as_chunks_mut::<W>();
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // Safety: the CPU supports AVX2 and FMA (checked at run time just above).
            unsafe {
                run_avx2::<W>(
                    &program.program().code,
                    regs,
                    masks,
                    &mut self.counters,
                    lanes,
                    host,
                )
            };
            return;
        }
        run_ops::<W>(
            &program.program().code,
            regs,
            masks,
            &mut self.counters,
            lanes,
            host,
        );
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<const W: usize>(
    code: &[Op],
    r: &mut [[f32; W]],
    masks: &mut [[u32; W]],
    counters: &mut [u32],
    lanes: Lanes,
    host: &mut dyn Host,
) {
    run_ops::<W>(code, r, masks, counters, lanes, host)
}

/// How many lanes hold samples, and whether dynamic optimization is on.
#[derive(Copy, Clone)]
struct Lanes {
    len: usize,
    dynamic: bool,
}

/// The lanes an op affects.
struct Exec<const W: usize> {
    mask: [u32; W],
    /// Every lane of the packet is active: store without blending.
    full: bool,
    entry: [u32; W],
    /// Dynamic optimization on: `full` may hold and empty regions are skipped.
    dynamic: bool,
}

impl<const W: usize> Exec<W> {
    #[inline(always)]
    fn set(&mut self, mask: [u32; W]) {
        self.mask = mask;
        let mut full = true;
        for i in 0..W {
            full &= (mask[i] & self.entry[i]) == self.entry[i];
        }
        self.full = full && self.dynamic;
    }
    #[inline(always)]
    fn active(&self) -> [bool; W] {
        let mut a = [false; W];
        for i in 0..W {
            a[i] = self.mask[i] != 0;
        }
        a
    }
}

#[inline(always)]
fn none<const W: usize>(m: &[u32; W]) -> bool {
    let mut acc = 0;
    for &x in m {
        acc |= x;
    }
    acc == 0
}

/// True when every lane holds the same bits.
#[inline(always)]
fn uniform<const W: usize>(x: &[f32; W]) -> bool {
    let first = x[0].to_bits();
    let mut differ = 0;
    for &v in x {
        differ |= v.to_bits() ^ first;
    }
    differ == 0
}

#[inline(always)]
fn mask_of<const W: usize>(r: &[f32; W]) -> [u32; W] {
    let mut m = [0u32; W];
    for i in 0..W {
        m[i] = if r[i].to_bits() != 0 { u32::MAX } else { 0 };
    }
    m
}

/// Marks the code that calls it as the unlikely side of a branch (masked stores), so that
/// register allocation and block layout favour the unmasked path.
#[cold]
#[inline(never)]
fn masked_path() {}

#[inline(always)]
fn store<const W: usize>(dst: &mut [f32; W], v: &[f32; W], ex: &Exec<W>) {
    if ex.full {
        *dst = *v;
    } else {
        masked_path();
        // Exec masks are canonical (all bits or none): a bitwise blend, which vectorizes (a
        // per-lane choice between `v[i]` and `dst[i]` compiles to a scalar loop).
        for i in 0..W {
            let m = ex.mask[i];
            dst[i] = f32::from_bits((v[i].to_bits() & m) | (dst[i].to_bits() & !m));
        }
    }
}

// Handlers are macros, not functions taking closures: a closure that LLVM leaves outlined is
// called per lane and compiled without the AVX2 features of the packet loop it came from.

/// Component-wise unary op: `|x, o| body` with `x: &[f32; W]` (a copy of the source) and
/// `o: &mut [f32; W]` (the destination itself when every lane is active).
macro_rules! un {
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, lanes1(|$x:ident| $e:expr) $(,)?) => {
        un!($r, $ex, $s, $d, $a, |xs, o| for i in 0..W {
            let $x = xs[i];
            o[i] = $e;
        })
    };
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, lanes1($f:path)) => {
        un!($r, $ex, $s, $d, $a, |xs, o| for i in 0..W {
            o[i] = $f(xs[i]);
        })
    };
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, |$x:ident, $o:ident| $body:expr) => {
        for c in 0..$s.n() {
            let xv = $r[$a.offset($s.src_offset(0, c))];
            let $x = &xv;
            if $ex.full {
                let $o = &mut $r[$d.offset(c)];
                $body;
            } else {
                masked_path();
                let mut out = [0.0; W];
                {
                    let $o = &mut out;
                    $body;
                }
                store(&mut $r[$d.offset(c)], &out, &$ex);
            }
        }
    };
}

/// Component-wise binary op, as [`un!`] with two sources.
macro_rules! bin {
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, $b:ident, lanes2(|$x:ident, $y:ident| $e:expr) $(,)?) => {
        bin!($r, $ex, $s, $d, $a, $b, |xs, ys, o| for i in 0..W {
            let $x = xs[i];
            let $y = ys[i];
            o[i] = $e;
        })
    };
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, $b:ident, lanes2($f:path)) => {
        bin!($r, $ex, $s, $d, $a, $b, |xs, ys, o| for i in 0..W {
            o[i] = $f(xs[i], ys[i]);
        })
    };
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, $b:ident, |$x:ident, $y:ident, $o:ident| $body:expr) => {
        for c in 0..$s.n() {
            let xv = $r[$a.offset($s.src_offset(0, c))];
            let yv = $r[$b.offset($s.src_offset(1, c))];
            let ($x, $y) = (&xv, &yv);
            if $ex.full {
                let $o = &mut $r[$d.offset(c)];
                $body;
            } else {
                masked_path();
                let mut out = [0.0; W];
                {
                    let $o = &mut out;
                    $body;
                }
                store(&mut $r[$d.offset(c)], &out, &$ex);
            }
        }
    };
}

/// Component-wise ternary op on lanes: `|x, y, z| expr` or a function path.
macro_rules! tern {
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, $b:ident, $c3:ident, |$x:ident, $y:ident, $z:ident| $e:expr) => {
        for c in 0..$s.n() {
            let xv = $r[$a.offset($s.src_offset(0, c))];
            let yv = $r[$b.offset($s.src_offset(1, c))];
            let zv = $r[$c3.offset($s.src_offset(2, c))];
            let mut out = [0.0; W];
            for i in 0..W {
                let ($x, $y, $z) = (xv[i], yv[i], zv[i]);
                out[i] = $e;
            }
            store(&mut $r[$d.offset(c)], &out, &$ex);
        }
    };
    ($r:ident, $ex:ident, $s:ident, $d:ident, $a:ident, $b:ident, $c3:ident, $f:path) => {
        tern!($r, $ex, $s, $d, $a, $b, $c3, |x, y, z| $f(x, y, z))
    };
}

/// Scalar comparison into a mask: `|x, y| bool`.
macro_rules! cmp {
    ($r:ident, $ex:ident, $d:ident, $a:ident, $b:ident, |$x:ident, $y:ident| $e:expr) => {{
        let xv = $r[$a.index()];
        let yv = $r[$b.index()];
        let mut out = [0.0; W];
        for i in 0..W {
            let ($x, $y) = (xv[i], yv[i]);
            out[i] = mask_value($e);
        }
        store(&mut $r[$d.index()], &out, &$ex);
    }};
}

/// Mask op on the lanes' bits: `|x, y| u32`.
macro_rules! mask2 {
    ($r:ident, $ex:ident, $d:ident, $a:ident, $b:ident, |$x:ident, $y:ident| $e:expr) => {{
        let xv = $r[$a.index()];
        let yv = $r[$b.index()];
        let mut out = [0.0; W];
        for i in 0..W {
            let ($x, $y) = (xv[i].to_bits(), yv[i].to_bits());
            out[i] = f32::from_bits($e);
        }
        store(&mut $r[$d.index()], &out, &$ex);
    }};
}

/// Reads the `min(s.n(), N)` components of a vector operand from `base`; the rest stay 0
/// (reading all `N` would run past the operand, and past the register file, for short shapes).
#[inline(always)]
fn vec<const W: usize, const N: usize>(
    r: &[[f32; W]],
    base: Reg,
    s: Shape,
    src: usize,
) -> [[f32; W]; N] {
    let mut v = [[0.0; W]; N];
    for (c, vc) in v.iter_mut().enumerate().take(s.n()) {
        *vc = r[base.offset(s.src_offset(src, c))];
    }
    v
}

#[inline(always)]
fn dot_n<const W: usize>(r: &[[f32; W]], s: Shape, a: Reg, b: Reg) -> [f32; W] {
    let mut acc = [0.0f32; W];
    for c in 0..s.n() {
        let x = &r[a.offset(s.src_offset(0, c))];
        let y = &r[b.offset(s.src_offset(1, c))];
        if c == 0 {
            for i in 0..W {
                acc[i] = x[i] * y[i];
            }
        } else {
            for i in 0..W {
                acc[i] += x[i] * y[i];
            }
        }
    }
    acc
}

/// The largest absolute component of a vector operand, lane by lane (for overflow-safe
/// lengths).
#[inline(always)]
fn max_abs<const W: usize>(r: &[[f32; W]], s: Shape, a: Reg) -> [f32; W] {
    let mut m = [0.0f32; W];
    for c in 0..s.n() {
        let x = &r[a.offset(s.src_offset(0, c))];
        for i in 0..W {
            let ax = x[i].abs();
            // NaN must propagate: `max` would drop it.
            m[i] = if ax > m[i] || ax.is_nan() { ax } else { m[i] };
        }
    }
    m
}

/// The first `min(n, 3)` components of a noise position; missing ones are 0.
#[inline(always)]
fn point<const W: usize>(r: &[[f32; W]], p: Reg, s: Shape) -> [[f32; W]; 3] {
    let mut v = [[0.0; W]; 3];
    for (c, vc) in v.iter_mut().enumerate().take(s.n().min(3)) {
        *vc = r[p.offset(s.src_offset(0, c))];
    }
    v
}

/// The packet loop.
#[inline(always)]
fn run_ops<const W: usize>(
    code: &[Op],
    r: &mut [[f32; W]],
    masks: &mut [[u32; W]],
    counters: &mut [u32],
    lanes: Lanes,
    host: &mut dyn Host,
) {
    let len = lanes.len;
    let mut entry = [0u32; W];
    for (i, e) in entry.iter_mut().enumerate() {
        *e = if i < len { u32::MAX } else { 0 };
    }
    let mut ex = Exec {
        mask: entry,
        full: lanes.dynamic,
        entry,
        dynamic: lanes.dynamic,
    };
    if len == 0 {
        return;
    }
    let mut depth = 0usize;
    let mut pc = 0usize;
    while pc < code.len() {
        let op = code[pc];
        pc += 1;
        match op {
            Op::Mov { s, d, a } => un!(r, ex, s, d, a, |x, o| *o = *x),
            Op::Select { s, d, m, a, b } => {
                let mk = mask_of(&r[m.index()]);
                for c in 0..s.n() {
                    let x = r[a.offset(s.src_offset(0, c))];
                    let y = r[b.offset(s.src_offset(1, c))];
                    let mut out = [0.0; W];
                    for i in 0..W {
                        out[i] = if mk[i] != 0 { x[i] } else { y[i] };
                    }
                    store(&mut r[d.offset(c)], &out, &ex);
                }
            }
            Op::Add { s, d, a, b } => bin!(r, ex, s, d, a, b, lanes2(|x, y| x + y)),
            Op::Sub { s, d, a, b } => bin!(r, ex, s, d, a, b, lanes2(|x, y| x - y)),
            Op::Mul { s, d, a, b } => bin!(r, ex, s, d, a, b, lanes2(|x, y| x * y)),
            Op::Div { s, d, a, b } => bin!(r, ex, s, d, a, b, lanes2(|x, y| x / y)),
            Op::Mad { s, d, a, b, c } => tern!(r, ex, s, d, a, b, c, |x, y, z| x * y + z),
            Op::Fma { s, d, a, b, c } => tern!(r, ex, s, d, a, b, c, f32::mul_add),
            Op::Min { s, d, a, b } => bin!(r, ex, s, d, a, b, lanes2(f32::min)),
            Op::Max { s, d, a, b } => bin!(r, ex, s, d, a, b, lanes2(f32::max)),
            Op::Mod { s, d, a, b } => {
                bin!(r, ex, s, d, a, b, |x, y, o| math::modulo_lanes(x, y, o))
            }
            Op::Step { s, d, edge, x } => bin!(
                r,
                ex,
                s,
                d,
                edge,
                x,
                lanes2(|e, x| if x < e { 0.0 } else { 1.0 }),
            ),
            Op::Pow { s, d, a, b } => bin!(r, ex, s, d, a, b, |x, y, o| {
                // Exponents are nearly always constants: one exponent for the whole packet
                // takes the specialised loop (bit-identical, see `math::pow_lanes_uniform`).
                if uniform(y) {
                    math::pow_lanes_uniform(x, y[0], o)
                } else {
                    math::pow_lanes(x, y, o)
                }
            }),
            Op::Atan2 { s, d, a, b } => {
                bin!(r, ex, s, d, a, b, |x, y, o| math::atan2_lanes(x, y, o))
            }
            Op::FastPow { s, d, a, b } => {
                bin!(r, ex, s, d, a, b, |x, y, o| math::fast_pow_lanes(x, y, o))
            }
            Op::Mix { s, d, a, b, t } => {
                tern!(r, ex, s, d, a, b, t, |x, y, t| x * (1.0 - t) + y * t)
            }
            Op::Clamp { s, d, x, lo, hi } => {
                tern!(r, ex, s, d, x, lo, hi, |x, lo, hi| x.max(lo).min(hi))
            }
            Op::Smoothstep { s, d, e0, e1, x } => tern!(r, ex, s, d, e0, e1, x, |e0, e1, x| {
                // max/min, not clamp: a NaN ratio (e0 == e1) becomes 0 instead of NaN.
                #[allow(clippy::manual_clamp)]
                let t = ((x - e0) / (e1 - e0)).max(0.0).min(1.0);
                t * t * (3.0 - 2.0 * t)
            }),
            Op::Neg { s, d, a } => un!(r, ex, s, d, a, lanes1(|x| -x)),
            Op::Abs { s, d, a } => un!(r, ex, s, d, a, lanes1(f32::abs)),
            Op::Sign { s, d, a } => un!(
                r,
                ex,
                s,
                d,
                a,
                lanes1(|x| {
                    if x > 0.0 {
                        1.0
                    } else if x < 0.0 {
                        -1.0
                    } else {
                        x
                    }
                }),
            ),
            Op::Floor { s, d, a } => un!(r, ex, s, d, a, |x, o| math::floor_lanes(x, o)),
            Op::Ceil { s, d, a } => un!(r, ex, s, d, a, |x, o| math::ceil_lanes(x, o)),
            Op::Fract { s, d, a } => un!(r, ex, s, d, a, |x, o| math::fract_lanes(x, o)),
            Op::Sqrt { s, d, a } => un!(r, ex, s, d, a, lanes1(f32::sqrt)),
            Op::Sin { s, d, a } => un!(r, ex, s, d, a, |x, o| math::sin_lanes(x, o)),
            Op::Cos { s, d, a } => un!(r, ex, s, d, a, |x, o| math::cos_lanes(x, o)),
            Op::Tan { s, d, a } => un!(r, ex, s, d, a, |x, o| math::tan_lanes(x, o)),
            Op::Asin { s, d, a } => un!(r, ex, s, d, a, |x, o| math::asin_lanes(x, o)),
            Op::Acos { s, d, a } => un!(r, ex, s, d, a, |x, o| math::acos_lanes(x, o)),
            Op::Atan { s, d, a } => un!(r, ex, s, d, a, |x, o| math::atan_lanes(x, o)),
            Op::Exp { s, d, a } => un!(r, ex, s, d, a, |x, o| math::exp_lanes(x, o)),
            Op::Log { s, d, a } => un!(r, ex, s, d, a, |x, o| math::log_lanes(x, o)),
            Op::FastSin { s, d, a } => un!(r, ex, s, d, a, |x, o| math::fast_sin_lanes(x, o)),
            Op::FastCos { s, d, a } => un!(r, ex, s, d, a, |x, o| math::fast_cos_lanes(x, o)),
            Op::FastExp { s, d, a } => un!(r, ex, s, d, a, |x, o| math::fast_exp_lanes(x, o)),
            Op::FastLog { s, d, a } => un!(r, ex, s, d, a, |x, o| math::fast_log_lanes(x, o)),

            Op::Dot { s, d, a, b } => {
                let out = dot_n(r, s, a, b);
                store(&mut r[d.index()], &out, &ex);
            }
            Op::Length { s, d, a } => {
                // |a| = m * |a / m| with m the largest component: no overflow or underflow.
                let m = max_abs(r, s, a);
                let mut acc = [0.0f32; W];
                for c in 0..s.n() {
                    let x = &r[a.offset(s.src_offset(0, c))];
                    for i in 0..W {
                        let q = if m[i] > 0.0 { x[i] / m[i] } else { 0.0 };
                        acc[i] += q * q;
                    }
                }
                let mut out = [0.0; W];
                for i in 0..W {
                    out[i] = if m[i] > 0.0 && m[i].is_finite() {
                        m[i] * acc[i].sqrt()
                    } else {
                        m[i]
                    };
                }
                store(&mut r[d.index()], &out, &ex);
            }
            Op::Normalize { s, d, a } => {
                let m = max_abs(r, s, a);
                let v: [[f32; W]; 4] = vec(r, a, s, 0);
                let mut acc = [0.0f32; W];
                for vc in v.iter().take(s.n()) {
                    for i in 0..W {
                        let q = if m[i] > 0.0 { vc[i] / m[i] } else { 0.0 };
                        acc[i] += q * q;
                    }
                }
                for (c, vc) in v.iter().enumerate().take(s.n()) {
                    let mut out = [0.0; W];
                    for i in 0..W {
                        // Zero stays zero; Inf or NaN components give NaN (Inf / Inf).
                        out[i] = if m[i] == 0.0 {
                            vc[i] * 0.0
                        } else {
                            (vc[i] / m[i]) / acc[i].sqrt()
                        };
                    }
                    store(&mut r[d.offset(c)], &out, &ex);
                }
            }
            Op::Cross { d, a, b } => {
                let x: [[f32; W]; 3] = vec(r, a, Shape::VEC3, 0);
                let y: [[f32; W]; 3] = vec(r, b, Shape::VEC3, 0);
                for c in 0..3 {
                    let (i1, i2) = ((c + 1) % 3, (c + 2) % 3);
                    let mut out = [0.0; W];
                    for i in 0..W {
                        out[i] = x[i1][i] * y[i2][i] - x[i2][i] * y[i1][i];
                    }
                    store(&mut r[d.offset(c)], &out, &ex);
                }
            }
            Op::Reflect { s, d, i, n } => {
                let k = dot_n(r, s, i, n);
                let iv: [[f32; W]; 4] = vec(r, i, s, 0);
                let nv: [[f32; W]; 4] = vec(r, n, s, 1);
                for c in 0..s.n() {
                    let mut out = [0.0; W];
                    for l in 0..W {
                        out[l] = iv[c][l] - (2.0 * k[l]) * nv[c][l];
                    }
                    store(&mut r[d.offset(c)], &out, &ex);
                }
            }
            Op::Refract { d, i, n, eta } => {
                let iv: [[f32; W]; 3] = vec(r, i, Shape::VEC3, 0);
                let nv: [[f32; W]; 3] = vec(r, n, Shape::VEC3, 0);
                let e = r[eta.index()];
                let ni = dot_n(r, Shape::VEC3, n, i);
                for c in 0..3 {
                    let mut out = [0.0; W];
                    for l in 0..W {
                        let k = 1.0 - e[l] * e[l] * (1.0 - ni[l] * ni[l]);
                        out[l] = if k < 0.0 {
                            0.0
                        } else {
                            e[l] * iv[c][l] - (e[l] * ni[l] + k.sqrt()) * nv[c][l]
                        };
                    }
                    store(&mut r[d.offset(c)], &out, &ex);
                }
            }
            Op::Faceforward { s, d, n, i, nref } => {
                let mut acc = [0.0f32; W];
                for c in 0..s.n() {
                    let x = &r[nref.offset(s.src_offset(2, c))];
                    let y = &r[i.offset(s.src_offset(1, c))];
                    for l in 0..W {
                        acc[l] = if c == 0 {
                            x[l] * y[l]
                        } else {
                            acc[l] + x[l] * y[l]
                        };
                    }
                }
                for c in 0..s.n() {
                    let nv = r[n.offset(s.src_offset(0, c))];
                    let mut out = [0.0; W];
                    for l in 0..W {
                        out[l] = if acc[l] < 0.0 { nv[l] } else { -nv[l] };
                    }
                    store(&mut r[d.offset(c)], &out, &ex);
                }
            }
            Op::Noise { s, d, p } => {
                let pv = point(r, p, s);
                let mut out = [0.0; W];
                let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
                // A constant dimension per call site lets each kernel specialize.
                match s.n() {
                    1 => noise::noise_lanes(p3, 1, &mut out),
                    2 => noise::noise_lanes(p3, 2, &mut out),
                    _ => noise::noise_lanes(p3, 3, &mut out),
                }
                store(&mut r[d.index()], &out, &ex);
            }
            Op::Fbm { s, d, p, octaves } => {
                let pv = point(r, p, s);
                let oct = r[octaves.index()];
                let mut out = [0.0; W];
                let p3 = [&pv[0][..], &pv[1][..], &pv[2][..]];
                match s.n() {
                    1 => noise::fbm_lanes(p3, 1, &oct, &mut out),
                    2 => noise::fbm_lanes(p3, 2, &oct, &mut out),
                    _ => noise::fbm_lanes(p3, 3, &oct, &mut out),
                }
                store(&mut r[d.index()], &out, &ex);
            }

            Op::Lt { d, a, b } => cmp!(r, ex, d, a, b, |x, y| x < y),
            Op::Le { d, a, b } => cmp!(r, ex, d, a, b, |x, y| x <= y),
            Op::Gt { d, a, b } => cmp!(r, ex, d, a, b, |x, y| x > y),
            Op::Ge { d, a, b } => cmp!(r, ex, d, a, b, |x, y| x >= y),
            Op::Eq { d, a, b } => cmp!(r, ex, d, a, b, |x, y| x == y),
            Op::Ne { d, a, b } => cmp!(r, ex, d, a, b, |x, y| x != y),
            Op::And { d, a, b } => mask2!(r, ex, d, a, b, |x, y| canon(x) & canon(y)),
            Op::Or { d, a, b } => mask2!(r, ex, d, a, b, |x, y| canon(x) | canon(y)),
            Op::Xor { d, a, b } => mask2!(r, ex, d, a, b, |x, y| canon(x) ^ canon(y)),
            Op::Not { d, a } => mask2!(r, ex, d, a, a, |x, _y| !canon(x)),
            Op::MovMask { d, a } => mask2!(r, ex, d, a, a, |x, _y| canon(x)),
            Op::MaskToFloat { d, m } => {
                let x = r[m.index()];
                let mut out = [0.0; W];
                for i in 0..W {
                    out[i] = if x[i].to_bits() != 0 { 1.0 } else { 0.0 };
                }
                store(&mut r[d.index()], &out, &ex);
            }
            Op::FloatToMask { d, a } => {
                let x = r[a.index()];
                let mut out = [0.0; W];
                for i in 0..W {
                    // `x != 0.0` is true for NaN, as documented.
                    out[i] = mask_value(x[i] != 0.0);
                }
                store(&mut r[d.index()], &out, &ex);
            }

            Op::If { m, else_pc } => {
                let cond = mask_of(&r[m.index()]);
                let mut then = [0u32; W];
                let mut other = [0u32; W];
                for i in 0..W {
                    then[i] = ex.mask[i] & cond[i];
                    other[i] = ex.mask[i] & !cond[i];
                }
                masks[2 * depth] = ex.mask;
                masks[2 * depth + 1] = other;
                depth += 1;
                if ex.dynamic && none(&then) {
                    pc = else_pc as usize;
                } else {
                    ex.set(then);
                }
            }
            Op::Else { end_pc } => {
                let other = masks[2 * depth - 1];
                if ex.dynamic && none(&other) {
                    pc = end_pc as usize;
                } else {
                    ex.set(other);
                }
            }
            Op::EndIf {} => {
                depth -= 1;
                ex.set(masks[2 * depth]);
            }
            Op::Loop { max, end_pc: _ } => {
                masks[2 * depth] = ex.mask;
                counters[depth] = max;
                depth += 1;
            }
            Op::LoopIf { m, end_pc } => {
                let cond = mask_of(&r[m.index()]);
                let mut next = [0u32; W];
                for i in 0..W {
                    next[i] = ex.mask[i] & cond[i];
                }
                if none(&next) || counters[depth - 1] == 0 {
                    depth -= 1;
                    ex.set(masks[2 * depth]);
                    pc = end_pc as usize + 1;
                } else {
                    counters[depth - 1] -= 1;
                    ex.set(next);
                }
            }
            Op::EndLoop { head_pc } => pc = head_pc as usize,

            Op::Texture { d, tex, uv, width } => {
                let active = ex.active();
                let mut out = [[0.0f32; W]; 4];
                {
                    let [o0, o1, o2, o3] = &mut out;
                    host.texture(
                        tex as u32,
                        &active,
                        [&r[uv.index()], &r[uv.offset(1)]],
                        &r[width.index()],
                        [o0, o1, o2, o3],
                    );
                }
                for (c, o) in out.iter().enumerate() {
                    store(&mut r[d.offset(c)], o, &ex);
                }
            }
            Op::Visible { d, p, l, dist } => {
                let active = ex.active();
                let mut vis = [false; W];
                host.visible(
                    &active,
                    [&r[p.index()], &r[p.offset(1)], &r[p.offset(2)]],
                    [&r[l.index()], &r[l.offset(1)], &r[l.offset(2)]],
                    &r[dist.index()],
                    &mut vis,
                );
                let mut out = [0.0; W];
                for i in 0..W {
                    out[i] = mask_value(vis[i]);
                }
                store(&mut r[d.index()], &out, &ex);
            }
            Op::Trace { d, o, dir } => {
                let active = ex.active();
                let mut out = [[0.0f32; W]; 3];
                {
                    let [o0, o1, o2] = &mut out;
                    host.trace(
                        &active,
                        [&r[o.index()], &r[o.offset(1)], &r[o.offset(2)]],
                        [&r[dir.index()], &r[dir.offset(1)], &r[dir.offset(2)]],
                        [o0, o1, o2],
                    );
                }
                for (c, v) in out.iter().enumerate() {
                    store(&mut r[d.offset(c)], v, &ex);
                }
            }
            Op::Radiosity { d, p, n } => {
                let active = ex.active();
                let mut out = [[0.0f32; W]; 3];
                {
                    let [o0, o1, o2] = &mut out;
                    host.radiosity(
                        &active,
                        [&r[p.index()], &r[p.offset(1)], &r[p.offset(2)]],
                        [&r[n.index()], &r[n.offset(1)], &r[n.offset(2)]],
                        [o0, o1, o2],
                    );
                }
                for (c, v) in out.iter().enumerate() {
                    store(&mut r[d.offset(c)], v, &ex);
                }
            }
            Op::LightCount { d } => {
                let n = host.light_count() as f32;
                store(&mut r[d.index()], &[n; W], &ex);
            }
            Op::LightSample {
                l,
                cl,
                dist,
                index,
                p,
                n,
            } => {
                let active = ex.active();
                let mut out = [[0.0f32; W]; 7];
                {
                    let [l0, l1, l2, c0, c1, c2, ds] = &mut out;
                    host.light_sample(
                        &active,
                        &r[index.index()],
                        [&r[p.index()], &r[p.offset(1)], &r[p.offset(2)]],
                        [&r[n.index()], &r[n.offset(1)], &r[n.offset(2)]],
                        [l0, l1, l2],
                        [c0, c1, c2],
                        ds,
                    );
                }
                for c in 0..3 {
                    store(&mut r[l.offset(c)], &out[c], &ex);
                    store(&mut r[cl.offset(c)], &out[3 + c], &ex);
                }
                store(&mut r[dist.index()], &out[6], &ex);
            }
        }
    }
}

/// A mask lane in canonical form: all bits for true.
#[inline(always)]
fn canon(x: u32) -> u32 {
    if x != 0 {
        u32::MAX
    } else {
        0
    }
}
