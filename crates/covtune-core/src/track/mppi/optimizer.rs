//! Nav2 MPPI's `Optimizer` (`src/optimizer.cpp`), `NoiseGenerator` (`src/noise_generator.cpp`)
//! and `DiffDriveMotionModel` (`include/nav2_mppi_controller/motion_models.hpp`), in single
//! precision as Nav2 computes them.
//!
//! The batch is laid out trajectory by trajectory: each trajectory's row holds its controls,
//! velocities and poses as seven contiguous arrays of `time_steps` floats (`cvx`, `cwz`, `vx`,
//! `wz`, `x`, `y`, `yaw`), so that rayon hands whole trajectories to its threads. Every
//! trajectory is rolled out and scored from its own inputs alone, and every reduction over the
//! batch (the softmax, the weighted mean, the furthest reached path point) runs serially in
//! trajectory order, so a cycle is bit-identical whatever the number of threads.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::critics::{CRITICS, Critic, Critics, Prepared, Rollout, Scene, Scores};
use super::utils::{Control, savitzky_golay_filter};

/// The optimizer's settings in the precision Nav2 keeps them (`OptimizerSettings`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Trajectories sampled per iteration.
    pub batch_size: usize,
    /// Steps per trajectory.
    pub time_steps: usize,
    /// Iterations per cycle.
    pub iteration_count: usize,
    /// Step of the trajectories \[s\].
    pub model_dt: f32,
    /// Softmax temperature \[cost units\].
    pub temperature: f32,
    /// Control cost weight \[cost units\].
    pub gamma: f32,
    /// Largest forward speed \[m/s\].
    pub vx_max: f32,
    /// Smallest forward speed (negative: reversing) \[m/s\].
    pub vx_min: f32,
    /// Largest yaw rate magnitude \[rad/s\].
    pub wz_max: f32,
    /// Largest acceleration (made positive) \[m/s^2\].
    pub ax_max: f32,
    /// Largest deceleration (made negative) \[m/s^2\].
    pub ax_min: f32,
    /// Largest angular acceleration \[rad/s^2\].
    pub az_max: f32,
    /// The control cost's forward-speed standard deviation \[m/s\].
    pub vx_std: f32,
    /// The control cost's yaw-rate standard deviation \[rad/s\].
    pub wz_std: f32,
    /// Soft resets before a failed cycle is an error.
    pub retry_attempt_limit: usize,
    /// New noise for every iteration rather than at resets only.
    pub regenerate_noises: bool,
    /// The sequence moves on by one step each cycle (the controller period equals `model_dt`).
    pub shift_control_sequence: bool,
}

/// The robot's state at the start of a cycle, in the precision Nav2 rolls out from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Start {
    /// Position (map frame) \[m\].
    pub x: f32,
    /// See `x` \[m\].
    pub y: f32,
    /// Yaw in (-pi, pi] \[rad\].
    pub yaw: f32,
    /// Measured forward speed \[m/s\].
    pub vx: f32,
    /// Measured yaw rate \[rad/s\].
    pub wz: f32,
}

/// Quantities per trajectory row.
const ROW: usize = 7;

/// The noise: one ChaCha8 stream per generation (`set_stream`), each trajectory's draws in
/// its own region of it (2^40 words apart), so generating them in parallel gives the draws
/// of the serial loop.
#[derive(Clone, Debug)]
struct Noise {
    base: ChaCha8Rng,
    zig: Ziggurat,
    /// Nav2 samples with the standard deviations of its construction.
    std_vx: f32,
    std_wz: f32,
    generation: u64,
    stale: bool,
    /// Rows of `2 * time_steps`: forward-speed noise, then yaw-rate noise.
    rows: Vec<f32>,
    /// Test hook: noise of zeros.
    zero: bool,
}

/// Words of the stream set aside for each trajectory's draws.
const WORDS_PER_TRAJECTORY: u128 = 1 << 40;

impl Noise {
    fn new(seed: u64, std_vx: f32, std_wz: f32) -> Self {
        Self {
            base: ChaCha8Rng::seed_from_u64(seed),
            zig: Ziggurat::new(),
            std_vx,
            std_wz,
            generation: 0,
            stale: true,
            rows: Vec::new(),
            zero: false,
        }
    }

    /// Makes the requested generation if one is pending (Nav2's `generateNoisedControls`).
    fn refresh(&mut self, n: usize, t: usize) {
        if !self.stale && self.rows.len() == n * 2 * t {
            return;
        }
        self.stale = false;
        self.generation += 1;
        self.rows.clear();
        self.rows.resize(n * 2 * t, 0.0);
        if self.zero || t == 0 {
            return;
        }
        let (base, zig, generation) = (&self.base, &self.zig, self.generation);
        let (sx, sw) = (self.std_vx, self.std_wz);
        self.rows
            .par_chunks_mut(2 * t)
            .enumerate()
            .with_min_len(16)
            .for_each(|(k, row)| {
                let mut rng = base.clone();
                rng.set_stream(generation);
                rng.set_word_pos(k as u128 * WORDS_PER_TRAJECTORY);
                let (vx, wz) = row.split_at_mut(t);
                vx.iter_mut().for_each(|v| *v = sx * zig.sample(&mut rng));
                wz.iter_mut().for_each(|w| *w = sw * zig.sample(&mut rng));
            });
    }
}

/// Marsaglia and Tsang's ziggurat for standard normals ("The Ziggurat Method for Generating
/// Random Variables", J. Stat. Softw. 2000, `RNOR` with 128 boxes), its tables in single
/// precision: one 32-bit word per sample 98.8 % of the time.
#[derive(Clone, Debug)]
pub struct Ziggurat {
    kn: [u32; 128],
    wn: [f32; 128],
    fn_: [f32; 128],
}

impl Default for Ziggurat {
    fn default() -> Self {
        Self::new()
    }
}

impl Ziggurat {
    /// The start of the tail \[standard deviations\].
    const R: f64 = 3.442619855899;

    /// The tables (`zigset`).
    pub fn new() -> Self {
        let m1 = 2147483648.0f64;
        let vn = 9.91256303526217e-3f64;
        let mut dn = Self::R;
        let mut tn = dn;
        let q = vn / (-0.5 * dn * dn).exp();
        let mut kn = [0u32; 128];
        let mut wn = [0f32; 128];
        let mut fn_ = [0f32; 128];
        kn[0] = ((dn / q) * m1) as u32;
        kn[1] = 0;
        wn[0] = (q / m1) as f32;
        wn[127] = (dn / m1) as f32;
        fn_[0] = 1.0;
        fn_[127] = (-0.5 * dn * dn).exp() as f32;
        for i in (1..=126).rev() {
            dn = (-2.0 * (vn / dn + (-0.5 * dn * dn).exp()).ln()).sqrt();
            kn[i + 1] = ((dn / tn) * m1) as u32;
            tn = dn;
            fn_[i] = (-0.5 * dn * dn).exp() as f32;
            wn[i] = (dn / m1) as f32;
        }
        Self { kn, wn, fn_ }
    }

    /// A uniform in (0, 1) from one word.
    fn uni(rng: &mut ChaCha8Rng) -> f32 {
        ((rng.next_u32() >> 8) as f32 + 0.5) * (1.0 / (1u32 << 24) as f32)
    }

    /// One standard normal sample.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> f32 {
        loop {
            let hz = rng.next_u32() as i32;
            let iz = (hz & 127) as usize;
            if hz.unsigned_abs() < self.kn[iz] {
                return hz as f32 * self.wn[iz];
            }
            let x = hz as f32 * self.wn[iz];
            if iz == 0 {
                // The tail beyond R.
                loop {
                    let x = -Self::uni(rng).ln() * (1.0 / Self::R as f32);
                    let y = -Self::uni(rng).ln();
                    if y + y >= x * x {
                        let r = Self::R as f32;
                        return if hz > 0 { r + x } else { -r - x };
                    }
                }
            }
            let f = self.fn_[iz] + Self::uni(rng) * (self.fn_[iz - 1] - self.fn_[iz]);
            if f < (-0.5 * x * x).exp() {
                return x;
            }
        }
    }
}

/// The clamp Nav2's motion model applies: `cwiseMax(lo).cwiseMin(hi)`.
fn clamp_max_min(v: f32, lo: f32, hi: f32) -> f32 {
    v.max(lo).min(hi)
}

/// `utils::clamp(lower, upper, input)`: `min(upper, max(input, lower))`.
fn nav2_clamp(lower: f32, upper: f32, input: f32) -> f32 {
    upper.min(input.max(lower))
}

/// One trajectory: the noised controls, the DiffDrive model's `predict` (each control bounded
/// by the acceleration limits around the velocity before it, which it then becomes), and the
/// integration of the poses (`integrateStateVelocities`).
#[allow(clippy::too_many_arguments)]
fn roll_out(
    s: &Settings,
    start: Start,
    seq_vx: &[f32],
    seq_wz: &[f32],
    noise: &[f32],
    row: &mut [f32],
) {
    let t = seq_vx.len();
    let (cvx, rest) = row.split_at_mut(t);
    let (cwz, rest) = rest.split_at_mut(t);
    let (vx, rest) = rest.split_at_mut(t);
    let (wz, rest) = rest.split_at_mut(t);
    let (x, rest) = rest.split_at_mut(t);
    let (y, yaw) = rest.split_at_mut(t);
    let (noise_vx, noise_wz) = noise.split_at(t);
    for j in 0..t {
        cvx[j] = noise_vx[j] + seq_vx[j];
        cwz[j] = noise_wz[j] + seq_wz[j];
    }
    predict(s, start, cvx, cwz, vx, wz);
    integrate(s.model_dt, start, vx, wz, x, y, yaw);
}

/// `MotionModel::predict`: `vx[0]`, `wz[0]` the measured speeds; then each control bounded by
/// the acceleration limits from the velocity before it (for a forward speed, deceleration
/// toward zero is limited by `ax_min` and acceleration away from it by `ax_max`, mirrored when
/// reversing), and the next velocity that control. The last control is not bounded. Speed
/// limits are not applied here (ConstraintCritic scores them).
fn predict(
    s: &Settings,
    start: Start,
    cvx: &mut [f32],
    cwz: &mut [f32],
    vx: &mut [f32],
    wz: &mut [f32],
) {
    let max_delta_vx = s.model_dt * s.ax_max;
    let min_delta_vx = s.model_dt * s.ax_min;
    let max_delta_wz = s.model_dt * s.az_max;
    vx[0] = start.vx;
    wz[0] = start.wz;
    for i in 1..vx.len() {
        let pv = vx[i - 1];
        let (lo, hi) = if pv > 0.0 {
            (pv + min_delta_vx, pv + max_delta_vx)
        } else {
            (pv - max_delta_vx, pv - min_delta_vx)
        };
        cvx[i - 1] = clamp_max_min(cvx[i - 1], lo, hi);
        vx[i] = cvx[i - 1];
        let pw = wz[i - 1];
        cwz[i - 1] = clamp_max_min(cwz[i - 1], pw - max_delta_wz, pw + max_delta_wz);
        wz[i] = cwz[i - 1];
    }
}

/// `integrateStateVelocities`: the yaws the cumulative sums of `wz * dt` from the start's;
/// each position step `vx * cos/sin(yaw)` with the yaw *before* the step (the start's for the
/// first), times `dt`, summed from the start's position.
pub fn integrate(
    dt: f32,
    start: Start,
    vx: &[f32],
    wz: &[f32],
    x: &mut [f32],
    y: &mut [f32],
    yaw: &mut [f32],
) {
    let mut last_yaw = start.yaw;
    for (w, out) in wz.iter().zip(yaw.iter_mut()) {
        last_yaw += w * dt;
        *out = last_yaw;
    }
    let (mut last_x, mut last_y) = (start.x, start.y);
    let (mut s, mut c) = start.yaw.sin_cos();
    for i in 0..vx.len() {
        if i > 0 {
            (s, c) = yaw[i - 1].sin_cos();
        }
        let dx = vx[i] * c;
        let dy = vx[i] * s;
        last_x += dx * dt;
        last_y += dy * dt;
        x[i] = last_x;
        y[i] = last_y;
    }
}

/// The optimizer's state between cycles: the control sequence, the filter's history, the
/// noise and the last batch.
#[derive(Clone, Debug)]
pub struct Optimizer {
    /// The settings in force.
    pub s: Settings,
    noise: Noise,
    /// The optimal control sequence: forward speed per step \[m/s\].
    pub seq_vx: Vec<f32>,
    /// The optimal control sequence: yaw rate per step \[rad/s\].
    pub seq_wz: Vec<f32>,
    /// The Savitzky-Golay filter's last four commands, oldest first.
    pub history: [Control; 4],
    /// Rows of `7 * time_steps` (see the module doc).
    rows: Vec<f32>,
    /// Each trajectory's cost.
    pub costs: Vec<f32>,
    /// Each trajectory's critic terms in the last scored iteration.
    pub scores: Vec<Scores>,
    /// The batch-wide scoring data of the last scored iteration.
    pub prepared: Prepared,
    /// The smallest ObstaclesCritic repulsion of the last scored iteration.
    pub min_repulsive: f32,
    /// The softmax weights of the last iteration.
    pub weights: Vec<f32>,
}

impl Optimizer {
    /// An optimizer with `s`, sampling with the standard deviations `std_vx`, `std_wz` from
    /// the stream of `seed` (Nav2's `initialize`, then `reset`).
    pub fn new(s: Settings, seed: u64) -> Self {
        let mut o = Self {
            noise: Noise::new(seed, s.vx_std, s.wz_std),
            s,
            seq_vx: Vec::new(),
            seq_wz: Vec::new(),
            history: [Control::default(); 4],
            rows: Vec::new(),
            costs: Vec::new(),
            scores: Vec::new(),
            prepared: Prepared::default(),
            min_repulsive: 0.0,
            weights: Vec::new(),
        };
        o.reset();
        o
    }

    /// Test hook: zero noise from now on.
    #[cfg(test)]
    pub fn zero_noise(&mut self) {
        self.noise.zero = true;
        self.noise.stale = true;
    }

    /// Nav2's `reset`: the batch, the sequence, the history and the costs zeroed, and new
    /// noise requested.
    pub fn reset(&mut self) {
        let (n, t) = (self.s.batch_size, self.s.time_steps);
        self.rows.clear();
        self.rows.resize(n * ROW * t, 0.0);
        self.seq_vx = vec![0.0; t];
        self.seq_wz = vec![0.0; t];
        self.history = [Control::default(); 4];
        self.costs.clear();
        self.costs.resize(n, 0.0);
        self.scores.clear();
        self.scores.resize(n, Scores::default());
        self.weights.clear();
        self.noise.stale = true;
    }

    /// Trajectory `k`'s row as the critics read it.
    pub fn rollout(&self, k: usize) -> Rollout<'_> {
        let t = self.s.time_steps;
        let row = &self.rows[k * ROW * t..(k + 1) * ROW * t];
        Rollout {
            vx: &row[2 * t..3 * t],
            wz: &row[3 * t..4 * t],
            x: &row[4 * t..5 * t],
            y: &row[5 * t..6 * t],
            yaw: &row[6 * t..7 * t],
        }
    }

    /// Trajectory `k`'s noised (and acceleration-bounded) controls `cvx`, `cwz`.
    pub fn controls(&self, k: usize) -> (&[f32], &[f32]) {
        let t = self.s.time_steps;
        let row = &self.rows[k * ROW * t..(k + 1) * ROW * t];
        (&row[..t], &row[t..2 * t])
    }

    /// Nav2's `generateNoisedTrajectories`: the noised controls, the velocities and the poses
    /// of every trajectory from `start`.
    pub fn generate_noised_trajectories(&mut self, start: Start) {
        let (n, t) = (self.s.batch_size, self.s.time_steps);
        self.noise.refresh(n, t);
        if self.s.regenerate_noises {
            // generateNextNoises: the next iteration samples anew.
            self.noise.stale = true;
        }
        if t == 0 {
            return;
        }
        let s = self.s;
        let (seq_vx, seq_wz, noise) = (&self.seq_vx, &self.seq_wz, &self.noise.rows);
        self.rows
            .par_chunks_mut(ROW * t)
            .zip(noise.par_chunks(2 * t))
            .with_min_len(16)
            .for_each(|(row, noise)| roll_out(&s, start, seq_vx, seq_wz, noise, row));
    }

    /// The critics' scores of the batch, added to the costs in the critics' order; whether
    /// every trajectory collides (Nav2's `fail_flag`).
    pub fn score(&mut self, scene: &Scene, critics: &Critics) -> bool {
        let n = self.s.batch_size;
        let t = self.s.time_steps;
        if t == 0 || n == 0 {
            return false;
        }
        let last = |k: usize, q: usize| self.rows[k * ROW * t + q * t + t - 1];
        self.prepared = critics.prepare(
            scene,
            (0..n).map(|k| last(k, 4)),
            (0..n).map(|k| last(k, 5)),
        );
        let this = &*self;
        let scores: Vec<Scores> = (0..n)
            .into_par_iter()
            .with_min_len(16)
            .map(|k| critics.score(scene, &this.prepared, &this.rollout(k)))
            .collect();
        self.scores = scores;
        let active = self.prepared.active;
        let obstacles = Critic::Obstacles as usize;
        let cost = Critic::Cost as usize;
        // CostCritic fails the cycle when every trajectory collides; the critics after it do
        // not run then. ObstaclesCritic likewise.
        let cost_fails = active[cost] && self.scores.iter().all(|s| s.cost_collides);
        let obstacles_fails =
            !cost_fails && active[obstacles] && self.scores.iter().all(|s| s.obstacles_collide);
        self.min_repulsive = self
            .scores
            .iter()
            .map(|s| s.obstacles.repulsive)
            .fold(f32::INFINITY, f32::min);
        let upto = if cost_fails {
            cost + 1
        } else if obstacles_fails {
            obstacles + 1
        } else {
            CRITICS
        };
        for (k, s) in self.scores.iter_mut().enumerate() {
            if active[obstacles] {
                s.terms[obstacles] = critics.obstacles_term(s.obstacles, self.min_repulsive, t);
            }
            for (i, term) in s.terms.iter_mut().enumerate() {
                if i >= upto {
                    *term = 0.0;
                }
            }
            let mut c = self.costs[k];
            for (i, term) in s.terms.iter().enumerate() {
                if active[i] {
                    c += term;
                }
            }
            self.costs[k] = c;
        }
        cost_fails || obstacles_fails
    }

    /// Nav2's `updateControlSequence`: the control cost `gamma / std^2 * sum(u * (c - u))`
    /// (`c` the trajectory's bounded noised control, `u` the sequence) added to each cost, the
    /// softmax of the costs at `temperature`, the sequence the weighted mean of the
    /// trajectories' controls, then bounded ([`Optimizer::apply_control_sequence_constraints`]).
    pub fn update_control_sequence(&mut self) {
        let (n, t) = (self.s.batch_size, self.s.time_steps);
        if n == 0 || t == 0 {
            return;
        }
        let s = self.s;
        let gamma_vx = s.gamma / (s.vx_std * s.vx_std);
        let gamma_wz = s.gamma / (s.wz_std * s.wz_std);
        let (seq_vx, seq_wz, rows) = (&self.seq_vx, &self.seq_wz, &self.rows);
        self.costs
            .par_iter_mut()
            .enumerate()
            .with_min_len(64)
            .for_each(|(k, cost)| {
                let row = &rows[k * ROW * t..(k + 1) * ROW * t];
                let (cvx, cwz) = (&row[..t], &row[t..2 * t]);
                let sum_vx: f32 = cvx.iter().zip(seq_vx).map(|(c, u)| (c - u) * u).sum();
                *cost += gamma_vx * sum_vx;
                if s.wz_std > 0.0 {
                    let sum_wz: f32 = cwz.iter().zip(seq_wz).map(|(c, u)| (c - u) * u).sum();
                    *cost += gamma_wz * sum_wz;
                }
            });
        let min = self.costs.iter().copied().fold(f32::INFINITY, f32::min);
        let inv_temp = 1.0 / s.temperature;
        self.weights.clear();
        self.weights
            .extend(self.costs.iter().map(|c| (-inv_temp * (c - min)).exp()));
        let sum: f32 = self.weights.iter().sum();
        self.weights.iter_mut().for_each(|w| *w /= sum);
        let mut vx = vec![0.0f32; t];
        let mut wz = vec![0.0f32; t];
        for (k, w) in self.weights.iter().enumerate() {
            let row = &rows[k * ROW * t..(k + 1) * ROW * t];
            for j in 0..t {
                vx[j] += row[j] * w;
                wz[j] += row[t + j] * w;
            }
        }
        self.seq_vx = vx;
        self.seq_wz = wz;
        self.apply_control_sequence_constraints();
    }

    /// Nav2's `applyControlSequenceConstraints`: each control clamped to the speed limits,
    /// then to the acceleration limits from the one before it (the first only to the speed
    /// limits).
    pub fn apply_control_sequence_constraints(&mut self) {
        let s = &self.s;
        if self.seq_vx.is_empty() {
            return;
        }
        let max_delta_vx = s.model_dt * s.ax_max;
        let min_delta_vx = s.model_dt * s.ax_min;
        let max_delta_wz = s.model_dt * s.az_max;
        let mut vx_last = nav2_clamp(s.vx_min, s.vx_max, self.seq_vx[0]);
        let mut wz_last = nav2_clamp(-s.wz_max, s.wz_max, self.seq_wz[0]);
        self.seq_vx[0] = vx_last;
        self.seq_wz[0] = wz_last;
        for i in 1..self.seq_vx.len() {
            let mut v = nav2_clamp(s.vx_min, s.vx_max, self.seq_vx[i]);
            v = if vx_last > 0.0 {
                nav2_clamp(vx_last + min_delta_vx, vx_last + max_delta_vx, v)
            } else {
                nav2_clamp(vx_last - max_delta_vx, vx_last - min_delta_vx, v)
            };
            self.seq_vx[i] = v;
            vx_last = v;
            let mut w = nav2_clamp(-s.wz_max, s.wz_max, self.seq_wz[i]);
            w = nav2_clamp(wz_last - max_delta_wz, wz_last + max_delta_wz, w);
            self.seq_wz[i] = w;
            wz_last = w;
        }
    }

    /// Nav2's `shiftControlSequence`: every control one step earlier, the last repeated.
    pub fn shift_control_sequence(&mut self) {
        for seq in [&mut self.seq_vx, &mut self.seq_wz] {
            let n = seq.len();
            if n >= 2 {
                seq.copy_within(1.., 0);
                seq[n - 1] = seq[n - 2];
            }
        }
    }

    /// One cycle of Nav2's `evalControl` up to the command: `iteration_count` iterations of
    /// rollouts, scoring and update, with Nav2's fallback on a cycle where every trajectory
    /// collides (reset and retry, up to `retry_attempt_limit` times; as in Nav2 the failure
    /// flag is not cleared for the retries, whose critics therefore do not run, so a failed
    /// cycle ends in an error); then the Savitzky-Golay filter, the command at the sequence's
    /// offset, and the shift. `Err` carries the number of soft resets.
    pub fn eval_control(
        &mut self,
        start: Start,
        scene: &Scene,
        critics: &Critics,
    ) -> Result<(f32, f32), usize> {
        self.costs.iter_mut().for_each(|c| *c = 0.0);
        let mut fail = false;
        let mut resets = 0;
        loop {
            for _ in 0..self.s.iteration_count {
                self.generate_noised_trajectories(start);
                if !fail {
                    fail = self.score(scene, critics);
                }
                self.update_control_sequence();
            }
            if !fail {
                break;
            }
            self.reset();
            resets += 1;
            if resets > self.s.retry_attempt_limit {
                return Err(resets);
            }
        }
        let offset = usize::from(self.s.shift_control_sequence);
        savitzky_golay_filter(
            &mut self.seq_vx,
            &mut self.seq_wz,
            &mut self.history,
            offset,
        );
        let cmd = (
            self.seq_vx.get(offset).copied().unwrap_or(0.0),
            self.seq_wz.get(offset).copied().unwrap_or(0.0),
        );
        if self.s.shift_control_sequence {
            self.shift_control_sequence();
        }
        Ok(cmd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(n: usize, t: usize) -> Settings {
        Settings {
            batch_size: n,
            time_steps: t,
            iteration_count: 1,
            model_dt: 0.05,
            temperature: 0.3,
            gamma: 0.015,
            vx_max: 0.5,
            vx_min: -0.35,
            wz_max: 1.9,
            ax_max: 3.0,
            ax_min: -3.0,
            az_max: 3.5,
            vx_std: 0.2,
            wz_std: 0.4,
            retry_attempt_limit: 1,
            regenerate_noises: false,
            shift_control_sequence: true,
        }
    }

    #[test]
    fn predict_with_no_time_step_copies_the_controls() {
        // Nav2's MotionModelTests.DiffDriveTest: an uninitialised model (dt 0, no
        // acceleration) with controls 10 and 1 and speeds 10 and 1: the velocities become
        // the controls.
        let s = Settings {
            model_dt: 0.0,
            ..settings(1, 50)
        };
        let mut cvx = vec![10.0f32; 50];
        let mut cwz = vec![1.0f32; 50];
        let (mut vx, mut wz) = (vec![0.0; 50], vec![0.0; 50]);
        let start = Start {
            vx: 10.0,
            wz: 1.0,
            ..Start::default()
        };
        predict(&s, start, &mut cvx, &mut cwz, &mut vx, &mut wz);
        assert_eq!(vx, cvx);
        assert_eq!(wz, cwz);
    }

    #[test]
    fn predict_bounds_each_control_by_the_acceleration_from_the_velocity_before() {
        // Nav2's OptimizerTests.updateStateVelocitiesTests (DiffDrive part): speeds 5 and 6,
        // controls 0.75 and 0.1, ax 3 / -3, az 3.5, dt 0.05.
        let s = settings(1, 50);
        let mut cvx = vec![0.75f32; 50];
        let mut cwz = vec![0.1f32; 50];
        let (mut vx, mut wz) = (vec![0.0; 50], vec![0.0; 50]);
        let start = Start {
            vx: 5.0,
            wz: 6.0,
            ..Start::default()
        };
        predict(&s, start, &mut cvx, &mut cwz, &mut vx, &mut wz);
        assert_eq!((vx[0], wz[0]), (5.0, 6.0));
        // std::clamp(0.75, 5 - 0.15, 5 + 0.15) = 4.85; std::clamp(0.1, 6 - 0.175, ...) = 5.825.
        assert!((vx[1] - 4.85).abs() < 1e-6, "{}", vx[1]);
        assert!((wz[1] - 5.825).abs() < 1e-6, "{}", wz[1]);
        // Reversing: speed -5, control -0.75: clamp(-0.75, -5 - 0.15... by Nav2's mirrored
        // bounds (pv - max, pv - min) = (-5.15, -4.85): -4.85.
        let mut cvx = vec![-0.75f32; 50];
        let mut cwz = vec![-0.1f32; 50];
        let start = Start {
            vx: -5.0,
            wz: -6.0,
            ..Start::default()
        };
        predict(&s, start, &mut cvx, &mut cwz, &mut vx, &mut wz);
        assert!((vx[1] + 4.85).abs() < 1e-6, "{}", vx[1]);
        assert!((wz[1] + 5.825).abs() < 1e-6, "{}", wz[1]);
    }

    #[test]
    fn integration_moves_along_the_yaw_before_each_step() {
        // Nav2's OptimizerTests.integrateStateVelocitiesTests (model_dt 0.1): vx 0.1 but 0
        // at step 0, no rotation: x_i = 0.01 i.
        let t = 50;
        let mut vx = vec![0.1f32; t];
        vx[0] = 0.0;
        let wz = vec![0.0f32; t];
        let (mut x, mut y, mut yaw) = (vec![0.0; t], vec![0.0; t], vec![0.0; t]);
        integrate(0.1, Start::default(), &vx, &wz, &mut x, &mut y, &mut yaw);
        for i in 0..t {
            assert!((x[i] - i as f32 * 0.01).abs() < 1e-3);
            assert_eq!((y[i], yaw[i]), (0.0, 0.0));
        }
        // With wz 0.2 (0 at step 0): step i moves along the yaw after step i - 1,
        // 0.02 (i - 1).
        let mut wz = vec![0.2f32; t];
        wz[0] = 0.0;
        integrate(0.1, Start::default(), &vx, &wz, &mut x, &mut y, &mut yaw);
        let (mut ex, mut ey) = (0.0f32, 0.0f32);
        for i in 1..t {
            ex += (0.1 * (0.2f32 * 0.1 * (i - 1) as f32).cos()) * 0.1;
            ey += (0.1 * (0.2f32 * 0.1 * (i - 1) as f32).sin()) * 0.1;
            assert!((x[i] - ex).abs() < 1e-6, "step {i}");
            assert!((y[i] - ey).abs() < 1e-6, "step {i}");
        }
    }

    #[test]
    fn the_sequence_is_clamped_to_the_speed_limits() {
        // Nav2's OptimizerTests.applyControlSequenceConstraintsTests (vx 1 / -1, wz 2).
        let s = Settings {
            vx_max: 1.0,
            vx_min: -1.0,
            wz_max: 2.0,
            ..settings(1, 50)
        };
        let mut o = Optimizer::new(s, 0);
        for (v, w, want_v, want_w) in [
            (1.0, 2.0, 1.0, 2.0),
            (5.0, 5.0, 1.0, 2.0),
            (-5.0, -5.0, -1.0, -2.0),
        ] {
            o.seq_vx = vec![v; 50];
            o.seq_wz = vec![w; 50];
            o.apply_control_sequence_constraints();
            assert!(o.seq_vx.iter().all(|&x| x == want_v), "{:?}", o.seq_vx);
            assert!(o.seq_wz.iter().all(|&x| x == want_w), "{:?}", o.seq_wz);
        }
        // And to the accelerations: 0 -> 1 in steps of ax_max * dt = 0.15.
        o.seq_vx = vec![0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        o.seq_wz = vec![0.0; 8];
        o.apply_control_sequence_constraints();
        let want = [0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1.0];
        for (got, want) in o.seq_vx.iter().zip(want) {
            assert!((got - want).abs() < 1e-6, "{:?}", o.seq_vx);
        }
    }

    #[test]
    fn the_shift_moves_the_sequence_one_step_earlier() {
        // Nav2's OptimizerTests.shiftControlSequenceTests.
        let mut o = Optimizer::new(settings(1, 100), 0);
        o.seq_vx[..3].copy_from_slice(&[9999.0, 6.0, 888.0]);
        o.seq_wz[..3].copy_from_slice(&[9999.0, 6.0, 888.0]);
        o.seq_vx[99] = 7.0;
        o.shift_control_sequence();
        assert_eq!(&o.seq_vx[..3], &[6.0, 888.0, 0.0]);
        assert_eq!(&o.seq_wz[..3], &[6.0, 888.0, 0.0]);
        assert_eq!(&o.seq_vx[98..], &[7.0, 7.0]);
    }

    #[test]
    fn reset_zeroes_the_sequence_history_and_costs() {
        // Nav2's OptimizerTests.resetTests.
        let mut o = Optimizer::new(settings(10, 20), 0);
        o.seq_vx.fill(342.0);
        o.history[0] = Control {
            vx: 43.0,
            wz: 32432.0,
        };
        o.costs.fill(5.32);
        o.generate_noised_trajectories(Start::default());
        o.reset();
        assert!(o.seq_vx.iter().all(|&v| v == 0.0));
        assert_eq!(o.history[0], Control::default());
        assert!(o.costs.iter().all(|&c| c == 0.0));
        assert!(o.rollout(3).x.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn noise_is_centred_on_the_sequence_with_its_deviation() {
        // Nav2's NoiseGeneratorTest: noised controls within 0.3 of the sequence (0 and 9
        // there); here the sample moments of 200 x 50 draws.
        let mut o = Optimizer::new(settings(200, 50), 7);
        o.seq_vx.fill(0.25);
        o.generate_noised_trajectories(Start::default());
        let (mut sum, mut sum2, mut count) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..200 {
            // The last control is not bounded by the acceleration limits.
            let c = f64::from(o.controls(k).0[49]);
            sum += c;
            sum2 += c * c;
            count += 1.0;
        }
        let mean = sum / count;
        let sd = (sum2 / count - mean * mean).sqrt();
        assert!((mean - 0.25).abs() < 0.05, "mean {mean}");
        assert!((sd - 0.2).abs() < 0.04, "sd {sd}");
    }

    #[test]
    fn the_ziggurat_gives_standard_normals() {
        let zig = Ziggurat::new();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 200_000;
        let (mut sum, mut sum2, mut sum4, mut beyond2) = (0.0f64, 0.0f64, 0.0f64, 0usize);
        for _ in 0..n {
            let z = f64::from(zig.sample(&mut rng));
            assert!(z.is_finite());
            sum += z;
            sum2 += z * z;
            sum4 += z.powi(4);
            beyond2 += usize::from(z.abs() > 2.0);
        }
        let n = n as f64;
        assert!((sum / n).abs() < 0.01, "mean {}", sum / n);
        assert!((sum2 / n - 1.0).abs() < 0.015, "variance {}", sum2 / n);
        // Fourth moment 3; P(|z| > 2) = 0.0455.
        assert!((sum4 / n - 3.0).abs() < 0.1, "kurtosis {}", sum4 / n);
        assert!(
            (beyond2 as f64 / n - 0.0455).abs() < 0.002,
            "{}",
            beyond2 as f64 / n
        );
    }

    #[test]
    fn with_zero_noise_the_sequence_stays() {
        // Every rollout is the sequence itself: equal costs, equal weights, the mean of equal
        // controls is the sequence (feasible, so the constraints leave it).
        let mut o = Optimizer::new(settings(50, 30), 1);
        o.zero_noise();
        let seq: Vec<f32> = (0..30).map(|i| 0.01 * i as f32).collect();
        o.seq_vx = seq.clone();
        o.seq_wz = vec![0.1; 30];
        let start = Start {
            vx: 0.0,
            wz: 0.1,
            ..Start::default()
        };
        o.generate_noised_trajectories(start);
        o.update_control_sequence();
        for (a, b) in o.seq_vx.iter().zip(&seq) {
            assert!((a - b).abs() < 1e-6, "{:?}", o.seq_vx);
        }
        assert!(o.seq_wz.iter().all(|w| (w - 0.1).abs() < 1e-6));
    }

    #[test]
    fn softmax_weights_sum_to_one_and_favour_low_costs() {
        let mut o = Optimizer::new(settings(100, 20), 2);
        o.generate_noised_trajectories(Start::default());
        for (k, c) in o.costs.iter_mut().enumerate() {
            *c = k as f32 * 0.1;
        }
        o.update_control_sequence();
        let sum: f32 = o.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        // The control cost is the same order for all (the sequence is zero: no control cost at
        // all), so the weights fall with k: exp(-0.1 / 0.3) per step.
        for w in o.weights.windows(2) {
            assert!(w[1] < w[0]);
            assert!((w[1] / w[0] - (-0.1f32 / 0.3).exp()).abs() < 1e-4);
        }
    }

    #[test]
    fn every_rollout_keeps_the_acceleration_limits() {
        let mut o = Optimizer::new(settings(300, 56), 5);
        o.seq_vx.fill(0.4);
        o.seq_wz.fill(-0.5);
        let start = Start {
            vx: 0.3,
            wz: 0.2,
            ..Start::default()
        };
        o.generate_noised_trajectories(start);
        let s = o.s;
        let (dv, dvn, dw) = (
            s.model_dt * s.ax_max,
            s.model_dt * s.ax_min,
            s.model_dt * s.az_max,
        );
        for k in 0..300 {
            let r = o.rollout(k);
            assert_eq!((r.vx[0], r.wz[0]), (0.3, 0.2));
            for j in 1..56 {
                let (p, v) = (r.vx[j - 1], r.vx[j]);
                let (lo, hi) = if p > 0.0 {
                    (p + dvn, p + dv)
                } else {
                    (p - dv, p - dvn)
                };
                assert!(
                    v >= lo - 1e-6 && v <= hi + 1e-6,
                    "traj {k} step {j}: {p} -> {v}"
                );
                assert!((r.wz[j] - r.wz[j - 1]).abs() <= dw + 1e-6);
            }
        }
    }

    #[test]
    fn noise_generations_follow_the_regenerate_rule() {
        let mut fixed = Optimizer::new(settings(4, 10), 9);
        fixed.generate_noised_trajectories(Start::default());
        let first = fixed.controls(2).0.to_vec();
        fixed.generate_noised_trajectories(Start::default());
        assert_eq!(
            fixed.controls(2).0,
            first,
            "regenerate_noises false: one noise"
        );
        let mut fresh = Optimizer::new(
            Settings {
                regenerate_noises: true,
                ..settings(4, 10)
            },
            9,
        );
        fresh.generate_noised_trajectories(Start::default());
        assert_eq!(
            fresh.controls(2).0,
            first,
            "same seed, same first generation"
        );
        fresh.generate_noised_trajectories(Start::default());
        assert_ne!(
            fresh.controls(2).0,
            first,
            "regenerate_noises true: new noise"
        );
    }
}
