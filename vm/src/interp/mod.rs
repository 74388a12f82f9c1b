//! The interpreter: one `match` over [`Op`] per instruction, lane loops inside each handler.
//!
//! The `match` ([`step`]) is generated from the op table ([`for_each_op!`](crate::for_each_op)):
//! a component-wise op's row gives its lane expression or kernel, every other row names its
//! handler. Handlers are grouped by kind, one file each: `arith` (component-wise ops, copies),
//! `vector`, `procedural` (noise), `mask` (comparisons and mask logic), `control` (structured
//! control flow) and `host_calls` (the [`Host`] services). [`run_scalar`] runs the same
//! handlers on one lane, for constant folding.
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

use crate::host::{Host, LaneMask};
use crate::math;
use crate::op::{Op, Reg, Services};
use crate::packet::Packet;
use crate::verify::VerifiedProgram;
use mask::canon;

#[macro_use]
mod arith;
#[macro_use]
mod mask;
mod control;
mod host_calls;
mod procedural;
mod vector;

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
        let stopped = self.run_from(program, packet, host, None, false);
        debug_assert!(
            stopped.is_none(),
            "a run that defers no rays runs to the end"
        );
    }

    /// Runs `program` as [`Vm::run`] does, but stops right after each `trace` and `bounce`
    /// op, so that the host may answer those calls later: a renderer gathers the secondary
    /// rays of many packets and traces them together. The host's `trace`/`bounce` answer is
    /// stored in the active lanes as usual; before [`Vm::resume`], the host overwrites the
    /// lanes it deferred in the [`Suspension::output`] registers with their real answers.
    /// `None` when the program ran to its end.
    ///
    /// The VM keeps the run's control stack until it is resumed: each suspended packet needs
    /// a VM of its own. The results are bit-identical to [`Vm::run`]'s with a host that
    /// answered at once.
    pub fn run_deferring_rays(
        &mut self,
        program: &VerifiedProgram,
        packet: &mut Packet,
        host: &mut dyn Host,
    ) -> Option<Suspension> {
        self.run_from(program, packet, host, None, true)
    }

    /// Continues a run of [`Vm::run_deferring_rays`] after `suspension`, with the same
    /// program and packet, until the next `trace` or `bounce` (`Some`) or the end (`None`).
    /// A packet of another width than the suspended one panics.
    pub fn resume(
        &mut self,
        program: &VerifiedProgram,
        packet: &mut Packet,
        host: &mut dyn Host,
        suspension: Suspension,
    ) -> Option<Suspension> {
        assert_eq!(
            suspension.width,
            packet.width(),
            "a run resumes in the packet it stopped in"
        );
        self.run_from(program, packet, host, Some(suspension), true)
    }

    fn run_from(
        &mut self,
        program: &VerifiedProgram,
        packet: &mut Packet,
        host: &mut dyn Host,
        from: Option<Suspension>,
        defer_rays: bool,
    ) -> Option<Suspension> {
        let nregs = program.program().regs.len();
        assert!(
            packet.registers().len() >= nregs * packet.width(),
            "packet is not bound to this program"
        );
        let depth = program.max_depth();
        let w = packet.width();
        // A resumed run finds its frames where it left them (same program, same sizes).
        self.masks.resize(2 * depth.max(1) * w, 0);
        self.counters.resize(depth.max(1), 0);
        let len = packet.len();
        let run = Run {
            from: from.as_ref(),
            defer_rays,
        };
        match w {
            8 => self.dispatch::<8>(program, packet, len, host, run),
            16 => self.dispatch::<16>(program, packet, len, host, run),
            32 => self.dispatch::<32>(program, packet, len, host, run),
            64 => self.dispatch::<64>(program, packet, len, host, run),
            _ => unreachable!("packet widths are checked when packets are made"),
        }
    }

    fn dispatch<const W: usize>(
        &mut self,
        program: &VerifiedProgram,
        packet: &mut Packet,
        len: usize,
        host: &mut dyn Host,
        run: Run,
    ) -> Option<Suspension> {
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
            return unsafe {
                run_avx2::<W>(
                    &program.program().code,
                    regs,
                    masks,
                    &mut self.counters,
                    lanes,
                    host,
                    run,
                )
            };
        }
        run_ops::<W>(
            &program.program().code,
            regs,
            masks,
            &mut self.counters,
            lanes,
            host,
            run,
        )
    }
}

/// Where a run of [`Vm::run_deferring_rays`] stopped: right after a `trace` or `bounce` op,
/// with the control state to continue from ([`Vm::resume`]).
#[derive(Clone, Debug)]
pub struct Suspension {
    /// The op after the call.
    pc: usize,
    /// Open control frames (their masks and counters stay in the VM).
    depth: usize,
    /// The exec mask at the call (the first `width` lanes).
    mask: [u32; MAX_WIDTH],
    full: bool,
    width: usize,
    output: Reg,
}

impl Suspension {
    /// The first of the three registers (`output`, `output + 1`, `output + 2`) that hold the
    /// call's answer: the colour each active lane's ray brought back.
    pub fn output(&self) -> Reg {
        self.output
    }

    /// The lanes active at the call (those the host was asked for).
    pub fn active(&self) -> LaneMask {
        let mut bits = 0u64;
        for i in 0..self.width {
            bits |= u64::from(self.mask[i] >> 31) << i;
        }
        LaneMask::from_bits(bits)
    }
}

/// The widest packet.
const MAX_WIDTH: usize = 64;

/// How a run starts and whether it stops at secondary rays.
#[derive(Copy, Clone)]
struct Run<'a> {
    from: Option<&'a Suspension>,
    defer_rays: bool,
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
    run: Run,
) -> Option<Suspension> {
    run_ops::<W>(code, r, masks, counters, lanes, host, run)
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
    /// The active lanes as the [`Host`] gets them. Exec masks are canonical, so each lane's
    /// top bit is its state.
    #[inline(always)]
    fn lanes(&self) -> LaneMask {
        let mut bits = 0u64;
        for i in 0..W {
            bits |= u64::from(self.mask[i] >> 31) << i;
        }
        LaneMask::from_bits(bits)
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

/// The interpreter's state while it runs a program over one packet: what every handler
/// works on.
struct Machine<'a, const W: usize> {
    /// The register file, one lane array per register.
    r: &'a mut [[f32; W]],
    /// The lanes the current op affects.
    ex: Exec<W>,
    /// The control stack's saved exec masks and `else` masks, two per frame.
    masks: &'a mut [[u32; W]],
    /// Remaining iterations of each loop frame.
    counters: &'a mut [u32],
    /// The number of open `if` and loop frames.
    depth: usize,
    /// The index of the next op.
    pc: usize,
    /// The services.
    host: &'a mut dyn Host,
    /// Stop after each `trace` and `bounce` ([`Vm::run_deferring_rays`]).
    defer_rays: bool,
    /// Where the run stopped (the op after the call) and the call's output register.
    stopped: Option<(usize, Reg)>,
}

impl<const W: usize> Machine<'_, W> {
    /// Ends the packet loop after the current op if rays are deferred, remembering where
    /// to continue and which register the host answers into.
    #[inline(always)]
    fn stop_after_rays(&mut self, output: Reg) {
        if self.defer_rays {
            self.stopped = Some((self.pc, output));
            // Past the end: the packet loop's own bound check ends it, at no cost per op.
            self.pc = usize::MAX;
        }
    }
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
    run: Run,
) -> Option<Suspension> {
    let len = lanes.len;
    let mut entry = [0u32; W];
    for (i, e) in entry.iter_mut().enumerate() {
        *e = if i < len { u32::MAX } else { 0 };
    }
    if len == 0 {
        return None;
    }
    let mut m = Machine {
        r,
        ex: Exec {
            mask: entry,
            full: lanes.dynamic,
            entry,
            dynamic: lanes.dynamic,
        },
        masks,
        counters,
        depth: 0,
        pc: 0,
        host,
        defer_rays: run.defer_rays,
        stopped: None,
    };
    if let Some(s) = run.from {
        m.pc = s.pc;
        m.depth = s.depth;
        m.ex.mask.copy_from_slice(&s.mask[..W]);
        m.ex.full = s.full;
    }
    while m.pc < code.len() {
        let op = code[m.pc];
        m.pc += 1;
        step(&mut m, op);
    }
    let (pc, output) = m.stopped?;
    let mut mask = [0u32; MAX_WIDTH];
    mask[..W].copy_from_slice(&m.ex.mask);
    Some(Suspension {
        pc,
        depth: m.depth,
        mask,
        full: m.ex.full,
        width: W,
        output,
    })
}

/// One row's handler, by the interpreter column of the op table (see
/// [`for_each_op!`](crate::for_each_op)).
macro_rules! run {
    // `lanes(…)`: one expression or scalar function per lane, of one to three sources.
    ($m:ident; lanes (|$x:ident| $e:expr); $s:ident: Shape, $d:ident: FD, $a:ident: FS) => {
        un!($m, $s, $d, $a, lanes1(|$x| $e))
    };
    ($m:ident; lanes (|$x:ident, $y:ident| $e:expr);
        $s:ident: Shape, $d:ident: FD, $a:ident: FS, $b:ident: FS) => {
        bin!($m, $s, $d, $a, $b, lanes2(|$x, $y| $e))
    };
    ($m:ident; lanes (|$x:ident, $y:ident, $z:ident| $e:expr);
        $s:ident: Shape, $d:ident: FD, $a:ident: FS, $b:ident: FS, $c:ident: FS) => {
        tern!($m, $s, $d, $a, $b, $c, |$x, $y, $z| $e)
    };
    ($m:ident; lanes ($f:path); $s:ident: Shape, $d:ident: FD, $a:ident: FS) => {
        un!($m, $s, $d, $a, lanes1($f))
    };
    ($m:ident; lanes ($f:path); $s:ident: Shape, $d:ident: FD, $a:ident: FS, $b:ident: FS) => {
        bin!($m, $s, $d, $a, $b, lanes2($f))
    };
    ($m:ident; lanes ($f:path);
        $s:ident: Shape, $d:ident: FD, $a:ident: FS, $b:ident: FS, $c:ident: FS) => {
        tern!($m, $s, $d, $a, $b, $c, $f)
    };
    // `kernel(f)`: a lane-array kernel `f(x, [y,] out)`.
    ($m:ident; kernel ($f:path); $s:ident: Shape, $d:ident: FD, $a:ident: FS) => {
        un!($m, $s, $d, $a, |x, o| $f(x, o))
    };
    ($m:ident; kernel ($f:path); $s:ident: Shape, $d:ident: FD, $a:ident: FS, $b:ident: FS) => {
        bin!($m, $s, $d, $a, $b, |x, y, o| $f(x, y, o))
    };
    // `compare(…)` and `logic(…)`: into a mask register.
    ($m:ident; compare (|$x:ident, $y:ident| $e:expr); $d:ident: MD, $a:ident: F1S, $b:ident: F1S) => {
        cmp!($m, $d, $a, $b, |$x, $y| $e)
    };
    ($m:ident; logic (|$x:ident, $y:ident| $e:expr); $d:ident: MD, $a:ident: MS, $b:ident: MS) => {
        mask2!($m, $d, $a, $b, |$x, $y| $e)
    };
    ($m:ident; logic (|$x:ident| $e:expr); $d:ident: MD, $a:ident: MS) => {
        mask2!($m, $d, $a, $a, |$x, _y| $e)
    };
    // `handler(file::function)`: called with the machine and the operands in table order.
    ($m:ident; handler ($f:path); $($field:ident: $kind:ident),*) => {
        $f($m, $($field),*)
    };
}

macro_rules! dispatch {
    ($(
        $section:ident {
            $(
                $(#[$doc:meta])*
                $name:ident = $mn:literal { $($field:ident : $kind:ident),* $(,)? }
                    nan: $nan:literal, => $how:ident $exec:tt;
            )*
        }
    )*) => {
        /// Runs one op: the dispatch, one arm per row of the op table.
        #[inline(always)]
        fn step<const W: usize>(m: &mut Machine<'_, W>, op: Op) {
            match op {
                $($( Op::$name { $($field),* } => run!(m; $how $exec; $($field: $kind),*), )*)*
            }
        }
    };
}

crate::for_each_op!(dispatch);

/// Why [`run_scalar`] did not run an op.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ScalarError {
    /// The op calls a host service or is control flow: it computes nothing on its own.
    #[error("`{0}` is not a computation on registers")]
    NotPure(&'static str),
    /// The op reads or writes a register past the end of the given ones.
    #[error("`{mnemonic}` uses r{register}, past the {count} registers given")]
    Register {
        /// The op.
        mnemonic: &'static str,
        /// The first register out of range.
        register: usize,
        /// How many registers were given.
        count: usize,
    },
}

/// A host no op of [`run_scalar`] calls (it refuses ops that would).
struct NoHost;

impl Host for NoHost {}

/// Runs one op on a single lane of `registers` (register `i` is `registers[i]`, masks as their
/// bits): the interpreter's own handler, so the result has the bits the VM computes in every
/// lane of a packet. For constant folding; ops that call the host or move the program counter
/// are refused.
///
/// ```
/// use poxel_vm::{run_scalar, Op, Reg, Shape};
/// let mut regs = [0.0, 0.5, 0.25];
/// run_scalar(&Op::Add { s: Shape::SCALAR, d: Reg(0), a: Reg(1), b: Reg(2) }, &mut regs).unwrap();
/// assert_eq!(regs[0], 0.75);
/// ```
pub fn run_scalar(op: &Op, registers: &mut [f32]) -> Result<(), ScalarError> {
    if op.is_control() || op.service() != Services::NONE {
        return Err(ScalarError::NotPure(op.mnemonic()));
    }
    let count = registers.len();
    let mut out_of_range = None;
    op.for_each_reg(|reg, n, _| {
        if reg.index() + n > count && out_of_range.is_none() {
            out_of_range = Some(reg.index().max(count));
        }
    });
    if let Some(register) = out_of_range {
        return Err(ScalarError::Register {
            mnemonic: op.mnemonic(),
            register,
            count,
        });
    }
    run_uniform(std::slice::from_ref(op), registers);
    Ok(())
}

/// Runs `code` — computations on registers only, every register in range (a verified
/// prologue, or one op [`run_scalar`] checked) — on a single lane of `registers`, with the
/// interpreter's own handlers: each result has the bits the VM computes in every lane of a
/// packet.
pub(crate) fn run_uniform(code: &[Op], registers: &mut [f32]) {
    let (r, _) = registers.as_chunks_mut::<1>();
    let entry = [u32::MAX];
    let mut m = Machine {
        r,
        ex: Exec {
            mask: entry,
            full: true,
            entry,
            dynamic: true,
        },
        masks: &mut [],
        counters: &mut [],
        depth: 0,
        pc: 0,
        host: &mut NoHost,
        defer_rays: false,
        stopped: None,
    };
    for op in code {
        step(&mut m, *op);
    }
}
