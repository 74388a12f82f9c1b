//! Optimization strategies `poxel bench` compares: named pass pipelines and runtime switches.

use poxel_optimizer::{Level, Options};
use poxel_renderer::lights::LightSampling;
use poxel_renderer::prepare::{CompileOptions, Specialize};
use poxel_renderer::sampling::SamplerKind;
use poxel_renderer::Renderer;

/// A strategy: changes to the level's pass pipeline and to the renderer's runtime settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Strategy {
    /// The name given on the command line.
    pub name: String,
    /// Exactly these passes instead of the level's pipeline.
    pub passes: Option<Vec<String>>,
    /// Passes switched off.
    pub disable: Vec<String>,
    /// Scene facts given to the optimizer.
    pub specialize: bool,
    /// The VM's packet width (`None`: the default).
    pub width: Option<usize>,
    /// Uniform-branch skipping and unmasked execution in the VM.
    pub dynamic: bool,
    /// The sampler (`None`: the scene's).
    pub sampler: Option<SamplerKind>,
    /// How area lights are sampled (`None`: as the scene says).
    pub light_sampling: Option<LightSampling>,
    /// What becomes of parameter values (`None`: the level's default).
    pub params: Option<Specialize>,
    /// The -O3 error budget (`None`: [`poxel_optimizer::DEFAULT_ERROR_BUDGET`]).
    pub error_budget: Option<f32>,
}

impl Default for Strategy {
    fn default() -> Strategy {
        Strategy {
            name: "default".into(),
            passes: None,
            disable: Vec::new(),
            specialize: true,
            width: None,
            dynamic: true,
            sampler: None,
            light_sampling: None,
            params: None,
            error_budget: None,
        }
    }
}

/// The names `Strategy::parse` knows, with what they do (for errors and docs).
pub const STRATEGIES: &[(&str, &str)] = &[
    (
        "default",
        "the level's pipeline, scene facts, dynamic optimization, packet width 64",
    ),
    ("no-fold", "without fold_constants and fold_branches"),
    (
        "no-dce",
        "without eliminate_dead_code and eliminate_dead_stores",
    ),
    ("no-cse", "without number_values"),
    (
        "no-narrow",
        "without narrow_visibility (a shadow ray for every lane, lit branch or not)",
    ),
    (
        "no-specialize",
        "without scene facts (light count, services, outputs)",
    ),
    (
        "no-dynamic",
        "the VM runs every branch masked, even when no lane or every lane takes it",
    ),
    ("width8, width16, width32, width64", "the VM's packet width"),
    (
        "sampler:independent, sampler:stratified, sampler:sobol",
        "the sampler instead of the scene's",
    ),
    (
        "lights:area, lights:solid-angle",
        "area lights sampled by area or by solid angle (default: as the scene says)",
    ),
    (
        "specialize:none, specialize:all, specialize:hot",
        "generic programs with parameter blocks, every material specialized, or the hot ones during the render (from -O2; below, programs are generic)",
    ),
    (
        "budget:E",
        "the -O3 error budget E (0 to 1, as `compile --error-budget`; default 1e-5; the other levels are exact and do not use it)",
    ),
    ("passes:a+b+c", "exactly the passes a, b, c in that order"),
    ("no:a+b", "the level's pipeline without the passes a and b"),
];

impl Strategy {
    /// Parses a strategy name (see [`STRATEGIES`]).
    pub fn parse(name: &str) -> Result<Strategy, String> {
        let mut s = Strategy {
            name: name.to_string(),
            ..Strategy::default()
        };
        let off = |names: &[&str]| names.iter().map(|n| n.to_string()).collect();
        match name {
            "default" => {}
            "no-fold" => s.disable = off(&["fold_constants", "fold_branches"]),
            "no-dce" => s.disable = off(&["eliminate_dead_code", "eliminate_dead_stores"]),
            "no-cse" => s.disable = off(&["number_values"]),
            "no-narrow" => s.disable = off(&["narrow_visibility"]),
            "no-specialize" => {
                s.specialize = false;
                s.disable = off(&["specialize_facts"]);
            }
            "no-dynamic" => s.dynamic = false,
            _ => {
                if let Some(w) = name.strip_prefix("width") {
                    let width: usize = w.parse().map_err(|_| unknown(name))?;
                    if !poxel_vm::WIDTHS.contains(&width) {
                        return Err(format!(
                            "strategy `{name}`: the packet width must be 8, 16, 32 or 64"
                        ));
                    }
                    s.width = Some(width);
                } else if let Some(kind) = name.strip_prefix("sampler:") {
                    let kind = kind
                        .parse()
                        .map_err(|e| format!("strategy `{name}`: {e}"))?;
                    s.sampler = Some(kind);
                } else if let Some(method) = name.strip_prefix("lights:") {
                    s.light_sampling = Some(
                        method
                            .parse()
                            .map_err(|e| format!("strategy `{name}`: {e}"))?,
                    );
                } else if let Some(how) = name.strip_prefix("specialize:") {
                    s.params = Some(Specialize::from_name(how).ok_or_else(|| {
                        format!("strategy `{name}`: expected specialize:none, :all or :hot")
                    })?);
                } else if let Some(budget) = name.strip_prefix("budget:") {
                    s.error_budget = Some(
                        crate::compile_cmd::parse_error_budget(budget)
                            .map_err(|e| format!("strategy `{name}`: {e}"))?,
                    );
                } else if let Some(list) = name.strip_prefix("no:") {
                    s.disable = pass_list(list);
                } else if let Some(list) = name.strip_prefix("passes:") {
                    s.passes = Some(pass_list(list));
                } else {
                    return Err(unknown(name));
                }
            }
        }
        let probe = s.options(Level::O2);
        probe
            .validate()
            .map_err(|e| format!("strategy `{name}`: {e}"))?;
        Ok(s)
    }

    /// The optimizer options of this strategy at `level` (the renderer adds the scene's facts
    /// when [`specialize`](Strategy::specialize) holds).
    pub fn options(&self, level: Level) -> Options {
        Options {
            passes: self.passes.clone(),
            disable: self.disable.clone(),
            error_budget: self
                .error_budget
                .unwrap_or(poxel_optimizer::DEFAULT_ERROR_BUDGET),
            ..Options::level(level)
        }
    }

    /// The error budget a run at `level` approximates within: at -O3 only.
    pub fn budget_at(&self, level: Level) -> Option<f32> {
        (level == Level::O3).then(|| self.options(level).error_budget)
    }

    /// How this strategy compiles a scene's materials at `level`.
    pub fn compile_options(&self, level: Level) -> CompileOptions {
        CompileOptions {
            optimizer: self.options(level),
            scene_facts: self.specialize,
            // `specialize_params` is an -O2 pass: below, every program is generic.
            specialize: match self.params {
                Some(s) if level >= Level::O2 => s,
                _ => Specialize::default_for(level),
            },
        }
    }

    /// Applies the runtime switches to a prepared renderer (every switch, so a renderer
    /// another strategy configured is reset).
    pub fn configure(&self, renderer: &mut Renderer) {
        renderer.packet_width = self.width.unwrap_or(poxel_vm::DEFAULT_WIDTH);
        renderer.dynamic = self.dynamic;
        renderer.sampler = self.sampler.unwrap_or(renderer.scene.settings.sampler);
        renderer.light_sampling = self
            .light_sampling
            .unwrap_or(renderer.scene.settings.light_sampling);
    }
}

/// The pass names of `a+b+c`.
fn pass_list(list: &str) -> Vec<String> {
    list.split('+')
        .filter(|p| !p.is_empty())
        .map(String::from)
        .collect()
}

fn unknown(name: &str) -> String {
    let known: Vec<&str> = STRATEGIES.iter().map(|(n, _)| *n).collect();
    format!(
        "unknown strategy `{name}`; the strategies are: {}",
        known.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategies_parse_into_switches() {
        assert_eq!(Strategy::parse("default").unwrap(), Strategy::default());
        assert_eq!(Strategy::parse("width16").unwrap().width, Some(16));
        assert!(!Strategy::parse("no-dynamic").unwrap().dynamic);
        assert_eq!(
            Strategy::parse("no-fold").unwrap().disable,
            ["fold_constants", "fold_branches"]
        );
        let p = Strategy::parse("passes:fold_constants+eliminate_dead_code").unwrap();
        assert_eq!(p.passes.unwrap(), ["fold_constants", "eliminate_dead_code"]);
        assert_eq!(
            Strategy::parse("no-narrow").unwrap().disable,
            ["narrow_visibility"]
        );
        let n = Strategy::parse("no:fuse_mad+hoist_invariants").unwrap();
        assert_eq!(n.disable, ["fuse_mad", "hoist_invariants"]);
        assert_eq!(n.passes, None);
        for kind in SamplerKind::ALL {
            let s = Strategy::parse(&format!("sampler:{kind}")).unwrap();
            assert_eq!(s.sampler, Some(kind));
            assert_eq!(s.options(Level::O2), Strategy::default().options(Level::O2));
        }
        let b = Strategy::parse("budget:1e-3").unwrap();
        assert_eq!(b.options(Level::O3).error_budget, 1e-3);
        assert_eq!(b.budget_at(Level::O3), Some(1e-3));
        assert_eq!(b.budget_at(Level::O2), None);
        assert_eq!(
            Strategy::default().budget_at(Level::O3),
            Some(poxel_optimizer::DEFAULT_ERROR_BUDGET)
        );
        assert_eq!(
            Strategy::parse("lights:area").unwrap().light_sampling,
            Some(LightSampling::Area)
        );
        assert_eq!(
            Strategy::parse("lights:solid-angle")
                .unwrap()
                .light_sampling,
            Some(LightSampling::SolidAngle)
        );
    }

    #[test]
    fn bad_strategies_are_errors() {
        assert!(Strategy::parse("width12")
            .unwrap_err()
            .contains("8, 16, 32 or 64"));
        assert!(Strategy::parse("fast")
            .unwrap_err()
            .contains("unknown strategy"));
        assert!(Strategy::parse("lights:cone")
            .unwrap_err()
            .contains("`area` or `solid-angle`"));
        assert!(Strategy::parse("passes:no_such_pass")
            .unwrap_err()
            .contains("unknown pass"));
        assert!(Strategy::parse("sampler:halton")
            .unwrap_err()
            .contains("unknown sampler `halton`"));
        for bad in ["budget:2", "budget:-1", "budget:nan", "budget:", "budget:x"] {
            let e = Strategy::parse(bad).unwrap_err();
            assert!(e.contains("error budget"), "{bad}: {e}");
        }
        assert!(Strategy::parse("no:no_such_pass")
            .unwrap_err()
            .contains("unknown pass"));
    }
}
