//! Expectations on a run's metrics: the regression gate of `covtune check`.
//!
//! An expectation file is TOML, one key per metric (the keys of [`METRICS`]):
//!
//! ```toml
//! tracking_cross_p95_m = "<= 0.05"                          # a bound: <=, <, >=, >, ==
//! reversing_events = "== 0"
//! floor_coverage_pct = ">= 97"
//! completed = true                                        # a flag, or a count, must equal
//! path_deviation_rms_m = { baseline = 0.0871, tolerance = 0.05 }  # v <= b + 5 % of |b|
//! floor_coverage_pct = { baseline = 97.2, tolerance = 0.01 }       # v >= b - 1 % of |b|
//! lane_deviation_p95_m = { baseline = 0.0428, tolerance = 0.05, two_sided = true }  # |v - b| <= 5 %
//! ```
//!
//! A baseline is direction-aware: a run only fails it by getting worse than the baseline by
//! more than the tolerance, in the metric's own direction ([`Better`]: a deviation worse
//! upwards, a coverage downwards). A run that got better by more than the tolerance passes
//! and is reported as improved, with a hint to take it as the new baseline (`--update`); so a
//! robot that beats its simulation passes the gate. `two_sided = true` asks for the old
//! snapshot test instead (any change beyond the tolerance fails), and a metric without a
//! direction (a length, a count) is always compared two-sided.
//!
//! The file beside `presets/NAME.toml` is `presets/NAME.expect.toml` ([`beside`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::metrics::{Better, METRICS, MetricInfo, MetricKey, MetricValue, Metrics, UnknownMetric};

/// Relative tolerance of the baselines `--update` writes for metrics that had none.
pub const DEFAULT_TOLERANCE: f64 = 0.02;

/// How a bound compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// `<=`
    Le,
    /// `<`
    Lt,
    /// `>=`
    Ge,
    /// `>`
    Gt,
    /// `==`
    Eq,
}

impl Op {
    fn text(self) -> &'static str {
        match self {
            Op::Le => "<=",
            Op::Lt => "<",
            Op::Ge => ">=",
            Op::Gt => ">",
            Op::Eq => "==",
        }
    }
}

/// What one metric must satisfy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Expectation {
    /// `value OP limit` (flags as 0 and 1).
    Bound {
        /// The comparison.
        op: Op,
        /// The limit, in the metric's unit.
        limit: f64,
    },
    /// Not worse than `baseline` by more than `tolerance * |baseline|`, in the direction
    /// `better` (`Better::Neither`: two-sided, `|value - baseline| <= tolerance * |baseline|`).
    Baseline {
        /// The reference value, in the metric's unit.
        baseline: f64,
        /// Allowed relative difference (0.05 = 5 %).
        tolerance: f64,
        /// Which way is better: the metric's own direction, or `Better::Neither` for a
        /// two-sided snapshot (`two_sided = true`, or a metric without a direction).
        better: Better,
    },
}

impl Expectation {
    /// The expectation as the table prints it.
    pub fn text(&self) -> String {
        match *self {
            Expectation::Bound { op, limit } => format!("{} {limit}", op.text()),
            Expectation::Baseline {
                baseline,
                tolerance,
                better,
            } => {
                let sign = match better {
                    Better::Lower => "+",
                    Better::Higher => "-",
                    Better::Neither => "±",
                };
                format!("{} {sign} {} %", short(baseline), 100.0 * tolerance)
            }
        }
    }

    /// Whether `value` is better than a one-sided baseline by more than its tolerance (an
    /// improvement to take with `--update`); never for a bound or a two-sided baseline.
    pub fn improved(&self, value: f64) -> bool {
        match *self {
            Expectation::Baseline {
                baseline,
                tolerance,
                better,
            } => {
                let allowed = tolerance * baseline.abs();
                match better {
                    Better::Lower => value < baseline - allowed,
                    Better::Higher => value > baseline + allowed,
                    Better::Neither => false,
                }
            }
            Expectation::Bound { .. } => false,
        }
    }

    /// The margin of `value`: how far it is inside the expectation (negative: outside), in the
    /// metric's unit. `==` has margin 0 when met, minus the difference when not.
    pub fn margin(&self, value: f64) -> f64 {
        match *self {
            Expectation::Bound { op, limit } => match op {
                Op::Le | Op::Lt => limit - value,
                Op::Ge | Op::Gt => value - limit,
                Op::Eq => -(value - limit).abs(),
            },
            Expectation::Baseline {
                baseline,
                tolerance,
                better,
            } => {
                let allowed = tolerance * baseline.abs();
                match better {
                    Better::Lower => allowed - (value - baseline),
                    Better::Higher => allowed - (baseline - value),
                    Better::Neither => allowed - (value - baseline).abs(),
                }
            }
        }
    }

    /// Whether `value` meets the expectation (never when it is NaN).
    pub fn holds(&self, value: f64) -> bool {
        let m = self.margin(value);
        match *self {
            Expectation::Bound {
                op: Op::Lt | Op::Gt,
                ..
            } => m > 0.0,
            _ => m >= 0.0,
        }
    }
}

/// Why an expectation file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The file cannot be read.
    #[error("cannot read expectation file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not TOML.
    #[error("expectation file {path} is not valid TOML: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message, with the line and column.
        message: String,
    },
    /// A key is not a metric.
    #[error("expectation file {path}: {unknown}")]
    UnknownMetric {
        /// The file.
        path: PathBuf,
        /// The key, and the metrics there are.
        unknown: UnknownMetric,
    },
    /// A value is not an expectation.
    #[error("expectation file {path}, key `{key}`: {message}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// The expectations of a file, in [`METRICS`] order.
#[derive(Clone, Debug, Default)]
pub struct Expectations {
    /// One entry per metric named in the file.
    pub entries: Vec<(&'static MetricInfo, Expectation)>,
}

impl PartialEq for Expectations {
    fn eq(&self, other: &Self) -> bool {
        self.entries.len() == other.entries.len()
            && self
                .entries
                .iter()
                .zip(&other.entries)
                .all(|((a, x), (b, y))| a.key == b.key && x == y)
    }
}

/// The expectation file beside preset `preset`: `NAME.expect.toml` for `NAME.toml`.
pub fn beside(preset: &Path) -> PathBuf {
    let stem = preset.file_stem().unwrap_or_default().to_string_lossy();
    preset.with_file_name(format!("{stem}.expect.toml"))
}

/// Whether `path` names an expectation file (not a preset).
pub fn is_expectation_file(path: &Path) -> bool {
    path.file_name()
        .is_some_and(|n| n.to_string_lossy().ends_with(".expect.toml"))
}

const EXPECTED: &str = "expected a bound such as \"<= 0.05\", \">= 97\" or \"== 0\", true or false \
     for a flag, a whole number for a count, or { baseline = VALUE, tolerance = FRACTION } (with two_sided = true to fail a change \
     for the better too)";

impl Expectations {
    /// Reads and parses the file at `path`.
    pub fn load(path: &Path) -> Result<Self, CheckError> {
        let text = std::fs::read_to_string(path).map_err(|source| CheckError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses expectation TOML; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, CheckError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| CheckError::Toml {
                path: path.to_owned(),
                message: e.to_string().trim_end().to_owned(),
            })?;
        let bad = |key: &str, message: String| CheckError::BadValue {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        for key in table.keys() {
            if let Err(unknown) = key.parse::<MetricKey>() {
                return Err(CheckError::UnknownMetric {
                    path: path.to_owned(),
                    unknown,
                });
            }
        }
        let mut entries = Vec::new();
        for info in METRICS {
            let Some(value) = table.get(info.key) else {
                continue;
            };
            let is_flag = info.is_flag();
            let expectation = match value {
                toml::Value::String(s) => parse_bound(s, is_flag).map_err(|m| bad(info.key, m))?,
                toml::Value::Boolean(b) if is_flag => Expectation::Bound {
                    op: Op::Eq,
                    limit: f64::from(u8::from(*b)),
                },
                toml::Value::Integer(n) if !is_flag => Expectation::Bound {
                    op: Op::Eq,
                    limit: *n as f64,
                },
                toml::Value::Table(t) => {
                    parse_baseline(t, info.better).map_err(|m| bad(info.key, m))?
                }
                other => {
                    return Err(bad(
                        info.key,
                        format!("got {} `{other}`; {EXPECTED}", other.type_str()),
                    ));
                }
            };
            entries.push((info, expectation));
        }
        Ok(Self { entries })
    }

    /// The file's text: one line per expectation, in [`METRICS`] order, under a header.
    pub fn to_toml(&self, title: &str) -> String {
        let mut out = format!(
            "# covtune check: expectations for {title}.\n# A bound (\"<= 0.05\"), a flag or count that \
             must equal, or a baseline with a relative\n# tolerance; `covtune check --update` sets \
             the baselines to the current values.\n"
        );
        for (info, e) in &self.entries {
            let unit = if info.unit.is_empty() {
                String::new()
            } else {
                format!("  # [{}]", info.unit)
            };
            let is_flag = info.is_flag();
            let value = match *e {
                Expectation::Bound { op: Op::Eq, limit } if is_flag => (limit != 0.0).to_string(),
                Expectation::Bound { op, limit } => format!("\"{} {limit}\"", op.text()),
                Expectation::Baseline {
                    baseline,
                    tolerance,
                    better,
                } => format!(
                    "{{ baseline = {}, tolerance = {tolerance}{} }}",
                    toml_float(baseline),
                    if better == Better::Neither && info.better != Better::Neither {
                        ", two_sided = true"
                    } else {
                        ""
                    }
                ),
            };
            let _ = writeln!(out, "{} = {value}{unit}", info.key);
        }
        out
    }

    /// These expectations with every baseline set to its value in `metrics` (a metric that
    /// does not apply to the run keeps its old baseline); from no file, a baseline (tolerance
    /// [`DEFAULT_TOLERANCE`]) for every metric with a direction that applies.
    pub fn updated(previous: Option<&Self>, metrics: &Metrics) -> Self {
        let applies = |info: &MetricInfo| info.of(metrics) != MetricValue::NotApplicable;
        let entries = match previous {
            Some(p) => p
                .entries
                .iter()
                .map(|&(info, e)| match e {
                    Expectation::Baseline {
                        tolerance, better, ..
                    } if applies(info) => (
                        info,
                        Expectation::Baseline {
                            baseline: info.of(metrics).as_f64(),
                            tolerance,
                            better,
                        },
                    ),
                    kept => (info, kept),
                })
                .collect(),
            None => METRICS
                .iter()
                .filter(|m| m.better != Better::Neither && applies(m))
                .map(|info| {
                    let e = match info.of(metrics) {
                        MetricValue::Flag(b) => Expectation::Bound {
                            op: Op::Eq,
                            limit: f64::from(u8::from(b)),
                        },
                        v => Expectation::Baseline {
                            baseline: v.as_f64(),
                            tolerance: DEFAULT_TOLERANCE,
                            better: info.better,
                        },
                    };
                    (info, e)
                })
                .collect(),
        };
        Self { entries }
    }

    /// Every expectation against `metrics`.
    pub fn evaluate(&self, metrics: &Metrics) -> Vec<Outcome> {
        self.entries
            .iter()
            .map(|&(info, expectation)| {
                let value = info.of(metrics);
                Outcome {
                    info,
                    value,
                    expectation,
                    margin: expectation.margin(value.as_f64()),
                    pass: expectation.holds(value.as_f64()),
                    improved: expectation.improved(value.as_f64()),
                }
            })
            .collect()
    }
}

/// A number to 6 decimals without trailing zeros, for tables.
fn short(v: f64) -> String {
    let text = format!("{v:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_owned()
    } else {
        text.to_owned()
    }
}

/// A float as TOML reads it back exactly (`{}` of f64 with a `.0` for whole numbers).
fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

fn parse_bound(text: &str, is_flag: bool) -> Result<Expectation, String> {
    let t = text.trim();
    let (op, rest) = [
        ("<=", Op::Le),
        (">=", Op::Ge),
        ("==", Op::Eq),
        ("<", Op::Lt),
        (">", Op::Gt),
    ]
    .into_iter()
    .find_map(|(p, op)| t.strip_prefix(p).map(|rest| (op, rest.trim())))
    .ok_or_else(|| format!("got \"{text}\"; {EXPECTED}"))?;
    let limit = match rest {
        "true" if is_flag => 1.0,
        "false" if is_flag => 0.0,
        _ => rest
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                format!("got \"{text}\": `{rest}` is not a finite number; {EXPECTED}")
            })?,
    };
    Ok(Expectation::Bound { op, limit })
}

/// A baseline table of a metric whose direction is `better`.
fn parse_baseline(table: &toml::Table, better: Better) -> Result<Expectation, String> {
    let number = |key: &str| match table.get(key) {
        Some(toml::Value::Float(v)) => Ok(*v),
        Some(toml::Value::Integer(n)) => Ok(*n as f64),
        Some(other) => Err(format!(
            "`{key}` must be a number, got `{other}`; {EXPECTED}"
        )),
        None => Err(format!("a baseline table needs `{key}`; {EXPECTED}")),
    };
    if let Some(extra) = table
        .keys()
        .find(|k| !["baseline", "tolerance", "two_sided"].contains(&k.as_str()))
    {
        return Err(format!("unknown field `{extra}`; {EXPECTED}"));
    }
    let baseline = number("baseline")?;
    let tolerance = number("tolerance")?;
    if !baseline.is_finite() {
        return Err(format!("the baseline must be finite, got {baseline}"));
    }
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(format!(
            "the tolerance is a relative fraction >= 0 (0.05 = 5 %), got {tolerance}"
        ));
    }
    let two_sided = match table.get("two_sided") {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(other) => {
            return Err(format!(
                "`two_sided` must be true or false, got `{other}`; {EXPECTED}"
            ));
        }
    };
    Ok(Expectation::Baseline {
        baseline,
        tolerance,
        better: if two_sided { Better::Neither } else { better },
    })
}

/// One expectation checked.
#[derive(Clone, Copy, Debug)]
pub struct Outcome {
    /// The metric.
    pub info: &'static MetricInfo,
    /// Its value in the run.
    pub value: MetricValue,
    /// What it had to meet.
    pub expectation: Expectation,
    /// How far inside the expectation it is, in the metric's unit (negative: outside).
    pub margin: f64,
    /// Whether it met it.
    pub pass: bool,
    /// Whether it is better than its (one-sided) baseline by more than the tolerance.
    pub improved: bool,
}

/// The outcomes as a plain-text table: metric, value, unit, expectation, margin, result.
pub fn table(outcomes: &[Outcome]) -> String {
    let mut out = format!(
        "{:<31} {:>14}  {:<7} {:<20} {:>12}  result\n",
        "metric", "value", "unit", "expected", "margin"
    );
    for o in outcomes {
        let _ = writeln!(
            out,
            "{:<31} {:>14}  {:<7} {:<20} {:>12.4}  {}",
            o.info.key,
            o.value.text(),
            o.info.unit,
            o.expectation.text(),
            o.margin,
            match (o.pass, o.improved) {
                (false, _) => "FAIL",
                (true, true) => "pass (improved)",
                (true, false) => "pass",
            }
        );
    }
    let failed = outcomes.iter().filter(|o| !o.pass).count();
    let _ = writeln!(
        out,
        "{} of {} expectations met{}",
        outcomes.len() - failed,
        outcomes.len(),
        if failed > 0 {
            format!(", {failed} failed")
        } else {
            String::new()
        }
    );
    let improved = outcomes.iter().filter(|o| o.improved).count();
    if improved > 0 {
        let _ = writeln!(
            out,
            "{improved} better than the baseline by more than its tolerance: `covtune check --update` \
             takes the current values as the new baselines"
        );
    }
    out
}

/// The outcomes as a JUnit XML report: one test suite `suite`, one test case per metric.
pub fn junit(suite: &str, outcomes: &[Outcome], time_s: f64) -> String {
    let failures = outcomes.iter().filter(|o| !o.pass).count();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<testsuites name=\"covtune check\" tests=\"{}\" failures=\"{failures}\" time=\"{time_s:.3}\">",
        outcomes.len()
    );
    let _ = writeln!(
        out,
        "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\" errors=\"0\" time=\"{time_s:.3}\">",
        xml_escape(suite),
        outcomes.len()
    );
    for o in outcomes {
        let name = xml_escape(o.info.key);
        let class = xml_escape(&format!("covtune.check.{suite}"));
        if o.pass {
            let _ = writeln!(out, "    <testcase classname=\"{class}\" name=\"{name}\"/>");
        } else {
            let unit = if o.info.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", o.info.unit)
            };
            let message = xml_escape(&format!(
                "{} = {}{unit}, expected {} (margin {:.4})",
                o.info.key,
                o.value.text(),
                o.expectation.text(),
                o.margin
            ));
            let _ = writeln!(
                out,
                "    <testcase classname=\"{class}\" name=\"{name}\">\n      <failure message=\"{message}\" type=\"expectation\">{message}</failure>\n    </testcase>"
            );
        }
    }
    out.push_str("  </testsuite>\n</testsuites>\n");
    out
}

fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Expectations, CheckError> {
        Expectations::parse(text, Path::new("x.expect.toml"))
    }

    fn metrics() -> Metrics {
        Metrics {
            tracking_cross_p95_m: 0.04,
            reversing_events: 2,
            floor_coverage_pct: 98.0,
            completed: true,
            path_deviation_rms_m: 0.1,
            plan_coverage_pct: Some(97.0),
            ..Metrics::default()
        }
    }

    #[test]
    fn bounds_flags_counts_and_baselines_are_checked_with_their_margins() {
        let e = parse(
            r#"
            tracking_cross_p95_m = "<= 0.05"
            reversing_events = "== 0"
            floor_coverage_pct = ">= 97"
            completed = true
            path_deviation_rms_m = { baseline = 0.09, tolerance = 0.2 }
            "#,
        )
        .unwrap();
        let out = e.evaluate(&metrics());
        let get = |key: &str| out.iter().find(|o| o.info.key == key).unwrap();
        // 0.05 - 0.04 = 0.01 inside the bound.
        assert!(get("tracking_cross_p95_m").pass);
        assert!((get("tracking_cross_p95_m").margin - 0.01).abs() < 1e-12);
        // Two events where none are allowed: 2 outside.
        assert!(!get("reversing_events").pass);
        assert_eq!(get("reversing_events").margin, -2.0);
        assert!(get("floor_coverage_pct").pass);
        assert_eq!(get("floor_coverage_pct").margin, 1.0);
        assert!(get("completed").pass);
        // |0.1 - 0.09| = 0.01 <= 0.2 * 0.09 = 0.018: 0.008 inside.
        assert!(get("path_deviation_rms_m").pass);
        assert!((get("path_deviation_rms_m").margin - 0.008).abs() < 1e-12);
        // In METRICS order, not the file's.
        let keys: Vec<_> = out.iter().map(|o| o.info.key).collect();
        let order: Vec<_> = keys
            .iter()
            .map(|k| METRICS.iter().position(|m| m.key == *k).unwrap())
            .collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn a_baseline_fails_only_a_change_for_the_worse_unless_two_sided() {
        // The issue's case: lane_deviation_p95_m 0.0398 against a baseline of 0.0428 with 5 %
        // (0.00214): 0.0030 better, beyond the tolerance. It passes, improved, margin
        // 0.00214 + 0.0030 = 0.00514; 0.0452 is 0.0024 worse: fails, margin -0.00026.
        let e = parse("lane_deviation_p95_m = { baseline = 0.0428, tolerance = 0.05 }").unwrap();
        let at = |v: f64| {
            let m = Metrics {
                lane_deviation_p95_m: v,
                ..metrics()
            };
            e.evaluate(&m)[0]
        };
        let better = at(0.0398);
        assert!(better.pass && better.improved, "{better:?}");
        assert!((better.margin - 0.00514).abs() < 1e-12, "{}", better.margin);
        let worse = at(0.0452);
        assert!(!worse.pass && !worse.improved);
        assert!((worse.margin + 0.00026).abs() < 1e-12, "{}", worse.margin);
        let near = at(0.0440);
        assert!(near.pass && !near.improved);
        let table = table(&[better]);
        assert!(
            table.contains("0.0428 + 5 %") && table.contains("pass (improved)"),
            "{table}"
        );
        assert!(table.contains("covtune check --update"), "{table}");
        // A coverage (higher is better) fails downwards only: 98 against 99 with 1 % (0.99)
        // is 0.01 short; 100 passes improved.
        let e = parse("floor_coverage_pct = { baseline = 99.0, tolerance = 0.01 }").unwrap();
        let o = e.evaluate(&metrics())[0];
        assert!(!o.pass && (o.margin + 0.01).abs() < 1e-9, "{o:?}");
        let o = e.evaluate(&Metrics {
            floor_coverage_pct: 100.0,
            ..metrics()
        })[0];
        assert!(
            o.pass && o.improved && o.expectation.text() == "99 - 1 %",
            "{o:?}"
        );
        // Asked for, the snapshot fails the better run too, and round-trips.
        let two = parse(
            "lane_deviation_p95_m = { baseline = 0.0428, tolerance = 0.05, two_sided = true }",
        )
        .unwrap();
        let o = two.evaluate(&Metrics {
            lane_deviation_p95_m: 0.0398,
            ..metrics()
        })[0];
        assert!(
            !o.pass && !o.improved && (o.margin + 0.00086).abs() < 1e-12,
            "{o:?}"
        );
        assert!(two.to_toml("t").contains("two_sided = true"));
        assert_eq!(parse(&two.to_toml("t")).unwrap(), two);
        let e = parse("lane_deviation_p95_m = { baseline = 0.1, tolerance = 0.1, two_sided = 1 }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`two_sided` must be true or false"), "{e}");
    }

    #[test]
    fn strict_bounds_fail_on_equality_and_nan_never_passes() {
        for (op, limit, value, pass) in [
            (Op::Lt, 1.0, 1.0, false),
            (Op::Le, 1.0, 1.0, true),
            (Op::Gt, 1.0, 1.0, false),
            (Op::Ge, 1.0, 1.0, true),
            (Op::Eq, 1.0, 1.0, true),
            (Op::Le, 1.0, f64::NAN, false),
            (Op::Ge, 1.0, f64::NAN, false),
        ] {
            let e = Expectation::Bound { op, limit };
            assert_eq!(e.holds(value), pass, "{op:?} {limit} {value}");
        }
        let b = Expectation::Baseline {
            baseline: 0.0,
            tolerance: 0.5,
            better: Better::Neither,
        };
        assert!(b.holds(0.0) && !b.holds(1e-9));
    }

    #[test]
    fn bad_files_are_refused_naming_the_file_key_and_what_was_expected() {
        let err = |text: &str| parse(text).unwrap_err().to_string();
        let e = err("tracking_cross_p95 = \"<= 1\"");
        assert!(
            e.contains("x.expect.toml")
                && e.contains("\"tracking_cross_p95\" is not a metric (the metrics: ")
                && e.contains("tracking_cross_p95_m"),
            "{e}"
        );
        let e = err("tracking_cross_p95_m = \"about 1\"");
        assert!(
            e.contains("`tracking_cross_p95_m`") && e.contains("expected a bound"),
            "{e}"
        );
        let e = err("tracking_cross_p95_m = \"<= lots\"");
        assert!(e.contains("`lots` is not a finite number"), "{e}");
        let e = err("tracking_cross_p95_m = 0.05");
        assert!(e.contains("got float `0.05`"), "{e}");
        let e = err("completed = 1");
        assert!(e.contains("`completed`"), "{e}");
        let e = err("path_deviation_rms_m = { baseline = 0.1 }");
        assert!(e.contains("needs `tolerance`"), "{e}");
        let e = err("path_deviation_rms_m = { baseline = 0.1, tolerance = -1 }");
        assert!(e.contains("tolerance is a relative fraction"), "{e}");
        let e = err("path_deviation_rms_m = { baseline = 0.1, tolerance = 0.1, x = 1 }");
        assert!(e.contains("unknown field `x`"), "{e}");
        let e = err("a = = 1");
        assert!(e.contains("not valid TOML") && e.contains("line 1"), "{e}");
    }

    #[test]
    fn update_rewrites_baselines_keeps_bounds_and_round_trips() {
        let old = parse(
            "reversing_events = \"<= 3\"\npath_deviation_rms_m = { baseline = 0.5, tolerance = 0.1 }",
        )
        .unwrap();
        let new = Expectations::updated(Some(&old), &metrics());
        let find =
            |e: &Expectations, key: &str| e.entries.iter().find(|(i, _)| i.key == key).unwrap().1;
        assert_eq!(
            find(&new, "reversing_events"),
            find(&old, "reversing_events")
        );
        assert_eq!(
            new.entries
                .iter()
                .find(|(i, _)| i.key == "path_deviation_rms_m")
                .unwrap()
                .1,
            Expectation::Baseline {
                baseline: 0.1,
                tolerance: 0.1,
                better: Better::Lower,
            }
        );
        let text = new.to_toml("test");
        assert_eq!(parse(&text).unwrap(), new);
        // From no file: every metric with a direction, the flags as equalities; all pass.
        let fresh = Expectations::updated(None, &metrics());
        let directed = METRICS
            .iter()
            .filter(|m| m.better != Better::Neither)
            .count();
        assert_eq!(fresh.entries.len(), directed);
        assert_eq!(parse(&fresh.to_toml("t")).unwrap(), fresh);
        assert!(fresh.evaluate(&metrics()).iter().all(|o| o.pass));
        // A metric that does not apply to the run gets no baseline from it, and keeps the one
        // it had.
        let without_plan = Metrics {
            plan_coverage_pct: None,
            ..metrics()
        };
        let fresh = Expectations::updated(None, &without_plan);
        assert_eq!(fresh.entries.len(), directed - 1);
        assert!(
            !fresh
                .entries
                .iter()
                .any(|(i, _)| i.key == "plan_coverage_pct")
        );
        let old = parse("plan_coverage_pct = { baseline = 90.0, tolerance = 0.1 }").unwrap();
        assert_eq!(Expectations::updated(Some(&old), &without_plan), old);
    }

    #[test]
    fn the_file_beside_a_preset_is_its_stem_dot_expect() {
        assert_eq!(
            beside(Path::new("presets/seed-0.25.toml")),
            Path::new("presets/seed-0.25.expect.toml")
        );
        assert!(is_expectation_file(Path::new(
            "presets/seed-0.25.expect.toml"
        )));
        assert!(!is_expectation_file(Path::new("presets/seed-0.25.toml")));
    }

    #[test]
    fn junit_has_a_case_per_metric_and_a_failure_for_each_miss() {
        let e = parse("reversing_events = \"== 0\"\nfloor_coverage_pct = \">= 97\"").unwrap();
        let xml = junit("seed<1>", &e.evaluate(&metrics()), 0.5);
        assert!(xml.contains("tests=\"2\" failures=\"1\""), "{xml}");
        assert_eq!(xml.matches("<testcase ").count(), 2);
        assert_eq!(xml.matches("<failure ").count(), 1);
        assert!(xml.contains("name=\"seed&lt;1&gt;\""), "{xml}");
        assert!(
            xml.contains("reversing_events = 2, expected == 0 (margin -2.0000)"),
            "{xml}"
        );
    }
}
