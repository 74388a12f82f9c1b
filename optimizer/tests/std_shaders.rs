//! Every std shader (that lowers with its defaults) at O0, O1 and O2: bit-identical on the VM
//! for random poxels with extreme values.

mod common;

use poxel_compiler::Session;
use poxel_optimizer::{optimize_verified, Facts, Level, Options};

fn levels_agree(session: &Session, name: &str, facts: &Facts) -> Result<(), String> {
    let f = session.lower(name, &[]).map_err(|d| d.to_string())?;
    let p0 = poxel_compiler::codegen(&f);
    let mut rng = common::Rng(0x9e37_79b9_7f4a_7c15);
    let samples = common::inputs(&p0, 64, &mut rng, true);
    let r0 = common::run_on(&p0, &samples, &mut common::host_for(facts));
    let outputs = common::written(&p0);
    // The reference interpreter (the semantics constant folding uses) agrees with the VM.
    let mut h = common::host_for(facts);
    let reference: Vec<Vec<(String, Vec<f32>)>> = samples
        .iter()
        .map(|s| {
            let mut st = poxel_optimizer::reference::Sample::new(&f);
            for (name, v) in s {
                if let Some(i) = f.fields.iter().position(|d| d.name == *name) {
                    st.fields[i] = v.iter().copied().collect();
                }
            }
            poxel_optimizer::reference::run(&f, &mut st, &mut h);
            let mut out: Vec<(String, Vec<f32>)> = f
                .fields
                .iter()
                .zip(&st.fields)
                .map(|(d, v)| (d.name.clone(), v.to_vec()))
                .collect();
            out.sort_by(|a, b| a.0.cmp(&b.0));
            out
        })
        .collect();
    common::compare_exact(&r0, &reference, &outputs)
        .map_err(|e| format!("{name}: VM vs reference interpreter: {e}"))?;
    for level in [Level::O1, Level::O2] {
        let o = Options {
            facts: facts.clone(),
            ..Options::level(level)
        };
        let (g, _) = optimize_verified(f.clone(), &o)
            .map_err(|(p, e)| format!("{name} {level:?}: verify after {p}: {e}"))?;
        let p = poxel_compiler::codegen(&g);
        let r = common::run_on(&p, &samples, &mut common::host_for(facts));
        common::compare_exact(&r0, &r, &outputs)
            .map_err(|e| format!("{name} at {level:?}: {e}\n{g}"))?;
    }
    Ok(())
}

#[test]
fn every_std_shader_is_bit_identical_at_o0_o1_o2() {
    let session = Session::new();
    let mut tested = 0;
    let mut failures = Vec::new();
    let facts = Facts {
        light_count: Some(2),
        ..Facts::default()
    };
    for (name, _) in session.std_shaders() {
        if session.lower(&name, &[]).is_err() {
            continue; // a parameter without a default
        }
        tested += 1;
        // With a known light count (the light loop unrolls) and without (it stays a loop).
        // And with shadow rays narrowed to the lanes whose lit branch changes something.
        let narrowed = Facts {
            costly_visibility: true,
            ..facts.clone()
        };
        for facts in [&facts, &Facts::default(), &narrowed] {
            if let Err(e) = levels_agree(&session, &name, facts) {
                failures.push(e);
            }
        }
    }
    assert!(tested >= 10, "only {tested} std shaders lowered");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
