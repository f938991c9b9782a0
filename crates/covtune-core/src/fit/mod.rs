//! `covtune fit-plant`: a plant fitted to a real robot's log of commanded and measured
//! velocities, and checked on a part of the log it was not fitted on.
//!
//! The log comes as four channels, each at its own times ([`RawLog`]: from a bag by the
//! front end, or from a CSV by [`read_csv`]); [`clean`] handles what real logs have
//! (commands at another rate, gaps, time jumps, outliers, rest) and puts them on one grid, the
//! measured channel's median interval. For each candidate latency `L` (0 to 1 s in tenths of
//! the interval) each channel is fitted by least squares to the discrete first-order lag the
//! plant integrates:
//!
//! `y[k+1] - y[k] = b (u(t_k - L) - y[k])`, `b = 1 - exp(-dt / tau)`,
//!
//! with `u(t - L)` the held command, linearly mixed between its samples for the fraction of an
//! interval in `L`. The latency is the one with the least residual, summed over both channels
//! in units of their own variance; a constant offset between the commands' and the
//! measurements' clocks is part of it. Steps at an acceleration limit (the measured change far
//! smaller than the lag asks for, at the largest rate of change in the log) are left out of a
//! second fit; they give the acceleration limit, if there are enough of them. The speed limit
//! is the largest measured speed if the base held it while commanded more, else the largest
//! speed seen is a lower bound only. Only the grid's usable steps of the fit's part are fitted.
//!
//! Two models: the realistic plant ([`fit`]: `tau_v`, `tau_w`, limits) and the per-wheel
//! base ([`wheels`]: the wheel geometry, one wheel lag, the wheel speed budget). Both are
//! checked by [`validate`]: the fitted plant, as the simulator runs it, driven open-loop by the
//! logged commands, against the measured speeds on the fit's part and on the held-out rest.
//!
//! What a velocity log cannot tell: the pose feedback's latency and rate, and odometry noise.

pub mod clean;
pub mod validate;
pub mod wheels;

use std::path::{Path, PathBuf};

pub use clean::{CleanError, CleanOptions, CleanReport, Grid, RawLog, Samples};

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
    /// A cell that is not a number.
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
    /// A log that cannot be cleaned (see [`clean`]).
    #[error("{}: {source}", path.display())]
    Clean {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: CleanError,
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

/// A CSV log's time cell in seconds: rostopic's `%time` (PlotJuggler's export of it) is in
/// nanoseconds, every other time column in seconds. A division, so that whole tenths of a
/// second come out as the decimal reads.
pub fn log_seconds(column: &str, value: f64) -> f64 {
    if column == "%time" {
        value / 1e9
    } else {
        value
    }
}

/// Reads a CSV log (a header line, then one row per sample; `#` lines and blank lines
/// skipped) into its four channels: each column's cells that are not empty, at their row's
/// time (PlotJuggler leaves a cell empty where a topic had no message).
pub fn read_csv(path: &Path, columns: &Columns) -> Result<RawLog, FitError> {
    let text = std::fs::read_to_string(path).map_err(|source| FitError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_csv(&text, path, columns)
}

/// [`read_csv`] on the text of `path`.
pub fn parse_csv(text: &str, path: &Path, columns: &Columns) -> Result<RawLog, FitError> {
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
    let time_name = names[index[0]];
    let mut out: [Samples; 4] = Default::default();
    for (n, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let cell = |i: usize| -> Result<Option<f64>, FitError> {
            let text = cells.get(i).copied().unwrap_or("");
            if text.is_empty() {
                return Ok(None);
            }
            text.parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .map(Some)
                .ok_or_else(|| FitError::Cell {
                    path: path.to_owned(),
                    line: n + 1,
                    column: names[i].to_owned(),
                    text: text.to_owned(),
                    expected: "a finite number".to_owned(),
                })
        };
        // The time is the row's own: a row without one is skipped.
        let Some(t) = cell(index[0])? else {
            continue;
        };
        let t = log_seconds(time_name, t);
        for (channel, &i) in out.iter_mut().zip(&index[1..]) {
            if let Some(x) = cell(i)? {
                channel.push((t, x));
            }
        }
    }
    let [v_cmd, w_cmd, v, w] = out;
    if v.len() < 20 || v_cmd.is_empty() {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: format!(
                "{} rows with a measured speed and {} with a command: expected at least 20 samples",
                v.len(),
                v_cmd.len()
            ),
        });
    }
    Ok(RawLog {
        v_cmd,
        w_cmd,
        v,
        w,
        wheels: None,
    })
}

/// [`Grid::build`], its error naming the file.
pub fn grid(
    raw: &RawLog,
    options: &CleanOptions,
    path: &Path,
) -> Result<(Grid, CleanReport), FitError> {
    Grid::build(raw, options).map_err(|source| FitError::Clean {
        path: path.to_owned(),
        source,
    })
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
    /// The largest rate of change in the fitted steps \[unit/s\].
    pub largest_acc: f64,
    /// The speed limit, if the base held it while commanded more \[unit\].
    pub max_vel: Option<f64>,
    /// The largest measured magnitude in the fitted steps \[unit\].
    pub largest_vel: f64,
    /// The largest commanded magnitude in the fitted steps \[unit\].
    pub largest_cmd: f64,
    /// R² of the one-step fit.
    pub r2: f64,
    /// RMS error of the discrete fitted model run on the logged commands over each run of
    /// fitted steps, from the measured value at its start \[unit\].
    pub replay_rms: f64,
    /// Steps left out of the second fit as acceleration-limited.
    pub limited_steps: usize,
}

/// The fitted realistic plant.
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
    /// The grid steps fitted.
    pub samples: usize,
}

/// The steps at an acceleration limit a channel needs before its limit is reported.
const MIN_LIMITED_STEPS: usize = 5;
/// The longest latency tried \[s\].
pub const MAX_LATENCY_S: f64 = 1.0;

/// The command `u` delayed by `shift` intervals (held before the log's start), at sample `k`.
fn delayed(u: &[f64], k: usize, shift: f64) -> f64 {
    let whole = shift.floor();
    let frac = shift - whole;
    let at = |i: isize| u[i.clamp(0, u.len() as isize - 1) as usize];
    let i = k as isize - whole as isize;
    (1.0 - frac) * at(i) + frac * at(i - 1)
}

/// The sums of the least squares of `dy = b (u_delayed - y)` over the steps `used`:
/// `(sum x^2, sum xz, sum z^2)`.
fn lag_sums(u: &[f64], y: &[f64], shift: f64, used: &[bool]) -> (f64, f64, f64) {
    let (mut sxx, mut sxz, mut szz) = (0.0, 0.0, 0.0);
    for k in 0..y.len() - 1 {
        if !used[k] {
            continue;
        }
        let x = delayed(u, k, shift) - y[k];
        let z = y[k + 1] - y[k];
        sxx += x * x;
        sxz += x * z;
        szz += z * z;
    }
    (sxx, sxz, szz)
}

/// Least squares of `dy = b (u_delayed - y)` over the steps `used`: `b` and the residual
/// sum of squares (`sum z^2 - b sum xz`, one pass).
fn lag_fit(u: &[f64], y: &[f64], shift: f64, used: &[bool]) -> (f64, f64) {
    let (sxx, sxz, szz) = lag_sums(u, y, shift, used);
    let b = if sxx > 0.0 { sxz / sxx } else { 0.0 };
    (b, (szz - b * sxz).max(0.0))
}

/// The variance of the steps `y[k+1] - y[k]` that are `used` (1 where the channel never
/// moves).
fn step_variance(y: &[f64], used: &[bool]) -> f64 {
    let steps: Vec<f64> = (0..y.len() - 1)
        .filter(|&k| used[k])
        .map(|k| y[k + 1] - y[k])
        .collect();
    let n = steps.len().max(1) as f64;
    let mean = steps.iter().sum::<f64>() / n;
    let var = steps.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n;
    if var > 0.0 { var } else { 1.0 }
}

/// `a && !b`, step by step.
fn and_not(a: &[bool], b: &[bool]) -> Vec<bool> {
    a.iter().zip(b).map(|(a, b)| *a && !*b).collect()
}

/// The `used` steps of a channel at its acceleration limit, at latency `shift` [intervals]:
/// the change at the largest rate of the used steps and short of what the lag asks for. The
/// lag is fitted on the other steps and the steps found again with it, until they no longer
/// change.
fn limited_steps(u: &[f64], y: &[f64], shift: f64, used: &[bool]) -> Vec<bool> {
    let n = y.len();
    let largest = (0..n - 1)
        .filter(|&k| used[k])
        .map(|k| (y[k + 1] - y[k]).abs())
        .fold(0.0, f64::max);
    let mut skip = vec![false; n];
    for _ in 0..20 {
        let (b, _) = lag_fit(u, y, shift, &and_not(used, &skip));
        let next: Vec<bool> = (0..n)
            .map(|k| {
                if k + 1 >= n || !used[k] {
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

/// `tau` of a discrete lag's `b` at interval `dt` (0 for `b >= 1`, infinite for `b <= 0`).
fn tau_of(b: f64, dt: f64) -> f64 {
    if b >= 1.0 {
        0.0
    } else if b > 0.0 {
        -dt / (1.0 - b).ln()
    } else {
        f64::INFINITY
    }
}

/// The lag and limits of one channel at latency `shift` [intervals], on the steps `used`.
fn fit_channel(u: &[f64], y: &[f64], shift: f64, dt: f64, used: &[bool]) -> ChannelFit {
    let n = y.len();
    let steps = || (0..n - 1).filter(|&k| used[k]);
    let largest_acc = steps()
        .map(|k| (y[k + 1] - y[k]).abs() / dt)
        .fold(0.0, f64::max);
    let skip = limited_steps(u, y, shift, used);
    let limited_steps = skip.iter().filter(|s| **s).count();
    let kept = and_not(used, &skip);
    let (b, ss) = lag_fit(u, y, shift, &kept);
    let tau = tau_of(b, dt);
    let dz: Vec<f64> = (0..n - 1)
        .filter(|&k| kept[k])
        .map(|k| y[k + 1] - y[k])
        .collect();
    let mean = dz.iter().sum::<f64>() / dz.len().max(1) as f64;
    let total: f64 = dz.iter().map(|z| (z - mean).powi(2)).sum();
    let r2 = if total > 0.0 { 1.0 - ss / total } else { 1.0 };
    let largest_vel = steps()
        .flat_map(|k| [y[k].abs(), y[k + 1].abs()])
        .fold(0.0, f64::max);
    let largest_cmd = steps()
        .map(|k| delayed(u, k, shift).abs())
        .fold(0.0, f64::max);
    // The speed limit: the base at its largest speed while the command asks for more.
    let held = steps()
        .filter(|&k| {
            let c = delayed(u, k, shift);
            y[k].abs() >= 0.995 * largest_vel
                && c.abs() > y[k].abs() + 0.02 * largest_vel
                && c.signum() == y[k].signum()
        })
        .count();
    let max_acc = (limited_steps >= MIN_LIMITED_STEPS).then_some(largest_acc);
    let max_vel = (held >= MIN_LIMITED_STEPS).then_some(largest_vel);
    // The fitted model run on the commands over each run of used steps.
    let b_run = b.clamp(0.0, 1.0);
    let (mut sim, mut se, mut count) = (0.0, 0.0, 0usize);
    for k in 0..n - 1 {
        if !used[k] {
            continue;
        }
        if k == 0 || !used[k - 1] {
            sim = y[k];
        }
        let mut step = b_run * (delayed(u, k, shift) - sim);
        if let Some(a) = max_acc {
            step = step.clamp(-a * dt, a * dt);
        }
        sim += step;
        if let Some(m) = max_vel {
            sim = sim.clamp(-m, m);
        }
        se += (sim - y[k + 1]).powi(2);
        count += 1;
    }
    ChannelFit {
        tau,
        b,
        max_acc,
        largest_acc,
        max_vel,
        largest_vel,
        largest_cmd,
        r2,
        replay_rms: (se / count.max(1) as f64).sqrt(),
        limited_steps,
    }
}

/// The latency [intervals] with the least residual of the two channels `(u, y)` together,
/// each in units of its own step variance: first on every used step, then again without the
/// steps at an acceleration limit there.
fn best_shift(channels: [(&[f64], &[f64]); 2], used: &[bool], dt: f64) -> f64 {
    let var = channels.map(|(_, y)| step_variance(y, used));
    let steps = ((MAX_LATENCY_S / dt) * 10.0).floor() as usize;
    let search = |masks: [&[bool]; 2]| {
        let mut best = (f64::INFINITY, 0.0);
        for s in 0..=steps {
            let shift = s as f64 / 10.0;
            let score: f64 = (0..2)
                .map(|c| lag_fit(channels[c].0, channels[c].1, shift, masks[c]).1 / var[c])
                .sum();
            if score < best.0 {
                best = (score, shift);
            }
        }
        best.1
    };
    let first = search([used, used]);
    let kept = channels.map(|(u, y)| and_not(used, &limited_steps(u, y, first, used)));
    search([&kept[0], &kept[1]])
}

/// The grid's data checked for a fit on the steps `used`.
fn check_fittable(grid: &Grid, used: &[bool], path: &Path) -> Result<usize, FitError> {
    let n = used.iter().filter(|u| **u).count();
    if n < 20 {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: format!(
                "{n} usable steps on the grid (of {}): expected at least 20; the rest is at \
                 rest, in gaps or beside outliers",
                grid.len().saturating_sub(1)
            ),
        });
    }
    let moves = |u: &[f64]| {
        let mut values = (0..grid.len()).filter(|&k| used[k]).map(|k| u[k]);
        let first = values.next().unwrap_or(0.0);
        values.any(|x| x != first)
    };
    if !moves(&grid.v_cmd) && !moves(&grid.w_cmd) {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: "the commands never change: nothing to fit the response to".to_owned(),
        });
    }
    Ok(n)
}

/// Fits the realistic plant on the grid steps `used` (see the module's documentation);
/// `path` names the log in errors.
pub fn fit_on(grid: &Grid, used: &[bool], path: &Path) -> Result<PlantFit, FitError> {
    let samples = check_fittable(grid, used, path)?;
    let shift = best_shift(
        [(&grid.v_cmd, &grid.v), (&grid.w_cmd, &grid.w)],
        used,
        grid.dt,
    );
    let v = fit_channel(&grid.v_cmd, &grid.v, shift, grid.dt, used);
    let w = fit_channel(&grid.w_cmd, &grid.w, shift, grid.dt, used);
    for (name, c) in [("forward speed", &v), ("yaw rate", &w)] {
        if !c.tau.is_finite() {
            return Err(FitError::Data {
                path: path.to_owned(),
                reason: format!(
                    "the measured {name} does not follow its command (least-squares b = {:.3}): are the channels right?",
                    c.b
                ),
            });
        }
    }
    Ok(PlantFit {
        latency: shift * grid.dt,
        v,
        w,
        dt: grid.dt,
        samples,
    })
}

/// [`fit_on`] every usable step of the grid.
pub fn fit(grid: &Grid, path: &Path) -> Result<PlantFit, FitError> {
    fit_on(grid, &grid.usable, path)
}

/// What the log says about the base's command timeout: how it behaved in the command gaps
/// longer than covtune's default timeout, where the last command was not zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeoutFinding {
    /// No such gap: the log cannot tell.
    NotSeen,
    /// The base kept following its last command through every such gap: its timeout is at
    /// least the longest \[s\].
    AtLeast {
        /// The longest gap ridden through \[s\].
        gap_s: f64,
        /// How many such gaps.
        gaps: usize,
    },
    /// The base stopped in a gap: its timeout is about `timeout_s` \[s\] (the time from the
    /// last command to the speed halving, less the latency and the lag's half-time).
    About {
        /// The estimated timeout \[s\].
        timeout_s: f64,
        /// The gap it was seen in \[s\].
        gap_s: f64,
    },
}

/// A command this small does not count as moving in [`timeout_finding`] [m/s, rad/s].
const MOVING_CMD: (f64, f64) = (0.02, 0.05);

/// How the base behaved in the command gaps: commands are the grid's `cmd_arrived` points,
/// `latency` and `tau` \[s\] the fitted ones (for the estimate of a timeout).
pub fn timeout_finding(grid: &Grid, latency: f64, tau: f64) -> TimeoutFinding {
    let default = crate::robot::RealisticParams::default().cmd_timeout;
    let n = grid.len();
    let arrivals: Vec<usize> = (0..n).filter(|&k| grid.cmd_arrived[k]).collect();
    let (mut rode, mut rode_gaps) = (0.0f64, 0usize);
    let mut stopped: Option<(f64, f64)> = None;
    for pair in arrivals.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let gap = grid.t[b] - grid.t[a];
        if gap <= default || grid.segment_starts.iter().any(|&s| s > a && s <= b) {
            continue;
        }
        let (vc, wc) = (grid.v_cmd[a], grid.w_cmd[a]);
        // The channel commanded most, relative to what counts as moving.
        let (cmd, measured): (f64, &[f64]) = if vc.abs() / MOVING_CMD.0 >= wc.abs() / MOVING_CMD.1 {
            (vc, &grid.v)
        } else {
            (wc, &grid.w)
        };
        if vc.abs() < MOVING_CMD.0 && wc.abs() < MOVING_CMD.1 {
            continue;
        }
        let following = |k: usize| measured[k] * cmd.signum() >= 0.5 * cmd.abs();
        let last = (a..b).rev().find(|&k| grid.fresh[k]);
        match last {
            Some(k) if following(k) => {
                rode = rode.max(gap);
                rode_gaps += 1;
            }
            Some(_) => {
                // The first point after the command took effect at which the base no
                // longer follows.
                let start = grid.t[a] + latency + 3.0 * tau;
                if let Some(k) =
                    (a..b).find(|&k| grid.t[k] >= start && grid.fresh[k] && !following(k))
                {
                    let estimate =
                        (grid.t[k] - grid.t[a] - latency - tau * std::f64::consts::LN_2).max(0.0);
                    if stopped.is_none_or(|(t, _)| estimate < t) {
                        stopped = Some((estimate, gap));
                    }
                }
            }
            None => {}
        }
    }
    match stopped {
        Some((timeout_s, gap_s)) => TimeoutFinding::About { timeout_s, gap_s },
        None if rode_gaps > 0 => TimeoutFinding::AtLeast {
            gap_s: rode,
            gaps: rode_gaps,
        },
        None => TimeoutFinding::NotSeen,
    }
}

impl TimeoutFinding {
    /// The `cmd_timeout` a preset should have \[s\] (`None`: keep the default), within the
    /// key's range.
    pub fn cmd_timeout(&self) -> Option<f64> {
        match *self {
            TimeoutFinding::NotSeen => None,
            // Whole tenths at or above the gap: the base's own timeout did not end it.
            TimeoutFinding::AtLeast { gap_s, .. } => {
                Some((((gap_s * 10.0) - 1e-6).ceil() / 10.0).min(10.0))
            }
            TimeoutFinding::About { timeout_s, .. } => Some(timeout_s.clamp(0.01, 10.0)),
        }
    }

    /// The `cmd_timeout` line of a `[robot]` section, with how it was found.
    pub fn line(&self) -> String {
        let default = crate::robot::RealisticParams::default().cmd_timeout;
        match *self {
            TimeoutFinding::NotSeen => format!(
                "cmd_timeout = {default}  # [s] not in the log (no command gap over {default} s with the base moving): the default\n"
            ),
            TimeoutFinding::AtLeast { gap_s, gaps } => format!(
                "cmd_timeout = {:.1}  # [s] a lower bound: the base kept following its last command through {gaps} command gap(s) of up to {gap_s:.2} s\n",
                self.cmd_timeout().unwrap_or(default)
            ),
            TimeoutFinding::About { timeout_s, gap_s } => format!(
                "cmd_timeout = {:.2}  # [s] the base stopped {timeout_s:.2} s into a {gap_s:.2} s command gap\n",
                self.cmd_timeout().unwrap_or(default)
            ),
        }
    }
}

/// `value` within the range of `[robot]` key `key` (unchanged for a key without one).
pub(crate) fn in_range(key: &str, value: f64) -> f64 {
    match crate::preset::find("robot", key).map(|p| p.kind) {
        Some(crate::preset::Kind::Float { min, max, .. }) => value.clamp(min, max),
        _ => value,
    }
}

/// A limit line of a `[robot]` section: reached in the log, or the largest seen as a lower
/// bound.
fn limit_line(key: &str, found: Option<f64>, seen: f64, unit: &str, what: &str) -> String {
    match found {
        Some(x) => format!(
            "{key} = {:.4}  # [{unit}] {what}, reached in the log (as its interval shows it)\n",
            in_range(key, x)
        ),
        None => format!(
            "{key} = {:.4}  # [{unit}] {what} not reached in the log: the largest seen, a lower bound\n",
            in_range(key, seen)
        ),
    }
}

impl PlantFit {
    /// The `[robot]` section of a preset with the fitted values, each with a comment on how it
    /// was found; `source` names the log, `timeout` is what the log says of the command
    /// timeout.
    pub fn robot_section(&self, source: &str, timeout: &TimeoutFinding) -> String {
        let mut out = format!(
            "# Fitted by covtune fit-plant from {source} ({} steps every {:.4} s).\n\
             # Not in a velocity log, so left to the defaults: the pose feedback's rate and latency,\n\
             # odometry noise.\n[robot]\nmodel = \"realistic\"\n",
            self.samples, self.dt
        );
        out += &format!(
            "tau_v = {:.4}  # [s] forward-speed lag (one-step R2 {:.4}, replay RMS {:.4} m/s)\n",
            in_range("tau_v", self.v.tau),
            self.v.r2,
            self.v.replay_rms
        );
        out += &format!(
            "tau_w = {:.4}  # [s] yaw-rate lag (one-step R2 {:.4}, replay RMS {:.4} rad/s)\n",
            in_range("tau_w", self.w.tau),
            self.w.r2,
            self.w.replay_rms
        );
        out += &format!(
            "cmd_latency = {:.4}  # [s] the latency that fits both channels best\n",
            in_range("cmd_latency", self.latency)
        );
        out += &timeout.line();
        out += &limit_line(
            "max_vel",
            self.v.max_vel,
            self.v.largest_vel,
            "m/s",
            "the speed limit",
        );
        out += &limit_line(
            "max_acc",
            self.v.max_acc,
            self.v.largest_acc,
            "m/s^2",
            "the acceleration limit",
        );
        out += &limit_line(
            "max_ang_vel",
            self.w.max_vel,
            self.w.largest_vel,
            "rad/s",
            "the yaw-rate limit",
        );
        out += &limit_line(
            "max_ang_acc",
            self.w.max_acc,
            self.w.largest_acc,
            "rad/s^2",
            "the yaw acceleration limit",
        );
        out
    }

    /// The plant a preset with [`PlantFit::robot_section`] simulates.
    pub fn plant_config(&self, timeout: &TimeoutFinding) -> crate::robot::PlantConfig {
        let limit = |key: &str, found: Option<f64>, seen: f64| {
            // As the section writes it: four decimals.
            (in_range(key, found.unwrap_or(seen)) * 1e4).round() / 1e4
        };
        let four = |key: &str, x: f64| (in_range(key, x) * 1e4).round() / 1e4;
        let defaults = crate::robot::RealisticParams::default();
        crate::robot::PlantConfig {
            model: crate::robot::PlantModel::Realistic,
            realistic: crate::robot::RealisticParams {
                tau_v: four("tau_v", self.v.tau),
                tau_w: four("tau_w", self.w.tau),
                cmd_latency: four("cmd_latency", self.latency),
                cmd_timeout: timeout.cmd_timeout().unwrap_or(defaults.cmd_timeout),
                max_vel: limit("max_vel", self.v.max_vel, self.v.largest_vel),
                max_acc: limit("max_acc", self.v.max_acc, self.v.largest_acc),
                max_ang_vel: limit("max_ang_vel", self.w.max_vel, self.w.largest_vel),
                max_ang_acc: limit("max_ang_acc", self.w.max_acc, self.w.largest_acc),
                ..defaults
            },
            ..crate::robot::PlantConfig::default()
        }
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
            let log = Grid::uniform(dt, u, w_u, y, w_y);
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
        let log = Grid::uniform(dt, u, w_u, y, w_y);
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
        let log = Grid::uniform(dt, u.clone(), u, y.clone(), y);
        let f = fit(&log, Path::new("synthetic.csv")).unwrap();
        assert!((f.latency - 0.125).abs() < 1e-9, "{f:?}");
        assert!((f.v.tau - 0.25).abs() < 1e-6, "{f:?}");
    }

    #[test]
    fn the_csv_is_read_with_empty_cells_left_out_nanosecond_times_and_named_columns() {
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
        let raw = parse_csv(&text, Path::new("echo.csv"), &columns).unwrap();
        // Each column's cells that are not empty, at their rows' times [s].
        assert_eq!(raw.v_cmd[..2], [(1.0, 0.5), (1.2, 0.5)]);
        assert_eq!(raw.w_cmd[0], (1.1, 0.1));
        assert_eq!(raw.v[..2], [(1.0, 0.0), (1.1, 0.1)]);
        assert_eq!(raw.w[..2], [(1.0, 0.0), (1.2, 0.05)]);
        assert_eq!(raw.v.len(), 30);
        // On the grid: from the first time every channel has a sample (1.1 s), every 0.1 s;
        // commands held, measurements interpolated.
        let (g, report) = grid(&raw, &CleanOptions::default(), Path::new("echo.csv")).unwrap();
        assert!((g.dt - 0.1).abs() < 1e-9);
        assert_eq!(g.len(), 29);
        assert_eq!((g.v_cmd[0], g.w_cmd[0]), (0.5, 0.1));
        assert_eq!(g.v[0], 0.1);
        assert!((g.w[0] - 0.025).abs() < 1e-12, "{}", g.w[0]);
        assert_eq!(report.measured_samples, 30);
    }

    #[test]
    fn bad_logs_name_the_file_the_line_and_the_column() {
        let columns = Columns::default();
        let e = parse_csv("a,b\n1,2\n", Path::new("x.csv"), &columns).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("x.csv") && msg.contains("--t"), "{msg}");
        let text = "t,v_cmd,w_cmd,v,w\n0,1,0,0,0\n0.1,abc,0,0,0\n";
        let msg = parse_csv(text, Path::new("x.csv"), &columns)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("x.csv:3") && msg.contains("v_cmd"), "{msg}");
        let msg = parse_csv(
            "t,v_cmd,w_cmd,v,w\n0,1,0,0,0\n",
            Path::new("x.csv"),
            &columns,
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("at least 20"), "{msg}");
    }

    #[test]
    fn a_base_that_follows_through_command_gaps_has_a_timeout_at_least_the_longest() {
        // Commands every 0.1 s but for a 2 s gap from 5 s (the command 0.3 held), a base
        // that follows it exactly; then one that stops 0.8 s into a gap.
        let dt = 0.1;
        let n = 200;
        let mut g = Grid::uniform(dt, vec![0.3; n], vec![0.0; n], vec![0.3; n], vec![0.0; n]);
        for k in 51..70 {
            g.cmd_arrived[k] = false;
        }
        let found = timeout_finding(&g, 0.0, 0.0);
        assert!(
            matches!(found, TimeoutFinding::AtLeast { gaps: 1, gap_s } if (gap_s - 2.0).abs() < 1e-9),
            "{found:?}"
        );
        assert_eq!(found.cmd_timeout(), Some(2.0));
        for k in 58..70 {
            g.v[k] = 0.0;
        }
        let found = timeout_finding(&g, 0.0, 0.0);
        assert!(
            matches!(found, TimeoutFinding::About { timeout_s, .. } if (timeout_s - 0.8).abs() < 1e-9),
            "{found:?}"
        );
        // Gaps no longer than the default timeout say nothing.
        let mut g = Grid::uniform(dt, vec![0.3; n], vec![0.0; n], vec![0.3; n], vec![0.0; n]);
        for k in 51..55 {
            g.cmd_arrived[k] = false;
        }
        assert_eq!(timeout_finding(&g, 0.0, 0.0), TimeoutFinding::NotSeen);
    }
}
