//! The schema: one row per setting, as data. A row says where the setting lives in a preset
//! (section and key, upstream's name where upstream has the parameter), its type and range, its
//! default, unit, when a change applies, the group the app shows it in, whether it is
//! upstream's, covtune's extension of upstream's behaviour or a setting of the simulated world,
//! what it does, and which field of [`Settings`] holds it.
//!
//! To add a key: add the typed field (with its unit and default) to the stage's config, then
//! one row here. `typed_defaults_equal_schema_defaults` checks the two defaults agree.

use std::fmt;

use super::Settings;
use crate::plan::{Algorithm, LaneAxis};
use crate::robot::PlantModel;
use crate::track::ControllerKind;
use crate::track::mppi::critics::PathAngleMode;

/// A TOML section (table) of a preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// `[map]`: the occupancy map.
    Map,
    /// `[planner]`: the coverage planner and the robot's start.
    Planner,
    /// `[costmap]`: Nav2's costmap of the map (static and inflation layers), for MPPI and RPP.
    Costmap,
    /// `[interpolator]`: tracking_pid's path interpolator.
    Interpolator,
    /// `[controller]`: tracking_pid's controller and its node.
    Controller,
    /// `[local_costmap]`: the size of Nav2's local costmap, for RPP and Graceful.
    LocalCostmap,
    /// `[regulated_pure_pursuit]`: Nav2's Regulated Pure Pursuit.
    RegulatedPurePursuit,
    /// `[pure_pursuit]`: pure pursuit as the seed describes it.
    PurePursuit,
    /// `[graceful]`: Nav2's Graceful controller.
    Graceful,
    /// `[mppi]`: Nav2's MPPI controller and its critics.
    Mppi,
    /// `[goal_checker]`: Nav2's SimpleGoalChecker, for the path trackers.
    GoalChecker,
    /// `[progress_checker]`: Nav2's SimpleProgressChecker, for the path trackers.
    ProgressChecker,
    /// `[robot]`: the simulated base and its pose feedback.
    Robot,
    /// `[sim]`: the scheduler.
    Sim,
}

impl Section {
    /// Every section, in file order.
    pub const ALL: [Section; 14] = [
        Section::Map,
        Section::Planner,
        Section::Costmap,
        Section::Interpolator,
        Section::Controller,
        Section::LocalCostmap,
        Section::RegulatedPurePursuit,
        Section::PurePursuit,
        Section::Graceful,
        Section::Mppi,
        Section::GoalChecker,
        Section::ProgressChecker,
        Section::Robot,
        Section::Sim,
    ];

    /// The section's name in a preset file.
    pub const fn name(self) -> &'static str {
        match self {
            Section::Map => "map",
            Section::Planner => "planner",
            Section::Costmap => "costmap",
            Section::Interpolator => "interpolator",
            Section::Controller => "controller",
            Section::LocalCostmap => "local_costmap",
            Section::RegulatedPurePursuit => "regulated_pure_pursuit",
            Section::PurePursuit => "pure_pursuit",
            Section::Graceful => "graceful",
            Section::Mppi => "mppi",
            Section::GoalChecker => "goal_checker",
            Section::ProgressChecker => "progress_checker",
            Section::Robot => "robot",
            Section::Sim => "sim",
        }
    }

    /// The section called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Section> {
        Section::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The group a setting is shown in by the app.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The interpolator's speeds and rate.
    Interpolator,
    /// Gains and switches of the longitudinal loop.
    LongitudinalLoop,
    /// Gains and switches of the lateral loop.
    LateralLoop,
    /// Gains and switches of the angular loop.
    AngularLoop,
    /// The angle-to-speed coupling.
    Coupling,
    /// covtune's per-loop filter cutoffs.
    FilterCutoffs,
    /// covtune's other controller extensions.
    Extensions,
    /// The controller node: control point, modes, rate, timeout.
    ControllerNode,
    /// Nav2's Regulated Pure Pursuit.
    RegulatedPurePursuit,
    /// Pure pursuit.
    PurePursuit,
    /// Nav2's Graceful controller.
    Graceful,
    /// Nav2's MPPI controller: sampling, limits, path handling.
    Mppi,
    /// MPPI's ConstraintCritic.
    MppiConstraintCritic,
    /// MPPI's CostCritic.
    MppiCostCritic,
    /// MPPI's ObstaclesCritic.
    MppiObstaclesCritic,
    /// MPPI's GoalCritic.
    MppiGoalCritic,
    /// MPPI's GoalAngleCritic.
    MppiGoalAngleCritic,
    /// MPPI's PathAlignCritic.
    MppiPathAlignCritic,
    /// MPPI's PathFollowCritic.
    MppiPathFollowCritic,
    /// MPPI's PathAngleCritic.
    MppiPathAngleCritic,
    /// MPPI's PreferForwardCritic.
    MppiPreferForwardCritic,
    /// MPPI's TwirlingCritic.
    MppiTwirlingCritic,
    /// Nav2's costmap of the map (for MPPI and RPP).
    Costmap,
    /// The path trackers' goal and progress checkers.
    GoalChecker,
    /// The size of Nav2's local costmap (RPP, Graceful).
    LocalCostmap,
    /// The simulated base and its pose feedback.
    RobotPlant,
    /// The map, the planner and the start pose.
    PlannerAndMap,
    /// The scheduler.
    Simulation,
}

impl Group {
    /// Every group, in display order.
    pub const ALL: [Group; 28] = [
        Group::Interpolator,
        Group::LongitudinalLoop,
        Group::LateralLoop,
        Group::AngularLoop,
        Group::Coupling,
        Group::FilterCutoffs,
        Group::Extensions,
        Group::ControllerNode,
        Group::RegulatedPurePursuit,
        Group::PurePursuit,
        Group::Graceful,
        Group::Mppi,
        Group::MppiConstraintCritic,
        Group::MppiCostCritic,
        Group::MppiObstaclesCritic,
        Group::MppiGoalCritic,
        Group::MppiGoalAngleCritic,
        Group::MppiPathAlignCritic,
        Group::MppiPathFollowCritic,
        Group::MppiPathAngleCritic,
        Group::MppiPreferForwardCritic,
        Group::MppiTwirlingCritic,
        Group::Costmap,
        Group::GoalChecker,
        Group::LocalCostmap,
        Group::RobotPlant,
        Group::PlannerAndMap,
        Group::Simulation,
    ];

    /// The group's title.
    pub const fn title(self) -> &'static str {
        match self {
            Group::Interpolator => "Interpolator",
            Group::LongitudinalLoop => "Controller: longitudinal loop",
            Group::LateralLoop => "Controller: lateral loop",
            Group::AngularLoop => "Controller: angular loop",
            Group::Coupling => "Coupling",
            Group::FilterCutoffs => "Filter cutoffs (extension)",
            Group::Extensions => "Extensions",
            Group::ControllerNode => "Controller node",
            Group::RegulatedPurePursuit => "Regulated Pure Pursuit (Nav2)",
            Group::PurePursuit => "Pure pursuit",
            Group::Graceful => "Graceful (Nav2)",
            Group::Mppi => "MPPI (Nav2)",
            Group::MppiConstraintCritic => "MPPI: ConstraintCritic",
            Group::MppiCostCritic => "MPPI: CostCritic",
            Group::MppiObstaclesCritic => "MPPI: ObstaclesCritic",
            Group::MppiGoalCritic => "MPPI: GoalCritic",
            Group::MppiGoalAngleCritic => "MPPI: GoalAngleCritic",
            Group::MppiPathAlignCritic => "MPPI: PathAlignCritic",
            Group::MppiPathFollowCritic => "MPPI: PathFollowCritic",
            Group::MppiPathAngleCritic => "MPPI: PathAngleCritic",
            Group::MppiPreferForwardCritic => "MPPI: PreferForwardCritic",
            Group::MppiTwirlingCritic => "MPPI: TwirlingCritic",
            Group::Costmap => "Costmap (Nav2)",
            Group::GoalChecker => "Goal and progress checkers (Nav2)",
            Group::LocalCostmap => "Local costmap size (Nav2)",
            Group::RobotPlant => "Robot plant",
            Group::PlannerAndMap => "Planner and map",
            Group::Simulation => "Simulation",
        }
    }
}

/// Where a setting comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// A parameter of upstream's code (tracking_pid, full_coverage_path_planner; Nav2 for its
    /// controllers and goal checker), with upstream's name and default.
    Upstream,
    /// covtune's option on upstream's behaviour; its default is upstream's behaviour.
    Extension,
    /// A setting of the simulated world (map file, start pose, plant, scheduler).
    Simulation,
}

impl Origin {
    /// The origin in one word, for tables.
    pub const fn label(self) -> &'static str {
        match self {
            Origin::Upstream => "upstream",
            Origin::Extension => "extension",
            Origin::Simulation => "simulation",
        }
    }
}

/// When a change takes effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Apply {
    /// At the next tick of the running simulation.
    Live,
    /// The run restarts.
    Restart,
}

impl Apply {
    /// `live` or `restart`, for tables and tags.
    pub const fn label(self) -> &'static str {
        match self {
            Apply::Live => "live",
            Apply::Restart => "restart",
        }
    }
}

/// When a setting acts on a run at all. Where its condition does not hold, a change of the
/// setting leaves the run bit-identical: the plant's motion, the commands and every metric
/// (the test `inactive_settings_leave_the_run_bit_identical` changes each one in every
/// configuration it does not act in). The app greys such a setting out with the condition on
/// hover; `covtune keys` prints the condition; `sweep` and `tune` refuse to vary it.
#[derive(Clone, Copy)]
pub struct Acts {
    /// The condition in words, as a user writes the keys (`always` when there is none).
    pub when: &'static str,
    holds: fn(&Settings) -> bool,
}

impl Acts {
    /// Whether the setting acts in `settings`.
    pub fn holds(&self, settings: &Settings) -> bool {
        (self.holds)(settings)
    }

    /// Whether the setting acts in every configuration.
    pub fn is_always(&self) -> bool {
        self.when == ALWAYS.when
    }
}

impl fmt::Debug for Acts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Acts({})", self.when)
    }
}

fn kind_is(s: &Settings, kind: ControllerKind) -> bool {
    s.run.controller.kind == kind
}

fn pid(s: &Settings) -> bool {
    kind_is(s, ControllerKind::TrackingPid)
}

fn rpp(s: &Settings) -> bool {
    kind_is(s, ControllerKind::RegulatedPurePursuit)
}

fn mppi(s: &Settings) -> bool {
    kind_is(s, ControllerKind::Mppi)
}

fn rpp_cost_regulated(s: &Settings) -> bool {
    rpp(s)
        && s.run
            .trackers
            .rpp
            .use_cost_regulated_linear_velocity_scaling
}

fn rpp_collision(s: &Settings) -> bool {
    rpp(s) && s.run.trackers.rpp.use_collision_detection
}

/// Whether the run reads its costmap.
fn costmap(s: &Settings) -> bool {
    mppi(s) || rpp_cost_regulated(s) || rpp_collision(s)
}

fn model_is(s: &Settings, models: &[PlantModel]) -> bool {
    models.contains(&s.run.plant.model)
}

const ALWAYS: Acts = Acts {
    when: "always",
    holds: |_| true,
};
const LANES: Acts = Acts {
    when: "planner.algorithm = lanes",
    holds: |s| s.planner.algorithm == Algorithm::Lanes,
};
const PID: Acts = Acts {
    when: "controller.kind = tracking_pid",
    holds: pid,
};
const PID_HOLONOMIC: Acts = Acts {
    when: "controller.kind = tracking_pid and controller.holonomic_robot = true (on a \
           differential drive the lateral loop never reaches the command)",
    holds: |s| pid(s) && s.run.controller.pid.holonomic_robot,
};
const PID_COUPLING: Acts = Acts {
    when: "controller.kind = tracking_pid and controller.coupling_ang_long = true",
    holds: |s| pid(s) && s.run.controller.pid.coupling_ang_long,
};
const NEVER_FEEDFORWARD: Acts = Acts {
    when: "never: upstream's feedforward is dead code (controller.velocity_feedforward is \
           covtune's working one)",
    holds: |_| false,
};
const RPP: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit",
    holds: rpp,
};
const RPP_FIXED_LOOKAHEAD: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_velocity_scaled_lookahead_dist = false",
    holds: |s| rpp(s) && !s.run.trackers.rpp.use_velocity_scaled_lookahead_dist,
};
const RPP_SCALED_LOOKAHEAD: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_velocity_scaled_lookahead_dist = true",
    holds: |s| rpp(s) && s.run.trackers.rpp.use_velocity_scaled_lookahead_dist,
};
const RPP_REGULATED: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_regulated_linear_velocity_scaling = true",
    holds: |s| rpp(s) && s.run.trackers.rpp.use_regulated_linear_velocity_scaling,
};
const RPP_CURVATURE_LOOKAHEAD: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_fixed_curvature_lookahead = true",
    holds: |s| rpp(s) && s.run.trackers.rpp.use_fixed_curvature_lookahead,
};
const RPP_ROTATE: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_rotate_to_heading = true",
    holds: |s| rpp(s) && s.run.trackers.rpp.use_rotate_to_heading,
};
const RPP_COST_REGULATED: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_cost_regulated_linear_velocity_scaling = true",
    holds: rpp_cost_regulated,
};
const RPP_COLLISION: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit and \
           regulated_pure_pursuit.use_collision_detection = true",
    holds: rpp_collision,
};
const PURE_PURSUIT: Acts = Acts {
    when: "controller.kind = pure_pursuit",
    holds: |s| kind_is(s, ControllerKind::PurePursuit),
};
const GRACEFUL: Acts = Acts {
    when: "controller.kind = graceful",
    holds: |s| kind_is(s, ControllerKind::Graceful),
};
const GRACEFUL_INITIAL_ROTATION: Acts = Acts {
    when: "controller.kind = graceful and graceful.initial_rotation = true",
    holds: |s| kind_is(s, ControllerKind::Graceful) && s.run.trackers.graceful.initial_rotation,
};
const GRACEFUL_BACKWARD: Acts = Acts {
    when: "controller.kind = graceful and graceful.initial_rotation = false (Nav2 refuses \
           allow_backward together with initial_rotation)",
    holds: |s| kind_is(s, ControllerKind::Graceful) && !s.run.trackers.graceful.initial_rotation,
};
const MPPI: Acts = Acts {
    when: "controller.kind = mppi",
    holds: mppi,
};
const MPPI_VY: Acts = Acts {
    when: "controller.kind = mppi and mppi.constraint_critic_enabled = true (vy_max widens \
           ConstraintCritic's speed bound; a differential drive has no lateral speed)",
    holds: |s| mppi(s) && s.run.trackers.mppi.critics.constraint.enabled,
};
const NEVER_MPPI_RETRY: Acts = Acts {
    when: "never: once every trajectory collides, Nav2's soft resets cannot succeed (the \
           failure flag stays set), so the run aborts whatever the limit; only the error's \
           count of resets changes",
    holds: |_| false,
};
const COSTMAP: Acts = Acts {
    when: "controller.kind = mppi, or regulated_pure_pursuit with \
           use_cost_regulated_linear_velocity_scaling or use_collision_detection",
    holds: costmap,
};
const COSTMAP_INFLATION: Acts = Acts {
    when: "the costmap is read (controller.kind = mppi, or regulated_pure_pursuit with its \
           cost regulation or collision detection) and costmap.enabled = true",
    holds: |s| costmap(s) && s.costmap.enabled,
};
const COSTMAP_UNKNOWN: Acts = Acts {
    when: "the costmap is read (controller.kind = mppi, or regulated_pure_pursuit with its \
           cost regulation or collision detection), costmap.enabled = true and \
           costmap.track_unknown_space = true (otherwise no cell is unknown)",
    holds: |s| costmap(s) && s.costmap.enabled && s.costmap.track_unknown_space,
};
/// Whether the run's tracker reads the local costmap's size: RPP or Graceful, with its search
/// distance (`search`) or its local plan extent (`extent`) left to the costmap; MPPI, with its
/// search distance left to it (which reads both sides, `search` or `extent` asked).
fn reads_costmap(s: &Settings, search: bool, extent: bool) -> bool {
    let t = &s.run.trackers;
    match s.run.controller.kind {
        ControllerKind::RegulatedPurePursuit => {
            (search && t.rpp.max_robot_pose_search_dist.is_none())
                || (extent && t.rpp.local_plan_extent.is_none())
        }
        ControllerKind::Graceful => {
            (search && t.graceful.max_robot_pose_search_dist.is_none())
                || (extent && t.graceful.local_plan_extent.is_none())
        }
        ControllerKind::Mppi => t.mppi.max_robot_pose_search_dist.is_none(),
        _ => false,
    }
}
const COSTMAP_X: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit or graceful, with its \
           max_robot_pose_search_dist or local_plan_extent left to the costmap, or mppi with \
           its max_robot_pose_search_dist left to it",
    holds: |s| reads_costmap(s, true, true),
};
const COSTMAP_Y: Acts = Acts {
    when: "controller.kind = regulated_pure_pursuit or graceful, with its local_plan_extent \
           left to the costmap, or mppi with its max_robot_pose_search_dist left to it",
    holds: |s| reads_costmap(s, false, true),
};
const TRACKER: Acts = Acts {
    when: "controller.kind is a path tracker (not tracking_pid)",
    holds: |s| s.run.controller.kind.is_path_tracker(),
};
const REALISTIC: Acts = Acts {
    when: "robot.model = realistic",
    holds: |s| model_is(s, &[PlantModel::Realistic]),
};
const REALISTIC_OR_WHEELS: Acts = Acts {
    when: "robot.model = realistic or diff_drive",
    holds: |s| model_is(s, &[PlantModel::Realistic, PlantModel::DiffDrive]),
};
const WHEELS: Acts = Acts {
    when: "robot.model = diff_drive",
    holds: |s| model_is(s, &[PlantModel::DiffDrive]),
};
const NOISE: Acts = Acts {
    when: "robot.model = realistic or diff_drive, with robot.odom_noise_lin or \
           robot.odom_noise_ang above 0",
    holds: |s| {
        let r = &s.run.plant.realistic;
        model_is(s, &[PlantModel::Realistic, PlantModel::DiffDrive])
            && (r.odom_noise_lin > 0.0 || r.odom_noise_ang > 0.0)
    },
};

/// The type and allowed values of a setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A number in [min, max]; `log` asks for a logarithmic slider.
    Float {
        /// Smallest allowed value, in the setting's unit.
        min: f64,
        /// Largest allowed value, in the setting's unit.
        max: f64,
        /// Whether a slider should be logarithmic (gains).
        log: bool,
    },
    /// A whole number in [min, max].
    Int {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// `true` or `false`.
    Bool,
    /// One of a fixed set of words.
    Choice(&'static [&'static str]),
    /// A file path.
    File,
    /// A cutoff frequency \[Hz\]: -1 (unset: upstream's fixed filter) or a value in (0, max].
    Cutoff {
        /// Largest allowed frequency \[Hz\].
        max: f64,
    },
}

impl Kind {
    /// A number in [`min`, `max`], on a linear slider.
    pub const fn float(min: f64, max: f64) -> Kind {
        Kind::Float {
            min,
            max,
            log: false,
        }
    }

    /// A number in [`min`, `max`], on a logarithmic slider (gains).
    pub const fn log_float(min: f64, max: f64) -> Kind {
        Kind::Float {
            min,
            max,
            log: true,
        }
    }

    /// The type and range in words: the "expected ..." of error messages and the type column
    /// of `covtune keys`.
    pub fn describe(&self) -> String {
        match self {
            Kind::Float { min, max, .. } => format!("a number in [{min}, {max}]"),
            Kind::Int { min, max } => format!("an integer in [{min}, {max}]"),
            Kind::Bool => "true or false".to_owned(),
            Kind::Choice(options) => format!("one of {}", options.join(", ")),
            Kind::File => "a file path (string)".to_owned(),
            Kind::Cutoff { max } => format!("-1 (unset) or a frequency in (0, {max}]"),
        }
    }

    /// `value` if it is of this kind and in range (a whole number becomes a float where a float
    /// is asked for); `None` otherwise.
    pub fn check(&self, value: Value) -> Option<Value> {
        match (self, value) {
            (Kind::Float { min, max, .. }, Value::Float(v))
                if v.is_finite() && v >= *min && v <= *max =>
            {
                Some(Value::Float(v))
            }
            (Kind::Float { .. } | Kind::Cutoff { .. }, Value::Int(v)) => {
                self.check(Value::Float(v as f64))
            }
            (Kind::Cutoff { max }, Value::Float(v)) if v == -1.0 || (v > 0.0 && v <= *max) => {
                Some(Value::Float(v))
            }
            (Kind::Int { min, max }, Value::Int(v)) if v >= *min && v <= *max => {
                Some(Value::Int(v))
            }
            (Kind::Bool, Value::Bool(v)) => Some(Value::Bool(v)),
            (Kind::Choice(options), Value::Text(v)) if options.contains(&v.as_str()) => {
                Some(Value::Text(v))
            }
            (Kind::File, Value::Text(v)) if !v.is_empty() => Some(Value::Text(v)),
            _ => None,
        }
    }
}

/// A setting's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A number, in the setting's unit.
    Float(f64),
    /// A whole number.
    Int(i64),
    /// A switch.
    Bool(bool),
    /// A word of a choice, or a path.
    Text(String),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Float(v) => write!(f, "{v}"),
            Value::Int(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
            Value::Text(v) => write!(f, "{v:?}"),
        }
    }
}

/// Which field of [`Settings`] holds a setting: a reader and a writer of that typed field.
/// A writer returns false for a value the field cannot hold (a word outside a choice).
#[derive(Clone, Copy)]
enum Field {
    Float(fn(&Settings) -> f64, fn(&mut Settings, f64)),
    Int(fn(&Settings) -> i64, fn(&mut Settings, i64) -> bool),
    Bool(fn(&Settings) -> bool, fn(&mut Settings, bool)),
    Text(fn(&Settings) -> &str, fn(&mut Settings, &str) -> bool),
}

/// The reader and writer of a plain field: `field!(Float: run.controller.pid.long.kp)`.
macro_rules! field {
    ($variant:ident: $($path:tt)+) => {
        Field::$variant(|s| s.$($path)+, |s, v| s.$($path)+ = v)
    };
}

/// The reader and writer of a choice field (an enum implementing [`Choice`]).
macro_rules! choice_field {
    ($($path:tt)+) => {
        Field::Text(|s| s.$($path)+.name(), |s, v| set_choice(&mut s.$($path)+, v))
    };
}

/// The reader and writer of a whole-number field of any unsigned type: a value outside the
/// type is refused.
macro_rules! int_field {
    ($($path:tt)+) => {
        Field::Int(
            |s| i64::try_from(s.$($path)+).unwrap_or(i64::MAX),
            |s, v| match v.try_into() {
                Ok(v) => {
                    s.$($path)+ = v;
                    true
                }
                Err(_) => false,
            },
        )
    };
}

/// The reader and writer of a cutoff field: `None` reads and writes as -1.
macro_rules! cutoff_field {
    ($($path:tt)+) => {
        Field::Float(
            |s| s.$($path)+.unwrap_or(CUTOFF_UNSET),
            |s, v| s.$($path)+ = (v != CUTOFF_UNSET).then_some(v),
        )
    };
}

/// The reader and writer of a setting that defaults to a size of the local costmap
/// (`Option<f64>`, `None` = derived): it reads as the derived value while unset, and a value
/// equal to the derived one leaves (or makes) it unset, so a saved preset reads back as it was.
macro_rules! or_costmap_field {
    ($derived:ident: $($path:tt)+) => {
        Field::Float(
            |s| s.$($path)+.unwrap_or_else(|| s.run.trackers.local_costmap.$derived()),
            |s, v| {
                let derived = s.run.trackers.local_costmap.$derived();
                s.$($path)+ = (v != derived).then_some(v);
            },
        )
    };
}

/// The value of an unset cutoff frequency in a preset \[Hz\].
pub const CUTOFF_UNSET: f64 = -1.0;

/// One setting of the schema.
#[derive(Clone, Copy)]
pub struct Param {
    /// TOML section (table).
    pub section: Section,
    /// Key within the section; the upstream parameter name where one exists.
    pub key: &'static str,
    /// Type and range.
    pub kind: Kind,
    /// Unit, for display ("" for none).
    pub unit: &'static str,
    /// When a change applies.
    pub apply: Apply,
    /// Where the app shows the setting.
    pub group: Group,
    /// Upstream's parameter, covtune's extension or a setting of the simulation.
    pub origin: Origin,
    /// What the setting does.
    pub doc: &'static str,
    /// When the setting acts on a run at all.
    pub acts: Acts,
    field: Field,
}

impl fmt::Debug for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Param({})", self.name())
    }
}

impl Param {
    /// `section.key`, as `--set` and error messages write it.
    pub fn name(&self) -> String {
        format!("{}.{}", self.section.name(), self.key)
    }

    /// Whether the setting acts on a run driven by `kind` (the app shows only those): the
    /// interpolator and `[controller]` but its kind and rate belong to tracking_pid, each
    /// path tracker's section to it, the goal checker to every path tracker; the rest to all.
    pub fn applies_to(&self, kind: ControllerKind) -> bool {
        match self.section {
            Section::Interpolator => kind == ControllerKind::TrackingPid,
            Section::Controller => {
                matches!(self.key, "kind" | "loop_rate") || kind == ControllerKind::TrackingPid
            }
            Section::RegulatedPurePursuit => kind == ControllerKind::RegulatedPurePursuit,
            Section::PurePursuit => kind == ControllerKind::PurePursuit,
            Section::Graceful => kind == ControllerKind::Graceful,
            Section::Mppi => kind == ControllerKind::Mppi,
            Section::Costmap => kind.reads_costmap(),
            Section::GoalChecker | Section::ProgressChecker => kind.is_path_tracker(),
            Section::LocalCostmap => matches!(
                kind,
                ControllerKind::RegulatedPurePursuit
                    | ControllerKind::Graceful
                    | ControllerKind::Mppi
            ),
            Section::Map | Section::Planner | Section::Robot | Section::Sim => true,
        }
    }

    /// The setting's default: its value in `Settings::default()` (upstream's, where upstream
    /// has the setting; the typed configs' `Default`s are the one place defaults are written).
    pub fn default_value(&self) -> Value {
        self.get(defaults())
    }

    /// `Err` with the condition, in words, when the setting has no effect on a run with
    /// `settings` (see [`Acts`]).
    pub fn acts_in(&self, settings: &Settings) -> Result<(), String> {
        if self.acts.holds(settings) {
            Ok(())
        } else {
            Err(format!(
                "{} has no effect here: it acts only when {}",
                self.name(),
                self.acts.when
            ))
        }
    }

    /// The setting's value in `settings`.
    pub fn get(&self, settings: &Settings) -> Value {
        match self.field {
            Field::Float(get, _) => Value::Float(get(settings)),
            Field::Int(get, _) => Value::Int(get(settings)),
            Field::Bool(get, _) => Value::Bool(get(settings)),
            Field::Text(get, _) => Value::Text(get(settings).to_owned()),
        }
    }

    /// Writes `value` into `settings`. Returns false, and changes nothing, when `value` does not
    /// fit the field. Ranges are not checked here: see [`Kind::check`].
    pub(super) fn put(&self, settings: &mut Settings, value: &Value) -> bool {
        match (self.field, value) {
            (Field::Float(_, set), Value::Float(v)) => set(settings, *v),
            (Field::Int(_, set), Value::Int(v)) => return set(settings, *v),
            (Field::Bool(_, set), Value::Bool(v)) => set(settings, *v),
            (Field::Text(_, set), Value::Text(v)) => return set(settings, v),
            _ => return false,
        }
        true
    }
}

/// A setting whose value is one of a few words.
trait Choice: Copy + PartialEq + 'static {
    /// Every value, in the order of [`Choice::NAMES`].
    const ALL: &'static [Self];
    /// The words, in the order of [`Choice::ALL`].
    const NAMES: &'static [&'static str];

    /// The word for this value.
    fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .zip(Self::NAMES)
            .find(|(v, _)| **v == self)
            .map_or("", |(_, name)| name)
    }
}

/// Sets `slot` to the choice called `name`; false if there is none.
fn set_choice<T: Choice>(slot: &mut T, name: &str) -> bool {
    match T::NAMES.iter().position(|n| *n == name) {
        Some(i) => {
            *slot = T::ALL[i];
            true
        }
        None => false,
    }
}

impl Choice for Algorithm {
    const ALL: &'static [Self] = &[Algorithm::Spiral, Algorithm::Lanes];
    const NAMES: &'static [&'static str] = &["spiral", "lanes"];
}

impl Choice for LaneAxis {
    const ALL: &'static [Self] = &[LaneAxis::X, LaneAxis::Y];
    const NAMES: &'static [&'static str] = &["x", "y"];
}

impl Choice for PlantModel {
    const ALL: &'static [Self] = &[
        PlantModel::Ideal,
        PlantModel::Realistic,
        PlantModel::DiffDrive,
    ];
    const NAMES: &'static [&'static str] = &["ideal", "realistic", "diff_drive"];
}

impl Choice for ControllerKind {
    const ALL: &'static [Self] = &ControllerKind::ALL;
    const NAMES: &'static [&'static str] = &ControllerKind::NAMES;
}

impl Choice for PathAngleMode {
    const ALL: &'static [Self] = &[
        PathAngleMode::ForwardPreference,
        PathAngleMode::NoDirectionalPreference,
        PathAngleMode::ConsiderFeasiblePathOrientations,
    ];
    const NAMES: &'static [&'static str] = &[
        "forward_preference",
        "no_directional_preference",
        "consider_feasible_path_orientations",
    ];
}

/// The rows of one of tracking_pid's three loops.
#[derive(Clone, Copy)]
struct LoopRows {
    kp: Param,
    ki: Param,
    kd: Param,
    feedback: Param,
    feedforward: Param,
    cutoff: Param,
}

/// The rows of loop `$field` (index `$k` of the per-loop arrays): keys suffixed `$suffix`,
/// shown in `$group`, gains up to `$max`, acting when `$acts` holds.
macro_rules! pid_loop {
    ($field:ident, $k:literal, $suffix:literal, $what:literal, $group:ident, $max:literal, $acts:expr) => {
        LoopRows {
            kp: Param {
                section: Section::Controller,
                key: concat!("Kp_", $suffix),
                kind: Kind::log_float(0.0, $max),
                unit: "1/s",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: $acts,
                doc: concat!("P gain on the filtered ", $what, " error"),
                field: field!(Float: run.controller.pid.$field.kp),
            },
            ki: Param {
                section: Section::Controller,
                key: concat!("Ki_", $suffix),
                kind: Kind::log_float(0.0, 2.0),
                unit: "1/s^2",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: $acts,
                doc: concat!("I gain on the integral of the ", $what, " error"),
                field: field!(Float: run.controller.pid.$field.ki),
            },
            kd: Param {
                section: Section::Controller,
                key: concat!("Kd_", $suffix),
                kind: Kind::log_float(0.0, $max),
                unit: "",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: $acts,
                doc: concat!("D gain on the filtered ", $what, " error rate"),
                field: field!(Float: run.controller.pid.$field.kd),
            },
            feedback: Param {
                section: Section::Controller,
                key: concat!("feedback_", $suffix),
                kind: Kind::Bool,
                unit: "",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: $acts,
                doc: concat!("include the ", $what, " loop's P+I+D in the command"),
                field: field!(Bool: run.controller.pid.feedback[$k]),
            },
            feedforward: Param {
                section: Section::Controller,
                key: concat!("feedforward_", $suffix),
                kind: Kind::Bool,
                unit: "",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: NEVER_FEEDFORWARD,
                doc: "upstream flag, no effect: upstream's feedforward is dead code",
                field: field!(Bool: run.controller.pid.feedforward[$k]),
            },
            cutoff: Param {
                section: Section::Controller,
                key: concat!("cutoff_frequency_", $suffix),
                kind: Kind::Cutoff { max: 1000.0 },
                unit: "Hz",
                apply: Live,
                group: Group::FilterCutoffs,
                origin: Origin::Extension,
                acts: $acts,
                doc: concat!(
                    "extension: low-pass cutoff of the ",
                    $what,
                    " loop; -1 = upstream's fixed filter at a quarter of the loop rate"
                ),
                field: cutoff_field!(run.controller.pid.cutoff_frequency[$k]),
            },
        }
    };
}

/// tracking_pid's loops: longitudinal, lateral (on a holonomic base only), angular.
const LOOPS: [LoopRows; 3] = [
    pid_loop!(long, 0, "long", "longitudinal", LongitudinalLoop, 5.0, PID),
    pid_loop!(lat, 1, "lat", "lateral", LateralLoop, 10.0, PID_HOLONOMIC),
    pid_loop!(ang, 2, "ang", "angular (bearing)", AngularLoop, 10.0, PID),
];

use Apply::{Live, Restart};

/// Every setting covtune knows, grouped by section in file order: the rows up to `[graceful]`,
/// then `[mppi]`'s (its own and each critic's, written once per critic by `critic!`), then
/// the rest.
pub static SCHEMA: &[Param] = &join::<ROW_COUNT>(&[
    HEAD,
    MPPI_ROWS,
    &CONSTRAINT_CRITIC,
    &COST_CRITIC,
    &OBSTACLES_CRITIC,
    &GOAL_CRITIC,
    &GOAL_ANGLE_CRITIC,
    &PATH_ALIGN_CRITIC,
    &PATH_FOLLOW_CRITIC,
    &PATH_ANGLE_CRITIC,
    &PREFER_FORWARD_CRITIC,
    &TWIRLING_CRITIC,
    TAIL,
]);

/// The number of rows of [`SCHEMA`].
const ROW_COUNT: usize = HEAD.len()
    + MPPI_ROWS.len()
    + CONSTRAINT_CRITIC.len()
    + COST_CRITIC.len()
    + OBSTACLES_CRITIC.len()
    + GOAL_CRITIC.len()
    + GOAL_ANGLE_CRITIC.len()
    + PATH_ALIGN_CRITIC.len()
    + PATH_FOLLOW_CRITIC.len()
    + PATH_ANGLE_CRITIC.len()
    + PREFER_FORWARD_CRITIC.len()
    + TWIRLING_CRITIC.len()
    + TAIL.len();

/// `parts` one after the other; `N` is their total length (checked when the schema is
/// compiled).
const fn join<const N: usize>(parts: &[&[Param]]) -> [Param; N] {
    let mut out = [parts[0][0]; N];
    let (mut k, mut i) = (0, 0);
    while i < parts.len() {
        let mut j = 0;
        while j < parts[i].len() {
            out[k] = parts[i][j];
            k += 1;
            j += 1;
        }
        i += 1;
    }
    assert!(k == N, "ROW_COUNT is not the number of rows");
    out
}

/// The rows from `[map]` to `[graceful]`. (3.1416 is upstream's cfg limit, not pi.)
#[allow(clippy::approx_constant)]
const HEAD: &[Param] = &[
    // [map]
    Param {
        section: Section::Map,
        key: "file",
        kind: Kind::File,
        unit: "",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "ROS map_server YAML file; relative paths are tried against the preset's folder, the working directory and covtune's own folder",
        field: Field::Text(
            |s| &s.map.file,
            |s, v| {
                s.map.file = v.to_owned();
                true
            },
        ),
    },
    // [planner]
    Param {
        section: Section::Planner,
        key: "algorithm",
        kind: Kind::Choice(Algorithm::NAMES),
        unit: "",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Extension,
        acts: ALWAYS,
        doc: "coverage pattern: FCPP's spiral or boustrophedon lanes on the same tile grid",
        field: choice_field!(planner.algorithm),
    },
    Param {
        section: Section::Planner,
        key: "robot_radius",
        kind: Kind::float(0.01, 5.0),
        unit: "m",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Upstream,
        acts: ALWAYS,
        doc: "robot radius; sets the square collision window of each tile",
        field: field!(Float: planner.robot_radius),
    },
    Param {
        section: Section::Planner,
        key: "tool_radius",
        kind: Kind::float(0.01, 5.0),
        unit: "m",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Upstream,
        acts: ALWAYS,
        doc: "tool radius; the tile (and lane spacing) is one tool diameter",
        field: field!(Float: planner.tool_radius),
    },
    Param {
        section: Section::Planner,
        key: "start_x",
        kind: Kind::float(-1e4, 1e4),
        unit: "m",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "robot start position x in the map frame",
        field: field!(Float: planner.start.x),
    },
    Param {
        section: Section::Planner,
        key: "start_y",
        kind: Kind::float(-1e4, 1e4),
        unit: "m",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "robot start position y in the map frame",
        field: field!(Float: planner.start.y),
    },
    Param {
        section: Section::Planner,
        key: "start_yaw",
        kind: Kind::float(-7.0, 7.0),
        unit: "rad",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "robot start heading",
        field: field!(Float: planner.start.yaw),
    },
    Param {
        section: Section::Planner,
        key: "unknown_is_free",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Extension,
        acts: ALWAYS,
        doc: "treat unknown map cells as free (ROS1 FCPP does)",
        field: field!(Bool: planner.unknown_is_free),
    },
    Param {
        section: Section::Planner,
        key: "drop_duplicates",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Extension,
        acts: ALWAYS,
        doc: "drop consecutive identical poses (FCPP keeps them; each costs one interpolator tick)",
        field: field!(Bool: planner.drop_duplicates),
    },
    Param {
        section: Section::Planner,
        key: "lane_axis",
        kind: Kind::Choice(LaneAxis::NAMES),
        unit: "",
        apply: Restart,
        group: Group::PlannerAndMap,
        origin: Origin::Extension,
        acts: LANES,
        doc: "map axis the boustrophedon lanes run along",
        field: choice_field!(planner.lane_axis),
    },
    // [costmap]
    Param {
        section: Section::Costmap,
        key: "footprint_padding",
        kind: Kind::float(0.0, 1.0),
        unit: "m",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP,
        doc: "added to each coordinate of the footprint, Nav2's 16-gon of planner.robot_radius",
        field: field!(Float: costmap.footprint_padding),
    },
    Param {
        section: Section::Costmap,
        key: "track_unknown_space",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP,
        doc: "unknown map cells stay unknown (255) instead of free",
        field: field!(Bool: costmap.track_unknown_space),
    },
    Param {
        section: Section::Costmap,
        key: "enabled",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP,
        doc: "whether the inflation layer runs (off: only the map's obstacles cost)",
        field: field!(Bool: costmap.enabled),
    },
    Param {
        section: Section::Costmap,
        key: "inflation_radius",
        kind: Kind::float(0.0, 10.0),
        unit: "m",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP_INFLATION,
        doc: "distance from an obstacle up to which the inflation layer adds cost",
        field: field!(Float: costmap.inflation_radius),
    },
    Param {
        section: Section::Costmap,
        key: "cost_scaling_factor",
        kind: Kind::float(0.01, 100.0),
        unit: "1/m",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP_INFLATION,
        doc: "rate of the exponential decay of the cost beyond the inscribed radius",
        field: field!(Float: costmap.cost_scaling_factor),
    },
    Param {
        section: Section::Costmap,
        key: "inflate_unknown",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP_UNKNOWN,
        doc: "inflated cost may be written over unknown cells whatever its value",
        field: field!(Bool: costmap.inflate_unknown),
    },
    Param {
        section: Section::Costmap,
        key: "inflate_around_unknown",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::Costmap,
        origin: Origin::Upstream,
        acts: COSTMAP_UNKNOWN,
        doc: "unknown cells are inflated from like obstacles",
        field: field!(Bool: costmap.inflate_around_unknown),
    },
    // [interpolator]
    Param {
        section: Section::Interpolator,
        key: "target_x_vel",
        kind: Kind::float(0.01, 10.0),
        unit: "m/s",
        apply: Live,
        group: Group::Interpolator,
        origin: Origin::Upstream,
        acts: PID,
        doc: "cruise speed of the target along each section",
        field: field!(Float: run.interp.target_x_vel),
    },
    Param {
        section: Section::Interpolator,
        key: "target_x_acc",
        kind: Kind::float(0.001, 100.0),
        unit: "m/s^2",
        apply: Live,
        group: Group::Interpolator,
        origin: Origin::Upstream,
        acts: PID,
        doc: "acceleration and deceleration of the target in each section",
        field: field!(Float: run.interp.target_x_acc),
    },
    Param {
        section: Section::Interpolator,
        key: "target_yaw_vel",
        kind: Kind::float(0.01, 10.0),
        unit: "rad/s",
        apply: Live,
        group: Group::Interpolator,
        origin: Origin::Upstream,
        acts: PID,
        doc: "cruise yaw rate of the target",
        field: field!(Float: run.interp.target_yaw_vel),
    },
    Param {
        section: Section::Interpolator,
        key: "target_yaw_acc",
        kind: Kind::float(0.001, 100.0),
        unit: "rad/s^2",
        apply: Live,
        group: Group::Interpolator,
        origin: Origin::Upstream,
        acts: PID,
        doc: "yaw acceleration and deceleration of the target",
        field: field!(Float: run.interp.target_yaw_acc),
    },
    Param {
        section: Section::Interpolator,
        key: "rate",
        kind: Kind::float(1.0, 1000.0),
        unit: "Hz",
        apply: Restart,
        group: Group::Interpolator,
        origin: Origin::Upstream,
        acts: PID,
        doc: "interpolator timer rate",
        field: field!(Float: run.interp.rate),
    },
    // [controller]
    Param {
        section: Section::Controller,
        key: "kind",
        kind: Kind::Choice(&ControllerKind::NAMES),
        unit: "",
        apply: Restart,
        group: Group::ControllerNode,
        origin: Origin::Extension,
        acts: ALWAYS,
        doc: "which controller drives the robot: tracking_pid on the interpolator's carrot, or a path tracker on the plan (regulated_pure_pursuit, pure_pursuit, graceful: see their sections)",
        field: choice_field!(run.controller.kind),
    },
    Param {
        section: Section::Controller,
        key: "l",
        kind: Kind::float(-10.0, 10.0),
        unit: "m",
        apply: Live,
        group: Group::ControllerNode,
        origin: Origin::Upstream,
        acts: PID,
        doc: "distance of the control point ahead of base_link; negative tracks backwards",
        field: field!(Float: run.controller.pid.l),
    },
    // The three loops' gains, then their feedback and feedforward flags, as upstream's
    // Pid.cfg lists them (each loop's rows are `LOOPS`' entries, written once).
    LOOPS[0].kp,
    LOOPS[0].ki,
    LOOPS[0].kd,
    LOOPS[1].kp,
    LOOPS[1].ki,
    LOOPS[1].kd,
    LOOPS[2].kp,
    LOOPS[2].ki,
    LOOPS[2].kd,
    LOOPS[0].feedback,
    LOOPS[1].feedback,
    LOOPS[2].feedback,
    LOOPS[0].feedforward,
    LOOPS[1].feedforward,
    LOOPS[2].feedforward,
    Param {
        section: Section::Controller,
        key: "coupling_ang_long",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::Coupling,
        origin: Origin::Upstream,
        acts: PID,
        doc: "scale the forward command down with the angular error",
        field: field!(Bool: run.controller.pid.coupling_ang_long),
    },
    Param {
        section: Section::Controller,
        key: "dead_zone_yaw_error_cal",
        kind: Kind::float(0.0, 3.1416),
        unit: "rad",
        apply: Live,
        group: Group::Coupling,
        origin: Origin::Upstream,
        acts: PID_COUPLING,
        doc: "coupling: angular error below which the forward command is not scaled",
        field: field!(Float: run.controller.pid.dead_zone_yaw_error_cal),
    },
    Param {
        section: Section::Controller,
        key: "max_yaw_error_cal",
        kind: Kind::float(0.0, 3.1416),
        unit: "rad",
        apply: Live,
        group: Group::Coupling,
        origin: Origin::Upstream,
        acts: PID_COUPLING,
        doc: "coupling: angular error at which the forward command is scaled to zero",
        field: field!(Float: run.controller.pid.max_yaw_error_cal),
    },
    Param {
        section: Section::Controller,
        key: "controller_timeout",
        kind: Kind::float(0.0, 10.0),
        unit: "s",
        apply: Live,
        group: Group::ControllerNode,
        origin: Origin::Upstream,
        acts: PID,
        doc: "the controller goes idle when its setpoint is older than this",
        field: field!(Float: run.controller.node.controller_timeout),
    },
    Param {
        section: Section::Controller,
        key: "track_base_link",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::ControllerNode,
        origin: Origin::Upstream,
        acts: PID,
        doc: "shift the goal by l along its heading so base_link ends on the path",
        field: field!(Bool: run.controller.pid.track_base_link),
    },
    Param {
        section: Section::Controller,
        key: "holonomic_robot",
        kind: Kind::Bool,
        unit: "",
        apply: Restart,
        group: Group::ControllerNode,
        origin: Origin::Upstream,
        acts: PID,
        doc: "command a lateral speed from the lateral loop; no sign(l) on the yaw rate",
        field: field!(Bool: run.controller.pid.holonomic_robot),
    },
    Param {
        section: Section::Controller,
        key: "loop_rate",
        kind: Kind::float(1.0, 1000.0),
        unit: "Hz",
        apply: Restart,
        group: Group::ControllerNode,
        origin: Origin::Upstream,
        acts: ALWAYS,
        doc: "controller loop rate",
        field: field!(Float: run.controller.node.loop_rate),
    },
    LOOPS[0].cutoff,
    LOOPS[1].cutoff,
    LOOPS[2].cutoff,
    Param {
        section: Section::Controller,
        key: "velocity_feedforward",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::Extensions,
        origin: Origin::Extension,
        acts: PID,
        doc: "extension: add the target's speed and yaw rate to the commands (upstream's feedforward never worked)",
        field: field!(Bool: run.controller.pid.velocity_feedforward),
    },
    // [local_costmap]
    Param {
        section: Section::LocalCostmap,
        key: "width",
        kind: Kind::Int { min: 1, max: 40 },
        unit: "m",
        apply: Restart,
        group: Group::LocalCostmap,
        origin: Origin::Upstream,
        acts: COSTMAP_X,
        doc: "width of Nav2's rolling local costmap (nav2_params.yaml's 3; Costmap2DROS declares 5): half its getSizeInMetersX, (width / resolution - 0.5) * resolution, is RPP's and Graceful's default max_robot_pose_search_dist, half the larger side their local plan's extent; half the larger side in whole cells, MPPI's default max_robot_pose_search_dist",
        field: Field::Int(
            |s| s.run.trackers.local_costmap.width,
            |s, v| {
                s.run.trackers.local_costmap.width = v;
                true
            },
        ),
    },
    Param {
        section: Section::LocalCostmap,
        key: "height",
        kind: Kind::Int { min: 1, max: 40 },
        unit: "m",
        apply: Restart,
        group: Group::LocalCostmap,
        origin: Origin::Upstream,
        acts: COSTMAP_Y,
        doc: "height of Nav2's rolling local costmap (nav2_params.yaml's 3): half the larger side is RPP's and Graceful's local plan extent, and (in whole cells) MPPI's default max_robot_pose_search_dist",
        field: Field::Int(
            |s| s.run.trackers.local_costmap.height,
            |s, v| {
                s.run.trackers.local_costmap.height = v;
                true
            },
        ),
    },
    Param {
        section: Section::LocalCostmap,
        key: "resolution",
        kind: Kind::float(0.005, 1.0),
        unit: "m",
        apply: Restart,
        group: Group::LocalCostmap,
        origin: Origin::Upstream,
        acts: COSTMAP_X,
        doc: "cell size of Nav2's local costmap (nav2_params.yaml's 0.05; Costmap2DROS declares 0.1): its sides are a whole number of cells less half a cell",
        field: field!(Float: run.trackers.local_costmap.resolution),
    },
    // [regulated_pure_pursuit]
    Param {
        section: Section::RegulatedPurePursuit,
        key: "desired_linear_vel",
        kind: Kind::float(0.01, 5.0),
        unit: "m/s",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "cruise (and largest) forward speed",
        field: field!(Float: run.trackers.rpp.desired_linear_vel),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "lookahead_dist",
        kind: Kind::float(0.05, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_FIXED_LOOKAHEAD,
        doc: "fixed look-ahead distance",
        field: field!(Float: run.trackers.rpp.lookahead_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "min_lookahead_dist",
        kind: Kind::float(0.05, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_SCALED_LOOKAHEAD,
        doc: "lower bound of the speed-scaled look-ahead",
        field: field!(Float: run.trackers.rpp.min_lookahead_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "max_lookahead_dist",
        kind: Kind::float(0.05, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_SCALED_LOOKAHEAD,
        doc: "upper bound of the speed-scaled look-ahead",
        field: field!(Float: run.trackers.rpp.max_lookahead_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "lookahead_time",
        kind: Kind::float(0.1, 10.0),
        unit: "s",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_SCALED_LOOKAHEAD,
        doc: "speed-scaled look-ahead = measured speed times this",
        field: field!(Float: run.trackers.rpp.lookahead_time),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "use_velocity_scaled_lookahead_dist",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "scale the look-ahead with the measured speed",
        field: field!(Bool: run.trackers.rpp.use_velocity_scaled_lookahead_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "rotate_to_heading_angular_vel",
        kind: Kind::float(0.01, 10.0),
        unit: "rad/s",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_ROTATE,
        doc: "yaw rate of the in-place rotations",
        field: field!(Float: run.trackers.rpp.rotate_to_heading_angular_vel),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "min_approach_linear_velocity",
        kind: Kind::float(0.0, 5.0),
        unit: "m/s",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "floor of the slowdown near the goal",
        field: field!(Float: run.trackers.rpp.min_approach_linear_velocity),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "approach_velocity_scaling_dist",
        kind: Kind::float(0.0, 10.0),
        unit: "m",
        apply: Restart,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "remaining plan length below which the robot slows toward the goal (read at start-up: kilted does not update it live)",
        field: field!(Float: run.trackers.rpp.approach_velocity_scaling_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "use_regulated_linear_velocity_scaling",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "slow down on curvature tighter than regulated_linear_scaling_min_radius",
        field: field!(Bool: run.trackers.rpp.use_regulated_linear_velocity_scaling),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "regulated_linear_scaling_min_radius",
        kind: Kind::float(0.01, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_REGULATED,
        doc: "turning radius below which the speed is scaled by radius over this",
        field: field!(Float: run.trackers.rpp.regulated_linear_scaling_min_radius),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "regulated_linear_scaling_min_speed",
        kind: Kind::float(0.0, 5.0),
        unit: "m/s",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "floor of the curvature regulation",
        field: field!(Float: run.trackers.rpp.regulated_linear_scaling_min_speed),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "use_fixed_curvature_lookahead",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "take the curvature from a carrot at curvature_lookahead_dist",
        field: field!(Bool: run.trackers.rpp.use_fixed_curvature_lookahead),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "curvature_lookahead_dist",
        kind: Kind::float(0.05, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_CURVATURE_LOOKAHEAD,
        doc: "look-ahead of the curvature carrot",
        field: field!(Float: run.trackers.rpp.curvature_lookahead_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "use_rotate_to_heading",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "rotate in place toward the path and to the goal's heading",
        field: field!(Bool: run.trackers.rpp.use_rotate_to_heading),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "rotate_to_heading_min_angle",
        kind: Kind::float(0.0, 3.1416),
        unit: "rad",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_ROTATE,
        doc: "bearing of the carrot above which the robot rotates in place",
        field: field!(Float: run.trackers.rpp.rotate_to_heading_min_angle),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "max_angular_accel",
        kind: Kind::float(0.01, 100.0),
        unit: "rad/s^2",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_ROTATE,
        doc: "angular acceleration limit of the in-place rotations",
        field: field!(Float: run.trackers.rpp.max_angular_accel),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "allow_reversing",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "drive backwards to a carrot behind the robot; the look-ahead stops at cusps (with use_rotate_to_heading on, accepted at start-up but refused live, as kilted does)",
        field: field!(Bool: run.trackers.rpp.allow_reversing),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "max_robot_pose_search_dist",
        kind: Kind::float(0.1, 20.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "integrated plan length searched for the closest pose; unset, Nav2's default: half the local costmap's x size (local_costmap: 1.4875 for its default 3 m)",
        field: or_costmap_field!(default_search_dist: run.trackers.rpp.max_robot_pose_search_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "interpolate_curvature_after_goal",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_CURVATURE_LOOKAHEAD,
        doc: "extrapolate the curvature carrot past the plan's end; turned off at start-up unless use_fixed_curvature_lookahead is on; while on, a single-pose plan is refused (Nav2 kilted)",
        field: field!(Bool: run.trackers.rpp.interpolate_curvature_after_goal),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "stateful",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_ROTATE,
        doc: "latch the goal tolerance for the rotation to the goal's heading",
        field: field!(Bool: run.trackers.rpp.stateful),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "local_plan_extent",
        kind: Kind::float(0.1, 20.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Extension,
        acts: RPP,
        doc: "the local plan ends at the first pose farther than this from the robot; unset, Nav2's rule: half the local costmap's larger side (local_costmap: 1.4875 for its default 3 m)",
        field: or_costmap_field!(max_extent: run.trackers.rpp.local_plan_extent),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "path_spacing",
        kind: Kind::float(0.01, 1.0),
        unit: "m",
        apply: Restart,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Extension,
        acts: RPP,
        doc: "the plan is densified to a pose at most this far apart (Nav2's planners give one per 0.05 m costmap cell)",
        field: field!(Float: run.trackers.rpp.path_spacing),
    },
    // [regulated_pure_pursuit]: the costmap's rows
    Param {
        section: Section::RegulatedPurePursuit,
        key: "use_cost_regulated_linear_velocity_scaling",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "slow down near obstacles, by the distance to the nearest one read back from the costmap's cost under the robot",
        field: field!(Bool: run.trackers.rpp.use_cost_regulated_linear_velocity_scaling),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "cost_scaling_dist",
        kind: Kind::float(0.0, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_COST_REGULATED,
        doc: "distance to the nearest obstacle below which the speed is scaled by cost_scaling_gain times the distance over this",
        field: field!(Float: run.trackers.rpp.cost_scaling_dist),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "cost_scaling_gain",
        kind: Kind::float(0.0, 1.0),
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_COST_REGULATED,
        doc: "factor on the cost regulation's distance ratio (at most 1)",
        field: field!(Float: run.trackers.rpp.cost_scaling_gain),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "inflation_cost_scaling_factor",
        kind: Kind::float(0.01, 100.0),
        unit: "1/m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_COST_REGULATED,
        doc: "the inflation layer's decay rate the distance is read back with (Nav2: should equal costmap.cost_scaling_factor; its defaults 3 and 10 differ)",
        field: field!(Float: run.trackers.rpp.inflation_cost_scaling_factor),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "use_collision_detection",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP,
        doc: "refuse a command whose arc makes the footprint touch an obstacle before the carrot (the run aborts, as Nav2's task)",
        field: field!(Bool: run.trackers.rpp.use_collision_detection),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "max_allowed_time_to_collision_up_to_carrot",
        kind: Kind::float(0.0, 10.0),
        unit: "s",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_COLLISION,
        doc: "how far ahead in time the commanded arc is checked for collisions (up to the carrot)",
        field: field!(Float: run.trackers.rpp.max_allowed_time_to_collision_up_to_carrot),
    },
    Param {
        section: Section::RegulatedPurePursuit,
        key: "min_distance_to_obstacle",
        kind: Kind::float(-1.0, 10.0),
        unit: "m",
        apply: Live,
        group: Group::RegulatedPurePursuit,
        origin: Origin::Upstream,
        acts: RPP_COLLISION,
        doc: "when positive, the arc is checked at least this far ahead at the command's speed; -1 = off",
        field: field!(Float: run.trackers.rpp.min_distance_to_obstacle),
    },
    // [pure_pursuit]
    Param {
        section: Section::PurePursuit,
        key: "lookahead_dist",
        kind: Kind::float(0.05, 10.0),
        unit: "m",
        apply: Live,
        group: Group::PurePursuit,
        origin: Origin::Extension,
        acts: PURE_PURSUIT,
        doc: "radius of the look-ahead circle",
        field: field!(Float: run.trackers.pure_pursuit.lookahead_dist),
    },
    Param {
        section: Section::PurePursuit,
        key: "linear_vel",
        kind: Kind::float(0.01, 5.0),
        unit: "m/s",
        apply: Live,
        group: Group::PurePursuit,
        origin: Origin::Extension,
        acts: PURE_PURSUIT,
        doc: "the fixed forward speed",
        field: field!(Float: run.trackers.pure_pursuit.linear_vel),
    },
    Param {
        section: Section::PurePursuit,
        key: "goal_rotation_vel",
        kind: Kind::float(0.01, 10.0),
        unit: "rad/s",
        apply: Live,
        group: Group::PurePursuit,
        origin: Origin::Extension,
        acts: PURE_PURSUIT,
        doc: "yaw rate of the in-place turn to the goal's heading at the end",
        field: field!(Float: run.trackers.pure_pursuit.goal_rotation_vel),
    },
    Param {
        section: Section::PurePursuit,
        key: "max_robot_pose_search_dist",
        kind: Kind::float(0.1, 20.0),
        unit: "m",
        apply: Live,
        group: Group::PurePursuit,
        origin: Origin::Extension,
        acts: PURE_PURSUIT,
        doc: "integrated plan length searched for the closest pose",
        field: field!(Float: run.trackers.pure_pursuit.max_robot_pose_search_dist),
    },
    Param {
        section: Section::PurePursuit,
        key: "path_spacing",
        kind: Kind::float(0.01, 1.0),
        unit: "m",
        apply: Restart,
        group: Group::PurePursuit,
        origin: Origin::Extension,
        acts: PURE_PURSUIT,
        doc: "the plan is densified to a pose at most this far apart (the closest-pose search moves by poses)",
        field: field!(Float: run.trackers.pure_pursuit.path_spacing),
    },
    // [graceful]
    Param {
        section: Section::Graceful,
        key: "min_lookahead",
        kind: Kind::float(0.0, 10.0),
        unit: "m",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "far from the goal, a motion target closer than this along the plan is refused",
        field: field!(Float: run.trackers.graceful.min_lookahead),
    },
    Param {
        section: Section::Graceful,
        key: "max_lookahead",
        kind: Kind::float(0.05, 10.0),
        unit: "m",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "largest distance of the motion target along the plan",
        field: field!(Float: run.trackers.graceful.max_lookahead),
    },
    Param {
        section: Section::Graceful,
        key: "max_robot_pose_search_dist",
        kind: Kind::float(0.1, 20.0),
        unit: "m",
        apply: Restart,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "integrated plan length searched for the closest pose; unset, Nav2's default: half the local costmap's x size (local_costmap: 1.4875 for its default 3 m)",
        field: or_costmap_field!(default_search_dist: run.trackers.graceful.max_robot_pose_search_dist),
    },
    Param {
        section: Section::Graceful,
        key: "k_phi",
        kind: Kind::log_float(0.0, 20.0),
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "control-law gain on the target's orientation against the line of sight",
        field: field!(Float: run.trackers.graceful.k_phi),
    },
    Param {
        section: Section::Graceful,
        key: "k_delta",
        kind: Kind::log_float(0.0, 20.0),
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "control-law gain on the heading against the line of sight",
        field: field!(Float: run.trackers.graceful.k_delta),
    },
    Param {
        section: Section::Graceful,
        key: "beta",
        kind: Kind::float(0.0, 10.0),
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "how fast the speed drops with curvature",
        field: field!(Float: run.trackers.graceful.beta),
    },
    Param {
        section: Section::Graceful,
        key: "lambda",
        kind: Kind::float(0.0, 10.0),
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "sharpness of the speed drop with curvature",
        field: field!(Float: run.trackers.graceful.lambda),
    },
    Param {
        section: Section::Graceful,
        key: "v_linear_min",
        kind: Kind::float(0.0, 5.0),
        unit: "m/s",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "smallest forward speed of the control law",
        field: field!(Float: run.trackers.graceful.v_linear_min),
    },
    Param {
        section: Section::Graceful,
        key: "v_linear_max",
        kind: Kind::float(0.01, 5.0),
        unit: "m/s",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "largest forward speed of the control law",
        field: field!(Float: run.trackers.graceful.v_linear_max),
    },
    Param {
        section: Section::Graceful,
        key: "v_angular_max",
        kind: Kind::float(0.01, 10.0),
        unit: "rad/s",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "largest yaw rate of the control law",
        field: field!(Float: run.trackers.graceful.v_angular_max),
    },
    Param {
        section: Section::Graceful,
        key: "v_angular_min_in_place",
        kind: Kind::float(0.0, 10.0),
        unit: "rad/s",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "smallest yaw rate of an in-place rotation",
        field: field!(Float: run.trackers.graceful.v_angular_min_in_place),
    },
    Param {
        section: Section::Graceful,
        key: "slowdown_radius",
        kind: Kind::float(0.01, 10.0),
        unit: "m",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "the speed is at most v_linear_max times the target's distance over this",
        field: field!(Float: run.trackers.graceful.slowdown_radius),
    },
    Param {
        section: Section::Graceful,
        key: "initial_rotation",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "rotate in place toward the first motion target when it is far off the heading",
        field: field!(Bool: run.trackers.graceful.initial_rotation),
    },
    Param {
        section: Section::Graceful,
        key: "initial_rotation_tolerance",
        kind: Kind::float(0.0, 3.1416),
        unit: "rad",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL_INITIAL_ROTATION,
        doc: "bearing above which the initial rotation is made",
        field: field!(Float: run.trackers.graceful.initial_rotation_tolerance),
    },
    Param {
        section: Section::Graceful,
        key: "prefer_final_rotation",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "near the goal, aim along the line of sight and turn to the goal's heading in place at the end",
        field: field!(Bool: run.trackers.graceful.prefer_final_rotation),
    },
    Param {
        section: Section::Graceful,
        key: "rotation_scaling_factor",
        kind: Kind::float(0.0, 10.0),
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL,
        doc: "in-place yaw rate = this times the angle times v_angular_max",
        field: field!(Float: run.trackers.graceful.rotation_scaling_factor),
    },
    Param {
        section: Section::Graceful,
        key: "allow_backward",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Upstream,
        acts: GRACEFUL_BACKWARD,
        doc: "drive backwards to a motion target behind the robot (not with initial_rotation)",
        field: field!(Bool: run.trackers.graceful.allow_backward),
    },
    Param {
        section: Section::Graceful,
        key: "path_spacing",
        kind: Kind::float(0.01, 1.0),
        unit: "m",
        apply: Restart,
        group: Group::Graceful,
        origin: Origin::Extension,
        acts: GRACEFUL,
        doc: "the plan is densified to a pose at most this far apart; the motion targets are its poses",
        field: field!(Float: run.trackers.graceful.path_spacing),
    },
    Param {
        section: Section::Graceful,
        key: "local_plan_extent",
        kind: Kind::float(0.1, 20.0),
        unit: "m",
        apply: Live,
        group: Group::Graceful,
        origin: Origin::Extension,
        acts: GRACEFUL,
        doc: "the local plan ends at the first pose farther than this from the robot; unset, Nav2's rule: half the local costmap's larger side (local_costmap: 1.4875 for its default 3 m)",
        field: or_costmap_field!(max_extent: run.trackers.graceful.local_plan_extent),
    },
];

/// An `[mppi]` row of MPPI's own (not a critic's), Nav2's parameter unless `$origin` says.
macro_rules! mppi {
    ($key:literal, $kind:expr, $unit:literal, $apply:ident, $origin:ident, $acts:expr, $doc:literal,
     $variant:ident: $($path:tt)+) => {
        Param {
            section: Section::Mppi,
            key: $key,
            kind: $kind,
            unit: $unit,
            apply: $apply,
            group: Group::Mppi,
            origin: Origin::$origin,
            acts: $acts,
            doc: $doc,
            field: typed_field!($variant: run.trackers.mppi.$($path)+),
        }
    };
}

/// The reader and writer of a field by the row's type: `Float`, `Bool`, `Int` (any unsigned
/// type) or `Choice`.
macro_rules! typed_field {
    (Float: $($path:tt)+) => { field!(Float: $($path)+) };
    (Bool: $($path:tt)+) => { field!(Bool: $($path)+) };
    (Int: $($path:tt)+) => { int_field!($($path)+) };
    (Choice: $($path:tt)+) => { choice_field!($($path)+) };
    (OrCostmap: $($path:tt)+) => { or_costmap_field!(max_costmap_dist: $($path)+) };
}

/// MPPI's own rows: sampling, limits, path handling, covtune's keys. Nav2's dynamic
/// parameters are live; those it reads only at configure restart the run.
const MPPI_ROWS: &[Param] = &[
    mppi!("batch_size", Kind::Int { min: 1, max: 10_000 }, "", Live, Upstream, MPPI,
        "trajectories sampled per iteration (nav2_params.yaml 2000; the time per cycle grows with it)",
        Int: batch_size),
    mppi!("time_steps", Kind::Int { min: 2, max: 500 }, "", Live, Upstream, MPPI,
        "steps per trajectory, each one controller period (56 at 20 Hz: a 2.8 s horizon)",
        Int: time_steps),
    mppi!("iteration_count", Kind::Int { min: 1, max: 10 }, "", Live, Upstream, MPPI,
        "optimisation iterations per cycle",
        Int: iteration_count),
    mppi!("temperature", Kind::log_float(0.001, 10.0), "", Live, Upstream, MPPI,
        "softmax temperature of the trajectory weights: lower follows the best trajectories more sharply",
        Float: temperature),
    mppi!("gamma", Kind::log_float(0.0, 1.0), "", Live, Upstream, MPPI,
        "weight of the control cost (smoothness against energy)",
        Float: gamma),
    mppi!("vx_max", Kind::float(0.01, 5.0), "m/s", Live, Upstream, MPPI,
        "largest forward speed",
        Float: vx_max),
    mppi!("vx_min", Kind::float(-5.0, 0.0), "m/s", Live, Upstream, MPPI,
        "smallest forward speed; negative lets the robot reverse",
        Float: vx_min),
    mppi!("vy_max", Kind::float(0.0, 5.0), "m/s", Restart, Upstream, MPPI_VY,
        "lateral speed limit; on a differential drive it only widens ConstraintCritic's bound sqrt(vx_max^2 + vy_max^2), read at the start",
        Float: vy_max),
    mppi!("wz_max", Kind::float(0.01, 10.0), "rad/s", Live, Upstream, MPPI,
        "largest yaw rate",
        Float: wz_max),
    mppi!("ax_max", Kind::float(0.01, 100.0), "m/s^2", Live, Upstream, MPPI,
        "largest forward acceleration of the sampled controls",
        Float: ax_max),
    mppi!("ax_min", Kind::float(-100.0, -0.01), "m/s^2", Live, Upstream, MPPI,
        "largest deceleration of the sampled controls (negative)",
        Float: ax_min),
    mppi!("az_max", Kind::float(0.01, 100.0), "rad/s^2", Live, Upstream, MPPI,
        "largest angular acceleration of the sampled controls",
        Float: az_max),
    mppi!("vx_std", Kind::float(0.001, 5.0), "m/s", Restart, Upstream, MPPI,
        "standard deviation of the forward-speed noise (Nav2 samples with the value of the start)",
        Float: vx_std),
    mppi!("wz_std", Kind::float(0.0, 10.0), "rad/s", Restart, Upstream, MPPI,
        "standard deviation of the yaw-rate noise (Nav2 samples with the value of the start)",
        Float: wz_std),
    mppi!("retry_attempt_limit", Kind::Int { min: 0, max: 100 }, "", Live, Upstream, NEVER_MPPI_RETRY,
        "soft resets before a cycle on which every trajectory collides fails the run",
        Int: retry_attempt_limit),
    mppi!("regenerate_noises", Kind::Bool, "", Restart, Upstream, MPPI,
        "new noise every iteration (nav2_params.yaml true) rather than only at resets",
        Bool: regenerate_noises),
    mppi!("max_robot_pose_search_dist", Kind::float(0.1, 20.0), "m", Live, Upstream, MPPI,
        "integrated plan length searched for the closest pose; unset, Nav2's default: half the local costmap's larger side in whole cells (local_costmap: 1.5 for its default 3 m)",
        OrCostmap: max_robot_pose_search_dist),
    mppi!("prune_distance", Kind::float(0.1, 20.0), "m", Live, Upstream, MPPI,
        "length of plan ahead of the closest pose that the critics see",
        Float: prune_distance),
    mppi!("path_spacing", Kind::float(0.0, 1.0), "m", Restart, Extension, MPPI,
        "the plan is densified to a pose at most this far apart (the critics count path points, as from a planner at 0.05 m); 0 leaves it",
        Float: path_spacing),
    mppi!("seed", Kind::Int { min: 0, max: 9_007_199_254_740_992 }, "", Restart, Extension, MPPI,
        "seed of the sampling noise (Nav2's is not seeded; covtune's runs repeat bit for bit)",
        Int: seed),
    mppi!("goal_distance_along_path", Kind::Bool, "", Live, Extension, MPPI,
        "extension: the critics' near-goal switches also wait for the plan left to be shorter than their thresholds (Nav2 measures the straight distance, and a coverage plan's lane can pass near its end)",
        Bool: critics.goal_distance_along_path),
];

/// The rows of MPPI's critic `$critic` (`CriticsConfig::$critic`, Nav2's `$name`): keys
/// `$prefix_<param>` in `$group`; `_enabled` acts whenever MPPI drives, the critic's
/// parameters (`_cost_power`, then each `$key`) only while it is enabled. Nav2's critic
/// parameters are dynamic: live unless `$apply` says otherwise.
macro_rules! critic {
    ($critic:ident, $prefix:literal, $name:literal, $group:ident,
     [$($key:ident: $variant:ident, $kind:expr, $unit:literal, $apply:ident, $doc:literal;)*]) => {
        [
            Param {
                section: Section::Mppi,
                key: concat!($prefix, "_enabled"),
                kind: Kind::Bool,
                unit: "",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: MPPI,
                doc: concat!("whether ", $name, " scores the trajectories"),
                field: field!(Bool: run.trackers.mppi.critics.$critic.enabled),
            },
            Param {
                section: Section::Mppi,
                key: concat!($prefix, "_cost_power"),
                kind: Kind::Int { min: 1, max: 4 },
                unit: "",
                apply: Live,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: Acts {
                    when: concat!("controller.kind = mppi and mppi.", $prefix, "_enabled = true"),
                    holds: |s| mppi(s) && s.run.trackers.mppi.critics.$critic.enabled,
                },
                doc: concat!("exponent of ", $name, "'s weighted term"),
                field: int_field!(run.trackers.mppi.critics.$critic.cost_power),
            },
            $(Param {
                section: Section::Mppi,
                key: concat!($prefix, "_", stringify!($key)),
                kind: $kind,
                unit: $unit,
                apply: $apply,
                group: Group::$group,
                origin: Origin::Upstream,
                acts: Acts {
                    when: concat!("controller.kind = mppi and mppi.", $prefix, "_enabled = true"),
                    holds: |s| mppi(s) && s.run.trackers.mppi.critics.$critic.enabled,
                },
                doc: $doc,
                field: typed_field!($variant: run.trackers.mppi.critics.$critic.$key),
            },)*
        ]
    };
}

const CONSTRAINT_CRITIC: [Param; 3] = critic!(constraint, "constraint_critic", "ConstraintCritic",
    MppiConstraintCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/m", Live,
        "weight of the speeds outside the limits, times their duration";
]);
const COST_CRITIC: [Param; 8] = critic!(cost, "cost_critic", "CostCritic", MppiCostCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "", Live,
        "weight of the costmap's cost along the trajectory (divided by 254)";
    critical_cost: Float, Kind::log_float(0.0, 10_000.0), "", Live,
        "added per trajectory point at or above near_collision_cost";
    near_collision_cost: Int, Kind::Int { min: 0, max: 255 }, "", Live,
        "costmap cost from which a point counts as near a collision";
    collision_cost: Float, Kind::log_float(0.0, 1e7), "", Live,
        "a colliding trajectory's whole cost";
    near_goal_distance: Float, Kind::float(0.0, 20.0), "m", Live,
        "within this distance of the goal the plain cost of the points is not added";
    trajectory_point_step: Int, Kind::Int { min: 1, max: 50 }, "", Live,
        "every this many trajectory points is checked";
]);
const OBSTACLES_CRITIC: [Param; 7] = critic!(obstacles, "obstacles_critic", "ObstaclesCritic",
    MppiObstaclesCritic, [
    repulsion_weight: Float, Kind::log_float(0.0, 100.0), "1/m", Live,
        "weight of the preference for distance from obstacles (within the inflation radius)";
    critical_weight: Float, Kind::log_float(0.0, 1000.0), "1/m", Live,
        "weight of the near-collision and collision term";
    collision_cost: Float, Kind::log_float(0.0, 1e7), "m", Live,
        "a colliding trajectory's raw cost";
    collision_margin_distance: Float, Kind::float(0.0, 2.0), "m", Live,
        "distance to an obstacle under which points are punished severely";
    near_goal_distance: Float, Kind::float(0.0, 20.0), "m", Live,
        "within this distance of the goal the repulsion is not added";
]);
const GOAL_CRITIC: [Param; 4] = critic!(goal, "goal_critic", "GoalCritic", MppiGoalCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/m", Live,
        "weight of the trajectory's mean distance to the goal";
    threshold_to_consider: Float, Kind::float(0.0, 20.0), "m", Live,
        "it scores only when the robot is closer than this to the goal";
]);
const GOAL_ANGLE_CRITIC: [Param; 5] = critic!(goal_angle, "goal_angle_critic", "GoalAngleCritic",
    MppiGoalAngleCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/rad", Live,
        "weight of the heading error to the goal's heading";
    threshold_to_consider: Float, Kind::float(0.0, 20.0), "m", Live,
        "it scores only when the robot is closer than this to the goal";
    symmetric_yaw_tolerance: Bool, Kind::Bool, "", Live,
        "the goal's heading reversed counts as well";
]);
const PATH_ALIGN_CRITIC: [Param; 8] = critic!(path_align, "path_align_critic", "PathAlignCritic",
    MppiPathAlignCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/m", Live,
        "weight of the trajectory points' distance to the path";
    max_path_occupancy_ratio: Float, Kind::float(0.0, 1.0), "", Live,
        "it stops scoring when more than this share of the path up to the furthest reached point is blocked";
    offset_from_furthest: Int, Kind::Int { min: 0, max: 500 }, "", Live,
        "it scores only once the furthest reached path point is at least this many points along";
    trajectory_point_step: Int, Kind::Int { min: 1, max: 50 }, "", Live,
        "every this many trajectory points is compared";
    threshold_to_consider: Float, Kind::float(0.0, 20.0), "m", Live,
        "it does not score within this distance of the goal";
    use_path_orientations: Bool, Kind::Bool, "", Live,
        "include the heading difference to the path point";
]);
const PATH_FOLLOW_CRITIC: [Param; 5] = critic!(path_follow, "path_follow_critic",
    "PathFollowCritic", MppiPathFollowCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/m", Live,
        "weight of the trajectory end's distance to a path point ahead";
    offset_from_furthest: Int, Kind::Int { min: 0, max: 500 }, "", Live,
        "the point driven to is this many path points past the furthest reached one";
    threshold_to_consider: Float, Kind::float(0.0, 20.0), "m", Live,
        "it does not score within this distance of the goal";
]);
#[allow(clippy::approx_constant)]
const PATH_ANGLE_CRITIC: [Param; 7] = critic!(path_angle, "path_angle_critic", "PathAngleCritic",
    MppiPathAngleCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/rad", Live,
        "weight of the trajectory end's heading error toward a path point ahead";
    offset_from_furthest: Int, Kind::Int { min: 0, max: 500 }, "", Live,
        "the path point aimed at is this many points past the furthest reached one";
    threshold_to_consider: Float, Kind::float(0.0, 20.0), "m", Live,
        "it does not score within this distance of the goal";
    max_angle_to_furthest: Float, Kind::float(0.0, 3.1416), "rad", Live,
        "it scores only when the robot's heading is at least this far from the point";
    mode: Choice, Kind::Choice(PathAngleMode::NAMES), "", Restart,
        "which headings count: toward the point, toward it or away, or as the path's orientation asks (Nav2 reads it once)";
]);
const PREFER_FORWARD_CRITIC: [Param; 4] = critic!(prefer_forward, "prefer_forward_critic",
    "PreferForwardCritic", MppiPreferForwardCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "1/m", Live,
        "weight of the distance driven backwards";
    threshold_to_consider: Float, Kind::float(0.0, 20.0), "m", Live,
        "it does not score within this distance of the goal";
]);
const TWIRLING_CRITIC: [Param; 3] = critic!(twirling, "twirling_critic", "TwirlingCritic",
    MppiTwirlingCritic, [
    cost_weight: Float, Kind::log_float(0.0, 100.0), "s/rad", Live,
        "weight of the mean yaw rate";
]);

/// The rows from `[goal_checker]` to `[sim]`.
#[allow(clippy::approx_constant)]
const TAIL: &[Param] = &[
    // [goal_checker]
    Param {
        section: Section::GoalChecker,
        key: "xy_goal_tolerance",
        kind: Kind::float(0.001, 10.0),
        unit: "m",
        apply: Live,
        group: Group::GoalChecker,
        origin: Origin::Upstream,
        acts: TRACKER,
        doc: "distance to the last pose that counts as reached",
        field: field!(Float: run.trackers.goal.xy_goal_tolerance),
    },
    Param {
        section: Section::GoalChecker,
        key: "yaw_goal_tolerance",
        kind: Kind::float(0.001, 3.1416),
        unit: "rad",
        apply: Live,
        group: Group::GoalChecker,
        origin: Origin::Upstream,
        acts: TRACKER,
        doc: "heading error to the last pose that counts as reached",
        field: field!(Float: run.trackers.goal.yaw_goal_tolerance),
    },
    Param {
        section: Section::GoalChecker,
        key: "path_length_tolerance",
        kind: Kind::float(0.0, 1000.0),
        unit: "m",
        apply: Live,
        group: Group::GoalChecker,
        origin: Origin::Upstream,
        acts: TRACKER,
        doc: "the goal is checked only once the remaining plan is this short (Nav2 main's)",
        field: field!(Float: run.trackers.goal.path_length_tolerance),
    },
    Param {
        section: Section::GoalChecker,
        key: "stateful",
        kind: Kind::Bool,
        unit: "",
        apply: Live,
        group: Group::GoalChecker,
        origin: Origin::Upstream,
        acts: TRACKER,
        doc: "latch the position check once it has passed",
        field: field!(Bool: run.trackers.goal.stateful),
    },
    // [progress_checker]
    Param {
        section: Section::ProgressChecker,
        key: "required_movement_radius",
        kind: Kind::float(0.01, 100.0),
        unit: "m",
        apply: Live,
        group: Group::GoalChecker,
        origin: Origin::Upstream,
        acts: TRACKER,
        doc: "distance base_link must move to count as progress",
        field: field!(Float: run.trackers.progress.required_movement_radius),
    },
    Param {
        section: Section::ProgressChecker,
        key: "movement_time_allowance",
        kind: Kind::float(0.1, 10000.0),
        unit: "s",
        apply: Live,
        group: Group::GoalChecker,
        origin: Origin::Upstream,
        acts: TRACKER,
        doc: "the task is aborted when no progress was made for this long",
        field: field!(Float: run.trackers.progress.movement_time_allowance),
    },
    // [robot]
    Param {
        section: Section::Robot,
        key: "model",
        kind: Kind::Choice(PlantModel::NAMES),
        unit: "",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "plant: ideal integrates each command on arrival (mobile_robot_simulator); realistic adds lag, limits, latency and noise; diff_drive is two wheels sharing one speed budget, motor lags, encoders, slip",
        field: choice_field!(run.plant.model),
    },
    Param {
        section: Section::Robot,
        key: "feedback_rate",
        kind: Kind::float(1.0, 1000.0),
        unit: "Hz",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "rate of the pose feedback (mobile_robot_simulator's TF: 10 Hz)",
        field: field!(Float: run.plant.feedback.rate),
    },
    Param {
        section: Section::Robot,
        key: "feedback_latency",
        kind: Kind::float(0.0, 1.0),
        unit: "s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "delay of the pose feedback",
        field: field!(Float: run.plant.feedback.latency),
    },
    Param {
        section: Section::Robot,
        key: "max_vel",
        kind: Kind::float(0.01, 10.0),
        unit: "m/s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC,
        doc: "realistic plant: forward speed limit",
        field: field!(Float: run.plant.realistic.max_vel),
    },
    Param {
        section: Section::Robot,
        key: "max_ang_vel",
        kind: Kind::float(0.01, 20.0),
        unit: "rad/s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC,
        doc: "realistic plant: yaw rate limit",
        field: field!(Float: run.plant.realistic.max_ang_vel),
    },
    Param {
        section: Section::Robot,
        key: "max_acc",
        kind: Kind::float(0.01, 100.0),
        unit: "m/s^2",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC,
        doc: "realistic plant: forward acceleration limit",
        field: field!(Float: run.plant.realistic.max_acc),
    },
    Param {
        section: Section::Robot,
        key: "max_ang_acc",
        kind: Kind::float(0.01, 200.0),
        unit: "rad/s^2",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC,
        doc: "realistic plant: yaw acceleration limit",
        field: field!(Float: run.plant.realistic.max_ang_acc),
    },
    Param {
        section: Section::Robot,
        key: "tau_v",
        kind: Kind::float(0.0, 5.0),
        unit: "s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC,
        doc: "realistic plant: time constant of the forward-speed lag",
        field: field!(Float: run.plant.realistic.tau_v),
    },
    Param {
        section: Section::Robot,
        key: "tau_w",
        kind: Kind::float(0.0, 5.0),
        unit: "s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC,
        doc: "realistic plant: time constant of the yaw-rate lag",
        field: field!(Float: run.plant.realistic.tau_w),
    },
    Param {
        section: Section::Robot,
        key: "cmd_latency",
        kind: Kind::float(0.0, 1.0),
        unit: "s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC_OR_WHEELS,
        doc: "realistic and diff_drive plants: delay before a command acts",
        field: field!(Float: run.plant.realistic.cmd_latency),
    },
    Param {
        section: Section::Robot,
        key: "cmd_timeout",
        kind: Kind::float(0.01, 10.0),
        unit: "s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC_OR_WHEELS,
        doc: "realistic and diff_drive plants: the base stops when no command came for this long",
        field: field!(Float: run.plant.realistic.cmd_timeout),
    },
    Param {
        section: Section::Robot,
        key: "odom_noise_lin",
        kind: Kind::float(0.0, 1.0),
        unit: "m/s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC_OR_WHEELS,
        doc: "realistic and diff_drive plants: std of white noise on odometry speed",
        field: field!(Float: run.plant.realistic.odom_noise_lin),
    },
    Param {
        section: Section::Robot,
        key: "odom_noise_ang",
        kind: Kind::float(0.0, 1.0),
        unit: "rad/s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: REALISTIC_OR_WHEELS,
        doc: "realistic and diff_drive plants: std of white noise on odometry yaw rate",
        field: field!(Float: run.plant.realistic.odom_noise_ang),
    },
    Param {
        section: Section::Robot,
        key: "wheel_separation",
        kind: Kind::float(0.05, 2.0),
        unit: "m",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: distance between the wheels (home cleaners 0.23-0.24, scrubbers 0.45-0.6)",
        field: field!(Float: run.plant.wheels.wheel_separation),
    },
    Param {
        section: Section::Robot,
        key: "wheel_radius",
        kind: Kind::float(0.005, 0.5),
        unit: "m",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: wheel radius (home cleaners 0.035, scrubbers 0.08-0.125)",
        field: field!(Float: run.plant.wheels.wheel_radius),
    },
    Param {
        section: Section::Robot,
        key: "max_wheel_speed",
        kind: Kind::float(0.01, 10.0),
        unit: "m/s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: largest surface speed of a wheel; speed and yaw rate share it",
        field: field!(Float: run.plant.wheels.max_wheel_speed),
    },
    Param {
        section: Section::Robot,
        key: "max_wheel_acc",
        kind: Kind::float(0.01, 100.0),
        unit: "m/s^2",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: largest acceleration of a wheel",
        field: field!(Float: run.plant.wheels.max_wheel_acc),
    },
    Param {
        section: Section::Robot,
        key: "tau_wheel",
        kind: Kind::float(0.0, 5.0),
        unit: "s",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: time constant of each wheel's motor lag",
        field: field!(Float: run.plant.wheels.tau_wheel),
    },
    Param {
        section: Section::Robot,
        key: "encoder_ticks",
        kind: Kind::float(0.0, 1e6),
        unit: "ticks/rev",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: encoder ticks per wheel revolution (Kobuki 2578); 0 = exact odometry",
        field: field!(Float: run.plant.wheels.encoder_ticks),
    },
    Param {
        section: Section::Robot,
        key: "wheel_slip",
        kind: Kind::float(0.0, 0.5),
        unit: "",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: WHEELS,
        doc: "diff_drive plant: fraction of each wheel's speed lost to the floor (odometry counts the wheel)",
        field: field!(Float: run.plant.wheels.wheel_slip),
    },
    Param {
        section: Section::Robot,
        key: "seed",
        kind: Kind::Int {
            min: 0,
            max: 9_007_199_254_740_992,
        },
        unit: "",
        apply: Restart,
        group: Group::RobotPlant,
        origin: Origin::Simulation,
        acts: NOISE,
        doc: "seed of the odometry noise",
        // The range keeps it non-negative and below 2^53; a value outside u64 is refused.
        field: Field::Int(
            |s| i64::try_from(s.run.plant.realistic.seed).unwrap_or(i64::MAX),
            |s, v| {
                u64::try_from(v)
                    .map(|seed| s.run.plant.realistic.seed = seed)
                    .is_ok()
            },
        ),
    },
    // [sim]
    Param {
        section: Section::Sim,
        key: "max_time",
        kind: Kind::float(1.0, 1e6),
        unit: "s",
        apply: Restart,
        group: Group::Simulation,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "the run stops at this simulated time",
        field: field!(Float: run.sim.max_time),
    },
    Param {
        section: Section::Sim,
        key: "plant_rate",
        kind: Kind::float(1000.0, 100_000.0),
        unit: "Hz",
        apply: Restart,
        group: Group::Simulation,
        origin: Origin::Simulation,
        acts: ALWAYS,
        doc: "plant integration rate",
        field: field!(Float: run.sim.plant_rate),
    },
];

/// Every setting's default, typed.
fn defaults() -> &'static Settings {
    static DEFAULTS: std::sync::LazyLock<Settings> = std::sync::LazyLock::new(Settings::default);
    &DEFAULTS
}

/// The row of `section.key`, if the schema has one.
pub fn find(section: &str, key: &str) -> Option<&'static Param> {
    SCHEMA
        .iter()
        .find(|p| p.section.name() == section && p.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_grouped_by_section_in_file_order() {
        let order: Vec<usize> = SCHEMA
            .iter()
            .map(|p| Section::ALL.iter().position(|s| *s == p.section).unwrap())
            .collect();
        assert!(order.windows(2).all(|w| w[0] <= w[1]), "{order:?}");
        for section in Section::ALL {
            assert!(SCHEMA.iter().any(|p| p.section == section), "{section:?}");
        }
    }

    #[test]
    fn keys_are_unique_within_a_section_and_every_row_is_documented() {
        for (i, p) in SCHEMA.iter().enumerate() {
            assert!(!p.key.is_empty() && !p.doc.is_empty(), "{p:?}");
            let twin = SCHEMA[i + 1..]
                .iter()
                .any(|q| q.section == p.section && q.key == p.key);
            assert!(!twin, "{} twice", p.name());
        }
    }

    #[test]
    fn each_controller_sees_its_own_section_and_the_shared_ones() {
        use ControllerKind::*;
        let shown = |kind: ControllerKind| -> Vec<String> {
            SCHEMA
                .iter()
                .filter(|p| p.applies_to(kind))
                .map(|p| p.name())
                .collect()
        };
        let pid = shown(TrackingPid);
        assert!(pid.contains(&"controller.Kp_ang".to_owned()));
        assert!(pid.contains(&"interpolator.target_x_vel".to_owned()));
        assert!(!pid.iter().any(|n| n.starts_with("regulated_pure_pursuit.")));
        assert!(!pid.iter().any(|n| n.starts_with("goal_checker.")));
        for (kind, own) in [
            (RegulatedPurePursuit, "regulated_pure_pursuit."),
            (PurePursuit, "pure_pursuit."),
            (Graceful, "graceful."),
            (Mppi, "mppi."),
        ] {
            let names = shown(kind);
            assert!(names.iter().any(|n| n.starts_with(own)), "{kind:?}");
            assert!(names.contains(&"goal_checker.xy_goal_tolerance".to_owned()));
            assert!(names.contains(&"controller.kind".to_owned()));
            assert!(names.contains(&"controller.loop_rate".to_owned()));
            assert!(names.contains(&"robot.max_vel".to_owned()));
            assert!(!names.contains(&"controller.Kp_ang".to_owned()), "{kind:?}");
            assert!(!names.contains(&"interpolator.target_x_vel".to_owned()));
            // The costmap is MPPI's and RPP's only.
            assert_eq!(
                names.contains(&"costmap.inflation_radius".to_owned()),
                kind.reads_costmap(),
                "{kind:?}"
            );
            let others = [
                "regulated_pure_pursuit.",
                "pure_pursuit.",
                "graceful.",
                "mppi.",
            ];
            for other in others.iter().filter(|o| **o != own) {
                assert!(
                    !names.iter().any(|n| n.starts_with(other)),
                    "{kind:?} {other}"
                );
            }
        }
    }

    #[test]
    fn every_group_shows_at_least_one_setting() {
        for group in Group::ALL {
            assert!(SCHEMA.iter().any(|p| p.group == group), "{group:?}");
        }
    }

    #[test]
    fn every_field_reads_the_kind_of_its_row() {
        let settings = Settings::default();
        for p in SCHEMA {
            let value = p.get(&settings);
            let fits = matches!(
                (p.kind, &value),
                (Kind::Float { .. } | Kind::Cutoff { .. }, Value::Float(_))
                    | (Kind::Int { .. }, Value::Int(_))
                    | (Kind::Bool, Value::Bool(_))
                    | (Kind::Choice(_) | Kind::File, Value::Text(_))
            );
            assert!(fits, "{}: {:?} read as {value:?}", p.name(), p.kind);
        }
    }

    #[test]
    fn every_field_writes_what_it_reads_back() {
        // A value other than the default, within range, for each kind.
        for p in SCHEMA {
            let mut settings = Settings::default();
            let other = match p.kind {
                Kind::Float { min, max, .. } => Value::Float(0.5 * (min + max) + 1e-3),
                Kind::Cutoff { max } => Value::Float(max / 3.0),
                Kind::Int { max, .. } => Value::Int(max / 7),
                Kind::Bool => match p.get(&settings) {
                    Value::Bool(v) => Value::Bool(!v),
                    other => panic!("{}: {other:?}", p.name()),
                },
                Kind::Choice(options) => Value::Text(options[options.len() - 1].to_owned()),
                Kind::File => Value::Text("elsewhere/map.yaml".to_owned()),
            };
            assert!(p.put(&mut settings, &other), "{}", p.name());
            assert_eq!(p.get(&settings), other, "{}", p.name());
            // Exactly this setting moved (and, for the local costmap's size, the settings
            // left to it: `the_costmap_size_moves_the_distances_left_to_it`).
            let defaults = Settings::default();
            for q in SCHEMA {
                let derived = p.section == Section::LocalCostmap && derives_from_costmap(q);
                if (q.section != p.section || q.key != p.key) && !derived {
                    assert_eq!(
                        q.get(&settings),
                        q.get(&defaults),
                        "{} moved {}",
                        p.name(),
                        q.name()
                    );
                }
            }
        }
    }

    /// The rows that read as a size of the local costmap while unset.
    fn derives_from_costmap(q: &Param) -> bool {
        matches!(
            q.section,
            Section::RegulatedPurePursuit | Section::Graceful | Section::Mppi
        ) && matches!(q.key, "max_robot_pose_search_dist" | "local_plan_extent")
    }

    #[test]
    fn the_costmap_size_moves_the_distances_left_to_it() {
        let value = |s: &Settings, section, key| match find(section, key).unwrap().get(s) {
            Value::Float(v) => v,
            other => panic!("{section}.{key}: {other:?}"),
        };
        let mut s = Settings::default();
        // 3 m at 0.05 m: 60 cells, (60 - 1 + 0.5) * 0.05 = 2.975 m, half 1.4875 m.
        for section in ["regulated_pure_pursuit", "graceful"] {
            assert_eq!(value(&s, section, "max_robot_pose_search_dist"), 1.4875);
            assert_eq!(value(&s, section, "local_plan_extent"), 1.4875);
        }
        // MPPI's getMaxCostmapDist: 60 whole cells of 0.05 m, halved.
        assert_eq!(value(&s, "mppi", "max_robot_pose_search_dist"), 1.5);
        // 5 m wide at 0.1 m: 50 cells, 4.95 m, half 2.475 m; 3 m high: 30 cells, 2.95 m.
        assert!(
            find("local_costmap", "width")
                .unwrap()
                .put(&mut s, &Value::Int(5))
        );
        assert!(
            find("local_costmap", "resolution")
                .unwrap()
                .put(&mut s, &Value::Float(0.1))
        );
        for section in ["regulated_pure_pursuit", "graceful"] {
            assert_eq!(value(&s, section, "max_robot_pose_search_dist"), 2.475);
            assert_eq!(value(&s, section, "local_plan_extent"), 2.475);
        }
        // 50 cells of 0.1 m (the larger side), halved.
        assert_eq!(value(&s, "mppi", "max_robot_pose_search_dist"), 2.5);
        // The larger side is the extent: 7 m high, 70 cells, 6.95 m, half 3.475 m; the search
        // distance stays half the x size.
        assert!(
            find("local_costmap", "height")
                .unwrap()
                .put(&mut s, &Value::Int(7))
        );
        assert_eq!(
            value(&s, "regulated_pure_pursuit", "local_plan_extent"),
            3.475
        );
        assert_eq!(
            value(&s, "regulated_pure_pursuit", "max_robot_pose_search_dist"),
            2.475
        );
        // MPPI's is the larger side's: 70 cells of 0.1 m, halved.
        assert_eq!(value(&s, "mppi", "max_robot_pose_search_dist"), 3.5);
        // A distance set to something else stays where it was set.
        let search = find("graceful", "max_robot_pose_search_dist").unwrap();
        assert!(search.put(&mut s, &Value::Float(1.0)));
        assert!(
            find("local_costmap", "width")
                .unwrap()
                .put(&mut s, &Value::Int(9))
        );
        assert_eq!(value(&s, "graceful", "max_robot_pose_search_dist"), 1.0);
    }

    #[test]
    fn choice_names_follow_their_enums() {
        fn check<T: Choice + std::fmt::Debug>() {
            assert_eq!(T::ALL.len(), T::NAMES.len());
            for (value, name) in T::ALL.iter().zip(T::NAMES) {
                assert_eq!(value.name(), *name);
                let mut slot = T::ALL[0];
                assert!(set_choice(&mut slot, name));
                assert_eq!(slot, *value);
            }
            let mut slot = T::ALL[0];
            assert!(!set_choice(&mut slot, "zigzag"));
        }
        check::<Algorithm>();
        check::<LaneAxis>();
        check::<PlantModel>();
        check::<ControllerKind>();
        check::<PathAngleMode>();
    }

    #[test]
    fn every_critic_has_its_switch_power_and_parameters_acting_while_it_is_enabled() {
        use crate::preset::Preset;
        use crate::track::mppi::critics::Critic;
        let mut enabled = Preset::default();
        enabled.set_from_str("controller.kind=mppi").unwrap();
        for critic in Critic::ALL {
            // ConstraintCritic -> constraint_critic, PathAlignCritic -> path_align_critic.
            let mut prefix = String::new();
            for (i, c) in critic.name().trim_end_matches("Critic").chars().enumerate() {
                if c.is_uppercase() && i > 0 {
                    prefix.push('_');
                }
                prefix.push(c.to_ascii_lowercase());
            }
            let rows: Vec<&Param> = SCHEMA
                .iter()
                .filter(|p| {
                    p.section == Section::Mppi && p.key.starts_with(&format!("{prefix}_critic_"))
                })
                .collect();
            let switch = format!("{prefix}_critic_enabled");
            assert!(rows.iter().any(|p| p.key == switch), "{critic:?}");
            assert!(
                rows.iter()
                    .any(|p| p.key == format!("{prefix}_critic_cost_power")),
                "{critic:?}"
            );
            // Each row's switch is its own critic's: off, every other row of it is inactive.
            let mut off = enabled.clone();
            off.set_from_str(&format!("mppi.{switch}=false")).unwrap();
            let mut on = enabled.clone();
            on.set_from_str(&format!("mppi.{switch}=true")).unwrap();
            for p in rows.iter().filter(|p| p.key != switch) {
                assert!(p.acts.holds(&on.settings), "{}", p.name());
                assert!(!p.acts.holds(&off.settings), "{}", p.name());
                assert!(p.acts.when.contains(&switch), "{}", p.name());
            }
            let groups: Vec<Group> = rows.iter().map(|p| p.group).collect();
            assert!(
                groups.windows(2).all(|w| w[0] == w[1]),
                "{critic:?}: one group"
            );
            assert!(groups[0].title().contains(critic.name()), "{critic:?}");
        }
    }

    #[test]
    fn describe_names_type_and_range() {
        assert_eq!(
            Kind::Float {
                min: 0.0,
                max: 5.0,
                log: true
            }
            .describe(),
            "a number in [0, 5]"
        );
        assert_eq!(Kind::Choice(&["a", "b"]).describe(), "one of a, b");
        assert_eq!(
            Kind::Cutoff { max: 1000.0 }.describe(),
            "-1 (unset) or a frequency in (0, 1000]"
        );
    }

    #[test]
    fn check_takes_whole_numbers_for_floats_and_refuses_the_rest() {
        let gain = Kind::Float {
            min: 0.0,
            max: 5.0,
            log: true,
        };
        assert_eq!(gain.check(Value::Int(2)), Some(Value::Float(2.0)));
        assert_eq!(gain.check(Value::Float(5.5)), None);
        assert_eq!(gain.check(Value::Float(f64::NAN)), None);
        assert_eq!(gain.check(Value::Bool(true)), None);
        let cutoff = Kind::Cutoff { max: 1000.0 };
        assert_eq!(cutoff.check(Value::Int(-1)), Some(Value::Float(-1.0)));
        assert_eq!(cutoff.check(Value::Float(0.0)), None);
        assert_eq!(Kind::File.check(Value::Text(String::new())), None);
    }
}
