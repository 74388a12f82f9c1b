//! A reference interpreter of the IR, one sample at a time, with the VM's semantics (through
//! [`eval_op`]) and a VM [`Host`] for services. Differential tests run it next to the VM.

use crate::eval::{eval_op, truth, Comps};
use poxel_compiler::ir::{Block, Function, Inst, Opcode, Stmt, Storage};
use poxel_vm::host::{LaneMask, Vec3LanesMut};
use poxel_vm::Host;

/// The state of one sample: a value per field (by `FieldId`) and per variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Field contents, in `Function::fields` order.
    pub fields: Vec<Comps>,
    /// Variable contents (zero at the start).
    pub vars: Vec<Comps>,
}

impl Sample {
    /// A zeroed sample for `f`.
    pub fn new(f: &Function) -> Sample {
        Sample {
            fields: f
                .fields
                .iter()
                .map(|d| (0..d.ty.width()).map(|_| 0.0).collect())
                .collect(),
            vars: f
                .vars
                .iter()
                .map(|d| (0..d.ty.width()).map(|_| 0.0).collect())
                .collect(),
        }
    }
    /// The contents of the field named `name`.
    pub fn field(&self, f: &Function, name: &str) -> Option<&Comps> {
        f.fields
            .iter()
            .position(|d| d.name == name)
            .map(|i| &self.fields[i])
    }
}

/// Runs `f` on one sample.
pub fn run(f: &Function, sample: &mut Sample, host: &mut dyn Host) {
    let mut vals: Vec<Comps> = vec![Comps::new(); f.values.len()];
    block(f, &f.body, sample, &mut vals, host);
}

fn block(f: &Function, b: &Block, s: &mut Sample, vals: &mut Vec<Comps>, host: &mut dyn Host) {
    for st in b {
        match st {
            Stmt::Def(v) => {
                let r = def(f, *v, s, vals, host);
                vals[v.0 as usize] = r;
            }
            Stmt::Store(storage, v, _) => {
                let x = vals[v.0 as usize].clone();
                match storage {
                    Storage::Field(i) => s.fields[i.0 as usize] = x,
                    Storage::Var(i) => s.vars[i.0 as usize] = x,
                }
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                if truth(vals[cond.0 as usize][0]) {
                    block(f, then, s, vals, host);
                } else {
                    block(f, otherwise, s, vals, host);
                }
            }
            Stmt::Loop {
                max,
                header,
                cond,
                body,
            } => {
                let mut left = *max;
                loop {
                    block(f, header, s, vals, host);
                    if !truth(vals[cond.0 as usize][0]) || left == 0 {
                        break;
                    }
                    left -= 1;
                    block(f, body, s, vals, host);
                }
            }
        }
    }
}

fn def(
    f: &Function,
    v: poxel_compiler::ir::Value,
    s: &Sample,
    vals: &[Comps],
    host: &mut dyn Host,
) -> Comps {
    let width = f.ty(v).width();
    let get = |a: poxel_compiler::ir::Value| vals[a.0 as usize].as_slice();
    match &f.value(v).inst {
        Inst::Const(c) => c.clone(),
        Inst::Param(p) => f.params[p.0 as usize].value.clone(),
        Inst::Load(Storage::Field(i)) => s.fields[i.0 as usize].clone(),
        Inst::Load(Storage::Var(i)) => s.vars[i.0 as usize].clone(),
        Inst::Swizzle(a, comps) => comps.iter().map(|&c| get(*a)[c as usize]).collect(),
        Inst::Construct(parts) => parts.iter().flat_map(|p| get(*p).to_vec()).collect(),
        Inst::Texture(t, uv, w) => {
            let (uv, w) = (get(*uv), get(*w));
            let mut out = [[0.0f32]; 4];
            let [o0, o1, o2, o3] = &mut out;
            host.texture(
                *t as u32,
                ONE_LANE,
                [&uv[..1], &uv[1..2]],
                &w[..1],
                [o0, o1, o2, o3],
            );
            out.iter().map(|o| o[0]).collect()
        }
        Inst::Op(op, args) => {
            let a: Vec<&[f32]> = args.iter().map(|x| get(*x)).collect();
            if let Some(r) = eval_op(*op, &a, width) {
                return r;
            }
            service(*op, &a, width, host)
        }
    }
}

/// The one lane the reference interpreter asks the host about.
const ONE_LANE: LaneMask = LaneMask::first(1);

fn v3(x: &[f32]) -> [&[f32]; 3] {
    [&x[0..1], &x[1..2], &x[2..3]]
}

fn service(op: Opcode, a: &[&[f32]], width: usize, host: &mut dyn Host) -> Comps {
    let mut o = [[0.0f32]; 8];
    match op {
        Opcode::Visible => {
            let vis = host.visible(ONE_LANE, v3(a[0]), v3(a[1]), &a[2][..1]);
            o[0][0] = if vis.contains(0) { 1.0 } else { 0.0 };
        }
        Opcode::Trace => {
            let [x, y, z, ..] = &mut o;
            host.trace(ONE_LANE, v3(a[0]), v3(a[1]), [x, y, z]);
        }
        Opcode::Radiosity => {
            let [x, y, z, ..] = &mut o;
            host.radiosity(ONE_LANE, v3(a[0]), v3(a[1]), [x, y, z]);
        }
        Opcode::RadiosityIndirect => {
            let [x, y, z, ..] = &mut o;
            host.radiosity_indirect(ONE_LANE, v3(a[0]), v3(a[1]), [x, y, z]);
        }
        Opcode::Bounce => {
            let [x, y, z, ..] = &mut o;
            host.bounce(
                ONE_LANE,
                v3(a[0]),
                v3(a[1]),
                v3(a[2]),
                &a[3][..1],
                [x, y, z],
            );
        }
        Opcode::LightPdf => host.light_pdf(ONE_LANE, &mut o[0]),
        Opcode::Sample => {
            let [x, y, z, ..] = &mut o;
            host.sample(ONE_LANE, &a[0][..1], [x, y, z]);
        }
        Opcode::LightCount => o[0][0] = host.light_count() as f32,
        Opcode::LightSample | Opcode::LightPick => {
            let [l0, l1, l2, c0, c1, c2, d, pdf] = &mut o;
            let (which, p, n) = (&a[0][..1], v3(a[1]), v3(a[2]));
            let (l, c): (Vec3LanesMut, Vec3LanesMut) = ([l0, l1, l2], [c0, c1, c2]);
            if op == Opcode::LightSample {
                host.light_sample(ONE_LANE, which, p, n, l, c, d, pdf);
            } else {
                host.light_pick(ONE_LANE, which, p, n, l, c, d, pdf);
            }
        }
        // `fma`: a fused multiply-add, only at -O3; the reference needs it only to check the
        // budget, where a libm call is acceptable.
        Opcode::Fma => {
            let at = |x: &[f32], c: usize| if x.len() == 1 { x[0] } else { x[c] };
            return (0..width)
                .map(|c| at(a[0], c).mul_add(at(a[1], c), at(a[2], c)))
                .collect();
        }
        _ => {}
    }
    o.iter().take(width).map(|x| x[0]).collect()
}
