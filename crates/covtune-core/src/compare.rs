//! Runs side by side: every metric of each run, its difference from the first run, and whether
//! that difference is better or worse by the metric's own direction.

use std::fmt::Write as _;

use crate::metrics::{Better, METRICS, MetricKey, MetricValue, Metrics};

/// The word for a difference: `better`, `worse`, or nothing (no change, or no direction).
fn mark(verdict: Option<bool>) -> &'static str {
    match verdict {
        Some(true) => "better",
        Some(false) => "worse",
        None => "",
    }
}

/// One cell: the value, and from the second run on the difference from the first and its mark.
fn cell(value: MetricValue, first: MetricValue, better: Better) -> String {
    let text = value.text();
    let delta = value.as_f64() - first.as_f64();
    if delta.is_nan() {
        // A NaN on either side: no difference to state.
        return text;
    }
    let shown = match value {
        // Too small for four decimals: two significant digits, so it never reads as +0.0000.
        MetricValue::Real(_) if delta.abs() < 5e-5 => format!("{delta:+.1e}"),
        MetricValue::Real(_) => format!("{delta:+.4}"),
        MetricValue::Count(_) => format!("{:+}", delta as i64),
        MetricValue::Flag(_) | MetricValue::NotApplicable => String::new(),
    };
    if delta.abs() < 1e-9 {
        return text;
    }
    let m = mark(better.verdict(delta));
    match (shown.is_empty(), m.is_empty()) {
        (true, true) => text,
        (true, false) => format!("{text} ({m})"),
        (false, true) => format!("{text} ({shown})"),
        (false, false) => format!("{text} ({shown}, {m})"),
    }
}

/// The comparison table: a row per metric (key, unit, then one column per run named by
/// `names`), the runs after the first with their difference from it and `better`/`worse`.
pub fn table(names: &[String], runs: &[Metrics]) -> String {
    let Some(first) = runs.first() else {
        return String::new();
    };
    let mut rows: Vec<Vec<String>> = Vec::with_capacity(METRICS.len() + 1);
    let mut header = vec!["metric".to_owned(), "unit".to_owned()];
    header.extend(names.iter().cloned());
    rows.push(header);
    for info in METRICS {
        let base = info.of(first);
        let mut row = vec![info.key.to_owned(), info.unit.to_owned(), base.text()];
        for run in &runs[1..] {
            row.push(cell(info.of(run), base, info.better));
        }
        rows.push(row);
    }
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in &rows {
        let mut line = String::new();
        for (c, text) in row.iter().enumerate() {
            let _ = write!(line, "{text:<width$}  ", width = widths[c]);
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The metrics of the controller comparison ([`markdown`]): the path, turns, speed,
/// reversing and coverage, and the completion time.
pub const COMPARISON_KEYS: &[MetricKey] = &[
    MetricKey::lane_deviation_rms_m,
    MetricKey::path_deviation_max_m,
    MetricKey::turn_overshoot_max_rad,
    MetricKey::turn_rate_reversals_mean,
    MetricKey::speed_over_set_pct,
    MetricKey::reversing_events,
    MetricKey::floor_coverage_pct,
    MetricKey::completion_time_s,
];

/// One run of a Markdown comparison: its name, its controller, how it stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkdownRow {
    /// The run's name (its preset's).
    pub name: String,
    /// The controller (`controller.kind`).
    pub controller: String,
    /// The metrics.
    pub metrics: Metrics,
}

/// A Markdown table, one row per run: its name, controller, the metrics named by `keys` (each
/// column headed by its key, units in the keys' suffixes) and how the run ended (`completed`,
/// `diverged at T s`, `aborted at T s` (a path tracker's controller failed or made no progress),
/// or `stopped at max_time`).
pub fn markdown(rows: &[MarkdownRow], keys: &[MetricKey]) -> String {
    let infos: Vec<_> = keys.iter().map(|k| k.info()).collect();
    let mut out = String::from("| run | controller |");
    for info in &infos {
        let _ = write!(out, " {} |", info.key);
    }
    out.push_str(" end |\n|---|---|");
    for _ in &infos {
        out.push_str("---:|");
    }
    out.push_str("---|\n");
    for row in rows {
        let m = &row.metrics;
        let _ = write!(out, "| {} | {} |", row.name, row.controller);
        for info in &infos {
            let _ = write!(out, " {} |", info.of(m).text());
        }
        let end = if m.completed {
            "completed".to_owned()
        } else if m.diverged && m.diverged_reason.starts_with("aborted") {
            format!("aborted at {:.1} s", m.diverged_at_s)
        } else if m.diverged {
            format!("diverged at {:.1} s", m.diverged_at_s)
        } else {
            "stopped at max_time".to_owned()
        };
        let _ = writeln!(out, " {end} |");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_markdown_table_has_a_row_per_run_its_columns_and_how_each_ended() {
        let done = Metrics {
            lane_deviation_rms_m: 0.0125,
            reversing_events: 3,
            completed: true,
            ..Metrics::default()
        };
        let off = Metrics {
            diverged: true,
            diverged_at_s: 12.34,
            ..Metrics::default()
        };
        let stuck = Metrics {
            diverged: true,
            diverged_at_s: 20.0,
            diverged_reason: "aborted: no progress".into(),
            ..Metrics::default()
        };
        let rows = [
            MarkdownRow {
                name: "a".into(),
                controller: "tracking_pid".into(),
                metrics: done,
            },
            MarkdownRow {
                name: "b".into(),
                controller: "pure_pursuit".into(),
                metrics: off,
            },
            MarkdownRow {
                name: "c".into(),
                controller: "graceful".into(),
                metrics: Metrics::default(),
            },
            MarkdownRow {
                name: "d".into(),
                controller: "graceful".into(),
                metrics: stuck,
            },
        ];
        let t = markdown(
            &rows,
            &[MetricKey::lane_deviation_rms_m, MetricKey::reversing_events],
        );
        assert_eq!(
            t,
            "| run | controller | lane_deviation_rms_m | reversing_events | end |\n\
             |---|---|---:|---:|---|\n\
             | a | tracking_pid | 0.0125 | 3 | completed |\n\
             | b | pure_pursuit | 0.0000 | 0 | diverged at 12.3 s |\n\
             | c | graceful | 0.0000 | 0 | stopped at max_time |\n\
             | d | graceful | 0.0000 | 0 | aborted at 20.0 s |\n"
        );
    }

    #[test]
    fn differences_are_from_the_first_run_and_marked_by_the_metrics_direction() {
        let a = Metrics {
            path_deviation_rms_m: 0.05,
            floor_coverage_pct: 90.0,
            reversing_events: 4,
            turns: 10,
            diverged: false,
            ..Metrics::default()
        };
        let b = Metrics {
            // Lower is better: 0.03 is 0.02 better.
            path_deviation_rms_m: 0.03,
            // Higher is better: 85 is 5 worse.
            floor_coverage_pct: 85.0,
            // Lower is better: 6 is 2 worse.
            reversing_events: 6,
            // No direction: the difference, no mark.
            turns: 12,
            diverged: true,
            ..a.clone()
        };
        let t = table(&["a".into(), "b".into()], &[a.clone(), b]);
        let row = |key: &str| {
            t.lines()
                .find(|l| l.split_whitespace().next() == Some(key))
                .unwrap_or_else(|| panic!("no row {key} in\n{t}"))
                .to_owned()
        };
        assert!(
            t.lines()
                .next()
                .is_some_and(|h| h.ends_with("a  b") || h.contains(" a "))
        );
        assert!(
            row("path_deviation_rms_m").ends_with("0.0300 (-0.0200, better)"),
            "{t}"
        );
        assert!(
            row("floor_coverage_pct").ends_with("85.0000 (-5.0000, worse)"),
            "{t}"
        );
        assert!(row("reversing_events").ends_with("6 (+2, worse)"), "{t}");
        assert!(row("turns").ends_with("12 (+2)"), "{t}");
        assert!(row("diverged").ends_with("true (worse)"), "{t}");
        // A metric that did not change shows the value alone.
        let tiny = Metrics {
            path_deviation_rms_m: 0.05 + 2e-6,
            ..a.clone()
        };
        let t2 = table(&["a".into(), "c".into()], &[a.clone(), tiny]);
        assert!(t2.contains("0.0500 (+2.0e-6, worse)"), "{t2}");
        let same = row("jerk_rms_mps3");
        assert!(
            same.split_whitespace().skip(2).eq(["0.0000", "0.0000"]),
            "{t}"
        );
        // One run: its values, no differences.
        let one = table(&["a".into()], &[a]);
        assert!(!one.contains("better") && !one.contains("worse"));
    }
}
