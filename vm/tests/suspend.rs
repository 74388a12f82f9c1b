//! Runs that stop at secondary rays (`Vm::run_deferring_rays`, `Vm::resume`) and are answered
//! afterwards give the bits of a run whose host answered at once: through loops, `if`s,
//! lanes that skip the call and every packet width.

use poxel_vm::host::{LaneMask, Vec3Lanes, Vec3LanesMut};
use poxel_vm::text::parse_program;
use poxel_vm::{verify, Host, Packet, Reg, VerifiedProgram, Vm, WIDTHS};

/// Three loop iterations, each bouncing in the lanes whose `P.x` exceeds the iteration
/// number, then one `trace` in every lane: four calls, each lane in one to four of them.
const PROGRAM: &str = "\
.poxel 1
.regs 20
.mask r10 r11
.field P vec3 r0 read
.field N vec3 r3 read
.field C color r6 read write
.const r9 1.0
.const r12 0.0
.const r13 3.0
   0: mov.1 r14, r12
   1: loop 8, @10
   2: lt r10, r14, r13
   3: loopif r10, @10
   4: gt r11, r0, r14
   5: if r11, @8
   6: bounce r15, r0, r3, r3, r14
   7: mad.3 r6, r15, r9.x, r6
   8: endif
   9: add.1 r14, r14, r9
  10: endloop @2
  11: trace r15, r6, r3
  12: add.3 r6, r6, r15
";

/// What a ray from `o` along `d` (density `pdf`) brings back: any function of the inputs.
fn answer(o: [f32; 3], d: [f32; 3], pdf: f32) -> [f32; 3] {
    [o[0] * 0.5 + d[1], o[1] - d[2] * pdf, o[2] * d[0] + 0.25]
}

fn lane(v: Vec3Lanes, i: usize) -> [f32; 3] {
    [v[0][i], v[1][i], v[2][i]]
}

/// Answers every call at once.
struct AtOnce;

impl Host for AtOnce {
    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, mut out: Vec3LanesMut) {
        let n = out[0].len();
        for i in active.iter().take_while(|&i| i < n) {
            let a = answer(lane(o, i), lane(dir, i), -1.0);
            for (c, o) in out.iter_mut().enumerate() {
                o[i] = a[c];
            }
        }
    }
    fn bounce(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        _n: Vec3Lanes,
        pdf: &[f32],
        mut out: Vec3LanesMut,
    ) {
        let n = out[0].len();
        for i in active.iter().take_while(|&i| i < n) {
            let a = answer(lane(o, i), lane(dir, i), pdf[i]);
            for (c, o) in out.iter_mut().enumerate() {
                o[i] = a[c];
            }
        }
    }
}

/// Answers zero and remembers what each active lane asked for, to answer after the stop.
#[derive(Default)]
struct Later {
    asked: Vec<(usize, [f32; 3])>,
    calls: usize,
}

impl Later {
    fn ask(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        pdf: Option<&[f32]>,
        mut out: Vec3LanesMut,
    ) {
        self.calls += 1;
        let n = out[0].len();
        for i in active.iter().take_while(|&i| i < n) {
            self.asked.push((
                i,
                answer(lane(o, i), lane(dir, i), pdf.map_or(-1.0, |p| p[i])),
            ));
            for o in out.iter_mut() {
                o[i] = 0.0;
            }
        }
    }
}

impl Host for Later {
    fn trace(&mut self, active: LaneMask, o: Vec3Lanes, dir: Vec3Lanes, out: Vec3LanesMut) {
        self.ask(active, o, dir, None, out);
    }
    fn bounce(
        &mut self,
        active: LaneMask,
        o: Vec3Lanes,
        dir: Vec3Lanes,
        _n: Vec3Lanes,
        pdf: &[f32],
        out: Vec3LanesMut,
    ) {
        self.ask(active, o, dir, Some(pdf), out);
    }
}

fn program() -> VerifiedProgram {
    verify(parse_program(PROGRAM).expect("the test program parses")).expect("it verifies")
}

/// A packet of `width` lanes, `len` of them filled: `P.x` from -0.9 up by 0.6 a lane.
fn packet(program: &VerifiedProgram, width: usize, len: usize) -> Packet {
    let mut p = Packet::new(program, width).unwrap();
    p.set_len(len).unwrap();
    for r in 0..9u16 {
        let lanes = p.lanes_mut(Reg(r));
        for (i, x) in lanes.iter_mut().enumerate() {
            *x = match r {
                0 => i as f32 * 0.6 - 0.9,
                _ => (i as f32 * 0.37 + r as f32).sin(),
            };
        }
    }
    p
}

fn bits(p: &Packet) -> Vec<u32> {
    p.registers().iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_run_answered_after_each_stop_has_the_bits_of_one_answered_at_once() {
    let program = program();
    for width in WIDTHS {
        for len in [1, 3, width / 2 + 1, width] {
            for dynamic in [true, false] {
                let mut at_once = packet(&program, width, len);
                let mut vm = Vm::new();
                vm.set_dynamic(dynamic);
                vm.run(&program, &mut at_once, &mut AtOnce);

                let mut later = packet(&program, width, len);
                let mut vm = Vm::new();
                vm.set_dynamic(dynamic);
                let mut host = Later::default();
                let mut stop = vm.run_deferring_rays(&program, &mut later, &mut host);
                let mut stops = 0;
                while let Some(s) = stop {
                    stops += 1;
                    assert_eq!(stops, host.calls, "one stop per call");
                    let asked: Vec<usize> = host.asked.iter().map(|&(i, _)| i).collect();
                    assert_eq!(
                        asked,
                        s.active()
                            .iter()
                            .take_while(|&i| i < len)
                            .collect::<Vec<_>>()
                    );
                    for (i, a) in host.asked.drain(..) {
                        for (c, &v) in a.iter().enumerate() {
                            later.lanes_mut(Reg((s.output().offset(c)) as u16))[i] = v;
                        }
                    }
                    stop = vm.resume(&program, &mut later, &mut host, s);
                }
                // Lane 2 and beyond bounce at least once; every lane traces.
                let least = if len >= 3 { 2 } else { 1 };
                assert!(stops >= least, "width {width}, {len} lanes: {stops} stops");
                assert_eq!(
                    bits(&at_once),
                    bits(&later),
                    "width {width}, {len} lanes, dynamic {dynamic}"
                );
            }
        }
    }
}
