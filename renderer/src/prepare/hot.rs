//! `--specialize`: a render reporting what became of the materials' parameters
//! ([`Prepared::render_rows`]), and with [`Specialize::Hot`] the thread that specializes the
//! materials taking most of the time while the render runs.

use super::assemble::Prepared;
use super::compile::Specialize;
use crate::error::SceneError;
use crate::frame::{Passes, Progressed, RenderOptions, SpecializationStats, Stats};
use crate::material::Material;
use std::time::Instant;

impl Prepared {
    /// Renders as [`Renderer::render_rows`](crate::renderer::Renderer::render_rows), reporting what
    /// `--specialize` did. With [`Specialize::Hot`] a second thread specializes meanwhile: once the
    /// render has shaded [`HOT_SHARE`] of the frame's camera samples (the first tiles), it takes
    /// the material whose packets took the most time so far and is not specialized yet, compiles it
    /// specialized and swaps it in (packets started after that run it), and again, until the render
    /// ends, every material seen is specialized, or the compiles would take more than
    /// [`HOT_BUDGET`] of the frame's estimated time. Below `-O3` the pixels are the same, bit for
    /// bit, whatever program shades them; at `-O3` they depend on which packets ran before a
    /// swap (see [`Specialize`]).
    pub fn render_rows(
        &self,
        opts: &RenderOptions,
        sink: impl FnMut(&[[f32; 3]], &[f32]) -> Result<(), SceneError> + Send,
    ) -> Result<Stats, SceneError> {
        let mut report = self.specialization_report();
        let mut stats = if self.options.specialize == Specialize::Hot {
            let plan = self.renderer.plan(opts)?;
            let rows = (plan.y1 - plan.y0) as u64;
            let frame = Frame {
                samples: plan.width as u64 * rows * plan.spp as u64,
                rows,
                rows_done: std::sync::atomic::AtomicU64::new(0),
                done: std::sync::atomic::AtomicBool::new(false),
                start: Instant::now(),
            };
            let mut sink = sink;
            let counting_sink = |row: &[[f32; 3]], aovs: &[f32]| {
                (frame.rows_done).fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                sink(row, aovs)
            };
            let (stats, hot) = std::thread::scope(|s| {
                let specializer = s.spawn(|| self.specialize_hot(&frame));
                let stats = self.renderer.render_rows(opts, counting_sink);
                frame.done.store(true, std::sync::atomic::Ordering::Relaxed);
                (stats, specializer.join())
            });
            let hot = hot.map_err(|_| SceneError::Material {
                material: "(specialization)".into(),
                message: "the specializing thread panicked (a compiler bug)".into(),
            })??;
            (
                report.specialized,
                report.background_seconds,
                report.first_swap,
            ) = hot;
            stats?
        } else {
            self.renderer.render_rows(opts, sink)?
        };
        stats.specialization = Some(report);
        Ok(stats)
    }

    /// Renders progressively as
    /// [`Renderer::render_progressive`](crate::renderer::Renderer::render_progressive),
    /// reporting what `--specialize` did. [`Specialize::Hot`] is refused: it picks the
    /// materials to specialize from the first rows of tiles, which a progressive render
    /// finishes only at its end.
    pub fn render_progressive(
        &self,
        opts: &RenderOptions,
        passes: &Passes,
    ) -> Result<Progressed, SceneError> {
        if self.options.specialize == Specialize::Hot {
            return Err(SceneError::invalid(
                &self.renderer.scene.path,
                "render options",
                "--specialize hot works with a render of all samples at once, not a \
                 progressive one (a time limit): use none or all",
            ));
        }
        let report = self.specialization_report();
        let mut progressed = self.renderer.render_progressive(opts, passes)?;
        progressed.stats.specialization = Some(report);
        Ok(progressed)
    }

    /// What `--specialize` made of the materials before the render: the strategy, the distinct
    /// programs and the seconds compiling them.
    fn specialization_report(&self) -> SpecializationStats {
        let mut programs: Vec<&poxel_vm::Program> = Vec::new();
        for m in &self.renderer.materials {
            let code = m.program.program();
            if !programs.iter().any(|p| {
                p.code == code.code && p.prologue == code.prologue && p.consts == code.consts
            }) {
                programs.push(code);
            }
        }
        SpecializationStats {
            strategy: self.options.specialize.name().into(),
            programs: programs.len(),
            compile_seconds: self.compile_seconds,
            ..Default::default()
        }
    }

    /// The specializing thread of [`Prepared::render_rows`]: (materials specialized, seconds
    /// compiling them, seconds from the frame's start to the first swap).
    fn specialize_hot(&self, frame: &Frame) -> Result<(usize, f64, f64), SceneError> {
        use std::sync::atomic::Ordering::Relaxed;
        let Frame {
            samples,
            rows,
            ref rows_done,
            ref done,
            start,
        } = *frame;
        let materials = &self.renderer.materials;
        let shaded = || {
            materials
                .iter()
                .map(|m| m.shaded.load(Relaxed))
                .sum::<u64>()
        };
        let wanted = ((samples as f64 * HOT_SHARE) as u64).max(1);
        let (mut count, mut compiled, mut compiling, mut first_swap) = (0, 0, 0.0, 0.0);
        let mut tried = vec![false; materials.len()];
        while !done.load(Relaxed) {
            // The hottest material not yet specialized: the one whose packets took the most
            // time so far.
            let hottest = (materials.iter().enumerate())
                .filter(|&(i, m)| !tried[i] && m.shaded.load(Relaxed) > 0)
                .map(|(i, m)| (m.shading_nanos.load(Relaxed), i))
                .max();
            let finished = rows_done.load(Relaxed);
            let Some((_, m)) = hottest.filter(|_| shaded() >= wanted && finished > 0) else {
                std::thread::sleep(std::time::Duration::from_millis(1));
                continue;
            };
            let elapsed = start.elapsed().as_secs_f64();
            if !hot_budget_allows(compiling, compiled, elapsed, (finished, rows)) {
                std::thread::sleep(std::time::Duration::from_millis(5));
                continue;
            }
            tried[m] = true;
            compiled += 1;
            let generic = &materials[m];
            let spec = &self.renderer.scene.materials[m];
            let t = Instant::now();
            let program = self.session.specialize(m, spec, &self.options)?;
            compiling += t.elapsed().as_secs_f64();
            // Specialization only removes code: the textures are the generic program's.
            if program.program().textures != generic.program.program().textures {
                continue;
            }
            let fast = Material::new(
                spec.name.clone(),
                program,
                spec.fields.clone(),
                generic.textures.clone(),
            );
            if generic.specialized.set(Box::new(fast)).is_ok() {
                count += 1;
                if count == 1 {
                    first_swap = start.elapsed().as_secs_f64();
                }
            }
        }
        Ok((count, compiling, first_swap))
    }

    /// Drops the programs `--specialize hot` swapped in and the counts it chose them by
    /// (samples and time), so the next render starts generic again (benchmarks repeat
    /// renders).
    pub fn reset_specialization(&mut self) {
        for m in &mut self.renderer.materials {
            m.specialized.take();
            *m.shaded.get_mut() = 0;
            *m.shading_nanos.get_mut() = 0;
        }
    }
}

/// The share of a frame's camera samples `--specialize hot` lets the generic programs shade
/// before it chooses what to specialize (the first tiles).
pub const HOT_SHARE: f64 = 1.0 / 32.0;

/// The share of a frame's estimated render time `--specialize hot` may spend compiling:
/// its compiles take a core from the render threads, and a short render does not shade
/// enough samples per material to pay for them.
pub const HOT_BUDGET: f64 = 1.0 / 16.0;

/// Whether `--specialize hot` may compile one more material, having spent `compiling`
/// seconds on `compiled` so far, `elapsed` seconds into a frame of which `rows.0` pixel rows
/// of `rows.1` are finished: if the compiles, with one more of their mean cost, stay within
/// [`HOT_BUDGET`] of the frame's time extrapolated from the rows (they lag the tiles in
/// progress a little, so the estimate errs long). The first compile is always allowed.
fn hot_budget_allows(compiling: f64, compiled: usize, elapsed: f64, rows: (u64, u64)) -> bool {
    if compiled == 0 {
        return true;
    }
    let frame = elapsed * rows.1 as f64 / rows.0.max(1) as f64;
    compiling * (1.0 + 1.0 / compiled as f64) <= HOT_BUDGET * frame
}

/// A frame in progress, as [`Prepared::specialize_hot`] sees it.
struct Frame {
    /// Camera samples in the frame.
    samples: u64,
    /// Pixel rows in the frame.
    rows: u64,
    /// Pixel rows finished.
    rows_done: std::sync::atomic::AtomicU64,
    /// Set when the render has ended.
    done: std::sync::atomic::AtomicBool,
    /// When the render started.
    start: Instant,
}

#[cfg(test)]
mod tests {
    use super::{hot_budget_allows, HOT_BUDGET};

    #[test]
    fn hot_compiles_stay_within_their_share_of_the_frame() {
        // The first compile, whatever the frame.
        assert!(hot_budget_allows(0.0, 0, 0.001, (1, 1000)));
        // A frame extrapolated to 10 s allows 10·HOT_BUDGET s of compiles, one more of their
        // mean (2 ms) at a time.
        let budget = 10.0 * HOT_BUDGET;
        let n = (budget / 0.002) as usize;
        assert!(hot_budget_allows(
            0.002 * (n - 1) as f64,
            n - 1,
            1.0,
            (10, 100)
        ));
        assert!(!hot_budget_allows(
            0.002 * (n + 1) as f64,
            n + 1,
            1.0,
            (10, 100)
        ));
        // A short frame: 0.1 s allows 0.1·HOT_BUDGET s, about three compiles of 2 ms.
        assert!(!hot_budget_allows(0.01, 5, 0.05, (50, 100)));
    }
}
