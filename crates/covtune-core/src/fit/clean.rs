//! A robot's log made fit to fit: the four channels (commanded and measured forward speed and
//! yaw rate) as they were logged, each at its own times, put on one uniform grid, with every
//! real-data problem found, handled and counted ([`CleanReport`]).
//!
//! - **Duplicate times** (a recorder that stamps a burst of messages alike): the later
//!   sample is kept.
//! - **Outliers** in the measured channels ([`outliers`]): a sample farther from the median of
//!   its 11 neighbours (itself and five each side) than [`OUTLIER_MADS`] robust standard
//!   deviations of all such residuals (1.4826 × their median absolute value), and farther than
//!   [`OUTLIER_FLOOR_SHARE`] of the largest command of its channel, is dropped, and the grid
//!   steps it touched are left out of the fit. The floor keeps a quiet channel (whose residuals
//!   are nearly all 0) from losing ordinary samples.
//! - **Time jumps**: a measured time before the previous one (a clock reset) or a forward jump
//!   longer than [`SPLIT_GAP_S`] and [`SPLIT_GAP_INTERVALS`] intervals splits the log into
//!   segments, gridded one by one; the first [`super::MAX_LATENCY_S`] of every segment after
//!   the first only feeds the latency search (the command before it is not known). If the
//!   command channels go back in time at other places than the measured ones, their clocks do
//!   not agree and the log is refused.
//! - **Gaps** (dropped messages): a measured interval longer than [`GAP_INTERVALS`] median
//!   intervals; the grid points in it are interpolated across it (for drawing) and left out of
//!   the fit. Each gap is counted with the messages it is missing.
//! - **Commands at another or an irregular rate**: a command holds until the next (what a base
//!   does with `cmd_vel`), so the grid takes the last command at or before each of its times;
//!   command gaps longer than the default command timeout are counted (see
//!   [`super::TimeoutFinding`]).
//! - **Rest**: stretches of at least [`CleanOptions::rest_min_s`] with zero commands and the
//!   base still ([`REST_V`], [`REST_W`]) are left out of the fit and of the validation
//!   statistics (they are fitted by any model and would only flatter it).
//!
//! The grid's interval is the measured channel's median interval; measured values are
//! interpolated linearly between their samples (they are continuous), commands held.

/// One channel as logged: `(time [s], value)`, in log order.
pub type Samples = Vec<(f64, f64)>;

/// A log as it was recorded, before cleaning: each channel at its own times.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawLog {
    /// Commanded forward speed \[m/s\].
    pub v_cmd: Samples,
    /// Commanded yaw rate \[rad/s\].
    pub w_cmd: Samples,
    /// Measured forward speed \[m/s\].
    pub v: Samples,
    /// Measured yaw rate \[rad/s\].
    pub w: Samples,
    /// The wheels' joint angles \[rad\] (left, right), where the log has them
    /// (`sensor_msgs/JointState` positions): they give the wheel separation and radius.
    pub wheels: Option<[Samples; 2]>,
}

/// The cleaning's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanOptions {
    /// A stretch at rest at least this long is left out of the fit \[s\].
    pub rest_min_s: f64,
}

impl Default for CleanOptions {
    fn default() -> Self {
        Self { rest_min_s: 1.0 }
    }
}

/// A measured interval longer than this many median intervals is a gap (dropped messages).
pub const GAP_INTERVALS: f64 = 2.5;
/// A forward jump longer than this \[s\] ...
pub const SPLIT_GAP_S: f64 = 1.0;
/// ... and this many median intervals splits the log.
pub const SPLIT_GAP_INTERVALS: f64 = 20.0;
/// Half the window of the outlier rule's running median \[samples\].
pub const OUTLIER_HALF_WINDOW: usize = 5;
/// An outlier is this many robust standard deviations from its running median ...
pub const OUTLIER_MADS: f64 = 8.0;
/// ... and farther than this share of its channel's largest command.
pub const OUTLIER_FLOOR_SHARE: f64 = 0.5;
/// A command this small is zero (for rest) [m/s, rad/s].
pub const REST_CMD: f64 = 1e-3;
/// A base slower than this is still [m/s].
pub const REST_V: f64 = 0.01;
/// A base turning slower than this is still [rad/s].
pub const REST_W: f64 = 0.02;

/// What the cleaning found, for the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CleanReport {
    /// Samples of the measured forward speed (after duplicates).
    pub measured_samples: usize,
    /// The measured channel's median interval \[s\].
    pub measured_interval_s: f64,
    /// Command messages (samples of the commanded forward speed).
    pub command_samples: usize,
    /// The commands' median interval \[s\].
    pub command_interval_s: f64,
    /// The commands' longest interval \[s\].
    pub command_longest_gap_s: f64,
    /// Samples dropped because an earlier sample had the same time (all channels).
    pub duplicate_times: usize,
    /// Outliers dropped from the measured forward speed.
    pub outliers_v: usize,
    /// Outliers dropped from the measured yaw rate.
    pub outliers_w: usize,
    /// The outlier thresholds used (forward speed, yaw rate) [m/s, rad/s].
    pub outlier_thresholds: (f64, f64),
    /// The largest outlier dropped from each channel, by magnitude.
    pub largest_outliers: (Option<f64>, Option<f64>),
    /// Measured gaps (dropped messages) within segments.
    pub gaps: usize,
    /// Messages those gaps are missing (each gap's interval in median intervals, less one).
    pub dropped_messages: usize,
    /// Times that went back (each splits the log).
    pub backward_jumps: usize,
    /// Forward jumps long enough to split the log.
    pub forward_jumps: usize,
    /// The segments the log was gridded in.
    pub segments: usize,
    /// Stretches at rest left out.
    pub rest_stretches: usize,
    /// Their total duration \[s\].
    pub rest_s: f64,
    /// Grid steps the fit may use.
    pub usable_steps: usize,
    /// Grid steps in all.
    pub grid_steps: usize,
}

/// Why a log could not be cleaned (the caller names the file).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CleanError {
    /// A channel has too few samples.
    #[error("{channel}: {count} samples: expected at least 20")]
    TooFew {
        /// The channel.
        channel: &'static str,
        /// Its samples.
        count: usize,
    },
    /// A value that is not a finite number.
    #[error("{channel}: sample {index} (t = {t} s) is {value}: expected a finite number")]
    NotFinite {
        /// The channel.
        channel: &'static str,
        /// Its 0-based number.
        index: usize,
        /// Its time.
        t: f64,
        /// The value.
        value: f64,
    },
    /// The command and measured clocks go back at different places.
    #[error(
        "the commands' times go back {cmd} time(s) and the measured speeds' {measured} time(s) \
         (first at t = {first} s): their clocks disagree, so commands cannot be matched to \
         responses; record both on one clock (e.g. `--stamp record`)"
    )]
    Clocks {
        /// Backward jumps of the commands.
        cmd: usize,
        /// Backward jumps of the measured channel.
        measured: usize,
        /// Where the first one is \[s\].
        first: f64,
    },
    /// The commands and the measurements never overlap in time.
    #[error(
        "the commands (t = {cmd_from} .. {cmd_to} s) and the measured speeds (t = {from} .. {to} s) do not overlap"
    )]
    NoOverlap {
        /// First command time.
        cmd_from: f64,
        /// Last command time.
        cmd_to: f64,
        /// First measured time.
        from: f64,
        /// Last measured time.
        to: f64,
    },
}

/// The median of `values` (0 for none); sorts them.
pub(crate) fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// The median of the positive intervals between the samples' times (0 for none).
fn median_interval(s: &[(f64, f64)]) -> f64 {
    let mut d: Vec<f64> = s
        .windows(2)
        .map(|p| p[1].0 - p[0].0)
        .filter(|d| *d > 0.0)
        .collect();
    median(&mut d)
}

/// `s` without samples at the time of the one before (the later one kept); how many went.
fn dedup_times(s: &[(f64, f64)]) -> (Samples, usize) {
    let mut out: Samples = Vec::with_capacity(s.len());
    let mut dropped = 0;
    for &(t, v) in s {
        match out.last_mut() {
            Some(last) if last.0 == t => {
                *last = (t, v);
                dropped += 1;
            }
            _ => out.push((t, v)),
        }
    }
    (out, dropped)
}

/// `s` cut where its time goes back: the pieces, in order.
fn monotone_pieces(s: &[(f64, f64)]) -> Vec<Samples> {
    let mut out: Vec<Samples> = vec![Vec::new()];
    for &(t, v) in s {
        let piece = out.last_mut().filter(|p| p.last().is_none_or(|l| t >= l.0));
        match piece {
            Some(p) => p.push((t, v)),
            None => out.push(vec![(t, v)]),
        }
    }
    out
}

/// The outlier rule on one channel: the indices of the samples farther from the median of
/// their window (themselves and `h` neighbours each side, fewer near the ends, as many on
/// each side, so that the window stays centred: a window slid inwards would make the first
/// samples of a start from rest look like outliers) than `max(k * 1.4826 * MAD, floor)`, MAD
/// the median of the absolute residuals of the samples kept; and the threshold used.
///
/// The rule is applied again with the samples it dropped left out of every other sample's
/// window, until the dropped set no longer changes: a spike of 100 rad/s beside a step would
/// otherwise pull the step's edge samples off their window's median and drop them too.
pub fn outliers(values: &[f64], h: usize, k: f64, floor: f64) -> (Vec<usize>, f64) {
    let n = values.len();
    if n < 2 * h + 1 {
        return (Vec::new(), f64::INFINITY);
    }
    let mut dropped = vec![false; n];
    let mut threshold = f64::INFINITY;
    let mut window = Vec::with_capacity(2 * h + 1);
    // Each pass drops a superset's worth of change or stops; a bound keeps a pathological
    // input from cycling.
    for _ in 0..20 {
        let kept: Vec<usize> = (0..n).filter(|&i| !dropped[i]).collect();
        if kept.len() < 2 * h + 1 {
            break;
        }
        let residuals: Vec<f64> = (0..n)
            .map(|i| {
                // The kept samples other than i: those before it are kept[..pos], after it
                // kept[pos + skip..].
                let pos = kept.partition_point(|&j| j < i);
                let skip = usize::from(kept.get(pos) == Some(&i));
                let others = kept.len() - skip;
                let half = h.min(pos).min(others - pos);
                window.clear();
                window.push(values[i]);
                for m in pos - half..pos + half {
                    let j = if m < pos { kept[m] } else { kept[m + skip] };
                    window.push(values[j]);
                }
                values[i] - median(&mut window)
            })
            .collect();
        let mut abs: Vec<f64> = kept.iter().map(|&i| residuals[i].abs()).collect();
        let sigma = 1.4826 * median(&mut abs);
        threshold = (k * sigma).max(floor);
        let next: Vec<bool> = residuals.iter().map(|r| r.abs() > threshold).collect();
        if next == dropped {
            break;
        }
        dropped = next;
    }
    ((0..n).filter(|&i| dropped[i]).collect(), threshold)
}

/// The log on one grid, segments one after another.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The grid's interval \[s\].
    pub dt: f64,
    /// Each grid point's log time \[s\] (uniform within a segment).
    pub t: Vec<f64>,
    /// Commanded forward speed (held) \[m/s\].
    pub v_cmd: Vec<f64>,
    /// Commanded yaw rate (held) \[rad/s\].
    pub w_cmd: Vec<f64>,
    /// Measured forward speed (interpolated) \[m/s\].
    pub v: Vec<f64>,
    /// Measured yaw rate (interpolated) \[rad/s\].
    pub w: Vec<f64>,
    /// Wheel joint angles (left, right) on the grid (interpolated) \[rad\], if logged.
    pub wheels: Option<[Vec<f64>; 2]>,
    /// Whether the step from point k to k + 1 may be fitted (both points fresh measurements
    /// of one segment, not at rest, past the segment's warm-up).
    pub usable: Vec<bool>,
    /// Whether point k is a fresh measurement (not in a gap, not beside an outlier).
    pub fresh: Vec<bool>,
    /// Whether point k lies in a stretch at rest.
    pub rest: Vec<bool>,
    /// Whether a command message arrived since point k - 1 (at a segment's first point: the
    /// command then in force).
    pub cmd_arrived: Vec<bool>,
    /// The index of each segment's first point.
    pub segment_starts: Vec<usize>,
}

/// A channel prepared for gridding: its samples (pieces by backward jumps), and for each
/// sample whether the interval after it held a dropped outlier.
struct Prepared {
    pieces: Vec<Samples>,
    tainted: Vec<Vec<bool>>,
}

fn check_finite(channel: &'static str, s: &[(f64, f64)]) -> Result<(), CleanError> {
    for (index, &(t, value)) in s.iter().enumerate() {
        if !t.is_finite() || !value.is_finite() {
            return Err(CleanError::NotFinite {
                channel,
                index,
                t,
                value: if t.is_finite() { value } else { t },
            });
        }
    }
    if s.len() < 20 {
        return Err(CleanError::TooFew {
            channel,
            count: s.len(),
        });
    }
    Ok(())
}

/// A measured channel: duplicates and outliers dropped, pieces by backward jumps.
fn prepare_measured(
    s: &[(f64, f64)],
    floor: f64,
    duplicates: &mut usize,
) -> (Prepared, usize, f64, Option<f64>) {
    let mut pieces = Vec::new();
    let mut tainted = Vec::new();
    let mut dropped = 0;
    let mut threshold = f64::INFINITY;
    let mut largest: Option<f64> = None;
    for piece in monotone_pieces(s) {
        let (piece, d) = dedup_times(&piece);
        *duplicates += d;
        let values: Vec<f64> = piece.iter().map(|p| p.1).collect();
        let (bad, th) = outliers(&values, OUTLIER_HALF_WINDOW, OUTLIER_MADS, floor);
        threshold = threshold.min(th);
        let mut kept = Vec::with_capacity(piece.len());
        let mut taint = Vec::with_capacity(piece.len());
        let mut next_bad = bad.iter().peekable();
        for (i, &p) in piece.iter().enumerate() {
            if next_bad.peek() == Some(&&i) {
                next_bad.next();
                dropped += 1;
                if largest.is_none_or(|l| p.1.abs() > l.abs()) {
                    largest = Some(p.1);
                }
                // The interval from the kept sample before it to the one after holds it.
                if let Some(last) = taint.last_mut() {
                    *last = true;
                }
                continue;
            }
            kept.push(p);
            taint.push(false);
        }
        pieces.push(kept);
        tainted.push(taint);
    }
    (Prepared { pieces, tainted }, dropped, threshold, largest)
}

/// The value of `s` at `t` interpolated linearly, from index `*j` on (moved forward); and
/// whether it is fresh: the bracketing interval no longer than `gap` and not `tainted`.
fn interpolate(s: &[(f64, f64)], tainted: &[bool], j: &mut usize, t: f64, gap: f64) -> (f64, bool) {
    while *j + 1 < s.len() && s[*j + 1].0 <= t {
        *j += 1;
    }
    let (t0, v0) = s[*j];
    if t <= t0 || *j + 1 >= s.len() {
        // Before the first sample or at/after the last: the nearest, fresh only on it.
        let fresh = (t - t0).abs() <= 1e-9 + 1e-6 * gap;
        return (v0, fresh && !tainted[*j]);
    }
    let (t1, v1) = s[*j + 1];
    let a = (t - t0) / (t1 - t0);
    let fresh = t1 - t0 <= gap && !tainted[*j];
    (v0 + a * (v1 - v0), fresh)
}

/// The last value of `s` at or before `t` (a hair of rounding allowed), from `*j` on; the
/// first value before it.
fn held(s: &[(f64, f64)], j: &mut usize, t: f64, dt: f64) -> f64 {
    let t = t + 1e-9 * dt;
    while *j + 1 < s.len() && s[*j + 1].0 <= t {
        *j += 1;
    }
    s[*j].1
}

/// A measured channel's own forward jumps and gaps within `[from, to]`, by its median
/// interval: (forward jump times, gaps, dropped messages).
fn jumps_and_gaps(s: &[(f64, f64)], interval: f64) -> (Vec<(f64, f64)>, usize, usize) {
    let split = SPLIT_GAP_S.max(SPLIT_GAP_INTERVALS * interval);
    let mut jumps = Vec::new();
    let (mut gaps, mut dropped) = (0, 0);
    for p in s.windows(2) {
        let d = p[1].0 - p[0].0;
        if d > split {
            jumps.push((p[0].0, p[1].0));
        } else if d > GAP_INTERVALS * interval {
            gaps += 1;
            dropped += ((d / interval).round() as usize).saturating_sub(1);
        }
    }
    (jumps, gaps, dropped)
}

impl Grid {
    /// Cleans `raw` and puts it on one grid (see the module's documentation).
    pub fn build(raw: &RawLog, options: &CleanOptions) -> Result<(Grid, CleanReport), CleanError> {
        check_finite("the commanded forward speed", &raw.v_cmd)?;
        check_finite("the commanded yaw rate", &raw.w_cmd)?;
        check_finite("the measured forward speed", &raw.v)?;
        check_finite("the measured yaw rate", &raw.w)?;
        let mut report = CleanReport::default();
        let largest_cmd = |s: &Samples| s.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        // The floor is a share of the largest command; a channel never commanded has none
        // but a tiny one (any motion there stands out).
        let floor_v = (OUTLIER_FLOOR_SHARE * largest_cmd(&raw.v_cmd)).max(1e-3);
        let floor_w = (OUTLIER_FLOOR_SHARE * largest_cmd(&raw.w_cmd)).max(1e-3);
        let mut dups = 0;
        let (v, out_v, th_v, big_v) = prepare_measured(&raw.v, floor_v, &mut dups);
        let (w, out_w, th_w, big_w) = prepare_measured(&raw.w, floor_w, &mut dups);
        report.outliers_v = out_v;
        report.outliers_w = out_w;
        report.outlier_thresholds = (th_v, th_w);
        report.largest_outliers = (big_v, big_w);
        let cmd_pieces = |s: &Samples, dups: &mut usize| -> Vec<Samples> {
            monotone_pieces(s)
                .into_iter()
                .map(|p| {
                    let (p, d) = dedup_times(&p);
                    *dups += d;
                    p
                })
                .collect()
        };
        let vc = cmd_pieces(&raw.v_cmd, &mut dups);
        let wc = cmd_pieces(&raw.w_cmd, &mut dups);
        let wheels: Option<[Vec<Samples>; 2]> = raw.wheels.as_ref().map(|[l, r]| {
            [
                monotone_pieces(l)
                    .iter()
                    .map(|p| dedup_times(p).0)
                    .collect(),
                monotone_pieces(r)
                    .iter()
                    .map(|p| dedup_times(p).0)
                    .collect(),
            ]
        });
        report.duplicate_times = dups;
        let jumps_back = v.pieces.len() - 1;
        let counts = [vc.len(), wc.len(), v.pieces.len(), w.pieces.len()];
        if counts.iter().any(|&c| c != counts[0]) {
            let first = [&v.pieces, &w.pieces, &vc, &wc]
                .iter()
                .filter(|p| p.len() > 1)
                .filter_map(|p| p[1].first().map(|s| s.0))
                .fold(f64::INFINITY, f64::min);
            return Err(CleanError::Clocks {
                cmd: vc.len().max(wc.len()) - 1,
                measured: v.pieces.len().max(w.pieces.len()) - 1,
                first,
            });
        }
        if let Some([l, r]) = &wheels
            && (l.len() != v.pieces.len() || r.len() != v.pieces.len())
        {
            return Err(CleanError::Clocks {
                cmd: vc.len() - 1,
                measured: l.len().max(r.len()) - 1,
                first: f64::NAN,
            });
        }
        report.backward_jumps = jumps_back;
        let all_v: Samples = v.pieces.concat();
        let interval = median_interval(&all_v);
        let all_cmd: Samples = vc.concat();
        report.measured_samples = all_v.len();
        report.measured_interval_s = interval;
        report.command_samples = all_cmd.len();
        report.command_interval_s = median_interval(&all_cmd);
        report.command_longest_gap_s = all_cmd
            .windows(2)
            .map(|p| p[1].0 - p[0].0)
            .fold(0.0, f64::max);
        let dt = interval;
        if dt <= 0.0 {
            return Err(CleanError::TooFew {
                channel: "the measured forward speed (distinct times)",
                count: 1,
            });
        }
        let gap = GAP_INTERVALS * interval;
        let mut grid = Grid {
            dt,
            t: Vec::new(),
            v_cmd: Vec::new(),
            w_cmd: Vec::new(),
            v: Vec::new(),
            w: Vec::new(),
            wheels: wheels.as_ref().map(|_| [Vec::new(), Vec::new()]),
            usable: Vec::new(),
            fresh: Vec::new(),
            rest: Vec::new(),
            cmd_arrived: Vec::new(),
            segment_starts: Vec::new(),
        };
        let warmup = (super::MAX_LATENCY_S / dt).ceil() as usize + 1;
        for piece in 0..v.pieces.len() {
            let (pv, pw) = (&v.pieces[piece], &w.pieces[piece]);
            let (pvc, pwc) = (&vc[piece], &wc[piece]);
            if pv.len() < 2 || pw.is_empty() || pvc.is_empty() || pwc.is_empty() {
                continue;
            }
            let (jumps, gaps, dropped) = jumps_and_gaps(pv, interval);
            report.gaps += gaps;
            report.dropped_messages += dropped;
            report.forward_jumps += jumps.len();
            // The piece's spans between forward jumps, each a segment, from where every
            // channel has begun.
            let begin = pv[0].0.max(pw[0].0).max(pvc[0].0).max(pwc[0].0);
            let end = pv[pv.len() - 1].0.min(pw[pw.len() - 1].0);
            let mut spans = Vec::new();
            let mut from = begin;
            for &(a, b) in &jumps {
                spans.push((from, a));
                from = b;
            }
            spans.push((from, end));
            let (mut jv, mut jw, mut jvc, mut jwc) = (0, 0, 0, 0);
            let mut jl = [0usize, 0];
            for (a, b) in spans {
                if b <= a {
                    continue;
                }
                let n = ((b - a) / dt + 1e-6).floor() as usize + 1;
                if n < 2 {
                    continue;
                }
                let first = grid.t.len();
                grid.segment_starts.push(first);
                for k in 0..n {
                    let t = a + k as f64 * dt;
                    let (vv, fv) = interpolate(pv, &v.tainted[piece], &mut jv, t, gap);
                    let (ww, fw) = interpolate(pw, &w.tainted[piece], &mut jw, t, gap);
                    grid.t.push(t);
                    grid.v.push(vv);
                    grid.w.push(ww);
                    grid.fresh.push(fv && fw);
                    let before = (jvc, jwc);
                    grid.v_cmd.push(held(pvc, &mut jvc, t, dt));
                    grid.w_cmd.push(held(pwc, &mut jwc, t, dt));
                    grid.cmd_arrived.push(k == 0 || (jvc, jwc) != before);
                    if let (Some(out), Some(src)) = (grid.wheels.as_mut(), wheels.as_ref()) {
                        for side in 0..2 {
                            let s = &src[side][piece];
                            let none = vec![false; s.len()];
                            let value = if s.is_empty() {
                                f64::NAN
                            } else {
                                interpolate(s, &none, &mut jl[side], t, gap).0
                            };
                            out[side].push(value);
                        }
                    }
                }
                // Segments after the first: the commands before them are not known.
                let skip = if grid.segment_starts.len() > 1 {
                    warmup
                } else {
                    0
                };
                for k in first..first + n {
                    let last_of_segment = k + 1 == first + n;
                    grid.usable.push(!last_of_segment && k >= first + skip);
                }
            }
        }
        report.segments = grid.segment_starts.len();
        if grid.t.len() < 20 {
            let (cmd_from, cmd_to) = (
                all_cmd.first().map_or(f64::NAN, |s| s.0),
                all_cmd.last().map_or(f64::NAN, |s| s.0),
            );
            let (from, to) = (
                all_v.first().map_or(f64::NAN, |s| s.0),
                all_v.last().map_or(f64::NAN, |s| s.0),
            );
            if cmd_to < from || to < cmd_from {
                return Err(CleanError::NoOverlap {
                    cmd_from,
                    cmd_to,
                    from,
                    to,
                });
            }
            return Err(CleanError::TooFew {
                channel: "the grid (where commands and measurements overlap)",
                count: grid.t.len(),
            });
        }
        grid.rest = rest_points(&grid, options.rest_min_s);
        let mut k = 0;
        while k < grid.t.len() {
            if grid.rest[k] {
                let start = k;
                while k < grid.t.len() && grid.rest[k] {
                    k += 1;
                }
                report.rest_stretches += 1;
                report.rest_s += (k - start) as f64 * dt;
            } else {
                k += 1;
            }
        }
        let n = grid.t.len();
        for k in 0..n {
            let next_ok = k + 1 < n && grid.fresh[k + 1] && !grid.rest[k + 1];
            grid.usable[k] = grid.usable[k] && grid.fresh[k] && !grid.rest[k] && next_ok;
        }
        report.grid_steps = n.saturating_sub(1);
        report.usable_steps = grid.usable.iter().filter(|u| **u).count();
        Ok((grid, report))
    }

    /// A grid of uniform samples with every step usable (a log without problems).
    pub fn uniform(dt: f64, v_cmd: Vec<f64>, w_cmd: Vec<f64>, v: Vec<f64>, w: Vec<f64>) -> Grid {
        let n = v.len();
        Grid {
            dt,
            t: (0..n).map(|k| k as f64 * dt).collect(),
            v_cmd,
            w_cmd,
            v,
            w,
            wheels: None,
            usable: (0..n).map(|k| k + 1 < n).collect(),
            fresh: vec![true; n],
            rest: vec![false; n],
            cmd_arrived: vec![true; n],
            segment_starts: vec![0],
        }
    }

    /// The number of grid points.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The index of the first point of the held-out part: the usable steps before it are
    /// `1 - holdout` of all usable steps (the fit's part), those from it on the rest.
    pub fn split_at(&self, holdout: f64) -> usize {
        let total = self.usable.iter().filter(|u| **u).count();
        let fit = ((1.0 - holdout) * total as f64).round() as usize;
        let mut seen = 0;
        for (k, u) in self.usable.iter().enumerate() {
            if seen >= fit {
                return k;
            }
            if *u {
                seen += 1;
            }
        }
        self.usable.len()
    }

    /// The usable steps before `split` (the fit's part), or from it on (`held_out`).
    pub fn part(&self, split: usize, held_out: bool) -> Vec<bool> {
        self.usable
            .iter()
            .enumerate()
            .map(|(k, u)| *u && ((k >= split) == held_out))
            .collect()
    }
}

/// The grid points in stretches of at least `min_s` with zero commands and the base still.
fn rest_points(grid: &Grid, min_s: f64) -> Vec<bool> {
    let n = grid.t.len();
    let still: Vec<bool> = (0..n)
        .map(|k| {
            grid.v_cmd[k].abs() <= REST_CMD
                && grid.w_cmd[k].abs() <= REST_CMD
                && grid.v[k].abs() <= REST_V
                && grid.w[k].abs() <= REST_W
        })
        .collect();
    let mut out = vec![false; n];
    let mut k = 0;
    while k < n {
        if !still[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < n && still[k] && (k == start || grid.t[k] > grid.t[k - 1]) {
            k += 1;
        }
        let span = grid.t[k - 1] - grid.t[start] + grid.dt;
        if span >= min_s - 1e-9 {
            out[start..k].iter_mut().for_each(|r| *r = true);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tests' sample interval: a power of two, so that every time is exact.
    const DT: f64 = 1.0 / 64.0;

    /// `n` samples every [`DT`] of `f(k)`.
    fn sampled(n: usize, f: impl Fn(usize) -> f64) -> Samples {
        (0..n).map(|k| (k as f64 * DT, f(k))).collect()
    }

    /// A square wave of 128 samples (2 s) high, 128 low.
    fn square(k: usize) -> f64 {
        if (k / 128).is_multiple_of(2) {
            0.4
        } else {
            0.1
        }
    }

    /// A log whose response is a copy of its square-wave command.
    fn raw(n: usize) -> RawLog {
        RawLog {
            v_cmd: sampled(n, square),
            w_cmd: sampled(n, |k| 0.5 * square(k)),
            v: sampled(n, square),
            w: sampled(n, |k| 0.5 * square(k)),
            wheels: None,
        }
    }

    #[test]
    fn the_outlier_rule_drops_spikes_and_keeps_steps_and_ramps() {
        // A ramp, a step and two spikes of 100: only the spikes go.
        let mut x: Vec<f64> = (0..100).map(|k| 0.01 * k as f64).collect();
        x.extend(std::iter::repeat_n(2.0, 50));
        x[30] = 100.0;
        x[120] = -100.0;
        let (bad, threshold) = outliers(&x, 5, 8.0, 0.25);
        assert_eq!(bad, [30, 120]);
        // A monotone run is its own running median: the residuals are 0 but at the spikes,
        // so the floor decides.
        assert_eq!(threshold, 0.25);
    }

    #[test]
    fn a_spike_beside_a_step_is_dropped_alone() {
        // 0.05 up to sample 255, 0.2 from 256, a spike of 97 at 250. In the first pass the
        // window of 255 (250..=260) holds the spike, five 0.05 and five 0.2: its median is
        // 0.2 and 255's residual -0.15, beyond the floor of 0.1. In the second pass its
        // window is itself, 249 and 251..=254 (six 0.05) and 256..=260 (five 0.2): median
        // 0.05, residual 0.
        let mut x: Vec<f64> = (0..400).map(|k| if k < 256 { 0.05 } else { 0.2 }).collect();
        x[250] = 97.0;
        let (bad, threshold) = outliers(&x, 5, 8.0, 0.1);
        assert_eq!(bad, [250]);
        assert_eq!(threshold, 0.1);
    }

    #[test]
    fn the_outlier_threshold_is_eight_robust_deviations_unless_the_floor_is_higher() {
        // -0.01 at even, +0.01 at odd indices, a spike of 0.3 at 21 (odd). A window of 11
        // starting at an odd index holds six +0.01: its median is +0.01, and the window of an
        // even index i (from i - 5, odd) has it, so its residual is -0.02; an odd index's
        // +0.02. The spike replaces a +0.01 by a larger value: no window's median changes.
        // Median |residual| = 0.02 (all but the six end samples 0, 2, 4, 36, 38, 40, whose
        // shorter centred windows hold more of their own sign: residual 0), sigma = 1.4826 * 0.02, threshold 8 sigma = 0.237216; the spike's residual is
        // 0.3 + 0.01 = 0.31. The second pass, without the spike in the windows, gives its
        // neighbours smaller residuals: at most ten more zeros of 40, the median stays 0.02.
        let mut x: Vec<f64> = (0..41)
            .map(|k| if k % 2 == 0 { -0.01 } else { 0.01 })
            .collect();
        x[21] = 0.3;
        let (bad, threshold) = outliers(&x, 5, 8.0, 0.0);
        assert!(
            (threshold - 8.0 * 1.4826 * 0.02).abs() < 1e-12,
            "{threshold}"
        );
        assert_eq!(bad, [21]);
        let (bad, threshold) = outliers(&x, 5, 8.0, 0.5);
        assert!(bad.is_empty());
        assert_eq!(threshold, 0.5);
    }

    #[test]
    fn a_clean_log_is_gridded_whole_and_every_step_usable() {
        let (g, r) = Grid::build(&raw(1000), &CleanOptions::default()).unwrap();
        assert_eq!(g.dt, DT);
        assert_eq!(g.len(), 1000);
        assert_eq!(r.usable_steps, 999);
        assert_eq!(
            (
                r.outliers_v,
                r.outliers_w,
                r.gaps,
                r.segments,
                r.rest_stretches
            ),
            (0, 0, 0, 1, 0)
        );
    }

    #[test]
    fn commands_at_a_lower_rate_are_held_between_messages() {
        let mut log = raw(1000);
        // Commands every 16 samples, each its own time [s].
        log.v_cmd = (0..63)
            .map(|k| (16.0 * k as f64 * DT, 16.0 * k as f64 * DT))
            .collect();
        log.w_cmd = log.v_cmd.clone();
        let (g, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!(r.command_interval_s, 16.0 * DT);
        // At sample 40 the last command is the one of sample 32; at 48 its own.
        assert_eq!(g.v_cmd[40], 32.0 * DT);
        assert_eq!(g.v_cmd[47], 32.0 * DT);
        assert_eq!(g.v_cmd[48], 48.0 * DT);
    }

    #[test]
    fn gaps_drop_their_steps_and_count_the_missing_messages() {
        let mut log = raw(1000);
        // Samples 301 to 309 missing: an interval of 10.
        log.v.retain(|p| !(301.0 * DT..=309.0 * DT).contains(&p.0));
        log.w.retain(|p| !(301.0 * DT..=309.0 * DT).contains(&p.0));
        let (g, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!((r.gaps, r.dropped_messages), (1, 9));
        // The grid points in the gap are interpolated across it, not fresh; the ten steps
        // from 300 to 310 are not usable.
        assert!((301..=309).all(|k| !g.fresh[k]) && g.fresh[300] && g.fresh[310]);
        assert!((g.v[305] - square(305)).abs() < 1e-12);
        assert_eq!(r.usable_steps, 999 - 10);
        assert!(!g.usable[300] && !g.usable[309] && g.usable[299] && g.usable[310]);
    }

    #[test]
    fn a_time_jump_back_splits_the_log_and_a_long_forward_jump_too() {
        let mut log = raw(1000);
        // Every channel's clock goes back 6 s after sample 600 (a simulator reset) ...
        for s in [&mut log.v_cmd, &mut log.w_cmd, &mut log.v, &mut log.w] {
            for p in s.iter_mut().skip(600) {
                p.0 -= 6.0;
            }
        }
        let (g, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!((r.backward_jumps, r.segments), (1, 2));
        assert_eq!(g.segment_starts, [0, 600]);
        // The last step of the first segment and the second's first second (the latency
        // search's reach: 64 intervals and one) are not fitted.
        assert!(!g.usable[599] && g.usable[598]);
        assert!(!g.usable[600..665].iter().any(|u| *u) && g.usable[665]);
        // ... and a measured forward jump of 5 s splits it too.
        let mut log = raw(1000);
        for s in [&mut log.v, &mut log.w] {
            s.retain(|p| !(p.0 > 4.0 && p.0 < 9.0));
        }
        let (_, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!((r.forward_jumps, r.segments, r.gaps), (1, 2, 0));
    }

    #[test]
    fn clocks_that_go_back_at_different_places_are_refused() {
        let mut log = raw(1000);
        for s in [&mut log.v, &mut log.w] {
            for p in s.iter_mut().skip(600) {
                p.0 -= 6.0;
            }
        }
        let e = Grid::build(&log, &CleanOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                CleanError::Clocks {
                    cmd: 0,
                    measured: 1,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("--stamp record"), "{e}");
    }

    #[test]
    fn spikes_in_the_measurements_are_dropped_counted_and_their_steps_left_out() {
        let mut log = raw(1000);
        log.w[250].1 = 97.0;
        log.w[700].1 = -101.0;
        log.v[400].1 = 12.0;
        let (g, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!((r.outliers_v, r.outliers_w), (1, 2));
        assert_eq!(r.largest_outliers, (Some(12.0), Some(-101.0)));
        // The spike's grid point is interpolated from its neighbours, and is not fresh.
        assert_eq!(g.w[250], 0.05);
        assert!(!g.fresh[250] && !g.usable[249] && !g.usable[250] && g.usable[251]);
        assert!(g.w.iter().all(|w| w.abs() < 1.0));
    }

    #[test]
    fn stretches_at_rest_longer_than_a_second_are_left_out() {
        let mut log = raw(1000);
        // Zero commands and a base still for 96 samples (1.5 s) from 128, and for 32 (0.5 s)
        // from 400.
        for s in [&mut log.v_cmd, &mut log.w_cmd, &mut log.v, &mut log.w] {
            for (k, p) in s.iter_mut().enumerate() {
                if (128..224).contains(&k) || (400..432).contains(&k) {
                    p.1 = 0.0;
                }
            }
        }
        let (g, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!(r.rest_stretches, 1);
        assert_eq!(r.rest_s, 1.5);
        assert!(g.rest[128] && g.rest[223] && !g.rest[224] && !g.rest[410]);
        assert!(!g.usable[127] && g.usable[126] && g.usable[224]);
    }

    #[test]
    fn duplicate_times_keep_the_later_sample() {
        let mut log = raw(1000);
        log.v.insert(101, (log.v[100].0, 0.3));
        log.w.insert(101, (log.w[100].0, 0.15));
        let (g, r) = Grid::build(&log, &CleanOptions::default()).unwrap();
        assert_eq!(r.duplicate_times, 2);
        assert_eq!((g.v[100], g.w[100]), (0.3, 0.15));
        assert_eq!(g.len(), 1000);
    }

    #[test]
    fn the_held_out_part_is_the_last_share_of_the_usable_steps() {
        let g = Grid::uniform(
            0.1,
            vec![0.0; 101],
            vec![0.0; 101],
            vec![0.0; 101],
            vec![0.0; 101],
        );
        let split = g.split_at(0.3);
        assert_eq!(split, 70);
        let (fit, held) = (g.part(split, false), g.part(split, true));
        assert_eq!(fit.iter().filter(|u| **u).count(), 70);
        assert_eq!(held.iter().filter(|u| **u).count(), 30);
        assert!(fit[69] && !fit[70] && held[70] && !held[69]);
    }
}
