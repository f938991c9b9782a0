//! `covtune fit-plant`: the realistic plant's lags, command latency and limits estimated from
//! a real robot's log of commanded and measured velocities.
//!
//! The log is resampled onto a uniform grid (the median sample interval), each column held
//! from its last sample (commands are held between messages; an empty cell, as PlotJuggler
//! writes where a topic had no message, holds the last value too). For each candidate latency
//! `L` (0 to 1 s in tenths of the interval) each channel is fitted by least squares to the
//! discrete first-order lag the plant integrates:
//!
//! `y[k+1] - y[k] = b (u(t_k - L) - y[k])`, `b = 1 - exp(-dt / tau)`,
//!
//! with `u(t - L)` the held command, linearly mixed between its samples for the fraction of an
//! interval in `L`. The latency is the one with the least residual, summed over both channels
//! in units of their own variance. Steps at an acceleration limit (the measured change far
//! smaller than the lag asks for, at the largest rate of change in the log) are left out of a
//! second fit; they give the acceleration limit, if there are enough of them. The speed limit
//! is the largest measured speed if the base held it while commanded more, else the largest
//! speed seen is a lower bound only. The fit quality is each channel's R² and the RMS error
//! of the fitted model run on the logged commands from the first measured value.
//!
//! What a velocity log cannot tell: the pose feedback's latency and rate, and odometry noise.

use std::path::{Path, PathBuf};

/// Why a log could not be read or fitted. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The file could not be read.
    #[error("{}: cannot read the log: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A column the fit needs is not in the header.
    #[error("{}: no column {name:?} for {what} (the header has: {header}); name it with {option}", path.display())]
    Column {
        /// The file.
        path: PathBuf,
        /// What the column holds.
        what: &'static str,
        /// The name looked for (or the names tried).
        name: String,
        /// The header's columns.
        header: String,
        /// The option that names the column.
        option: &'static str,
    },
    /// A cell that is not a number, or a time that goes back.
    #[error("{}:{line}: column {column:?}: {text:?}: {expected}", path.display())]
    Cell {
        /// The file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// The column's name.
        column: String,
        /// The cell.
        text: String,
        /// What was expected.
        expected: String,
    },
    /// Too little in the log to fit.
    #[error("{}: {reason}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
}

/// The names of the log's columns (`None`: the usual names are tried, see [`Columns::tried`]).
#[derive(Clone, Debug, Default)]
pub struct Columns {
    /// Time \[s\] (`%time`, rostopic's, in nanoseconds).
    pub t: Option<String>,
    /// Commanded forward speed \[m/s\].
    pub v_cmd: Option<String>,
    /// Commanded yaw rate \[rad/s\].
    pub w_cmd: Option<String>,
    /// Measured forward speed \[m/s\].
    pub v: Option<String>,
    /// Measured yaw rate \[rad/s\].
    pub w: Option<String>,
}

impl Columns {
    /// The names tried for each column when none is given: covtune's own `--csv` names first.
    pub fn tried(what: &str) -> &'static [&'static str] {
        match what {
            "t" => &["t", "t_s", "time", "__time", "%time"],
            "v_cmd" => &["v_cmd"],
            "w_cmd" => &["w_cmd"],
            "v" => &["v"],
            _ => &["w"],
        }
    }
}

/// A log on a uniform grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    /// The grid's interval \[s\].
    pub dt: f64,
    /// Commanded forward speed at each grid time \[m/s\].
    pub v_cmd: Vec<f64>,
    /// Commanded yaw rate \[rad/s\].
    pub w_cmd: Vec<f64>,
    /// Measured forward speed \[m/s\].
    pub v: Vec<f64>,
    /// Measured yaw rate \[rad/s\].
    pub w: Vec<f64>,
}

impl Log {
    /// Reads a CSV log (a header line, then one row per sample; `#` lines and blank lines
    /// skipped) and resamples it onto the median interval.
    pub fn load(path: &Path, columns: &Columns) -> Result<Log, FitError> {
        let text = std::fs::read_to_string(path).map_err(|source| FitError::Io {
            path: path.to_owned(),
            source,
        })?;
        Log::parse(&text, path, columns)
    }

    /// [`Log::load`] on the text of `path`.
    pub fn parse(text: &str, path: &Path, columns: &Columns) -> Result<Log, FitError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((_, header)) = lines.next() else {
            return Err(FitError::Data {
                path: path.to_owned(),
                reason: "empty: expected a header line and samples".to_owned(),
            });
        };
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let find = |what: &'static str, given: &Option<String>, option: &'static str| {
            let found = match given {
                Some(name) => names.iter().position(|n| n == name),
                None => Columns::tried(what)
                    .iter()
                    .find_map(|c| names.iter().position(|n| n == c)),
            };
            found.ok_or_else(|| FitError::Column {
                path: path.to_owned(),
                what: match what {
                    "t" => "the time",
                    "v_cmd" => "the commanded forward speed",
                    "w_cmd" => "the commanded yaw rate",
                    "v" => "the measured forward speed",
                    _ => "the measured yaw rate",
                },
                name: given
                    .clone()
                    .unwrap_or_else(|| Columns::tried(what).join(" or ")),
                header: names.join(", "),
                option,
            })
        };
        let index = [
            find("t", &columns.t, "--t")?,
            find("v_cmd", &columns.v_cmd, "--v-cmd")?,
            find("w_cmd", &columns.w_cmd, "--w-cmd")?,
            find("v", &columns.v, "--v")?,
            find("w", &columns.w, "--w")?,
        ];
        let nanoseconds = names[index[0]] == "%time";
        // Each row's values, the last one held where a cell is empty.
        let mut held: [Option<f64>; 5] = [None; 5];
        let mut rows: Vec<[f64; 5]> = Vec::new();
        for (n, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            for (slot, &i) in held.iter_mut().zip(&index) {
                let cell = cells.get(i).copied().unwrap_or("");
                if cell.is_empty() {
                    continue;
                }
                let x: f64 = cell
                    .parse()
                    .ok()
                    .filter(|x: &f64| x.is_finite())
                    .ok_or_else(|| FitError::Cell {
                        path: path.to_owned(),
                        line: n + 1,
                        column: names[i].to_owned(),
                        text: cell.to_owned(),
                        expected: "a finite number".to_owned(),
                    })?;
                *slot = Some(x);
            }
            // The time is the row's own: a row without one is skipped.
            let time = cells.get(index[0]).copied().unwrap_or("");
            if time.is_empty() {
                continue;
            }
            if let [Some(t), Some(a), Some(b), Some(c), Some(d)] = held {
                let t = if nanoseconds { t * 1e-9 } else { t };
                if let Some(last) = rows.last()
                    && t < last[0]
                {
                    return Err(FitError::Cell {
                        path: path.to_owned(),
                        line: n + 1,
                        column: names[index[0]].to_owned(),
                        text: time.to_owned(),
                        expected: format!("a time at or after the previous row's {}", last[0]),
                    });
                }
                rows.push([t, a, b, c, d]);
            }
        }
        let mut steps: Vec<f64> = rows
            .windows(2)
            .map(|p| p[1][0] - p[0][0])
            .filter(|d| *d > 0.0)
            .collect();
        if rows.len() < 20 || steps.is_empty() {
            return Err(FitError::Data {
                path: path.to_owned(),
                reason: format!(
                    "{} complete rows: expected at least 20 samples with increasing times",
                    rows.len()
                ),
            });
        }
        steps.sort_by(f64::total_cmp);
        let dt = steps[steps.len() / 2];
        let (t0, t1) = (rows[0][0], rows[rows.len() - 1][0]);
        let n = ((t1 - t0) / dt + 1e-6).floor() as usize + 1;
        let mut log = Log {
            dt,
            v_cmd: Vec::with_capacity(n),
            w_cmd: Vec::with_capacity(n),
            v: Vec::with_capacity(n),
            w: Vec::with_capacity(n),
        };
        let mut j = 0;
        for k in 0..n {
            // The last row at or before the grid time (a hair of rounding allowed).
            let t = t0 + k as f64 * dt + 1e-9 * dt;
            while j + 1 < rows.len() && rows[j + 1][0] <= t {
                j += 1;
            }
            let r = rows[j];
            log.v_cmd.push(r[1]);
            log.w_cmd.push(r[2]);
            log.v.push(r[3]);
            log.w.push(r[4]);
        }
        Ok(log)
    }
}

/// One channel's fit: the lag, the limits and the quality.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelFit {
    /// The lag's time constant \[s\]; 0 where the base follows within one interval.
    pub tau: f64,
    /// The least-squares `b` of the discrete lag (`1 - exp(-dt / tau)`).
    pub b: f64,
    /// The acceleration limit, if the log reached it often enough to tell \[unit/s\].
    pub max_acc: Option<f64>,
    /// The largest rate of change in the log \[unit/s\].
    pub largest_acc: f64,
    /// The speed limit, if the base held it while commanded more \[unit\].
    pub max_vel: Option<f64>,
    /// The largest measured magnitude in the log \[unit\].
    pub largest_vel: f64,
    /// R² of the one-step fit.
    pub r2: f64,
    /// RMS error of the fitted model run on the logged commands \[unit\].
    pub replay_rms: f64,
    /// Steps left out of the second fit as acceleration-limited.
    pub limited_steps: usize,
}

/// The fitted plant.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantFit {
    /// The command latency \[s\].
    pub latency: f64,
    /// The forward channel \[m/s\].
    pub v: ChannelFit,
    /// The yaw-rate channel \[rad/s\].
    pub w: ChannelFit,
    /// The grid's interval \[s\].
    pub dt: f64,
    /// The number of grid samples.
    pub samples: usize,
}

/// The steps at an acceleration limit a channel needs before its limit is reported.
const MIN_LIMITED_STEPS: usize = 5;
/// The longest latency tried \[s\].
const MAX_LATENCY_S: f64 = 1.0;

/// The command `u` delayed by `shift` intervals (held before the log's start), at sample `k`.
fn delayed(u: &[f64], k: usize, shift: f64) -> f64 {
    let whole = shift.floor();
    let frac = shift - whole;
    let at = |i: isize| u[i.clamp(0, u.len() as isize - 1) as usize];
    let i = k as isize - whole as isize;
    (1.0 - frac) * at(i) + frac * at(i - 1)
}

/// Least squares of `dy = b (u_delayed - y)` over the steps not in `skip`: `b` and the
/// residual sum of squares (`sum z^2 - b sum xz`, one pass).
fn lag_fit(u: &[f64], y: &[f64], shift: f64, skip: &[bool]) -> (f64, f64) {
    let (mut sxx, mut sxz, mut szz) = (0.0, 0.0, 0.0);
    for k in 0..y.len() - 1 {
        if skip[k] {
            continue;
        }
        let x = delayed(u, k, shift) - y[k];
        let z = y[k + 1] - y[k];
        sxx += x * x;
        sxz += x * z;
        szz += z * z;
    }
    let b = if sxx > 0.0 { sxz / sxx } else { 0.0 };
    (b, (szz - b * sxz).max(0.0))
}

/// The variance of the steps `y[k+1] - y[k]` (1 where the channel never moves).
fn step_variance(y: &[f64]) -> f64 {
    let n = (y.len() - 1) as f64;
    let mean = (y[y.len() - 1] - y[0]) / n;
    let var = y
        .windows(2)
        .map(|p| (p[1] - p[0] - mean).powi(2))
        .sum::<f64>()
        / n;
    if var > 0.0 { var } else { 1.0 }
}

/// The steps of a channel at its acceleration limit, at latency `shift` [intervals]: the
/// change at the log's largest rate and short of what the lag asks for. The lag is fitted on
/// the other steps and the steps found again with it, until they no longer change.
fn limited_steps(u: &[f64], y: &[f64], shift: f64) -> Vec<bool> {
    let n = y.len();
    let largest = y
        .windows(2)
        .map(|p| (p[1] - p[0]).abs())
        .fold(0.0, f64::max);
    let mut skip = vec![false; n];
    for _ in 0..20 {
        let (b, _) = lag_fit(u, y, shift, &skip);
        let next: Vec<bool> = (0..n)
            .map(|k| {
                if k + 1 >= n {
                    return false;
                }
                let asked = b * (delayed(u, k, shift) - y[k]);
                let got = y[k + 1] - y[k];
                got.abs() >= 0.97 * largest
                    && asked.abs() > 1.001 * got.abs()
                    && asked.signum() == got.signum()
            })
            .collect();
        if next == skip {
            break;
        }
        skip = next;
    }
    skip
}

/// The lag and limits of one channel at a given latency `shift` [intervals].
fn fit_channel(u: &[f64], y: &[f64], shift: f64, dt: f64) -> ChannelFit {
    let n = y.len();
    let largest_acc = y
        .windows(2)
        .map(|p| (p[1] - p[0]).abs() / dt)
        .fold(0.0, f64::max);
    let skip = limited_steps(u, y, shift);
    let limited_steps = skip.iter().filter(|s| **s).count();
    let (b, ss) = lag_fit(u, y, shift, &skip);
    let tau = if b >= 1.0 {
        0.0
    } else if b > 0.0 {
        -dt / (1.0 - b).ln()
    } else {
        f64::INFINITY
    };
    let kept: Vec<f64> = (0..n - 1)
        .filter(|&k| !skip[k])
        .map(|k| y[k + 1] - y[k])
        .collect();
    let mean = kept.iter().sum::<f64>() / kept.len().max(1) as f64;
    let total: f64 = kept.iter().map(|z| (z - mean).powi(2)).sum();
    let r2 = if total > 0.0 { 1.0 - ss / total } else { 1.0 };
    let largest_vel = y.iter().map(|v| v.abs()).fold(0.0, f64::max);
    // The speed limit: the base at its largest speed while the command asks for more.
    let held = (0..n)
        .filter(|&k| {
            let c = delayed(u, k, shift);
            y[k].abs() >= 0.995 * largest_vel
                && c.abs() > y[k].abs() + 0.02 * largest_vel
                && c.signum() == y[k].signum()
        })
        .count();
    let max_acc = (limited_steps >= MIN_LIMITED_STEPS).then_some(largest_acc);
    let max_vel = (held >= MIN_LIMITED_STEPS).then_some(largest_vel);
    // The fitted model run on the commands.
    let b_run = b.clamp(0.0, 1.0);
    let mut sim = y[0];
    let mut se = 0.0;
    for k in 0..n - 1 {
        let mut step = b_run * (delayed(u, k, shift) - sim);
        if let Some(a) = max_acc {
            step = step.clamp(-a * dt, a * dt);
        }
        sim += step;
        if let Some(m) = max_vel {
            sim = sim.clamp(-m, m);
        }
        se += (sim - y[k + 1]).powi(2);
    }
    ChannelFit {
        tau,
        b,
        max_acc,
        largest_acc,
        max_vel,
        largest_vel,
        r2,
        replay_rms: (se / (n - 1) as f64).sqrt(),
        limited_steps,
    }
}

/// Fits the plant to `log` (see the module's documentation); `path` names the log in errors.
pub fn fit(log: &Log, path: &Path) -> Result<PlantFit, FitError> {
    let n = log.v.len();
    if n < 20 {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: format!("{n} samples on the grid: expected at least 20"),
        });
    }
    let moves = |u: &[f64]| u.iter().any(|x| *x != u[0]);
    if !moves(&log.v_cmd) && !moves(&log.w_cmd) {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: "the commands never change: nothing to fit the response to".to_owned(),
        });
    }
    let (var_v, var_w) = (step_variance(&log.v), step_variance(&log.w));
    let steps = ((MAX_LATENCY_S / log.dt) * 10.0).floor() as usize;
    // The latency with the least residual, the steps in `skip_v`, `skip_w` left out.
    let best_shift = |skip_v: &[bool], skip_w: &[bool]| {
        let mut best = (f64::INFINITY, 0.0);
        for s in 0..=steps {
            let shift = s as f64 / 10.0;
            let (_, ss_v) = lag_fit(&log.v_cmd, &log.v, shift, skip_v);
            let (_, ss_w) = lag_fit(&log.w_cmd, &log.w, shift, skip_w);
            let score = ss_v / var_v + ss_w / var_w;
            if score < best.0 {
                best = (score, shift);
            }
        }
        best.1
    };
    // First on every step; then again without the steps at an acceleration limit there.
    let free = vec![false; n];
    let first = best_shift(&free, &free);
    let shift = best_shift(
        &limited_steps(&log.v_cmd, &log.v, first),
        &limited_steps(&log.w_cmd, &log.w, first),
    );
    let v = fit_channel(&log.v_cmd, &log.v, shift, log.dt);
    let w = fit_channel(&log.w_cmd, &log.w, shift, log.dt);
    for (name, c) in [("forward speed", &v), ("yaw rate", &w)] {
        if !c.tau.is_finite() {
            return Err(FitError::Data {
                path: path.to_owned(),
                reason: format!(
                    "the measured {name} does not follow its command (least-squares b = {:.3}): are the columns right?",
                    c.b
                ),
            });
        }
    }
    Ok(PlantFit {
        latency: shift * log.dt,
        v,
        w,
        dt: log.dt,
        samples: n,
    })
}

impl PlantFit {
    /// The `[robot]` section of a preset with the fitted values, each with a comment on how it
    /// was found; `source` names the log.
    pub fn robot_section(&self, source: &str) -> String {
        let mut out = format!(
            "# Fitted by covtune fit-plant from {source} ({} samples every {:.4} s).\n\
             # Not in a velocity log, so left to the defaults: the pose feedback's rate and latency,\n\
             # odometry noise.\n[robot]\nmodel = \"realistic\"\n",
            self.samples, self.dt
        );
        out += &format!(
            "tau_v = {:.4}  # [s] forward-speed lag (one-step R2 {:.4}, replay RMS {:.4} m/s)\n",
            self.v.tau, self.v.r2, self.v.replay_rms
        );
        out += &format!(
            "tau_w = {:.4}  # [s] yaw-rate lag (one-step R2 {:.4}, replay RMS {:.4} rad/s)\n",
            self.w.tau, self.w.r2, self.w.replay_rms
        );
        out += &format!(
            "cmd_latency = {:.4}  # [s] the latency that fits both channels best\n",
            self.latency
        );
        let limit = |key: &str, found: Option<f64>, seen: f64, unit: &str, what: &str| match found {
            Some(x) => format!(
                "{key} = {x:.4}  # [{unit}] {what}, reached in the log (as its interval shows it)\n"
            ),
            None => format!(
                "{key} = {seen:.4}  # [{unit}] {what} not reached in the log: the largest seen, a lower bound\n"
            ),
        };
        out += &limit(
            "max_vel",
            self.v.max_vel,
            self.v.largest_vel,
            "m/s",
            "the speed limit",
        );
        out += &limit(
            "max_acc",
            self.v.max_acc,
            self.v.largest_acc,
            "m/s^2",
            "the acceleration limit",
        );
        out += &limit(
            "max_ang_vel",
            self.w.max_vel,
            self.w.largest_vel,
            "rad/s",
            "the yaw-rate limit",
        );
        out += &limit(
            "max_ang_acc",
            self.w.max_acc,
            self.w.largest_acc,
            "rad/s^2",
            "the yaw acceleration limit",
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log of a first-order lag with `tau`, a latency of `delay` intervals and an
    /// acceleration limit, driven by a square wave.
    fn synthetic(tau: f64, delay: usize, acc: f64, dt: f64) -> (Vec<f64>, Vec<f64>) {
        let n = 2000;
        let u: Vec<f64> = (0..n)
            .map(|k| if (k / 150) % 2 == 0 { 0.6 } else { -0.2 })
            .collect();
        let b = 1.0 - (-dt / tau).exp();
        let mut y = vec![0.0; n];
        for k in 0..n - 1 {
            let c = if k >= delay { u[k - delay] } else { u[0] };
            let step = (b * (c - y[k])).clamp(-acc * dt, acc * dt);
            y[k + 1] = y[k] + step;
        }
        (u, y)
    }

    #[test]
    fn a_lag_without_limits_is_recovered_exactly_at_its_latency() {
        for (tau, delay) in [(0.3, 2), (0.1, 0), (0.6, 5)] {
            let dt = 0.05;
            let (u, y) = synthetic(tau, delay, 1e9, dt);
            let (w_u, w_y) = synthetic(0.15, delay, 1e9, dt);
            let log = Log {
                dt,
                v_cmd: u,
                w_cmd: w_u,
                v: y,
                w: w_y,
            };
            let f = fit(&log, Path::new("synthetic.csv")).unwrap();
            assert!((f.latency - delay as f64 * dt).abs() < 1e-9, "{f:?}");
            assert!((f.v.tau - tau).abs() < 1e-6, "{f:?}");
            assert!((f.w.tau - 0.15).abs() < 1e-6, "{f:?}");
            assert!(f.v.r2 > 0.999_999 && f.v.replay_rms < 1e-6, "{f:?}");
            assert_eq!(f.v.max_acc, None);
        }
    }

    #[test]
    fn an_acceleration_limit_that_acts_is_found_and_left_out_of_the_lag_fit() {
        let dt = 0.02;
        let (u, y) = synthetic(0.2, 3, 1.5, dt);
        let (w_u, w_y) = synthetic(0.1, 3, 1e9, dt);
        let log = Log {
            dt,
            v_cmd: u,
            w_cmd: w_u,
            v: y,
            w: w_y,
        };
        let f = fit(&log, Path::new("synthetic.csv")).unwrap();
        let acc = f.v.max_acc.unwrap();
        assert!((acc - 1.5).abs() < 1e-6, "{f:?}");
        assert!((f.v.tau - 0.2).abs() < 0.01, "{f:?}");
        assert!((f.latency - 0.06).abs() < 1e-9, "{f:?}");
    }

    #[test]
    fn a_fractional_latency_is_found_to_a_tenth_of_the_interval() {
        // A latency of 2.5 intervals: the command mixed half and half, as the fit models it.
        let dt = 0.05;
        let n = 1500;
        let u: Vec<f64> = (0..n)
            .map(|k| if (k / 97) % 2 == 0 { 0.5 } else { 0.0 })
            .collect();
        let b = 1.0 - (-dt / 0.25f64).exp();
        let mut y = vec![0.0; n];
        for k in 0..n - 1 {
            y[k + 1] = y[k] + b * (delayed(&u, k, 2.5) - y[k]);
        }
        let log = Log {
            dt,
            v_cmd: u.clone(),
            w_cmd: u,
            v: y.clone(),
            w: y,
        };
        let f = fit(&log, Path::new("synthetic.csv")).unwrap();
        assert!((f.latency - 0.125).abs() < 1e-9, "{f:?}");
        assert!((f.v.tau - 0.25).abs() < 1e-6, "{f:?}");
    }

    #[test]
    fn the_log_is_read_with_held_empty_cells_nanosecond_times_and_named_columns() {
        let text = "%time,cmd.x,cmd.z,odom.x,odom.z\n\
                    1000000000,0.5,,0,0\n\
                    1100000000,,0.1,0.1,\n\
                    1200000000,0.5,0.1,0.2,0.05\n"
            .to_owned()
            + &(3i64..30)
                .map(|k| format!("{},0.5,0.1,0.3,0.1\n", 1_000_000_000 + k * 100_000_000))
                .collect::<String>();
        let columns = Columns {
            t: None,
            v_cmd: Some("cmd.x".into()),
            w_cmd: Some("cmd.z".into()),
            v: Some("odom.x".into()),
            w: Some("odom.z".into()),
        };
        let log = Log::parse(&text, Path::new("echo.csv"), &columns).unwrap();
        assert!((log.dt - 0.1).abs() < 1e-9);
        // The first row lacks w_cmd: skipped; the second holds v_cmd and w.
        assert_eq!(log.v_cmd[0], 0.5);
        assert_eq!(log.w_cmd[0], 0.1);
        assert_eq!(log.v[0], 0.1);
        assert_eq!(log.w[0], 0.0);
        assert_eq!(log.v.len(), 29);
    }

    #[test]
    fn bad_logs_name_the_file_the_line_and_the_column() {
        let columns = Columns::default();
        let e = Log::parse("a,b\n1,2\n", Path::new("x.csv"), &columns).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("x.csv") && msg.contains("--t"), "{msg}");
        let text = "t,v_cmd,w_cmd,v,w\n0,1,0,0,0\n0.1,abc,0,0,0\n";
        let msg = Log::parse(text, Path::new("x.csv"), &columns)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("x.csv:3") && msg.contains("v_cmd"), "{msg}");
        let text = "t,v_cmd,w_cmd,v,w\n0,1,0,0,0\n-1,1,0,0,0\n";
        let msg = Log::parse(text, Path::new("x.csv"), &columns)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("x.csv:3") && msg.contains("previous"), "{msg}");
        let msg = Log::parse(
            "t,v_cmd,w_cmd,v,w\n0,1,0,0,0\n",
            Path::new("x.csv"),
            &columns,
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("at least 20"), "{msg}");
    }
}
