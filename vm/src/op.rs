//! The instruction set: one table, [`for_each_op!`](crate::for_each_op), with a row per op
//! (name, mnemonic, operands, semantics, NaN/Inf policy, how the interpreter runs it), and the
//! [`Op`] enum generated from it.
//!
//! # Naming scheme
//!
//! Every operand is a *register* `rN` (one lane array), a [`Shape`], a jump target (`@pc`), an
//! immediate or a texture slot. Operand kinds, as written in the table:
//!
//! | kind  | meaning |
//! |-------|---------|
//! | `FD`  | float destination, `shape.n()` consecutive registers |
//! | `FS`  | float source, `shape.n()` consecutive registers, or one register broadcast |
//! | `F1D`/`F1S` | one float register, whatever the shape |
//! | `V2S`, `V3S`, `V3D`, `V4D` | 2, 3 or 4 consecutive float registers |
//! | `MD`/`MS` | one mask register (a lane is active where its bits are non-zero) |
//! | `PC`  | absolute index of an op in the program |
//! | `IMM` | an unsigned immediate |
//! | `TEX` | index into [`Program::textures`](crate::Program::textures) |
//!
//! Component-wise ops carry a [`Shape`]: `add.3 r10, r4, r7` adds three components;
//! a source written `r7.x` is broadcast (the same register for every component).
//! The first doc line of every variant states its meaning in terms of lanes.
//!
//! Constants are registers too: the constant pool of a [`Program`](crate::Program) lives in
//! read-only registers filled once when a packet is bound, so no op needs an immediate form.

use smallvec::SmallVec;

/// A register index. Registers are lane arrays of `f32` (masks are stored bitwise).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Reg(pub u16);

impl Reg {
    /// The register `n` places after this one (`self + n`).
    pub fn offset(self, n: usize) -> usize {
        self.0 as usize + n
    }
    /// The index as `usize`.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// The component count (1–4) of a component-wise op and which of its float sources are
/// broadcast: bits 0–2 hold the count, bit `3 + i` marks float source `i` as one register.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct Shape(pub u8);

impl Shape {
    /// A shape of `n` components with no broadcast source.
    pub const fn new(n: u8) -> Shape {
        Shape(n & 7)
    }
    /// One component.
    pub const SCALAR: Shape = Shape(1);
    /// Three components.
    pub const VEC3: Shape = Shape(3);
    /// The number of components.
    pub fn n(self) -> usize {
        (self.0 & 7) as usize
    }
    /// True when float source `i` (counting only `FS` operands, from 0) is broadcast.
    pub fn broadcast(self, i: usize) -> bool {
        i < 5 && self.0 & (8 << i) != 0
    }
    /// This shape with float source `i` broadcast.
    pub fn with_broadcast(self, i: usize) -> Shape {
        Shape(self.0 | (8 << i))
    }
    /// The register offset of component `c` of float source `i`.
    #[inline(always)]
    pub fn src_offset(self, i: usize, c: usize) -> usize {
        if self.broadcast(i) {
            0
        } else {
            c
        }
    }
}

/// The kind of an operand, as listed in the module documentation.
#[allow(missing_docs)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Kind {
    Shape,
    FD,
    FS,
    F1D,
    F1S,
    V2S,
    V3S,
    V3D,
    V4D,
    MD,
    MS,
    PC,
    IMM,
    TEX,
}

impl Kind {
    /// True for register operands.
    pub fn is_reg(self) -> bool {
        !matches!(self, Kind::Shape | Kind::PC | Kind::IMM | Kind::TEX)
    }
    /// True for register operands that the op writes.
    pub fn is_def(self) -> bool {
        matches!(
            self,
            Kind::FD | Kind::F1D | Kind::V3D | Kind::V4D | Kind::MD
        )
    }
    /// True for mask registers.
    pub fn is_mask(self) -> bool {
        matches!(self, Kind::MD | Kind::MS)
    }
    /// The number of consecutive registers the operand spans, given the op's shape and whether
    /// it is a broadcast source.
    pub fn width(self, shape: Shape, broadcast: bool) -> usize {
        match self {
            Kind::FD => shape.n(),
            Kind::FS => {
                if broadcast {
                    1
                } else {
                    shape.n()
                }
            }
            Kind::V2S => 2,
            Kind::V3S | Kind::V3D => 3,
            Kind::V4D => 4,
            Kind::F1D | Kind::F1S | Kind::MD | Kind::MS => 1,
            Kind::Shape | Kind::PC | Kind::IMM | Kind::TEX => 0,
        }
    }
}

/// One operand of an op, for generic passes (verifier, disassembler, analyses).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Operand {
    /// What the operand is.
    pub kind: Kind,
    /// Its raw value: a register index, a pc, an immediate, a texture slot or the shape's bits.
    pub value: u32,
}

macro_rules! kind_ty {
    (Shape) => {
        Shape
    };
    (PC) => {
        u32
    };
    (IMM) => {
        u32
    };
    (TEX) => {
        u16
    };
    ($other:ident) => {
        Reg
    };
}

macro_rules! to_raw {
    (Shape, $v:expr) => {
        $v.0 as u32
    };
    (PC, $v:expr) => {
        *$v
    };
    (IMM, $v:expr) => {
        *$v
    };
    (TEX, $v:expr) => {
        *$v as u32
    };
    ($other:ident, $v:expr) => {
        $v.0 as u32
    };
}

macro_rules! from_raw {
    (Shape, $v:expr) => {
        u8::try_from($v).ok().map(Shape)
    };
    (PC, $v:expr) => {
        Some($v)
    };
    (IMM, $v:expr) => {
        Some($v)
    };
    (TEX, $v:expr) => {
        u16::try_from($v).ok()
    };
    ($other:ident, $v:expr) => {
        u16::try_from($v).ok().map(Reg)
    };
}

/// The instruction set as one table: calls `$callback! { … }` with every op's row, in three
/// sections. Everything that must know each op is generated from these rows: the [`Op`] enum,
/// its mnemonics and operand signatures (here), the interpreter's dispatch (`interp`), the
/// IR's `Opcode` with its arity and the IR → VM mapping of codegen (`poxel-compiler`).
///
/// A row reads
///
/// ```text
/// /// `d = a + b`.                                         semantics, in terms of lanes
/// Add = "add" { s: Shape, d: FD, a: FS, b: FS }            name, mnemonic, operands
///     nan: "IEEE 754; NaN in gives NaN",                   NaN/Inf policy
///     => lanes(|x, y| x + y);                              how the interpreter runs it
/// ```
///
/// Operands are named fields of the variant, in the order the text format writes them (kinds:
/// see the [module documentation](self)). The interpreter's column is one of
///
/// - `lanes(|x, …| expr)` or `lanes(path)`: a component-wise op computed lane by lane from
///   one expression or scalar function of its one to three `FS` sources;
/// - `kernel(path)`: a component-wise op computed by a lane-array kernel `f(x, [y,] out)`
///   (the `math` module's `*_lanes` functions);
/// - `compare(|x, y| bool)` / `logic(|x[, y]| bits)`: a comparison into a mask, a mask op on
///   canonical mask bits;
/// - `handler(file::function)`: anything else, a function of `vm/src/interp/file.rs`.
///
/// A plain new op (a component-wise function with a kernel in `math`) is one row in the `ir`
/// section plus its kernel; the IR, codegen, the interpreter and constant folding pick it up.
///
/// The sections: `ir` holds the computations the IR names (its `Opcode`s); `codegen` the ops
/// codegen adds for the IR's copies and texture lookups; `control` structured control flow.
#[macro_export]
macro_rules! for_each_op {
    ($callback:ident) => {
        $callback! {
            ir {
                // ---- component-wise arithmetic -------------------------------------------
                /// `d = m ? a : b` per lane (the mask is one register for every component).
                Select = "sel" { s: Shape, d: FD, m: MS, a: FS, b: FS }
                    nan: "the chosen source's bits, NaN payloads included",
                    => handler(arith::select);
                /// `d = a + b`.
                Add = "add" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "IEEE 754: NaN in gives NaN, Inf + -Inf gives NaN",
                    => lanes(|x, y| x + y);
                /// `d = a - b`.
                Sub = "sub" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "IEEE 754: NaN in gives NaN, Inf - Inf gives NaN",
                    => lanes(|x, y| x - y);
                /// `d = a * b`.
                Mul = "mul" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "IEEE 754: NaN in gives NaN, 0 * Inf gives NaN",
                    => lanes(|x, y| x * y);
                /// `d = a / b`.
                Div = "div" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "IEEE 754: x/±0 = ±Inf for x ≠ 0, 0/0 and Inf/Inf give NaN",
                    => lanes(|x, y| x / y);
                /// `d = (a * b) + c`, rounded twice (exactly `mul` then `add`; not a fused
                /// multiply-add).
                Mad = "mad" { s: Shape, d: FD, a: FS, b: FS, c: FS }
                    nan: "as `mul` then `add`",
                    => lanes(|x, y, z| x * y + z);
                /// `d = fma(a, b, c)`, rounded once. Not exact against `mul`+`add`: only `-O3`
                /// emits it.
                Fma = "fma" { s: Shape, d: FD, a: FS, b: FS, c: FS }
                    nan: "IEEE 754 fusedMultiplyAdd: 0 * Inf + c gives NaN",
                    => lanes(f32::mul_add);
                /// `d = min(a, b)`.
                Min = "min" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "IEEE minNum: if either is NaN the other is returned",
                    => lanes(f32::min);
                /// `d = max(a, b)`.
                Max = "max" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "IEEE maxNum: if either is NaN the other is returned",
                    => lanes(f32::max);
                /// `d = a - b * floor(a / b)` (GLSL `mod`: the result has the sign of `b`),
                /// exact before its one rounding.
                Mod = "mod" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "b = 0, a = ±Inf or NaN give NaN; b = ±Inf gives a if it has b's sign, else b",
                    => kernel(math::modulo_lanes);
                /// `d = x < edge ? 0 : 1` (GLSL `step(edge, x)`).
                Step = "step" { s: Shape, d: FD, edge: FS, x: FS }
                    nan: "NaN x or edge gives 1",
                    => lanes(|e, x| if x < e { 0.0 } else { 1.0 });
                /// `d = pow(a, b)`, ≤ 1 ulp.
                Pow = "pow" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "C99: pow(x, ±0) = 1 and pow(1, y) = 1 even for NaN; other NaN gives NaN",
                    => kernel(arith::pow);
                /// `d = atan2(a, b)` (`a` is y, `b` is x), in `[-π, π]`.
                Atan2 = "atan2" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "C99 cases for zeros and infinities (atan2(±0, -0) = ±π, …); NaN gives NaN",
                    => kernel(math::atan2_lanes);
                /// `d = a * (1 - t) + b * t`.
                Mix = "mix" { s: Shape, d: FD, a: FS, b: FS, t: FS }
                    nan: "as written: an infinite a or b gives NaN at the t that zeroes its weight",
                    => lanes(|x, y, t| x * (1.0 - t) + y * t);
                /// `d = min(max(x, lo), hi)`.
                Clamp = "clamp" { s: Shape, d: FD, x: FS, lo: FS, hi: FS }
                    nan: "NaN x gives min(lo, hi); a NaN bound is ignored",
                    => lanes(|x, lo, hi| x.max(lo).min(hi));
                /// `d = smoothstep(e0, e1, x)`: `t = clamp((x - e0) / (e1 - e0), 0, 1)`,
                /// `t * t * (3 - 2t)`.
                Smoothstep = "smoothstep" { s: Shape, d: FD, e0: FS, e1: FS, x: FS }
                    nan: "a NaN ratio (NaN x, or x = e0 = e1) gives 0",
                    => lanes(|e0, e1, x| {
                        // max/min, not clamp: a NaN ratio becomes 0 instead of NaN.
                        #[allow(clippy::manual_clamp)]
                        let t = ((x - e0) / (e1 - e0)).max(0.0).min(1.0);
                        t * t * (3.0 - 2.0 * t)
                    });

                // ---- component-wise, one source ------------------------------------------
                /// `d = -a`.
                Neg = "neg" { s: Shape, d: FD, a: FS }
                    nan: "flips the sign bit, also of NaN and 0",
                    => lanes(|x| -x);
                /// `d = |a|`.
                Abs = "abs" { s: Shape, d: FD, a: FS }
                    nan: "clears the sign bit, also of NaN",
                    => lanes(f32::abs);
                /// `d = sign(a)`: -1, 0 or 1.
                Sign = "sign" { s: Shape, d: FD, a: FS }
                    nan: "±0 keeps its sign; NaN stays NaN",
                    => lanes(|x| if x > 0.0 { 1.0 } else if x < 0.0 { -1.0 } else { x });
                /// `d = floor(a)`.
                Floor = "floor" { s: Shape, d: FD, a: FS }
                    nan: "±0, ±Inf and NaN unchanged",
                    => kernel(math::floor_lanes);
                /// `d = ceil(a)`.
                Ceil = "ceil" { s: Shape, d: FD, a: FS }
                    nan: "±0, ±Inf and NaN unchanged; ceil(-0.5) = -0",
                    => kernel(math::ceil_lanes);
                /// `d = a - floor(a)`, in `[0, 1)` (limited to the largest float below 1 where
                /// a tiny negative `a` would round to 1).
                Fract = "fract" { s: Shape, d: FD, a: FS }
                    nan: "±Inf and NaN give NaN",
                    => kernel(math::fract_lanes);
                /// `d = sqrt(a)`, correctly rounded.
                Sqrt = "sqrt" { s: Shape, d: FD, a: FS }
                    nan: "sqrt(-0) = -0, a < 0 gives NaN, sqrt(+Inf) = +Inf",
                    => lanes(f32::sqrt);
                /// `d = sin(a)`, ≤ 1 ulp.
                Sin = "sin" { s: Shape, d: FD, a: FS }
                    nan: "±Inf and NaN give NaN; sin(±0) = ±0",
                    => kernel(math::sin_lanes);
                /// `d = cos(a)`, ≤ 1 ulp.
                Cos = "cos" { s: Shape, d: FD, a: FS }
                    nan: "±Inf and NaN give NaN",
                    => kernel(math::cos_lanes);
                /// `d = tan(a)`, ≤ 1 ulp.
                Tan = "tan" { s: Shape, d: FD, a: FS }
                    nan: "±Inf and NaN give NaN; tan(±0) = ±0",
                    => kernel(math::tan_lanes);
                /// `d = asin(a)`, ≤ 1 ulp.
                Asin = "asin" { s: Shape, d: FD, a: FS }
                    nan: "|a| > 1, ±Inf and NaN give NaN",
                    => kernel(math::asin_lanes);
                /// `d = acos(a)`, ≤ 1 ulp.
                Acos = "acos" { s: Shape, d: FD, a: FS }
                    nan: "|a| > 1, ±Inf and NaN give NaN",
                    => kernel(math::acos_lanes);
                /// `d = atan(a)`, ≤ 1 ulp.
                Atan = "atan" { s: Shape, d: FD, a: FS }
                    nan: "atan(±Inf) = ±π/2; NaN gives NaN",
                    => kernel(math::atan_lanes);
                /// `d = e^a`, ≤ 1 ulp.
                Exp = "exp" { s: Shape, d: FD, a: FS }
                    nan: "exp(+Inf) = +Inf, exp(-Inf) = +0, overflow above 88.72 to +Inf; NaN gives NaN",
                    => kernel(math::exp_lanes);
                /// `d = 2^a`, ≤ 1 ulp, exact at integers.
                Exp2 = "exp2" { s: Shape, d: FD, a: FS }
                    nan: "exp2(+Inf) = +Inf, exp2(-Inf) = +0, overflow from 128 to +Inf; NaN gives NaN",
                    => kernel(math::exp2_lanes);
                /// `d = ln(a)`, ≤ 1 ulp.
                Log = "log" { s: Shape, d: FD, a: FS }
                    nan: "log(±0) = -Inf, a < 0 gives NaN, log(+Inf) = +Inf",
                    => kernel(math::log_lanes);
                /// `d ≈ sin(a)`, a cheap approximation for `-O3` (error documented in `math`).
                FastSin = "fast_sin" { s: Shape, d: FD, a: FS }
                    nan: "±Inf and NaN give NaN; the sign of a zero is not kept",
                    => kernel(math::fast_sin_lanes);
                /// `d ≈ cos(a)`, a cheap approximation for `-O3`.
                FastCos = "fast_cos" { s: Shape, d: FD, a: FS }
                    nan: "±Inf and NaN give NaN",
                    => kernel(math::fast_cos_lanes);
                /// `d ≈ e^a`, a cheap approximation for `-O3`.
                FastExp = "fast_exp" { s: Shape, d: FD, a: FS }
                    nan: "as `exp`",
                    => kernel(math::fast_exp_lanes);
                /// `d ≈ ln(a)`, a cheap approximation for `-O3`.
                FastLog = "fast_log" { s: Shape, d: FD, a: FS }
                    nan: "as `log`",
                    => kernel(math::fast_log_lanes);
                /// `d ≈ pow(a, b)`, a cheap approximation for `-O3`.
                FastPow = "fast_pow" { s: Shape, d: FD, a: FS, b: FS }
                    nan: "as `pow`",
                    => kernel(math::fast_pow_lanes);

                // ---- vectors -------------------------------------------------------------
                /// `d = dot(a, b)` over `n` components, summed left to right:
                /// `((a0 b0 + a1 b1) + a2 b2)`.
                Dot = "dot" { s: Shape, d: F1D, a: FS, b: FS }
                    nan: "IEEE 754 products and sums: 0 * Inf gives NaN",
                    => handler(vector::dot);
                /// `d = length(a) = sqrt(dot(a, a))`, scaled by the largest component so that it
                /// neither overflows nor underflows.
                Length = "len" { s: Shape, d: F1D, a: FS }
                    nan: "a NaN component gives NaN, else an infinite one gives +Inf",
                    => handler(vector::length);
                /// `d = a / length(a)`.
                Normalize = "norm" { s: Shape, d: FD, a: FS }
                    nan: "a zero vector stays zero (not NaN); Inf or NaN components give NaN",
                    => handler(vector::normalize);
                /// `d = cross(a, b)` (three components).
                Cross = "cross" { d: V3D, a: V3S, b: V3S }
                    nan: "IEEE 754 products and differences",
                    => handler(vector::cross);
                /// `d = i - 2 * dot(n, i) * n` (`n` assumed unit length).
                Reflect = "reflect" { s: Shape, d: FD, i: FS, n: FS }
                    nan: "IEEE 754 arithmetic as written",
                    => handler(vector::reflect);
                /// `d = refract(i, n, eta)` as in GLSL; zero on total internal reflection.
                Refract = "refract" { d: V3D, i: V3S, n: V3S, eta: F1S }
                    nan: "a NaN discriminant gives NaN (it is not `< 0`)",
                    => handler(vector::refract);
                /// `d = dot(nref, i) < 0 ? n : -n`.
                Faceforward = "faceforward" { s: Shape, d: FD, n: FS, i: FS, nref: FS }
                    nan: "a NaN dot product gives -n",
                    => handler(vector::faceforward);

                // ---- procedural ----------------------------------------------------------
                /// `d = noise(p)`: gradient noise of `s.n()` (1–3) dimensions, in about
                /// `[-1, 1]`.
                Noise = "noise" { s: Shape, d: F1D, p: FS }
                    nan: "a NaN coordinate gives NaN; ±Inf coordinates behave like lattice points",
                    => handler(procedural::noise);
                /// `d = fbm(p, octaves)`: sum of `octaves` (clamped to `[0, 16]`, truncated)
                /// octaves of noise, lacunarity 2, gain 0.5.
                Fbm = "fbm" { s: Shape, d: F1D, p: FS, octaves: F1S }
                    nan: "as `noise`; NaN octaves count as 0",
                    => handler(procedural::fbm);

                // ---- MaterialX's noise (`mx_noise`, exactly as MaterialX 1.39 computes it) --
                /// `d = mx_perlin_noise_float(p)`: MaterialX's signed Perlin noise of a 2-D or
                /// 3-D position (`s.n()`), in about `[-1, 1]`.
                MxNoise = "mxnoise" { s: Shape, d: F1D, p: FS }
                    nan: "a NaN coordinate gives NaN, an infinite one NaN or ±Inf",
                    => handler(procedural::mx_noise);
                /// `d = mx_perlin_noise_vec3(p)`: three channels of MaterialX's Perlin noise of a
                /// 2-D or 3-D position.
                MxNoise3 = "mxnoise3" { s: Shape, d: V3D, p: FS }
                    nan: "a NaN coordinate gives NaN, an infinite one NaN or ±Inf",
                    => handler(procedural::mx_noise3);
                /// `d = mx_cell_noise_float(p)`: MaterialX's cell noise of a 1-D to 3-D
                /// position, in `[0, 1]`, constant on each unit cell.
                MxCell = "mxcell" { s: Shape, d: F1D, p: FS }
                    nan: "NaN counts as cell 0, ±Inf and |p| ≥ 2^31 as the extreme cells",
                    => handler(procedural::mx_cell);
                /// `d = mx_fractal_noise_float(p, octaves, lacunarity, diminish)`: the sum over
                /// octaves `i = 0, 1, …` while `i < octaves` (at most 16) of `diminish^i ·
                /// mx_perlin_noise_float(lacunarity^i · p)`, 2-D or 3-D.
                MxFractal = "mxfractal" { s: Shape, d: F1D, p: FS, octaves: F1S, lacunarity: F1S, diminish: F1S }
                    nan: "as `mxnoise` (an octave's position past ±2^31 gives NaN or ±Inf); NaN octaves sum none (+0)",
                    => handler(procedural::mx_fractal);
                /// `d = mx_fractal_noise_vec3(p, octaves, lacunarity, diminish)`: as
                /// `mxfractal`, of `mx_perlin_noise_vec3`.
                MxFractal3 = "mxfractal3" { s: Shape, d: V3D, p: FS, octaves: F1S, lacunarity: F1S, diminish: F1S }
                    nan: "as `mxnoise` (an octave's position past ±2^31 gives NaN or ±Inf); NaN octaves sum none (+0)",
                    => handler(procedural::mx_fractal3);
                /// `d = mx_worley_noise_float(p, jitter, style, metric)`: MaterialX's Worley
                /// noise of a 2-D or 3-D position: the distance to the nearest feature point
                /// (`style` 0) or its cell's noise (`style` 1); `metric` 0 Euclidean, 1 its
                /// square, 2 Manhattan, 3 Chebyshev.
                MxWorley = "mxworley" { s: Shape, d: F1D, p: FS, jitter: F1S, style: F1S, metric: F1S }
                    nan: "a NaN coordinate finds no point: the distance 1e6 (1000 for metric 0)",
                    => handler(procedural::mx_worley);
                /// `d = mx_worley_noise_vec3(p, jitter, style, metric)`: the three smallest
                /// distances (`style` 0) or the nearest point's three-channel cell noise
                /// (`style` 1); the first two are `mx_worley_noise_vec2`.
                MxWorley3 = "mxworley3" { s: Shape, d: V3D, p: FS, jitter: F1S, style: F1S, metric: F1S }
                    nan: "a NaN coordinate finds no point: distances 1e6 (1000 for metric 0)",
                    => handler(procedural::mx_worley3);

                // ---- comparisons and masks -----------------------------------------------
                /// `d = a < b`.
                Lt = "lt" { d: MD, a: F1S, b: F1S }
                    nan: "false if either is NaN",
                    => compare(|x, y| x < y);
                /// `d = a <= b`.
                Le = "le" { d: MD, a: F1S, b: F1S }
                    nan: "false if either is NaN",
                    => compare(|x, y| x <= y);
                /// `d = a > b`.
                Gt = "gt" { d: MD, a: F1S, b: F1S }
                    nan: "false if either is NaN",
                    => compare(|x, y| x > y);
                /// `d = a >= b`.
                Ge = "ge" { d: MD, a: F1S, b: F1S }
                    nan: "false if either is NaN",
                    => compare(|x, y| x >= y);
                /// `d = a == b`.
                Eq = "eq" { d: MD, a: F1S, b: F1S }
                    nan: "false for NaN; 0 == -0 is true",
                    => compare(|x, y| x == y);
                /// `d = a != b`.
                Ne = "ne" { d: MD, a: F1S, b: F1S }
                    nan: "true for NaN",
                    => compare(|x, y| x != y);
                /// `d = a && b`.
                And = "and" { d: MD, a: MS, b: MS }
                    nan: "masks: any non-zero bits are true",
                    => logic(|x, y| canon(x) & canon(y));
                /// `d = a || b`.
                Or = "or" { d: MD, a: MS, b: MS }
                    nan: "masks: any non-zero bits are true",
                    => logic(|x, y| canon(x) | canon(y));
                /// `d = a != b` for masks.
                Xor = "xor" { d: MD, a: MS, b: MS }
                    nan: "masks: any non-zero bits are true",
                    => logic(|x, y| canon(x) ^ canon(y));
                /// `d = !a`.
                Not = "not" { d: MD, a: MS }
                    nan: "masks: any non-zero bits are true",
                    => logic(|x| !canon(x));
                /// `d = m ? 1.0 : 0.0`.
                MaskToFloat = "m2f" { d: F1D, m: MS }
                    nan: "masks: any non-zero bits are true",
                    => handler(mask::to_float);
                /// `d = a != 0`.
                FloatToMask = "f2m" { d: MD, a: F1S }
                    nan: "NaN is true, ±0 false",
                    => handler(mask::from_float);

                // ---- host services -------------------------------------------------------
                /// `d = visible(p, l, dist)`: true where a shadow ray from `p` along `l`
                /// reaches `dist`.
                Visible = "visible" { d: MD, p: V3S, l: V3S, dist: F1S }
                    nan: "the host's",
                    => handler(host_calls::visible);
                /// `d = trace(o, dir)`: radiance arriving at `o` from direction `dir`
                /// (depth-limited).
                Trace = "trace" { d: V3D, o: V3S, dir: V3S }
                    nan: "the host's",
                    => handler(host_calls::trace);
                /// `d = radiosity(p, n)`: the radiosity solution at the shaded point.
                Radiosity = "radiosity" { d: V3D, p: V3S, n: V3S }
                    nan: "the host's",
                    => handler(host_calls::radiosity);
                /// `d = number of lights` (the same in every lane).
                LightCount = "nlights" { d: F1D }
                    nan: "none: an exact count",
                    => handler(host_calls::light_count);
                /// Samples light `index` from `p` with normal `n`: `l` unit direction to the
                /// light, `cl` the light arriving, `dist` the distance to the sampled point,
                /// `pdf` the solid-angle density of `l` (+Inf for point and directional lights).
                LightSample = "light" { l: V3D, cl: V3D, dist: F1D, pdf: F1D, index: F1S, p: V3S, n: V3S }
                    nan: "the host's",
                    => handler(host_calls::light_sample);
                /// Samples one light drawn from all of them by their importance at `p` with
                /// normal `n` (choice `slot` of the shading point, 0, 1, …): `l` and `dist` as
                /// `light`; `cl` the light arriving divided by the probability of the choice,
                /// `pdf` the solid-angle density of `l` times that probability.
                LightPick = "lightpick" { l: V3D, cl: V3D, dist: F1D, pdf: F1D, slot: F1S, p: V3S, n: V3S }
                    nan: "the host's",
                    => handler(host_calls::light_pick);
                /// `d = bounce(o, dir, n, pdf)`: like `trace`, for a direction the shader
                /// sampled with solid-angle density `pdf` about the normal `n`: light the ray
                /// finds on emitters is weighted against light sampling (multiple importance
                /// sampling, power heuristic).
                Bounce = "bounce" { d: V3D, o: V3S, dir: V3S, n: V3S, pdf: F1S }
                    nan: "the host's",
                    => handler(host_calls::bounce);
                /// `d = light_pdf()`: the solid-angle density with which light sampling from
                /// the ray's origin picks the shaded point (0 where the point is on no light).
                LightPdf = "lightpdf" { d: F1D }
                    nan: "the host's",
                    => handler(host_calls::light_pdf);
                /// `d = sample(dim)`: three numbers in `[0, 1)`, dimensions `dim`, `dim + 1`
                /// and `dim + 2` of the lane's sample (the same for the same `dim`).
                Sample = "sample" { d: V3D, dim: F1S }
                    nan: "the host's",
                    => handler(host_calls::sample);
                /// `d = radiosity_indirect(p, n)`: the indirect part of the radiosity solution
                /// at the shaded point (light reflected at least once before it arrived).
                RadiosityIndirect = "radind" { d: V3D, p: V3S, n: V3S }
                    nan: "the host's",
                    => handler(host_calls::radiosity_indirect);
            }
            codegen {
                /// `d = a` (component-wise copy).
                Mov = "mov" { s: Shape, d: FD, a: FS }
                    nan: "bits copied, NaN payloads included",
                    => kernel(arith::copy);
                /// `d = a` as a mask copy.
                MovMask = "movm" { d: MD, a: MS }
                    nan: "masks: any non-zero bits are true (the copy is canonical)",
                    => logic(|x| canon(x));
                /// `d = texture(tex, uv)`: filtered RGBA lookup; `width` is the filter
                /// footprint in uv units (0 for the finest level).
                Texture = "tex" { d: V4D, tex: TEX, uv: V2S, width: F1S }
                    nan: "the host's",
                    => handler(host_calls::texture);
            }
            control {
                /// Begins a masked `if`: lanes where `m` holds run the `then` part; if none do,
                /// jumps to `else_pc` (the matching `else` or `endif`).
                If = "if" { m: MS, else_pc: PC }
                    nan: "masks: any non-zero bits are true",
                    => handler(control::begin_if);
                /// Switches to the lanes of the enclosing `if` where its mask did not hold; if
                /// none, jumps to `end_pc` (the matching `endif`).
                Else = "else" { end_pc: PC }
                    nan: "—",
                    => handler(control::begin_else);
                /// Ends an `if`, restoring the lanes active before it.
                EndIf = "endif" {}
                    nan: "—",
                    => handler(control::end_if);
                /// Begins a loop that runs its body at most `max` times; `end_pc` is the
                /// matching `endloop`.
                Loop = "loop" { max: IMM, end_pc: PC }
                    nan: "—",
                    => handler(control::begin_loop);
                /// Loop test: lanes where `m` fails leave the loop; when no lane is left or the
                /// bound is reached, jumps past `end_pc` and restores the lanes active before
                /// the loop.
                LoopIf = "loopif" { m: MS, end_pc: PC }
                    nan: "masks: any non-zero bits are true",
                    => handler(control::loop_test);
                /// Ends a loop body: jumps back to `head_pc` (the op after the matching `loop`).
                EndLoop = "endloop" { head_pc: PC }
                    nan: "—",
                    => handler(control::end_loop);
            }
        }
    };
}

macro_rules! define_ops {
    ($(
        $section:ident {
            $(
                $(#[$doc:meta])*
                $name:ident = $mn:literal { $($field:ident : $kind:ident),* $(,)? }
                    nan: $nan:literal, => $how:ident $exec:tt;
            )*
        }
    )*) => {
        /// One instruction. See the module documentation for operand kinds and
        /// [`for_each_op!`](crate::for_each_op) for the table.
        #[derive(Copy, Clone, Debug, PartialEq)]
        pub enum Op {
            $($(
                $(#[$doc])*
                #[doc = ""]
                #[doc = concat!("NaN/Inf: ", $nan, ".")]
                $name { $( #[allow(missing_docs)] $field: kind_ty!($kind) ),* },
            )*)*
        }

        impl Op {
            /// The op's mnemonic in the text format.
            pub fn mnemonic(&self) -> &'static str {
                match self { $($( Op::$name { .. } => $mn, )*)* }
            }

            /// The table section the op is listed in.
            pub fn section(&self) -> Section {
                match self { $($( Op::$name { .. } => section!($section), )*)* }
            }

            /// What the op does with NaN and infinite inputs (the table's `nan` column).
            pub fn nan_policy(&self) -> &'static str {
                match self { $($( Op::$name { .. } => $nan, )*)* }
            }

            /// The operands in table order.
            pub fn operands(&self) -> SmallVec<[Operand; 8]> {
                match self {
                    $($( #[allow(unused_variables, unused_mut)] Op::$name { $($field),* } => {
                        let mut v = SmallVec::new();
                        $( v.push(Operand { kind: Kind::$kind, value: to_raw!($kind, $field) }); )*
                        v
                    } )*)*
                }
            }

            /// The operand kinds of the op named `mnemonic`, in table order.
            pub fn signature(mnemonic: &str) -> Option<&'static [Kind]> {
                match mnemonic {
                    $($( $mn => Some(&[$(Kind::$kind),*]), )*)*
                    _ => None,
                }
            }

            /// Builds the op named `mnemonic` from raw operand values in table order; `None` if
            /// the name is unknown, the count is wrong or a value does not fit its field.
            pub fn from_operands(mnemonic: &str, values: &[u32]) -> Option<Op> {
                match mnemonic {
                    $($( $mn => {
                        #[allow(unused_mut, unused_variables)]
                        let mut it = values.iter().copied();
                        let op = Op::$name { $( $field: from_raw!($kind, it.next()?)? ),* };
                        if it.next().is_some() { return None; }
                        Some(op)
                    } )*)*
                    _ => None,
                }
            }

            /// Every mnemonic, in table order.
            pub const MNEMONICS: &'static [&'static str] = &[$($($mn),*),*];
        }
    };
}

/// The section of [`for_each_op!`](crate::for_each_op) an op is listed in.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Section {
    /// A computation the IR names (one of its opcodes).
    Ir,
    /// A copy or texture lookup codegen emits for the IR's loads, stores, swizzles and
    /// texture instructions.
    Codegen,
    /// Structured control flow: moves the program counter and the exec mask.
    Control,
}

macro_rules! section {
    (ir) => {
        Section::Ir
    };
    (codegen) => {
        Section::Codegen
    };
    (control) => {
        Section::Control
    };
}

for_each_op!(define_ops);

impl Op {
    /// True for the structured control flow ops (`if`, `else`, `endif`, `loop`, `loopif`,
    /// `endloop`).
    pub fn is_control(&self) -> bool {
        self.section() == Section::Control
    }
}

/// The host services an op may call, as a bit set (see [`Op::service`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Services(pub u8);

impl Services {
    /// `texture()`.
    pub const TEXTURE: Services = Services(1);
    /// `visible()` (shadow rays).
    pub const VISIBLE: Services = Services(2);
    /// `trace()` and `bounce()` (secondary rays).
    pub const TRACE: Services = Services(4);
    /// `radiosity()` and `radiosity_indirect()`.
    pub const RADIOSITY: Services = Services(8);
    /// The light loop: `nlights` and `light`, and `lightpdf`.
    pub const LIGHTS: Services = Services(16);
    /// The sampler: `sample`.
    pub const SAMPLER: Services = Services(32);
    /// Light selection by importance: `lightpick` (the host keeps a light hierarchy for it).
    pub const LIGHT_SELECTION: Services = Services(64);

    /// No service.
    pub const NONE: Services = Services(0);
    /// Every service with its name.
    pub const ALL: [(Services, &'static str); 7] = [
        (Services::TEXTURE, "texture"),
        (Services::VISIBLE, "visible"),
        (Services::TRACE, "trace"),
        (Services::RADIOSITY, "radiosity"),
        (Services::LIGHTS, "lights"),
        (Services::SAMPLER, "sampler"),
        (Services::LIGHT_SELECTION, "light_selection"),
    ];

    /// True if every service in `other` is in `self`.
    pub fn contains(self, other: Services) -> bool {
        self.0 & other.0 == other.0
    }
    /// The union.
    pub fn union(self, other: Services) -> Services {
        Services(self.0 | other.0)
    }
    /// The names of the services in the set.
    pub fn names(self) -> Vec<&'static str> {
        Services::ALL
            .iter()
            .filter(|(s, _)| self.contains(*s))
            .map(|(_, n)| *n)
            .collect()
    }
}

impl Op {
    /// The host service this op calls, if any.
    pub fn service(&self) -> Services {
        match self {
            Op::Texture { .. } => Services::TEXTURE,
            Op::Visible { .. } => Services::VISIBLE,
            Op::Trace { .. } | Op::Bounce { .. } => Services::TRACE,
            Op::Radiosity { .. } | Op::RadiosityIndirect { .. } => Services::RADIOSITY,
            Op::LightCount { .. } | Op::LightSample { .. } | Op::LightPdf { .. } => {
                Services::LIGHTS
            }
            Op::Sample { .. } => Services::SAMPLER,
            Op::LightPick { .. } => Services::LIGHT_SELECTION,
            _ => Services::NONE,
        }
    }

    /// The component counts the op's shape may have: `1..=4` for component-wise ops, the
    /// dimensions of a position for the noises (`noise`, `fbm` and `mxcell` 1 to 3, the other
    /// MaterialX noises 2 or 3, as MaterialX defines them).
    pub fn shape_counts(&self) -> std::ops::RangeInclusive<usize> {
        match self {
            Op::Noise { .. } | Op::Fbm { .. } | Op::MxCell { .. } => 1..=3,
            Op::MxNoise { .. }
            | Op::MxNoise3 { .. }
            | Op::MxFractal { .. }
            | Op::MxFractal3 { .. }
            | Op::MxWorley { .. }
            | Op::MxWorley3 { .. } => 2..=3,
            _ => 1..=4,
        }
    }

    /// The shape of a component-wise op, or `Shape::SCALAR` for ops without one.
    pub fn shape(&self) -> Shape {
        self.operands()
            .iter()
            .find(|o| o.kind == Kind::Shape)
            .map(|o| Shape(o.value as u8))
            .unwrap_or(Shape::SCALAR)
    }

    /// Calls `f(register, count, kind)` for every register range the op reads or writes,
    /// with `count` consecutive registers starting at `register`.
    pub fn for_each_reg(&self, mut f: impl FnMut(Reg, usize, Kind)) {
        let ops = self.operands();
        let shape = self.shape();
        let mut fs = 0;
        for o in &ops {
            if !o.kind.is_reg() {
                continue;
            }
            let broadcast = o.kind == Kind::FS && shape.broadcast(fs);
            if o.kind == Kind::FS {
                fs += 1;
            }
            f(Reg(o.value as u16), o.kind.width(shape, broadcast), o.kind);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn op_stays_small() {
        // The interpreter streams ops; keep them in one 16-byte slot.
        assert!(
            std::mem::size_of::<Op>() <= 16,
            "{}",
            std::mem::size_of::<Op>()
        );
    }

    #[test]
    fn operands_round_trip_through_from_operands() {
        let op = Op::Mad {
            s: Shape::new(3).with_broadcast(1),
            d: Reg(10),
            a: Reg(1),
            b: Reg(4),
            c: Reg(7),
        };
        let values: Vec<u32> = op.operands().iter().map(|o| o.value).collect();
        assert_eq!(Op::from_operands("mad", &values), Some(op));
        assert_eq!(op.to_string(), "mad.3 r10, r1, r4.x, r7");
    }
}
