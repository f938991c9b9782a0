//! Held-out validation: does the fitted plant predict the robot, or only fit it?
//!
//! The log's usable steps are split in time: the first `1 - holdout` of them (by count) are
//! the fit's part, the rest held out. The fitted plant is then run as the simulator runs it
//! (the core's own plant, on a 1 ms clock: [`replay`]), open-loop, driven by the logged
//! commands (each sent where a command message arrived, so a command timeout acts as on the
//! robot), from rest at the start of each segment; its speed and yaw rate at the grid points
//! are compared with the measured ones on each part: the RMS error and R² (one minus the
//! squared error over the measured values' variance about their mean in that part). Points at
//! rest, in gaps or beside outliers are not compared.

use std::path::Path;

use super::{
    CleanOptions, CleanReport, FitError, Grid, PlantFit, RawLog, TimeoutFinding, grid,
    timeout_finding, wheels,
};
use crate::robot::{PlantConfig, Twist};

/// A held-out R² below this says the model does not predict the channel.
pub const POOR_R2: f64 = 0.5;

/// One channel on one part of the log.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PartStats {
    /// Grid points compared.
    pub samples: usize,
    /// RMS of the replay's error \[unit\].
    pub rms: f64,
    /// R² of the replay; `None` where the measured values do not vary.
    pub r2: Option<f64>,
}

impl PartStats {
    /// The statistics of `predicted` against `measured` at the points `used`.
    pub fn of(predicted: &[f64], measured: &[f64], used: &[bool]) -> PartStats {
        let pts: Vec<usize> = (0..measured.len()).filter(|&k| used[k]).collect();
        let n = pts.len();
        if n == 0 {
            return PartStats::default();
        }
        let se: f64 = pts
            .iter()
            .map(|&k| (predicted[k] - measured[k]).powi(2))
            .sum();
        let mean = pts.iter().map(|&k| measured[k]).sum::<f64>() / n as f64;
        let total: f64 = pts.iter().map(|&k| (measured[k] - mean).powi(2)).sum();
        PartStats {
            samples: n,
            rms: (se / n as f64).sqrt(),
            r2: (total > 0.0).then(|| 1.0 - se / total),
        }
    }
}

/// One channel's validation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChannelCheck {
    /// On the part the model was fitted on.
    pub fit: PartStats,
    /// On the held-out part.
    pub held_out: PartStats,
}

/// The validation of a fitted plant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Validation {
    /// The held-out share of the usable steps.
    pub holdout: f64,
    /// The index of the held-out part's first grid point.
    pub split: usize,
    /// Its log time \[s\].
    pub split_t: f64,
    /// The forward speed [m/s].
    pub v: ChannelCheck,
    /// The yaw rate [rad/s].
    pub w: ChannelCheck,
    /// The replay's forward speed at every grid point [m/s].
    pub predicted_v: Vec<f64>,
    /// The replay's yaw rate at every grid point [rad/s].
    pub predicted_w: Vec<f64>,
}

impl Validation {
    /// The plain verdicts: a line per channel the model does not predict (held-out R² below
    /// [`POOR_R2`]), saying how the fit's part compares; empty when both predict.
    pub fn verdicts(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, c, unit) in [
            ("forward speed v", &self.v, "m/s"),
            ("yaw rate w", &self.w, "rad/s"),
        ] {
            if c.held_out.samples == 0 {
                continue;
            }
            let held = c.held_out.r2;
            if held.is_none_or(|r2| r2 >= POOR_R2) {
                continue;
            }
            let r2 = |r: Option<f64>| r.map_or("n/a".to_owned(), |r| format!("{r:.3}"));
            let why = if c.fit.r2.is_some_and(|r| r >= POOR_R2) {
                "it fits the first part but does not carry over to the rest (the robot or its \
                 load changed, or the rest drives it where the first part never did)"
            } else {
                "it explains little of the log at all (the speed follows more than its command: \
                 a closed loop, slip, contact, or the channels are not command and response)"
            };
            out.push(format!(
                "the model does not predict this robot's {name} well: held-out R2 {} (RMS {:.4} {unit}) against {} (RMS {:.4} {unit}) on the fit's part: {why}",
                r2(held),
                c.held_out.rms,
                r2(c.fit.r2),
                c.fit.rms
            ));
        }
        out
    }
}

/// The plant `config` run open-loop on the grid's commands: its forward speed and yaw rate at
/// every grid point. Each segment starts a plant at rest at its first point; a command is
/// sent at every point where one arrived; the plant steps every 1 ms.
pub fn replay(grid: &Grid, config: &PlantConfig) -> (Vec<f64>, Vec<f64>) {
    let n = grid.len();
    let (mut v, mut w) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut starts = grid.segment_starts.clone();
    starts.push(n);
    for seg in starts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let t0 = grid.t[a];
        let mut plant = config.build(crate::geom::Pose2::default());
        let mut now_us: i64 = 0;
        for k in a..b {
            let t_us = ((grid.t[k] - t0) * 1e6).round() as i64;
            // Whole milliseconds up to the point.
            while now_us + 1000 <= t_us {
                now_us += 1000;
                plant.advance(now_us);
            }
            let vel = plant.velocity();
            v.push(vel.v);
            w.push(vel.w);
            if grid.cmd_arrived[k] {
                plant.command(
                    now_us,
                    Twist {
                        v: grid.v_cmd[k],
                        vy: 0.0,
                        w: grid.w_cmd[k],
                    },
                );
            }
        }
    }
    (v, w)
}

/// The replay of `config` checked against the grid on both parts (see the module's
/// documentation).
pub fn validate(grid: &Grid, config: &PlantConfig, split: usize, holdout: f64) -> Validation {
    let (predicted_v, predicted_w) = replay(grid, config);
    let (fit_part, held_part) = (grid.part(split, false), grid.part(split, true));
    let check = |predicted: &[f64], measured: &[f64]| ChannelCheck {
        fit: PartStats::of(predicted, measured, &fit_part),
        held_out: PartStats::of(predicted, measured, &held_part),
    };
    Validation {
        holdout,
        split,
        split_t: grid.t.get(split).copied().unwrap_or(f64::NAN),
        v: check(&predicted_v, &grid.v),
        w: check(&predicted_w, &grid.w),
        predicted_v,
        predicted_w,
    }
}

/// Which plant to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FitModel {
    /// The realistic plant: lags per channel, latency, limits.
    #[default]
    Realistic,
    /// The per-wheel base.
    DiffDrive,
}

/// Everything `fit-plant` does, set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// The cleaning.
    pub clean: CleanOptions,
    /// The held-out share of the usable steps (0 fits on all and validates on none).
    pub holdout: f64,
    /// Which plant.
    pub model: FitModel,
    /// The wheel separation \[m\] for [`FitModel::DiffDrive`] where the log has no wheel
    /// joints (used instead of them when given).
    pub wheel_separation: Option<f64>,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            clean: CleanOptions::default(),
            holdout: 0.3,
            model: FitModel::Realistic,
            wheel_separation: None,
        }
    }
}

/// The fitted model.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelFit {
    /// The realistic plant.
    Realistic(PlantFit),
    /// The per-wheel base.
    DiffDrive(wheels::WheelFit),
}

/// A log fitted and validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// The grid the log was put on.
    pub grid: Grid,
    /// What the cleaning found.
    pub report: CleanReport,
    /// The fitted model (on the fit's part).
    pub model: ModelFit,
    /// What the log says of the command timeout.
    pub timeout: TimeoutFinding,
    /// The plant a preset with the fitted section simulates.
    pub plant: PlantConfig,
    /// Its replay against the log.
    pub validation: Validation,
}

/// Cleans `raw`, fits the model on the first part of its usable steps, and validates the
/// fitted plant on both parts; `path` names the log in errors.
pub fn fit_log(raw: &RawLog, options: &FitOptions, path: &Path) -> Result<Fitted, FitError> {
    if !(0.0..1.0).contains(&options.holdout) {
        return Err(FitError::Data {
            path: path.to_owned(),
            reason: format!(
                "--holdout {}: expected a share of the log in [0, 1)",
                options.holdout
            ),
        });
    }
    let (grid, report) = grid(raw, &options.clean, path)?;
    let split = grid.split_at(options.holdout);
    let fit_part = grid.part(split, false);
    let (model, latency, tau) = match options.model {
        FitModel::Realistic => {
            let f = super::fit_on(&grid, &fit_part, path)?;
            let (latency, tau) = (f.latency, f.v.tau.max(f.w.tau));
            (ModelFit::Realistic(f), latency, tau)
        }
        FitModel::DiffDrive => {
            let geometry = match options.wheel_separation {
                Some(separation) => wheels::Geometry {
                    separation,
                    radius: None,
                    source: wheels::GeometrySource::Given,
                },
                None => wheels::geometry_from_joints(&grid, &fit_part).map_err(|why| {
                    FitError::Data {
                        path: path.to_owned(),
                        reason: format!(
                            "the diff_drive model needs the wheel separation: {why}; give it with --wheel-separation METRES"
                        ),
                    }
                })?,
            };
            let f = wheels::fit_on(&grid, &fit_part, geometry, path)?;
            let (latency, tau) = (f.latency, f.tau_wheel);
            (ModelFit::DiffDrive(f), latency, tau)
        }
    };
    let timeout = timeout_finding(&grid, latency, tau);
    let plant = match &model {
        ModelFit::Realistic(f) => f.plant_config(&timeout),
        ModelFit::DiffDrive(f) => f.plant_config(&timeout),
    };
    let validation = validate(&grid, &plant, split, options.holdout);
    Ok(Fitted {
        grid,
        report,
        model,
        timeout,
        plant,
        validation,
    })
}

impl Fitted {
    /// The `[robot]` section of a preset with the fitted values; `source` names the log,
    /// `joints` the joint topic the wheel geometry came from.
    pub fn robot_section(&self, source: &str, joints: &str) -> String {
        let mut out = match &self.model {
            ModelFit::Realistic(f) => f.robot_section(source, &self.timeout),
            ModelFit::DiffDrive(f) => f.robot_section(source, joints, &self.timeout),
        };
        let v = &self.validation;
        if v.samples_any() {
            let r2 = |r: Option<f64>| r.map_or("n/a".to_owned(), |r| format!("{r:.3}"));
            let head = format!(
                "# Held-out check (the last {:.0} % of the log, from t = {:.2} s, replayed open-loop):\n",
                100.0 * v.holdout,
                v.split_t
            );
            out = out.replacen("[robot]\n", &format!("{head}#   v: R2 {} (fit {}), RMS {:.4} m/s; w: R2 {} (fit {}), RMS {:.4} rad/s\n[robot]\n",
                r2(v.v.held_out.r2), r2(v.v.fit.r2), v.v.held_out.rms,
                r2(v.w.held_out.r2), r2(v.w.fit.r2), v.w.held_out.rms), 1);
        }
        out
    }
}

impl Validation {
    /// Whether anything was held out.
    pub fn samples_any(&self) -> bool {
        self.v.held_out.samples > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{PlantModel, RealisticParams};

    /// A realistic plant with `tau` and `latency`, the rest loose.
    fn realistic(tau: f64, latency: f64) -> PlantConfig {
        PlantConfig {
            model: PlantModel::Realistic,
            realistic: RealisticParams {
                tau_v: tau,
                tau_w: tau,
                cmd_latency: latency,
                cmd_timeout: 10.0,
                max_vel: 5.0,
                max_acc: 100.0,
                max_ang_vel: 10.0,
                max_ang_acc: 100.0,
                ..RealisticParams::default()
            },
            ..PlantConfig::default()
        }
    }

    #[test]
    fn part_statistics_are_the_rms_and_r2_of_the_used_points() {
        // Errors 0, 1, -1, 2 against measured 1, 2, 3, 4 (mean 2.5, sum of squares 5): RMS
        // sqrt(6 / 4), R2 1 - 6 / 5.
        let measured = [1.0, 2.0, 3.0, 4.0, 100.0];
        let predicted = [1.0, 3.0, 2.0, 6.0, 0.0];
        let used = [true, true, true, true, false];
        let s = PartStats::of(&predicted, &measured, &used);
        assert_eq!(s.samples, 4);
        assert!((s.rms - 1.5f64.sqrt()).abs() < 1e-12);
        assert!((s.r2.unwrap() - (1.0 - 6.0 / 5.0)).abs() < 1e-12);
        let flat = PartStats::of(&[1.0; 3], &[2.0; 3], &[true; 3]);
        assert_eq!((flat.rms, flat.r2), (1.0, None));
    }

    #[test]
    fn the_replay_of_the_plant_that_made_a_log_matches_it_on_both_parts() {
        // The log: the plant's own replay of a square-wave command, every 20 ms.
        let config = realistic(0.2, 0.04);
        let n = 1500;
        let v_cmd: Vec<f64> = (0..n)
            .map(|k| if (k / 100) % 2 == 0 { 0.5 } else { 0.1 })
            .collect();
        let w_cmd: Vec<f64> = (0..n)
            .map(|k| if (k / 70) % 2 == 0 { 0.4 } else { -0.3 })
            .collect();
        let mut g = Grid::uniform(0.02, v_cmd, w_cmd, vec![0.0; n], vec![0.0; n]);
        let (v, w) = replay(&g, &config);
        g.v = v;
        g.w = w;
        let split = g.split_at(0.3);
        let val = validate(&g, &config, split, 0.3);
        assert_eq!(val.v.held_out.rms, 0.0);
        assert!(val.v.held_out.r2 == Some(1.0) && val.w.fit.r2 == Some(1.0));
        assert!(val.verdicts().is_empty());
        // Another plant predicts it worse, on both parts.
        let slow = validate(&g, &realistic(1.5, 0.04), split, 0.3);
        assert!(slow.v.held_out.rms > 0.05, "{:?}", slow.v);
        assert!(slow.v.held_out.r2.unwrap() < 0.9);
    }

    #[test]
    fn a_model_that_explains_little_gets_a_plain_verdict() {
        let val = Validation {
            v: ChannelCheck {
                fit: PartStats {
                    samples: 10,
                    rms: 0.01,
                    r2: Some(0.9),
                },
                held_out: PartStats {
                    samples: 5,
                    rms: 0.2,
                    r2: Some(0.31),
                },
            },
            w: ChannelCheck {
                fit: PartStats {
                    samples: 10,
                    rms: 0.01,
                    r2: Some(0.95),
                },
                held_out: PartStats {
                    samples: 5,
                    rms: 0.01,
                    r2: Some(0.93),
                },
            },
            ..Validation::default()
        };
        let lines = val.verdicts();
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(
            lines[0].starts_with(
                "the model does not predict this robot's forward speed v well: held-out R2 0.310"
            ),
            "{}",
            lines[0]
        );
        assert!(lines[0].contains("does not carry over"), "{}", lines[0]);
    }
}
