//! Every setting against the running simulation: each `live` row's change reaches a run that
//! is going on (through [`Sim::reconfigure`]), each `restart` row is one a running simulation
//! does not take live, and each setting that does not act in a configuration (its row's
//! [`Acts`]) leaves that configuration's run bit-identical.

use std::f64::consts::{FRAC_PI_2, PI};

use super::Setup;
use crate::geom::Pose2;
use crate::map::OccupancyGrid;
use crate::plan::plan as plan_coverage;
use crate::preset::{Apply, CUTOFF_UNSET, Kind, Param, Preset, SCHEMA, Section, Value, find};
use crate::sim::{Scenario, Sim};
use crate::trace::Trace;

/// A short path on the room map: a lane, an in-place turn, a second lane and a last turn at
/// the goal. Its first pose faces nearly away from the first lane, so a path tracker starts
/// with a rotation (or backwards, where it may).
fn path() -> Vec<Pose2> {
    vec![
        Pose2::new(1.0, 1.0, 0.9 * PI),
        Pose2::new(3.5, 1.0, 0.0),
        Pose2::new(3.5, 1.0, FRAC_PI_2),
        Pose2::new(3.5, 2.6, FRAC_PI_2),
        Pose2::new(3.5, 2.6, PI),
    ]
}

fn room() -> OccupancyGrid {
    let own = crate::preset::own_folder().expect("the source tree");
    OccupancyGrid::load(&own.join("assets/maps/room.yaml")).expect("the room map")
}

/// The configurations the settings are tried in: between them every condition of the schema
/// holds in one and fails in another.
fn bases() -> Vec<Preset> {
    let base = |sets: &[&str]| {
        let mut p = Preset::default();
        // The path takes under 30 s; a run that does not end by a minute is stopped there.
        p.set_from_str("sim.max_time=60").expect("max_time");
        for s in sets {
            p.set_from_str(s).expect(s);
        }
        p
    };
    vec![
        base(&[]),
        base(&[
            "controller.holonomic_robot=true",
            "controller.coupling_ang_long=true",
            "robot.model=realistic",
        ]),
        base(&["planner.algorithm=lanes", "robot.model=diff_drive"]),
        base(&[
            "controller.kind=regulated_pure_pursuit",
            "robot.model=diff_drive",
            "progress_checker.movement_time_allowance=3",
        ]),
        base(&[
            "controller.kind=regulated_pure_pursuit",
            "regulated_pure_pursuit.use_velocity_scaled_lookahead_dist=true",
            "regulated_pure_pursuit.use_fixed_curvature_lookahead=true",
            "regulated_pure_pursuit.use_rotate_to_heading=false",
            "regulated_pure_pursuit.use_regulated_linear_velocity_scaling=false",
            "regulated_pure_pursuit.use_cost_regulated_linear_velocity_scaling=false",
            "regulated_pure_pursuit.use_collision_detection=false",
            "robot.model=realistic",
        ]),
        // RPP near the walls: a costmap whose cost reaches the path and a slowdown that
        // reaches the robot there, and a robot that drives off toward the wall behind it.
        base(&[
            "controller.kind=regulated_pure_pursuit",
            "regulated_pure_pursuit.use_rotate_to_heading=false",
            "planner.robot_radius=0.2",
            "costmap.inflation_radius=2",
            "regulated_pure_pursuit.cost_scaling_dist=2",
        ]),
        // MPPI, on few short trajectories (the tests run it many times): Nav2's critics, and
        // the ones it leaves off with covtune's option and the other modes.
        base(&[
            "controller.kind=mppi",
            "mppi.batch_size=24",
            "mppi.time_steps=20",
        ]),
        base(&[
            "controller.kind=mppi",
            "mppi.batch_size=24",
            "mppi.time_steps=20",
            "mppi.obstacles_critic_enabled=true",
            "mppi.twirling_critic_enabled=true",
            "mppi.goal_distance_along_path=true",
            "mppi.path_angle_critic_mode=no_directional_preference",
            "mppi.path_align_critic_use_path_orientations=true",
            "costmap.track_unknown_space=true",
            "robot.model=realistic",
        ]),
        base(&["controller.kind=pure_pursuit"]),
        base(&["controller.kind=graceful", "robot.model=realistic"]),
        base(&[
            "controller.kind=graceful",
            "graceful.initial_rotation=false",
        ]),
        // A base that overruns the goal (late, lagging, no slowdown before it): where the goal
        // tolerances' latches ("stateful") show.
        base(&[
            "controller.kind=regulated_pure_pursuit",
            "robot.model=realistic",
            "robot.cmd_latency=0.3",
            "robot.tau_v=0.3",
            "regulated_pure_pursuit.approach_velocity_scaling_dist=0",
            // Tight enough that the lagging base, whose odometry the tracker sees as late as
            // its pose, leaves the tolerance again after entering it.
            "goal_checker.xy_goal_tolerance=0.05",
        ]),
    ]
}

/// The run of `preset` on the short path of the room map (no planner: the planner's keys are
/// checked on plans, below).
fn setup(preset: Preset, map: &OccupancyGrid) -> Setup {
    let path = path();
    let scenario = Scenario {
        path: path.clone(),
        run: preset.settings.run,
        bounds: None,
        costmap: super::costmap_for(&preset, map),
    };
    Setup {
        preset,
        map: map.clone(),
        plan: None,
        path,
        scenario,
    }
}

/// What a run shows a user: the plant's motion, the commands, the carrot, the sections, how it
/// ended, and the metrics (compared by what they are computed from). The terms of a loop that
/// never reaches the command are diagnostics of that loop, not the run.
struct Outcome<'a> {
    setup: &'a Setup,
    trace: Trace,
}

impl Outcome<'_> {
    fn commands(&self) -> Vec<(f64, f64, f64, f64, Pose2)> {
        self.trace
            .ticks
            .iter()
            .map(|t| (t.t_s, t.v_cmd, t.vy_cmd, t.w_cmd, t.world_from_goal))
            .collect()
    }

    fn same_as(&self, other: &Outcome) -> bool {
        let (a, b) = (&self.trace, &other.trace);
        a.plant == b.plant
            && self.commands() == other.commands()
            && a.carrot == b.carrot
            && a.sections == b.sections
            && (a.end_s, a.completed, &a.diverged) == (b.end_s, b.completed, &b.diverged)
            && self.metric_settings() == other.metric_settings()
    }

    /// The settings the metrics read beside the trace (the map is the same for every run
    /// here): with the same trace and these, the metrics are the same.
    fn metric_settings(&self) -> (f64, f64, bool, f64, bool) {
        let m = self.setup.metrics_input(&self.trace);
        (
            m.robot_radius,
            m.tool_radius,
            m.unknown_is_free,
            m.l,
            m.track_base_link,
        )
    }
}

fn outcome(setup: &Setup, trace: Trace) -> Outcome<'_> {
    Outcome { setup, trace }
}

/// Values of `param` other than its value in `preset` that the preset accepts.
fn other_values(param: &'static Param, preset: &Preset) -> Vec<Value> {
    let now = preset.value(param);
    let candidates = match (param.kind, &now) {
        (Kind::Float { min, max, .. }, Value::Float(v)) => vec![
            Value::Float(max),
            Value::Float(min),
            Value::Float(0.5 * (min + max)),
            Value::Float((2.0 * v).clamp(min, max)),
            Value::Float((0.5 * v).clamp(min, max)),
        ],
        (Kind::Cutoff { .. }, _) => vec![
            Value::Float(0.5),
            Value::Float(2.0),
            Value::Float(CUTOFF_UNSET),
        ],
        (Kind::Int { min, max }, _) => vec![Value::Int(min + 1), Value::Int(max / 3)],
        (Kind::Bool, Value::Bool(b)) => vec![Value::Bool(!b)],
        (Kind::Choice(options), _) => options
            .iter()
            .map(|o| Value::Text((*o).to_owned()))
            .collect(),
        _ => vec![],
    };
    candidates
        .into_iter()
        .filter(|v| *v != now)
        .filter(|v| preset.clone().set(param, v.clone()).is_ok())
        .collect()
}

fn with(preset: &Preset, param: &'static Param, value: Value) -> Preset {
    let mut p = preset.clone();
    p.set(param, value).expect("a value other_values accepted");
    p
}

/// The run of `setup`, with `change` applied live at `at_us` if given.
fn run_with_change(setup: &Setup, change: Option<(&Preset, i64)>) -> Trace {
    let mut sim = Sim::new(setup.scenario.clone());
    if let Some((preset, at_us)) = change {
        while sim.now_us() < at_us && sim.step() {}
        sim.reconfigure(&preset.settings.run);
    }
    sim.run(&mut |_| {});
    sim.into_trace()
}

#[test]
fn every_live_setting_reaches_a_running_simulation() {
    let map = room();
    let bases = bases();
    // Each configuration's run without a change, made once.
    let setups: Vec<Setup> = bases.iter().map(|b| setup(b.clone(), &map)).collect();
    let befores: Vec<Trace> = setups.iter().map(|s| run_with_change(s, None)).collect();
    let mut missed = Vec::new();
    for param in SCHEMA.iter().filter(|p| p.apply == Apply::Live) {
        // Every configuration in which the setting acts at all; the change arrives half a
        // second into the run, after the first commands.
        let acting: Vec<usize> = (0..bases.len())
            .filter(|&i| param.acts.holds(&bases[i].settings))
            .collect();
        if acting.is_empty() {
            // A setting that never acts is said so (its condition starts with "never"), and
            // checked by the tests below; there is nothing for a change of it to reach.
            assert!(param.acts.when.starts_with("never"), "{}", param.name());
            continue;
        }
        let reached = acting.iter().any(|&i| {
            let (base, setup) = (&bases[i], &setups[i]);
            let before = outcome(setup, befores[i].clone());
            other_values(param, base).into_iter().any(|value| {
                let changed = with(base, param, value);
                let after = run_with_change(setup, Some((&changed, 500_000)));
                !outcome(setup, after).same_as(&before)
            })
        });
        if !reached {
            missed.push(format!("{}: no change of it reached the run", param.name()));
        }
    }
    assert!(missed.is_empty(), "{}", missed.join("\n"));
}

#[test]
fn inactive_settings_leave_the_run_bit_identical() {
    use rayon::prelude::*;
    let map = room();
    // Every (configuration, inactive setting, other value) whose change leaves the setting
    // inactive (a switch that is its own condition makes itself act), run on every core. A
    // setting of a section the configuration's controller does not read at all
    // (`Param::applies_to`: the PID's on a path tracker, another tracker's, MPPI's on the
    // others) is tried on the first configuration of each controller only: what is checked is
    // that the controller does not read it, the same claim on each of its configurations, and
    // on the MPPI ones each run is an MPPI run.
    let bases = bases();
    let mut changes = Vec::new();
    let mut kinds_seen = Vec::new();
    for (i, base) in bases.iter().enumerate() {
        let kind = base.settings.run.controller.kind;
        let first_of_kind = !kinds_seen.contains(&kind);
        kinds_seen.push(kind);
        for param in SCHEMA
            .iter()
            .filter(|p| !p.acts.holds(&base.settings))
            .filter(|p| first_of_kind || p.applies_to(kind))
        {
            for value in other_values(param, base) {
                let changed = with(base, param, value.clone());
                if !param.acts.holds(&changed.settings) {
                    changes.push((i, param, value, changed));
                }
            }
        }
    }
    let reference_setups: Vec<Setup> = bases.iter().map(|b| setup(b.clone(), &map)).collect();
    let references: Vec<Outcome> = reference_setups
        .par_iter()
        .map(|s| outcome(s, s.run(&mut |_| {})))
        .collect();
    let acted: Vec<String> = changes
        .par_iter()
        .filter_map(|(i, param, value, changed)| {
            let s = setup(changed.clone(), &map);
            (!outcome(&s, s.run(&mut |_| {})).same_as(&references[*i])).then(|| {
                format!(
                    "{} = {value} changed the run although it acts only when {}",
                    param.name(),
                    param.acts.when
                )
            })
        })
        .collect();
    assert!(acted.is_empty(), "{}", acted.join("\n"));
    assert!(
        changes.len() > 100,
        "only {} changes checked",
        changes.len()
    );
}

#[test]
fn every_setting_acts_in_some_configuration_and_not_every_one_always() {
    // A condition that holds nowhere is a setting that does nothing (upstream's feedforward
    // flags, said so); every other must hold somewhere, or the tests above prove nothing.
    // (The odometry noise's seed acts only with noise, which the runs above leave out: noise
    // makes a run draw from its generator every millisecond, and a change of the seed then
    // changes the run, which the live test need not show, the seed being a restart key.)
    let mut bases = bases();
    let mut noisy = Preset::default();
    noisy.set_from_str("robot.model=realistic").expect("model");
    noisy
        .set_from_str("robot.odom_noise_lin=0.02")
        .expect("noise");
    bases.push(noisy);
    for param in SCHEMA {
        let somewhere = bases.iter().any(|b| param.acts.holds(&b.settings));
        assert_eq!(
            somewhere,
            !param.acts.when.starts_with("never"),
            "{}: {}",
            param.name(),
            param.acts.when
        );
    }
    // The lateral loop on a differential drive is the case the panel must tell.
    let lat = find("controller", "Kp_lat").expect("Kp_lat");
    assert!(lat.acts_in(&Preset::default().settings).is_err());
}

#[test]
fn the_planner_settings_change_the_plan_and_lane_axis_only_the_lanes() {
    let map = room();
    let plan_of = |sets: &[&str]| {
        let mut p = Preset::default();
        for s in sets {
            p.set_from_str(s).expect(s);
        }
        p.set_from_str("planner.start_x=1").expect("start");
        p.set_from_str("planner.start_y=1").expect("start");
        plan_coverage(&map, &p.settings.planner)
            .expect("a plan")
            .poses
    };
    // lane_axis acts only on the lanes.
    assert_eq!(plan_of(&[]), plan_of(&["planner.lane_axis=y"]));
    assert_ne!(
        plan_of(&["planner.algorithm=lanes"]),
        plan_of(&["planner.algorithm=lanes", "planner.lane_axis=y"])
    );
    // Every planner row restarts the run: the plan is made once, at the start.
    for p in SCHEMA.iter().filter(|p| p.section == Section::Planner) {
        assert_eq!(p.apply, Apply::Restart, "{}", p.name());
    }
}
