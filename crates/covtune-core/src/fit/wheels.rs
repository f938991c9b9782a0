//! The per-wheel base (`robot.model = "diff_drive"`) fitted to a log: the wheel geometry
//! from the wheels' joint angles where the log has them, one first-order lag for both wheels,
//! the wheel speed budget and acceleration limit.
//!
//! **Geometry.** With the wheels' angular rates `ω_l`, `ω_r` (the joint angles differentiated
//! on the grid, centred) the body moves at `v = (r_l ω_l + r_r ω_r) / 2` and turns at
//! `w = (r_r ω_r - r_l ω_l) / s`. Two least-squares fits, `v = a_l ω_l + a_r ω_r` and
//! `w = b_l ω_l + b_r ω_r`, against the measured `v` and `w` give `r_l = 2 a_l`,
//! `r_r = 2 a_r` and the separation twice, `-r_l / b_l` and `r_r / b_r`: the radius is the
//! mean of `|r_l|` and `|r_r|`, the separation the mean of the two (a joint whose axis points
//! the other way only flips signs). Without joint angles the separation is given
//! (`--wheel-separation`) and the radius keeps its default (it matters only for the encoder
//! ticks).
//!
//! **Wheels.** The measured wheel surface speeds are `v ∓ w s / 2`, the commanded ones the
//! same of the command (before the budget scales them). The latency and one lag `b` for both
//! wheels come from the same least squares as the realistic plant's, the two wheels summed;
//! each wheel's steps at an acceleration limit are left out. The speed budget is the largest
//! wheel speed seen where a wheel held it while commanded more (reached), else the largest
//! wheel speed seen or commanded (a lower bound).

use std::path::Path;

use super::{
    ChannelFit, FitError, Grid, MIN_LIMITED_STEPS, and_not, best_shift, check_fittable,
    fit_channel, in_range, lag_sums, limited_steps, tau_of,
};

/// Where the wheel geometry came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GeometrySource {
    /// The wheels' joint angles against the measured `v` and `w`.
    Joints {
        /// R² of `v` from the wheel rates.
        r2_v: f64,
        /// R² of `w` from the wheel rates.
        r2_w: f64,
        /// Grid points used.
        samples: usize,
    },
    /// Given by the user; the radius is the default.
    Given,
}

/// The wheels' geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Distance between the wheels' contact points \[m\].
    pub separation: f64,
    /// Wheel radius \[m\]; `None`: not in the log.
    pub radius: Option<f64>,
    /// How it was found.
    pub source: GeometrySource,
}

/// The centred rate of `x` at grid point `k` of a segment (`None` at a segment's ends).
fn rate(grid: &Grid, x: &[f64], k: usize) -> Option<f64> {
    if k == 0
        || k + 1 >= grid.len()
        || grid.segment_starts.contains(&k)
        || grid.segment_starts.contains(&(k + 1))
    {
        return None;
    }
    let dt = grid.t[k + 1] - grid.t[k - 1];
    (dt > 0.0).then(|| (x[k + 1] - x[k - 1]) / dt)
}

/// Least squares of `y = a p + b q`: `(a, b)` and R², `None` if `p` and `q` are collinear.
fn two_regressors(p: &[f64], q: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    let (mut spp, mut sqq, mut spq, mut spy, mut sqy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..y.len() {
        spp += p[i] * p[i];
        sqq += q[i] * q[i];
        spq += p[i] * q[i];
        spy += p[i] * y[i];
        sqy += q[i] * y[i];
    }
    let det = spp * sqq - spq * spq;
    if det.abs() <= 1e-12 * (spp * sqq).max(f64::MIN_POSITIVE) {
        return None;
    }
    let a = (spy * sqq - sqy * spq) / det;
    let b = (sqy * spp - spy * spq) / det;
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let total: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let resid: f64 = (0..y.len())
        .map(|i| (y[i] - a * p[i] - b * q[i]).powi(2))
        .sum();
    let r2 = if total > 0.0 {
        1.0 - resid / total
    } else {
        1.0
    };
    Some((a, b, r2))
}

/// The wheel geometry from the grid's joint angles on the points `used`; an error says why
/// the log cannot tell.
pub fn geometry_from_joints(grid: &Grid, used: &[bool]) -> Result<Geometry, String> {
    let Some([left, right]) = &grid.wheels else {
        return Err("the log has no wheel joint angles".into());
    };
    let (mut wl, mut wr, mut v, mut w) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in (0..grid.len()).filter(|&k| used[k]) {
        if let (Some(l), Some(r)) = (rate(grid, left, k), rate(grid, right, k))
            && l.is_finite()
            && r.is_finite()
        {
            wl.push(l);
            wr.push(r);
            v.push(grid.v[k]);
            w.push(grid.w[k]);
        }
    }
    if v.len() < 20 {
        return Err(format!(
            "{} grid points with both wheels' rates: expected at least 20",
            v.len()
        ));
    }
    let collinear = || {
        "the wheels never turned at different rates, or never turned: the separation cannot be told"
            .to_string()
    };
    let (a_l, a_r, r2_v) = two_regressors(&wl, &wr, &v).ok_or_else(collinear)?;
    let (b_l, b_r, r2_w) = two_regressors(&wl, &wr, &w).ok_or_else(collinear)?;
    let (r_l, r_r) = (2.0 * a_l, 2.0 * a_r);
    let separation = 0.5 * ((r_l / b_l).abs() + (r_r / b_r).abs());
    let radius = 0.5 * (r_l.abs() + r_r.abs());
    if !(separation.is_finite() && separation > 0.0 && radius.is_finite() && radius > 0.0) {
        return Err(format!(
            "the wheel rates give a separation of {separation} m and a radius of {radius} m: \
             are the joints the drive wheels?"
        ));
    }
    Ok(Geometry {
        separation,
        radius: Some(radius),
        source: GeometrySource::Joints {
            r2_v,
            r2_w,
            samples: v.len(),
        },
    })
}

/// The fitted per-wheel base.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelFit {
    /// The wheels' geometry.
    pub geometry: Geometry,
    /// The command latency \[s\].
    pub latency: f64,
    /// One lag for both wheels: its time constant \[s\].
    pub tau_wheel: f64,
    /// Its least-squares `b`.
    pub b: f64,
    /// R² of the one-step fit of both wheels.
    pub r2: f64,
    /// The left wheel's own fit (its lag is not used; its limits and quality are).
    pub left: ChannelFit,
    /// The right wheel's own fit.
    pub right: ChannelFit,
    /// The wheel speed budget if a wheel held it while commanded more \[m/s\].
    pub max_wheel_speed: Option<f64>,
    /// The largest wheel speed seen or commanded \[m/s\].
    pub largest_wheel_speed: f64,
    /// The wheel acceleration limit, if reached often enough to tell \[m/s^2\].
    pub max_wheel_acc: Option<f64>,
    /// The largest wheel acceleration seen \[m/s^2\].
    pub largest_wheel_acc: f64,
    /// The grid's interval \[s\].
    pub dt: f64,
    /// The grid steps fitted.
    pub samples: usize,
}

/// The wheels' surface speeds (left, right) of a body's `v` and `w` on a base of separation
/// `s` [m/s].
fn wheel_speeds(v: &[f64], w: &[f64], s: f64) -> (Vec<f64>, Vec<f64>) {
    v.iter()
        .zip(w)
        .map(|(v, w)| (v - 0.5 * s * w, v + 0.5 * s * w))
        .unzip()
}

/// Fits the per-wheel base on the grid steps `used`, on the wheel `geometry`.
pub fn fit_on(
    grid: &Grid,
    used: &[bool],
    geometry: Geometry,
    path: &Path,
) -> Result<WheelFit, FitError> {
    let samples = check_fittable(grid, used, path)?;
    let s = geometry.separation;
    let (ul, ur) = wheel_speeds(&grid.v_cmd, &grid.w_cmd, s);
    let (yl, yr) = wheel_speeds(&grid.v, &grid.w, s);
    let dt = grid.dt;
    let shift = best_shift([(&ul, &yl), (&ur, &yr)], used, dt);
    let left = fit_channel(&ul, &yl, shift, dt, used);
    let right = fit_channel(&ur, &yr, shift, dt, used);
    // One lag for both wheels: their sums together, each without its limited steps.
    let kept_l = and_not(used, &limited_steps(&ul, &yl, shift, used));
    let kept_r = and_not(used, &limited_steps(&ur, &yr, shift, used));
    let (xl, zl, ql) = lag_sums(&ul, &yl, shift, &kept_l);
    let (xr, zr, qr) = lag_sums(&ur, &yr, shift, &kept_r);
    let b = if xl + xr > 0.0 {
        (zl + zr) / (xl + xr)
    } else {
        0.0
    };
    let tau_wheel = tau_of(b, dt);
    if !tau_wheel.is_finite() {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: format!(
                "the measured wheel speeds do not follow their commands (least-squares b = {b:.3}): are the channels right?"
            ),
        });
    }
    let residual = (ql + qr - b * (zl + zr)).max(0.0);
    let dz = |y: &[f64], kept: &[bool]| -> Vec<f64> {
        (0..y.len() - 1)
            .filter(|&k| kept[k])
            .map(|k| y[k + 1] - y[k])
            .collect()
    };
    let mut all = dz(&yl, &kept_l);
    all.extend(dz(&yr, &kept_r));
    let mean = all.iter().sum::<f64>() / all.len().max(1) as f64;
    let total: f64 = all.iter().map(|z| (z - mean).powi(2)).sum();
    let r2 = if total > 0.0 {
        1.0 - residual / total
    } else {
        1.0
    };
    let largest_seen = left.largest_vel.max(right.largest_vel);
    let largest_cmd = left.largest_cmd.max(right.largest_cmd);
    let max_wheel_speed = left.max_vel.or(right.max_vel).map(|_| largest_seen);
    let limited = left.limited_steps + right.limited_steps;
    let largest_wheel_acc = left.largest_acc.max(right.largest_acc);
    let max_wheel_acc = (limited >= MIN_LIMITED_STEPS).then_some(largest_wheel_acc);
    Ok(WheelFit {
        geometry,
        latency: shift * dt,
        tau_wheel,
        b,
        r2,
        left,
        right,
        max_wheel_speed,
        largest_wheel_speed: largest_seen.max(largest_cmd),
        max_wheel_acc,
        largest_wheel_acc,
        dt,
        samples,
    })
}

/// Four decimals, within the `[robot]` key's range: the value as a section writes it.
fn four(key: &str, x: f64) -> f64 {
    (in_range(key, x) * 1e4).round() / 1e4
}

impl WheelFit {
    /// The wheel speed budget a preset gets \[m/s\].
    fn budget(&self) -> f64 {
        self.max_wheel_speed.unwrap_or(self.largest_wheel_speed)
    }

    /// The wheel acceleration limit a preset gets \[m/s^2\].
    fn acc(&self) -> f64 {
        self.max_wheel_acc.unwrap_or(self.largest_wheel_acc)
    }

    /// The `[robot]` section of a preset with the fitted values, each with a comment on how it
    /// was found; `source` names the log, `joints` the joint topic (if the geometry came from
    /// it), `timeout` is what the log says of the command timeout.
    pub fn robot_section(
        &self,
        source: &str,
        joints: &str,
        timeout: &super::TimeoutFinding,
    ) -> String {
        let g = &self.geometry;
        let mut out = format!(
            "# Fitted by covtune fit-plant --model diff_drive from {source} ({} steps every {:.4} s).\n\
             # Not in a velocity log, so left to the defaults: the pose feedback's rate and latency,\n\
             # odometry noise, wheel slip, the encoders' resolution.\n[robot]\nmodel = \"diff_drive\"\n",
            self.samples, self.dt
        );
        match g.source {
            GeometrySource::Joints {
                r2_v,
                r2_w,
                samples,
            } => {
                out += &format!(
                    "wheel_separation = {:.4}  # [m] from {joints}'s wheel rates against the odometry's w (R2 {r2_w:.4}, {samples} points)\n",
                    four("wheel_separation", g.separation)
                );
                if let Some(r) = g.radius {
                    out += &format!(
                        "wheel_radius = {:.4}  # [m] from {joints}'s wheel rates against the odometry's v (R2 {r2_v:.4})\n",
                        four("wheel_radius", r)
                    );
                }
            }
            GeometrySource::Given => {
                out += &format!(
                    "wheel_separation = {:.4}  # [m] given (--wheel-separation); the log has no wheel joints\n",
                    four("wheel_separation", g.separation)
                );
            }
        }
        out += &format!(
            "tau_wheel = {:.4}  # [s] both wheels' motor lag (one-step R2 {:.4})\n",
            four("tau_wheel", self.tau_wheel),
            self.r2
        );
        out += &format!(
            "cmd_latency = {:.4}  # [s] the latency that fits both wheels best\n",
            four("cmd_latency", self.latency)
        );
        out += &timeout.line();
        out += &match self.max_wheel_speed {
            Some(x) => format!(
                "max_wheel_speed = {:.4}  # [m/s] the wheel speed budget, reached in the log\n",
                four("max_wheel_speed", x)
            ),
            None => format!(
                "max_wheel_speed = {:.4}  # [m/s] the budget not reached in the log: the largest wheel speed seen or commanded, a lower bound\n",
                four("max_wheel_speed", self.largest_wheel_speed)
            ),
        };
        out += &match self.max_wheel_acc {
            Some(x) => format!(
                "max_wheel_acc = {:.4}  # [m/s^2] the wheel acceleration limit, reached in the log (as its interval shows it)\n",
                four("max_wheel_acc", x)
            ),
            None => format!(
                "max_wheel_acc = {:.4}  # [m/s^2] the wheel acceleration limit not reached in the log: the largest seen, a lower bound\n",
                four("max_wheel_acc", self.largest_wheel_acc)
            ),
        };
        out
    }

    /// The plant a preset with [`WheelFit::robot_section`] simulates.
    pub fn plant_config(&self, timeout: &super::TimeoutFinding) -> crate::robot::PlantConfig {
        let base = crate::robot::RealisticParams::default();
        let wheels = crate::robot::WheelParams::default();
        crate::robot::PlantConfig {
            model: crate::robot::PlantModel::DiffDrive,
            realistic: crate::robot::RealisticParams {
                cmd_latency: four("cmd_latency", self.latency),
                cmd_timeout: timeout.cmd_timeout().unwrap_or(base.cmd_timeout),
                ..base
            },
            wheels: crate::robot::WheelParams {
                wheel_separation: four("wheel_separation", self.geometry.separation),
                wheel_radius: self
                    .geometry
                    .radius
                    .map_or(wheels.wheel_radius, |r| four("wheel_radius", r)),
                max_wheel_speed: four("max_wheel_speed", self.budget()),
                max_wheel_acc: four("max_wheel_acc", self.acc()),
                tau_wheel: four("tau_wheel", self.tau_wheel),
                ..wheels
            },
            ..crate::robot::PlantConfig::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A base of separation 0.3 m and wheel radius 0.05 m whose right joint's axis points
    /// the other way, driven by a mix of speeds and turns, logged every 0.02 s.
    fn wheeled() -> Grid {
        let (s, r, dt, n) = (0.3, 0.05, 0.02, 600);
        let v: Vec<f64> = (0..n)
            .map(|k| 0.3 + 0.2 * (k as f64 * 0.013).sin())
            .collect();
        let w: Vec<f64> = (0..n).map(|k| 0.8 * (k as f64 * 0.031).cos()).collect();
        let mut g = Grid::uniform(dt, v.clone(), w.clone(), v.clone(), w.clone());
        let (mut left, mut right) = (vec![0.0; n], vec![0.0; n]);
        for k in 1..n {
            // Angles advanced by the mid-step rates, so the centred differences are exact
            // to second order.
            let (vl, vr) = (v[k] - 0.5 * s * w[k], v[k] + 0.5 * s * w[k]);
            let (pl, pr) = (v[k - 1] - 0.5 * s * w[k - 1], v[k - 1] + 0.5 * s * w[k - 1]);
            left[k] = left[k - 1] + 0.5 * (vl + pl) / r * dt;
            right[k] = right[k - 1] - 0.5 * (vr + pr) / r * dt;
        }
        g.wheels = Some([left, right]);
        g
    }

    #[test]
    fn the_geometry_is_found_from_the_wheel_rates_whichever_way_the_joints_turn() {
        let g = wheeled();
        let geo = geometry_from_joints(&g, &g.usable).unwrap();
        assert!((geo.separation - 0.3).abs() < 2e-3, "{geo:?}");
        assert!((geo.radius.unwrap() - 0.05).abs() < 2e-4, "{geo:?}");
        let GeometrySource::Joints { r2_v, r2_w, .. } = geo.source else {
            panic!("{geo:?}");
        };
        assert!(r2_v > 0.999 && r2_w > 0.999, "{geo:?}");
    }

    #[test]
    fn wheels_that_never_differ_cannot_tell_the_separation() {
        let mut g = wheeled();
        let n = g.len();
        g.w = vec![0.0; n];
        let same: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        g.wheels = Some([same.clone(), same]);
        let e = geometry_from_joints(&g, &g.usable).unwrap_err();
        assert!(e.contains("separation cannot be told"), "{e}");
    }

    #[test]
    fn a_wheel_lag_and_latency_are_recovered_with_the_budget_as_a_lower_bound() {
        // Each wheel a lag of 0.15 s behind its command, 3 intervals late.
        let (s, dt, n, delay) = (0.25, 0.02, 3000, 3);
        let v_cmd: Vec<f64> = (0..n)
            .map(|k| if (k / 200) % 2 == 0 { 0.4 } else { 0.1 })
            .collect();
        let w_cmd: Vec<f64> = (0..n)
            .map(|k| if (k / 130) % 2 == 0 { 0.6 } else { -0.5 })
            .collect();
        let b = 1.0 - (-dt / 0.15f64).exp();
        let (ul, ur) = wheel_speeds(&v_cmd, &w_cmd, s);
        let (mut yl, mut yr) = (vec![0.0; n], vec![0.0; n]);
        for k in 0..n - 1 {
            let j = k.saturating_sub(delay);
            let (cl, cr) = if k >= delay {
                (ul[j], ur[j])
            } else {
                (ul[0], ur[0])
            };
            yl[k + 1] = yl[k] + b * (cl - yl[k]);
            yr[k + 1] = yr[k] + b * (cr - yr[k]);
        }
        let v: Vec<f64> = yl.iter().zip(&yr).map(|(l, r)| 0.5 * (l + r)).collect();
        let w: Vec<f64> = yl.iter().zip(&yr).map(|(l, r)| (r - l) / s).collect();
        let g = Grid::uniform(dt, v_cmd, w_cmd, v, w);
        let geo = Geometry {
            separation: s,
            radius: None,
            source: GeometrySource::Given,
        };
        let f = fit_on(&g, &g.usable, geo, Path::new("wheels.csv")).unwrap();
        assert!((f.tau_wheel - 0.15).abs() < 1e-6, "{f:?}");
        assert!((f.latency - 0.06).abs() < 1e-9, "{f:?}");
        assert!(f.r2 > 0.999_999, "{f:?}");
        // The budget was never reached: the largest commanded wheel speed, 0.4 + 0.125 * 0.6.
        assert_eq!(f.max_wheel_speed, None);
        assert!((f.largest_wheel_speed - 0.475).abs() < 1e-9, "{f:?}");
        let section = f.robot_section("wheels.csv", "", &super::super::TimeoutFinding::NotSeen);
        assert!(
            section.contains("model = \"diff_drive\"") && section.contains("tau_wheel = 0.1500"),
            "{section}"
        );
        assert!(section.contains("a lower bound"), "{section}");
    }
}
