//! In-place turns: each rotation-only section of the path, watched from its start to
//! [`TURN_TAIL_S`] after its planned end (overshoot, yaw-rate reversals, drift), and for the
//! settle time until the next turn starts (or the run ends).

use crate::geom::normalize_angle;
use crate::trace::Trace;

use super::path::{TURN_TAIL_S, is_turn};
use super::{mean, signed_max};

/// A turn has settled once its yaw stays this close to the final yaw \[rad\].
pub const SETTLE_BAND_RAD: f64 = 0.05;
/// Yaw rates at or below this are left out of the reversal count [rad/s].
pub const REVERSAL_MIN_RATE: f64 = 0.01;

/// One in-place turn.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TurnReport {
    /// Index of the section (pose pair) in the path.
    pub section: usize,
    /// Simulated time the turn started \[s\].
    pub start_s: f64,
    /// Planned duration \[s\].
    pub planned_s: f64,
    /// Planned yaw change \[rad\].
    pub yaw_change_rad: f64,
    /// Largest rotation past the final yaw, in the turning direction \[rad\].
    pub overshoot_rad: f64,
    /// Time from the turn's start after which the yaw stayed within [`SETTLE_BAND_RAD`] of the
    /// final yaw until the next turn started (or the run ended) \[s\]; `None` if it was outside
    /// the band at that point.
    pub settle_s: Option<f64>,
    /// Sign reversals of the yaw rate (samples above [`REVERSAL_MIN_RATE`]).
    pub rate_reversals: u64,
    /// Largest distance of base_link from the turn's corner \[m\].
    pub drift_m: f64,
}

/// Every in-place turn of the run, in order. The yaw error is followed continuously: the
/// robot's yaw (unwrapped) rotated since the turn began, plus its wrapped error against the
/// section's start yaw then, minus the planned change; so turns of pi and more are measured
/// without wrapping.
pub fn turns(trace: &Trace) -> Vec<TurnReport> {
    let plant = &trace.plant;
    let mut out = Vec::new();
    let turn_sections: Vec<_> = trace
        .sections
        .iter()
        .filter(|s| is_turn(s.length_m, s.yaw_change_rad))
        .collect();
    for (n, s) in turn_sections.iter().enumerate() {
        let end = s.start_s + s.duration_s + TURN_TAIL_S;
        let first = plant.partition_point(|p| p.t_s < s.start_s);
        let last = plant.partition_point(|p| p.t_s <= end);
        let settle_last = match turn_sections.get(n + 1) {
            Some(next) => plant.partition_point(|p| p.t_s < next.start_s),
            None => plant.len(),
        };
        let window = &plant[first..last];
        let Some(start) = window.first() else {
            continue;
        };
        let dir = s.yaw_change_rad.signum();
        let yaw0 = start.world_from_robot.yaw;
        let e0 = normalize_angle(yaw0 - s.world_from_start.yaw);
        let error = |yaw: f64| (yaw - yaw0) + e0 - s.yaw_change_rad;
        let mut overshoot = 0.0f64;
        let (mut reversals, mut last_sign) = (0u64, 0.0);
        let mut drift = 0.0f64;
        let corner = s.world_from_start;
        for p in window {
            let e = error(p.world_from_robot.yaw);
            overshoot = overshoot.max(dir * e);
            if p.w.abs() > REVERSAL_MIN_RATE {
                let sign = p.w.signum();
                if last_sign != 0.0 && sign != last_sign {
                    reversals += 1;
                }
                last_sign = sign;
            }
            let pos = p.world_from_robot;
            drift = drift.max((pos.x - corner.x).hypot(pos.y - corner.y));
        }
        // The last sample outside the band; the turn settles at the sample after it.
        let settle = &plant[first..settle_last.max(first)];
        let settle_s = match settle
            .iter()
            .rposition(|p| error(p.world_from_robot.yaw).abs() > SETTLE_BAND_RAD)
        {
            None => Some(start.t_s - s.start_s),
            Some(j) => settle.get(j + 1).map(|p| p.t_s - s.start_s),
        };
        out.push(TurnReport {
            section: s.index,
            start_s: s.start_s,
            planned_s: s.duration_s,
            yaw_change_rad: s.yaw_change_rad,
            overshoot_rad: overshoot,
            settle_s,
            rate_reversals: reversals,
            drift_m: drift,
        });
    }
    out
}

/// The turns summarised.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TurnSummary {
    /// Largest overshoot \[rad\].
    pub overshoot_max: f64,
    /// Mean overshoot \[rad\].
    pub overshoot_mean: f64,
    /// Largest settle time minus planned duration over the settled turns \[s\].
    pub settle_excess_max: f64,
    /// Mean settle time minus planned duration over the settled turns \[s\].
    pub settle_excess_mean: f64,
    /// Turns that did not settle.
    pub unsettled: u64,
    /// Most yaw-rate reversals in one turn.
    pub reversals_max: u64,
    /// Mean yaw-rate reversals per turn.
    pub reversals_mean: f64,
    /// Largest drift from a corner \[m\].
    pub drift_max: f64,
    /// Mean of the turns' drifts \[m\].
    pub drift_mean: f64,
}

/// Max and mean over the turns (0 when there are none).
pub fn summary(turns: &[TurnReport]) -> TurnSummary {
    let excess = || {
        turns
            .iter()
            .filter_map(|t| t.settle_s.map(|s| s - t.planned_s))
    };
    TurnSummary {
        overshoot_max: super::max_of(turns.iter().map(|t| t.overshoot_rad)),
        overshoot_mean: mean(turns.iter().map(|t| t.overshoot_rad)),
        settle_excess_max: signed_max(excess()),
        settle_excess_mean: mean(excess()),
        unsettled: turns.iter().filter(|t| t.settle_s.is_none()).count() as u64,
        reversals_max: turns.iter().map(|t| t.rate_reversals).max().unwrap_or(0),
        reversals_mean: mean(turns.iter().map(|t| t.rate_reversals as f64)),
        drift_max: super::max_of(turns.iter().map(|t| t.drift_m)),
        drift_mean: mean(turns.iter().map(|t| t.drift_m)),
    }
}
