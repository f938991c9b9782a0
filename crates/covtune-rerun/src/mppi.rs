//! MPPI's trajectories on the map: the optimal trajectory of every cycle and the thinned sample
//! of its rollouts ([`covtune_core::trace::MppiCycle`]). With the map's history
//! ([`MapHistory::Kept`], files) each is logged at its cycle's time, so that the timeline's
//! cursor shows the cycle then; without ([`MapHistory::Latest`], live viewers) the newest of
//! each replaces the last, static, so the viewer holds one of each.
//!
//! What a file holds is bounded by the trace's thinning: per simulated hour at 20 Hz, 72 000
//! optimal trajectories of 15 points and 7 200 samples of 16 rollouts of 15 points, 8 bytes a
//! point: about 22 MB before Rerun's compression.

use covtune_core::trace::MppiCycle;
use covtune_core::track::mppi::critics::CRITICS;
use rerun::{Color, LineStrips2D, TimeColumn};

use crate::style::rgb;
use crate::ticks::Series;
use crate::{MapHistory, RecordError, Recorder, TIMELINE};

/// Entity of the optimal trajectory (one strip).
pub const MPPI_OPTIMAL: &str = "world/mppi/optimal";
/// Entity of the rollouts' sample (one strip each).
pub const MPPI_ROLLOUTS: &str = "world/mppi/rollouts";

const OPTIMAL: Color = rgb(20, 170, 60);
/// Faint, so that the optimal trajectory and the plan show through the sample.
const ROLLOUT: Color = Color(rerun::Rgba32::from_unmultiplied_rgba(90, 90, 90, 90));
/// Above the swath, below the robot.
const DRAW_ORDER: f32 = 20.0;

impl Recorder {
    /// The styles of MPPI's entities (static; their strips come per cycle).
    pub(crate) fn log_mppi_styles(&self) -> Result<(), RecordError> {
        self.static_(
            MPPI_OPTIMAL,
            &LineStrips2D::update_fields()
                .with_colors([OPTIMAL])
                .with_radii([-1.5])
                .with_draw_order(DRAW_ORDER),
        )?;
        self.static_(
            MPPI_ROLLOUTS,
            &LineStrips2D::update_fields()
                .with_colors([ROLLOUT])
                .with_radii([-0.75])
                .with_draw_order(DRAW_ORDER - 1.0),
        )
    }

    /// Logs consecutive MPPI cycles (nothing for another controller's run, whose trace has
    /// none): with the map's history each cycle at its time, without it the newest optimal
    /// trajectory and the newest sample of rollouts, static.
    pub fn log_mppi(&self, cycles: &[MppiCycle]) -> Result<(), RecordError> {
        let sampled = || cycles.iter().filter(|c| !c.rollouts.is_empty());
        if self.history == MapHistory::Latest {
            if let Some(last) = cycles.last() {
                self.static_(MPPI_OPTIMAL, &LineStrips2D::new([last.optimal.clone()]))?;
            }
            if let Some(last) = sampled().next_back() {
                self.static_(MPPI_ROLLOUTS, &LineStrips2D::new(last.rollouts.clone()))?;
            }
            return Ok(());
        }
        if cycles.is_empty() {
            return Ok(());
        }
        self.columns(
            MPPI_OPTIMAL,
            TimeColumn::new_duration_secs(TIMELINE, cycles.iter().map(|c| c.t_s)),
            LineStrips2D::new(cycles.iter().map(|c| c.optimal.clone())).columns_of_unit_batches(),
        )?;
        if sampled().next().is_none() {
            return Ok(());
        }
        self.columns(
            MPPI_ROLLOUTS,
            TimeColumn::new_duration_secs(TIMELINE, sampled().map(|c| c.t_s)),
            LineStrips2D::new(sampled().flat_map(|c| c.rollouts.iter().cloned()))
                .columns(sampled().map(|c| c.rollouts.len()).collect::<Vec<_>>()),
        )
    }
}

/// The series of MPPI's critic number `$k` (`TickRecord::critics[$k]`), `plots/mppi/$key`.
macro_rules! critic_series {
    ($k:literal, $key:literal, $name:literal, $colour:expr) => {
        (concat!("plots/mppi/", $key), $name, $colour, |t| {
            t.critics[$k]
        })
    };
}

/// Each critic's cost of the optimal trajectory (NaN, not logged, for another controller and
/// for a disabled critic), in scoring order
/// ([`covtune_core::track::mppi::critics::Critic::ALL`]).
const CRITIC_SERIES: [Series; CRITICS] = [
    critic_series!(0, "constraint", "ConstraintCritic", rgb(120, 120, 120)),
    critic_series!(1, "cost", "CostCritic", rgb(214, 39, 40)),
    critic_series!(2, "obstacles", "ObstaclesCritic", rgb(140, 86, 75)),
    critic_series!(3, "goal", "GoalCritic", rgb(44, 160, 44)),
    critic_series!(4, "goal_angle", "GoalAngleCritic", rgb(23, 190, 207)),
    critic_series!(5, "path_align", "PathAlignCritic", rgb(31, 119, 180)),
    critic_series!(6, "path_follow", "PathFollowCritic", rgb(255, 127, 14)),
    critic_series!(7, "path_angle", "PathAngleCritic", rgb(148, 103, 189)),
    critic_series!(
        8,
        "prefer_forward",
        "PreferForwardCritic",
        rgb(227, 119, 194)
    ),
    critic_series!(9, "twirling", "TwirlingCritic", rgb(188, 189, 34)),
];

/// `own` followed by MPPI's critic series; `N` is their total length (checked when the
/// series are compiled).
pub(crate) const fn with_critic_series<const N: usize>(own: &[Series]) -> [Series; N] {
    let mut out = [CRITIC_SERIES[0]; N];
    let mut k = 0;
    while k < own.len() {
        out[k] = own[k];
        k += 1;
    }
    let mut j = 0;
    while j < CRITICS {
        out[k + j] = CRITIC_SERIES[j];
        j += 1;
    }
    assert!(k + j == N, "N is not the number of series");
    out
}
