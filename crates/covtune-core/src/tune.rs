//! `covtune tune`: a derivative-free search (argmin's Nelder-Mead, or a CMA-ES, [`Method`])
//! over chosen preset keys, within their schema ranges, on a weighted cost over several
//! scenarios.
//!
//! The cost of a setting is the mean over the scenarios of
//! `sum_k weight_k * m_k / scale_k + diverged * [run diverged] + floor_coverage_lost * lost`,
//! where `m_k` is a metric of the scenario's run, `scale_k` that metric in the scenario's run
//! with the untuned settings (1 in the metric's unit where that is 0, so a term is relative to
//! where the search started), and `lost` the floor coverage, in percentage points, below the
//! untuned run's. A diverged run adds the divergence penalty in place of its metric terms.
//!
//! The search runs in coordinates that map each key's schema range onto [0, 1] (in the
//! logarithm for the keys the schema marks as logarithmic), clamped, so every evaluated setting
//! is in range. The first simplex is the start and one step (0.1 of the range, scaled by a
//! factor drawn from `seed`) along each key towards the middle of its range: the same seed, the
//! same search.
//!
//! The CMA-ES ([`cmaes`]) starts its distribution at the start with a step size of
//! [`CMAES_SIGMA0`] in those coordinates; a sampled point outside [0, 1] is run at its clamped
//! point (as Nelder-Mead's are) and ranked with a penalty on its squared distance outside, so
//! that the distribution does not drift away over the flat cost beyond a bound. Its population
//! of a generation runs at once, every scenario of every point in parallel, the costs taken in
//! the population's order: the same seed, the same search, on any number of threads.
//!
//! The scenarios of one evaluation run in parallel too; their costs are summed in scenario
//! order, so a cost is the same, bit for bit, on one thread or many.

pub mod cmaes;

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::metrics::{MetricInfo, MetricKey, Metrics};
use crate::preset::{Kind, Param, Preset, Value, find};
use crate::setup::Setup;

/// Why a tune could not be set up or run.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// A `--params` entry that is not a tunable key.
    #[error("--params {key:?}: {reason}")]
    Param {
        /// The entry.
        key: String,
        /// Why.
        reason: String,
    },
    /// A cost file that is not valid.
    #[error("{file}: {reason}")]
    Cost {
        /// The file.
        file: String,
        /// What is wrong, with the key or line.
        reason: String,
    },
    /// A scenario that cannot be set up.
    #[error("scenario {name}: {reason}")]
    Scenario {
        /// The scenario's name.
        name: String,
        /// Why.
        reason: String,
    },
    /// The optimiser failed.
    #[error("the optimiser stopped: {0}")]
    Optimiser(String),
}

/// The search `covtune tune --method` runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// argmin's Nelder-Mead from a seeded first simplex: one setting at a time (its scenarios
    /// in parallel).
    #[default]
    NelderMead,
    /// A (mu/mu_w, lambda)-CMA-ES ([`cmaes`]): a population of settings at a time, all run in
    /// parallel.
    Cmaes,
}

/// The CMA-ES's first step size, in the [0, 1] coordinates of the keys' ranges: a fifth of a
/// range would put most of the first population inside it from a start in its middle, an
/// eighth keeps a start near a bound mostly inside too.
pub const CMAES_SIGMA0: f64 = 0.125;

/// The CMA-ES's penalty per squared coordinate outside [0, 1], added to a point's cost for
/// ranking only: large against any cost's differences (a cost is a few units per scenario).
const CMAES_OUTSIDE_PENALTY: f64 = 1e4;

/// The CMA-ES stops when its spread (`sigma * sqrt(max C_ii)`) is below this, in the [0, 1]
/// coordinates: a millionth of a key's range.
const CMAES_SPREAD_TOLERANCE: f64 = 1e-6;

/// The weighted cost (see the module's documentation).
#[derive(Clone, Debug)]
pub struct CostSpec {
    /// Metrics and their weights.
    pub weights: Vec<(&'static MetricInfo, f64)>,
    /// Added for each scenario whose run diverged, in place of its terms.
    pub diverged: f64,
    /// Per percentage point of floor coverage below the untuned run's.
    pub floor_coverage_lost: f64,
}

impl Default for CostSpec {
    /// The seed study's cost: lane deviation, speed over the set speed on lanes, reversing,
    /// the turns' settle time and the completion time, equally weighted; divergence 100, each
    /// point of lost coverage 1.
    fn default() -> Self {
        let weights = [
            MetricKey::lane_deviation_rms_m,
            MetricKey::lane_speed_over_set_pct,
            MetricKey::reversing_events,
            MetricKey::turn_settle_excess_mean_s,
            MetricKey::completion_time_s,
        ]
        .iter()
        .map(|k| (k.info(), 1.0))
        .collect();
        Self {
            weights,
            diverged: 100.0,
            floor_coverage_lost: 1.0,
        }
    }
}

impl CostSpec {
    /// Reads a cost file: `[weights]` (metric key = weight) and optionally `[penalties]`
    /// (`diverged`, `floor_coverage_lost`).
    pub fn parse(text: &str, file: &str) -> Result<CostSpec, TuneError> {
        let bad = |reason: String| TuneError::Cost {
            file: file.to_owned(),
            reason,
        };
        let doc: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| bad(format!("not TOML: {}", e.message())))?;
        let mut spec = CostSpec {
            weights: Vec::new(),
            diverged: 100.0,
            floor_coverage_lost: 1.0,
        };
        let number = |section: &str, key: &str, v: &toml::Value| -> Result<f64, TuneError> {
            let x = match v {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(n) => *n as f64,
                _ => f64::NAN,
            };
            if x.is_finite() && x >= 0.0 {
                Ok(x)
            } else {
                Err(bad(format!(
                    "{section}.{key} = {v}: expected a number >= 0"
                )))
            }
        };
        for (section, value) in &doc {
            let Some(table) = value.as_table() else {
                return Err(bad(format!("{section}: expected a table [{section}]")));
            };
            match section.as_str() {
                "weights" => {
                    for (key, v) in table {
                        let metric = key
                            .parse::<MetricKey>()
                            .map_err(|e| bad(format!("weights.{key}: {e}")))?;
                        spec.weights.push((metric.info(), number(section, key, v)?));
                    }
                }
                "penalties" => {
                    for (key, v) in table {
                        let x = number(section, key, v)?;
                        match key.as_str() {
                            "diverged" => spec.diverged = x,
                            "floor_coverage_lost" => spec.floor_coverage_lost = x,
                            _ => {
                                return Err(bad(format!(
                                    "penalties.{key}: expected diverged or floor_coverage_lost"
                                )));
                            }
                        }
                    }
                }
                other => {
                    return Err(bad(format!(
                        "[{other}]: expected the sections [weights] and [penalties]"
                    )));
                }
            }
        }
        if spec.weights.is_empty() {
            return Err(bad("[weights] names no metric".to_owned()));
        }
        Ok(spec)
    }

    /// The cost of one scenario's run `m` against its untuned run `base`.
    pub fn scenario_cost(&self, m: &Metrics, base: &Metrics) -> f64 {
        let lost = (base.floor_coverage_pct - m.floor_coverage_pct).max(0.0);
        let coverage = self.floor_coverage_lost * if lost.is_finite() { lost } else { 100.0 };
        if m.diverged {
            return self.diverged + coverage;
        }
        let terms: f64 = self
            .weights
            .iter()
            .map(|(info, w)| {
                let v = info.of(m).as_f64();
                let scale = info.of(base).as_f64().abs();
                let scale = if scale > 1e-9 && scale.is_finite() {
                    scale
                } else {
                    1.0
                };
                // A NaN metric counts as the divergence would.
                if v.is_finite() {
                    w * v / scale
                } else {
                    self.diverged
                }
            })
            .sum();
        terms + coverage
    }
}

/// One key the search moves.
#[derive(Clone, Copy, Debug)]
pub struct TunedKey {
    /// The key.
    pub param: &'static Param,
    lo: f64,
    hi: f64,
    log: bool,
}

impl TunedKey {
    /// A float key of the schema, `SECTION.KEY`.
    pub fn parse(name: &str) -> Result<TunedKey, TuneError> {
        let bad = |reason: &str| TuneError::Param {
            key: name.to_owned(),
            reason: reason.to_owned(),
        };
        let (section, key) = name
            .trim()
            .split_once('.')
            .ok_or_else(|| bad("not SECTION.KEY"))?;
        let param = find(section, key).ok_or_else(|| bad("no such key (see `covtune keys`)"))?;
        let Kind::Float { min, max, log } = param.kind else {
            return Err(bad(&format!(
                "{} is {}: only number keys can be tuned",
                param.name(),
                param.kind.describe()
            )));
        };
        // A logarithmic range from 0 starts at a ten-thousandth of its top.
        let lo = if log && min <= 0.0 { max * 1e-4 } else { min };
        Ok(TunedKey {
            param,
            lo,
            hi: max,
            log,
        })
    }

    /// This key searched over `lo..=hi` only (a narrower range than the schema's, such as the
    /// documented range of real bases), on the same scale; an error naming the key if the
    /// range is empty, not finite, outside the schema's, or reaches 0 on a logarithmic key.
    pub fn within(self, lo: f64, hi: f64) -> Result<TunedKey, TuneError> {
        let bad = |reason: String| TuneError::Param {
            key: self.param.name(),
            reason,
        };
        let Kind::Float { min, max, .. } = self.param.kind else {
            return Err(bad("not a number key".to_owned()));
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad(format!(
                "range {lo}..{hi}: expected lo < hi, both finite"
            )));
        }
        if lo < min || hi > max {
            return Err(bad(format!(
                "range {lo}..{hi} is outside the key's range {min}..{max}"
            )));
        }
        if self.log && lo <= 0.0 {
            return Err(bad(format!(
                "range {lo}..{hi}: a logarithmic key's range must start above 0"
            )));
        }
        Ok(TunedKey { lo, hi, ..self })
    }

    /// The value at coordinate `u` (clamped to [0, 1]).
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    /// The coordinate of `value`.
    pub fn coordinate(&self, value: f64) -> f64 {
        let u = if self.log {
            (value.max(self.lo).ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (value - self.lo) / (self.hi - self.lo)
        };
        u.clamp(0.0, 1.0)
    }
}

/// A scenario: a preset whose tuned keys the search sets.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Its name (the preset's).
    pub name: String,
    /// Its settings.
    pub preset: Preset,
}

/// One evaluation, as the progress callback sees it.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Evaluations so far.
    pub evals: usize,
    /// The budget.
    pub budget: usize,
    /// This evaluation's cost.
    pub cost: f64,
    /// The best cost so far.
    pub best_cost: f64,
    /// The best values so far, one per key.
    pub best: Vec<f64>,
}

/// What a tune found.
#[derive(Clone, Debug)]
pub struct Tuned {
    /// The keys, their start values and the values found.
    pub keys: Vec<(&'static Param, f64, f64)>,
    /// The cost of the start and of the values found.
    pub cost_before: f64,
    /// See `cost_before`.
    pub cost_after: f64,
    /// Evaluations used.
    pub evals: usize,
    /// Each scenario's metrics with the start values and with the values found.
    pub before: Vec<Metrics>,
    /// See `before`.
    pub after: Vec<Metrics>,
    /// The base preset with the values found.
    pub preset: Preset,
}

/// The search's cost function: runs every scenario with the setting, in parallel.
struct Problem<'a> {
    keys: &'a [TunedKey],
    scenarios: &'a [Scenario],
    spec: &'a CostSpec,
    baseline: &'a [Metrics],
    budget: usize,
    evals: &'a AtomicUsize,
    best: &'a Mutex<(f64, Vec<f64>)>,
    progress: &'a (dyn Fn(&Progress) + Sync),
}

/// The scenarios' presets with `values` set.
fn presets_with(
    scenarios: &[Scenario],
    keys: &[TunedKey],
    values: &[f64],
) -> Result<Vec<Preset>, String> {
    scenarios
        .iter()
        .map(|s| {
            let mut preset = s.preset.clone();
            for (k, &v) in keys.iter().zip(values) {
                preset
                    .set(k.param, Value::Float(v))
                    .map_err(|e| e.to_string())?;
            }
            Ok(preset)
        })
        .collect()
}

/// Every scenario's metrics with `values` (`Err` if a scenario cannot be set up with them).
fn evaluate(
    scenarios: &[Scenario],
    keys: &[TunedKey],
    values: &[f64],
) -> Result<Vec<Metrics>, String> {
    let presets = presets_with(scenarios, keys, values)?;
    presets
        .into_par_iter()
        .map(|preset| {
            let setup = Setup::build(preset, None).map_err(|e| e.to_string())?;
            let trace = setup.run(&mut |_| {});
            Ok(setup.metrics(&trace))
        })
        .collect()
}

/// Every scenario's metrics for each of `candidates` (values, one per key): every scenario of
/// every candidate in parallel, the results in the candidates' order.
fn evaluate_many(
    scenarios: &[Scenario],
    keys: &[TunedKey],
    candidates: &[Vec<f64>],
) -> Vec<Result<Vec<Metrics>, String>> {
    let presets: Vec<Result<Vec<Preset>, String>> = candidates
        .iter()
        .map(|values| presets_with(scenarios, keys, values))
        .collect();
    let jobs: Vec<(usize, &Preset)> = presets
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.as_ref().ok().map(|p| (i, p)))
        .flat_map(|(i, p)| p.iter().map(move |preset| (i, preset)))
        .collect();
    let runs: Vec<(usize, Result<Metrics, String>)> = jobs
        .into_par_iter()
        .map(|(i, preset)| {
            let run = Setup::build(preset.clone(), None)
                .map(|setup| {
                    let trace = setup.run(&mut |_| {});
                    setup.metrics(&trace)
                })
                .map_err(|e| e.to_string());
            (i, run)
        })
        .collect();
    let mut out: Vec<Result<Vec<Metrics>, String>> = presets
        .into_iter()
        .map(|p| p.map(|p| Vec::with_capacity(p.len())))
        .collect();
    for (i, run) in runs {
        // `runs` is in job order: each candidate's scenarios in order.
        if let Ok(metrics) = &mut out[i] {
            match run {
                Ok(m) => metrics.push(m),
                Err(e) => out[i] = Err(e),
            }
        }
    }
    out
}

/// The cost of one evaluation: the mean over its scenarios, or, for a setting the presets
/// refuse (a rule between keys) or a cost that is not finite, ten divergences.
fn evaluation_cost(
    spec: &CostSpec,
    runs: &Result<Vec<Metrics>, String>,
    baseline: &[Metrics],
) -> f64 {
    let cost = match runs {
        Ok(runs) => mean_cost(spec, runs, baseline),
        Err(_) => spec.diverged * 10.0,
    };
    if cost.is_finite() {
        cost
    } else {
        spec.diverged * 10.0
    }
}

/// The mean cost of `runs` against `baseline`.
fn mean_cost(spec: &CostSpec, runs: &[Metrics], baseline: &[Metrics]) -> f64 {
    let total: f64 = runs
        .iter()
        .zip(baseline)
        .map(|(m, b)| spec.scenario_cost(m, b))
        .sum();
    total / runs.len().max(1) as f64
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Self::Param) -> Result<f64, ArgminError> {
        let n = self.evals.fetch_add(1, Ordering::SeqCst);
        if n >= self.budget {
            return Err(ArgminError::msg("evaluation budget used up"));
        }
        let values: Vec<f64> = self.keys.iter().zip(u).map(|(k, &x)| k.value(x)).collect();
        let runs = evaluate(self.scenarios, self.keys, &values);
        let cost = evaluation_cost(self.spec, &runs, self.baseline);
        let mut best = self
            .best
            .lock()
            .map_err(|_| ArgminError::msg("a cost evaluation panicked"))?;
        if cost < best.0 {
            *best = (cost, values.clone());
        }
        (self.progress)(&Progress {
            evals: n + 1,
            budget: self.budget,
            cost,
            best_cost: best.0,
            best: best.1.clone(),
        });
        Ok(cost)
    }
}

/// Tunes `keys` of `base` over `scenarios` (each a preset that the keys' values are set on;
/// `base` itself when empty) within `budget` evaluations, the first simplex drawn from `seed`:
/// [`tune_with`] Nelder-Mead.
pub fn tune(
    base: &Preset,
    keys: &[TunedKey],
    scenarios: &[Scenario],
    spec: &CostSpec,
    budget: usize,
    seed: u64,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Tuned, TuneError> {
    tune_with(
        Method::NelderMead,
        base,
        keys,
        scenarios,
        spec,
        budget,
        seed,
        progress,
    )
}

/// [`tune`] with the search `method`; `seed` draws Nelder-Mead's first simplex or the
/// CMA-ES's samples.
#[allow(clippy::too_many_arguments)]
pub fn tune_with(
    method: Method,
    base: &Preset,
    keys: &[TunedKey],
    scenarios: &[Scenario],
    spec: &CostSpec,
    budget: usize,
    seed: u64,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Tuned, TuneError> {
    if keys.is_empty() {
        return Err(TuneError::Param {
            key: String::new(),
            reason: "no key to tune".to_owned(),
        });
    }
    let own = [Scenario {
        name: base.name(),
        preset: base.clone(),
    }];
    let scenarios = if scenarios.is_empty() {
        &own[..]
    } else {
        scenarios
    };
    // A key that acts in none of the scenarios would leave every run as it is.
    for key in keys {
        let inert: Vec<String> = scenarios
            .iter()
            .filter_map(|s| key.param.acts_in(&s.preset.settings).err())
            .collect();
        if inert.len() == scenarios.len() {
            return Err(TuneError::Param {
                key: key.param.name(),
                reason: format!(
                    "{}; tuning it cannot change a run (set what it needs with --set, or tune a \
                     key that acts)",
                    inert[0]
                ),
            });
        }
    }
    let start: Vec<f64> = keys
        .iter()
        .map(|k| match base.value(k.param) {
            Value::Float(v) => v,
            Value::Int(v) => v as f64,
            _ => k.lo,
        })
        .collect();
    let baseline = evaluate(scenarios, keys, &start).map_err(|reason| TuneError::Scenario {
        name: scenarios
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        reason,
    })?;
    let cost_before = mean_cost(spec, &baseline, &baseline);
    let u0: Vec<f64> = keys
        .iter()
        .zip(&start)
        .map(|(k, &v)| k.coordinate(v))
        .collect();
    let start_best = (cost_before, start.clone());
    let (evals, (cost_after, values)) = match method {
        Method::NelderMead => {
            let best = Mutex::new(start_best);
            let evals = nelder_mead(
                keys, scenarios, spec, &baseline, &u0, budget, seed, &best, progress,
            )?;
            let best = best
                .into_inner()
                .map_err(|_| TuneError::Optimiser("a cost evaluation panicked".to_owned()))?;
            (evals, best)
        }
        Method::Cmaes => cmaes_search(
            keys, scenarios, spec, &baseline, &u0, budget, seed, start_best, progress,
        ),
    };
    let after = evaluate(scenarios, keys, &values).map_err(|reason| TuneError::Scenario {
        name: "the tuned setting".to_owned(),
        reason,
    })?;
    let mut preset = base.clone();
    for (k, &v) in keys.iter().zip(&values) {
        preset
            .set(k.param, Value::Float(v))
            .map_err(|e| TuneError::Optimiser(e.to_string()))?;
    }
    Ok(Tuned {
        keys: keys
            .iter()
            .zip(start.iter().zip(&values))
            .map(|(k, (&a, &b))| (k.param, a, b))
            .collect(),
        cost_before,
        cost_after,
        evals,
        before: baseline,
        after,
        preset,
    })
}

/// Nelder-Mead from `u0` within `budget` evaluations, the best in `best`; the evaluations
/// used.
#[allow(clippy::too_many_arguments)]
fn nelder_mead(
    keys: &[TunedKey],
    scenarios: &[Scenario],
    spec: &CostSpec,
    baseline: &[Metrics],
    u0: &[f64],
    budget: usize,
    seed: u64,
    best: &Mutex<(f64, Vec<f64>)>,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<usize, TuneError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut simplex = vec![u0.to_vec()];
    for i in 0..keys.len() {
        let step = 0.1 * (0.75 + 0.5 * rng.random::<f64>());
        let mut vertex = u0.to_vec();
        vertex[i] += if u0[i] < 0.5 { step } else { -step };
        simplex.push(vertex);
    }
    let budget = budget.max(keys.len() + 2);
    let evals = AtomicUsize::new(0);
    let problem = Problem {
        keys,
        scenarios,
        spec,
        baseline,
        budget,
        evals: &evals,
        best,
        progress,
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-6)
        .map_err(|e| TuneError::Optimiser(e.to_string()))?;
    let outcome = Executor::new(problem, solver)
        .configure(|state| state.max_iters(budget as u64))
        .run();
    if let Err(e) = &outcome {
        // Running out of evaluations ends the search normally; anything else is an error.
        if evals.load(Ordering::SeqCst) < budget {
            return Err(TuneError::Optimiser(e.to_string()));
        }
    }
    Ok(evals.load(Ordering::SeqCst).min(budget))
}

/// The CMA-ES from `u0` within `budget` evaluations (the last generation cut to what is left
/// of it); the evaluations used and the best cost and values, `best` (the start's) if no
/// point was better.
#[allow(clippy::too_many_arguments)]
fn cmaes_search(
    keys: &[TunedKey],
    scenarios: &[Scenario],
    spec: &CostSpec,
    baseline: &[Metrics],
    u0: &[f64],
    budget: usize,
    seed: u64,
    best: (f64, Vec<f64>),
    progress: &(dyn Fn(&Progress) + Sync),
) -> (usize, (f64, Vec<f64>)) {
    let mut es = cmaes::Cmaes::new(u0, CMAES_SIGMA0, seed);
    let mut evals = 0;
    let mut found = best;
    while evals < budget && es.spread() > CMAES_SPREAD_TOLERANCE {
        let points = es.ask();
        let count = points.len().min(budget - evals);
        let values: Vec<Vec<f64>> = points[..count]
            .iter()
            .map(|u| keys.iter().zip(u).map(|(k, &x)| k.value(x)).collect())
            .collect();
        let runs = evaluate_many(scenarios, keys, &values);
        let mut ranked = Vec::with_capacity(count);
        for ((u, values), runs) in points.iter().zip(values).zip(&runs) {
            let cost = evaluation_cost(spec, runs, baseline);
            evals += 1;
            if cost < found.0 {
                found = (cost, values);
            }
            progress(&Progress {
                evals,
                budget,
                cost,
                best_cost: found.0,
                best: found.1.clone(),
            });
            let outside: f64 = u.iter().map(|&x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
            ranked.push(cost + CMAES_OUTSIDE_PENALTY * outside);
        }
        if count < points.len() {
            break;
        }
        es.tell(&points, &ranked);
    }
    (evals, found)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metric(key: &str) -> &'static MetricInfo {
        key.parse::<MetricKey>().unwrap().info()
    }

    #[test]
    fn a_scenarios_cost_is_its_weighted_metrics_relative_to_the_untuned_run() {
        let spec = CostSpec {
            weights: vec![
                (metric("lane_deviation_rms_m"), 2.0),
                (metric("reversing_events"), 1.0),
            ],
            diverged: 100.0,
            floor_coverage_lost: 0.5,
        };
        let base = Metrics {
            lane_deviation_rms_m: 0.04,
            reversing_events: 0,
            floor_coverage_pct: 98.0,
            ..Metrics::default()
        };
        let run = Metrics {
            lane_deviation_rms_m: 0.02,
            reversing_events: 3,
            floor_coverage_pct: 96.0,
            ..Metrics::default()
        };
        // 2 * 0.02 / 0.04 + 1 * 3 / 1 (the untuned run had none) + 0.5 * (98 - 96) = 5.
        assert!((spec.scenario_cost(&run, &base) - 5.0).abs() < 1e-12);
        // The untuned run against itself: each term its weight (1 where the metric is 0 there).
        assert!((spec.scenario_cost(&base, &base) - 2.0).abs() < 1e-12);
        // Coverage above the untuned run's is no credit.
        let better = Metrics {
            floor_coverage_pct: 99.0,
            ..run.clone()
        };
        assert!((spec.scenario_cost(&better, &base) - 4.0).abs() < 1e-12);
        let diverged = Metrics {
            diverged: true,
            ..run
        };
        assert!((spec.scenario_cost(&diverged, &base) - 101.0).abs() < 1e-12);
    }

    #[test]
    fn cost_files_name_the_key_or_section_that_is_wrong() {
        let ok = CostSpec::parse(
            "[weights]\nlane_deviation_rms_m = 1\ncompletion_time_s = 0.5\n[penalties]\ndiverged = 50\n",
            "c.toml",
        )
        .unwrap();
        assert_eq!(ok.weights.len(), 2);
        // The default cost names five metrics, all of them keys of the table.
        assert_eq!(CostSpec::default().weights.len(), 5);
        assert_eq!(ok.diverged, 50.0);
        for (text, needle) in [
            (
                "[weights]\nend_s = 1\n",
                "weights.end_s: \"end_s\" is not a metric (the metrics: path_deviation_rms_m, ",
            ),
            (
                "[weights]\nreversing_events = -1\n",
                "weights.reversing_events = -1: expected a number >= 0",
            ),
            ("[weights]\nreversing_events = \"a\"\n", "expected a number"),
            (
                "[weights]\nreversing_events = 1\n[penalties]\nfoo = 1\n",
                "penalties.foo",
            ),
            ("[other]\nx = 1\n", "[other]"),
            ("[weights]\n", "names no metric"),
            ("weights = 3\n", "expected a table"),
            ("[weights\n", "not TOML"),
        ] {
            let e = CostSpec::parse(text, "c.toml").unwrap_err().to_string();
            assert!(
                e.starts_with("c.toml: ") && e.contains(needle),
                "{text:?}: {e}"
            );
        }
    }

    #[test]
    fn a_key_that_acts_in_no_scenario_is_refused_before_any_run() {
        let base = Preset::default();
        let keys = [TunedKey::parse("controller.Kp_lat").unwrap()];
        let err = tune(&base, &keys, &[], &CostSpec::default(), 5, 0, &|_| {})
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("--params \"controller.Kp_lat\": controller.Kp_lat has no effect")
                && err.contains("tuning it cannot change a run"),
            "{err}"
        );
    }

    /// A short tune of the default preset's longitudinal and angular gains, on a pool of
    /// `threads` threads.
    fn short_tune(threads: usize) -> Tuned {
        let base = Preset::default();
        let keys = [
            TunedKey::parse("controller.Kp_long").unwrap(),
            TunedKey::parse("controller.Kp_ang").unwrap(),
        ];
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| tune(&base, &keys, &[], &CostSpec::default(), 10, 3, &|_| {}))
            .unwrap()
    }

    #[test]
    fn nelder_mead_finds_the_same_bits_as_before_cmaes_at_one_and_two_threads() {
        // Recorded with the code before `--method cmaes` and the thread settings existed: the
        // default method's search is unchanged, bit for bit, and independent of the pool.
        for threads in [1, 2] {
            let tuned = short_tune(threads);
            let found: Vec<u64> = tuned.keys.iter().map(|k| k.2.to_bits()).collect();
            // Cost 4.215862709899534 at Kp_long 0.6519891175321602, Kp_ang 1.0952986248962415.
            assert_eq!(tuned.cost_after.to_bits(), 4616432657859725082, "{threads}");
            assert_eq!(
                found,
                [4604047815438811326, 4607611605651589042],
                "{threads}"
            );
            assert_eq!(tuned.evals, 10, "{threads}");
        }
    }

    /// A short CMA-ES tune of the same keys on `threads` threads: what it found and every
    /// evaluation's cost, as bits, in the order reported.
    fn short_cmaes(threads: usize, seed: u64) -> (Tuned, Vec<u64>) {
        let base = Preset::default();
        let keys = [
            TunedKey::parse("controller.Kp_long").unwrap(),
            TunedKey::parse("controller.Kp_ang").unwrap(),
        ];
        let costs = Mutex::new(Vec::new());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let tuned = pool
            .install(|| {
                tune_with(
                    Method::Cmaes,
                    &base,
                    &keys,
                    &[],
                    &CostSpec::default(),
                    15,
                    seed,
                    &|p| costs.lock().unwrap().push(p.cost.to_bits()),
                )
            })
            .unwrap();
        (tuned, costs.into_inner().unwrap())
    }

    #[test]
    fn cmaes_finds_the_same_bits_at_one_and_two_threads_and_lowers_the_cost() {
        let (one, one_costs) = short_cmaes(1, 3);
        let (two, two_costs) = short_cmaes(2, 3);
        // Two generations of six, and three points of the third: the budget, not more.
        assert_eq!((one.evals, one_costs.len()), (15, 15));
        assert_eq!(one_costs, two_costs);
        assert_eq!(one.cost_after.to_bits(), two.cost_after.to_bits());
        let values = |t: &Tuned| t.keys.iter().map(|k| k.2.to_bits()).collect::<Vec<_>>();
        assert_eq!(values(&one), values(&two));
        assert!(
            one.cost_after < one.cost_before,
            "{} -> {}",
            one.cost_before,
            one.cost_after
        );
        // The best cost reported is one of the evaluations', at the values reported.
        assert!(one_costs.contains(&one.cost_after.to_bits()));
        let (another, another_costs) = short_cmaes(1, 4);
        assert_ne!(one_costs, another_costs);
        assert_eq!(another.evals, 15);
    }

    #[test]
    fn coordinates_cover_the_schema_range_linearly_or_in_the_logarithm() {
        let kp = TunedKey::parse("controller.Kp_long").unwrap();
        let (lo, hi) = (kp.value(0.0), kp.value(1.0));
        assert!(lo > 0.0 && hi > lo);
        for v in [lo, 0.5, 1.0, 2.0, hi] {
            assert!(
                (kp.value(kp.coordinate(v)) - v).abs() < 1e-9 * v.max(1.0),
                "{v}"
            );
        }
        // Outside [0, 1] the coordinate is clamped: the value stays in range.
        assert_eq!(kp.value(-3.0), lo);
        assert_eq!(kp.value(7.0), hi);
        for (key, needle) in [
            ("controller.track_base_link", "only number keys"),
            ("controller.nope", "no such key"),
            ("Kp_long", "SECTION.KEY"),
        ] {
            let e = TunedKey::parse(key).unwrap_err().to_string();
            assert!(e.contains(needle), "{key}: {e}");
        }
    }

    #[test]
    fn a_key_within_a_narrower_range_maps_its_ends_to_0_and_1_and_refuses_a_wider_one() {
        let key = TunedKey::parse("robot.max_wheel_speed")
            .unwrap()
            .within(0.85, 1.5)
            .unwrap();
        assert_eq!(key.value(0.0), 0.85);
        assert_eq!(key.value(1.0), 1.5);
        assert_eq!(key.value(2.0), 1.5, "clamped");
        assert!((key.coordinate(1.175) - 0.5).abs() < 1e-12);
        assert!((key.value(0.5) - 1.175).abs() < 1e-12);
        let full = TunedKey::parse("robot.max_wheel_speed").unwrap();
        assert!(full.within(0.0, 1.0).is_err(), "below the schema's 0.01");
        assert!(full.within(1.0, 1.0).is_err(), "empty");
        assert!(full.within(f64::NAN, 1.0).is_err());
        // A logarithmic key keeps its scale: the middle of 0.1..10 is 1.
        let gain = TunedKey::parse("controller.Kp_long").unwrap();
        assert!(gain.log);
        let g = gain.within(0.1, 4.9).unwrap();
        assert!((g.value(0.5) - (0.1f64 * 4.9).sqrt()).abs() < 1e-12);
        assert!(gain.within(0.0, 1.0).is_err());
    }
}
