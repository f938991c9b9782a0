//! From a preset to a run: loads the map, plans the coverage path (or reads a path file), and
//! builds the [`Scenario`] the scheduler runs; then computes the run's metrics. The one place
//! that wires the stages to a preset, so that the CLI, the app and the tests set a run up
//! alike.

use std::path::Path;
use std::sync::Arc;

use crate::costmap::Costmap;
use crate::geom::Pose2;
use crate::interp::schedule;
use crate::map::{MapError, OccupancyGrid};
use crate::metrics::{Metrics, MetricsInput, Shared};
use crate::pathfile::{PathFileError, read_path};
use crate::plan::{Plan, PlanError, plan as plan_coverage};
use crate::preset::Preset;
use crate::sim::{Bounds, Scenario, Sim};
use crate::trace::Trace;

/// A run put together from a preset: map, path (planned or from a file) and scenario.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The settings.
    pub preset: Preset,
    /// The map.
    pub map: OccupancyGrid,
    /// The coverage plan (also built for a path file, with the start on the file's first pose,
    /// so that coverage can be measured; `None` if that start is not plannable).
    pub plan: Option<Plan>,
    /// The path the interpolator runs, map frame [m, m, rad].
    pub path: Vec<Pose2>,
    /// The scenario for [`Sim::new`].
    pub scenario: Scenario,
}

/// Why a run could not be put together.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The map could not be loaded.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The planner could not plan on the map.
    #[error("planner ({map}): {source}")]
    Plan {
        /// The map file.
        map: String,
        /// Why.
        source: PlanError,
    },
    /// The path file could not be read.
    #[error(transparent)]
    PathFile(#[from] PathFileError),
}

impl Setup {
    /// Loads the map, plans (or reads `path_file`) and builds the scenario.
    pub fn build(preset: Preset, path_file: Option<&Path>) -> Result<Self, SetupError> {
        match path_file {
            Some(file) => Self::with_path(preset, read_path(file)?),
            None => Self::planned(preset, None),
        }
    }

    /// Loads the map and builds the scenario on `path` (from a path file, or a robot's log;
    /// at least one pose) instead of planning one.
    pub fn with_path(preset: Preset, path: Vec<Pose2>) -> Result<Self, SetupError> {
        Self::planned(preset, Some(path))
    }

    fn planned(preset: Preset, given: Option<Vec<Pose2>>) -> Result<Self, SetupError> {
        let map_path = preset.map_path();
        let map = OccupancyGrid::load(&map_path)?;
        let mut planner = preset.settings.planner.clone();
        let (plan, path) = match given {
            Some(path) => {
                // A given path has a first pose (`read_path` refuses a file without poses).
                if let Some(first) = path.first() {
                    planner.start = *first;
                }
                // A given path need not start on a plannable tile (or on this map at all):
                // the run goes ahead, and its coverage is then not measured.
                (plan_coverage(&map, &planner).ok(), path)
            }
            None => {
                let plan = plan_coverage(&map, &planner).map_err(|source| SetupError::Plan {
                    map: map_path.display().to_string(),
                    source,
                })?;
                let path = plan.poses.clone();
                (Some(plan), path)
            }
        };
        let extent = Bounds {
            min_x: map.origin_x,
            min_y: map.origin_y,
            max_x: map.origin_x + map.size_x(),
            max_y: map.origin_y + map.size_y(),
        };
        // Leaving the map is divergence only where the path stays on it (a path file need not).
        let on_map = path.iter().all(|p| extent.contains(p.x, p.y));
        let scenario = Scenario {
            path: path.clone(),
            run: preset.settings.run,
            bounds: on_map.then_some(extent),
            costmap: costmap_for(&preset, &map),
        };
        Ok(Self {
            preset,
            map,
            plan,
            path,
            scenario,
        })
    }

    /// A setup of `preset` on this one's map, plan and path, without loading or planning
    /// again, if they are `preset`'s: the same source (the map file is resolved against it)
    /// and the same map and planner settings (what else differs is the run's, in the
    /// scenario). `None` if they are not. A sweep builds its first point's setup and every
    /// other point's from it.
    pub fn with_preset(&self, preset: &Preset) -> Option<Self> {
        let (old, new) = (&self.preset, preset);
        let same = old.source == new.source
            && old.settings.map == new.settings.map
            && old.settings.planner == new.settings.planner;
        same.then(|| Self {
            preset: preset.clone(),
            map: self.map.clone(),
            plan: self.plan.clone(),
            path: self.path.clone(),
            scenario: Scenario {
                run: preset.settings.run,
                ..self.scenario.clone()
            },
        })
    }

    /// Runs the scenario to the end; `progress` gets the simulated time \[s\] every simulated
    /// second.
    pub fn run(&self, progress: &mut dyn FnMut(f64)) -> Trace {
        let mut sim = Sim::new(self.scenario.clone());
        sim.run(progress);
        sim.into_trace()
    }

    /// The metrics of a run (finished or not) of this setup.
    pub fn metrics(&self, trace: &Trace) -> Metrics {
        crate::metrics::compute(&self.metrics_input(trace))
    }

    /// What the metrics of every run on this setup's map, plan and path share (the coverage's
    /// areas, the path's segments), for [`Setup::metrics_shared`].
    pub fn shared_metrics(&self) -> Shared {
        Shared::new(&self.metrics_input(&Trace::default()))
    }

    /// [`Setup::metrics`] with what `shared` holds for the run (the same metrics).
    pub fn metrics_shared(&self, trace: &Trace, shared: &Shared) -> Metrics {
        crate::metrics::compute_shared(&self.metrics_input(trace), shared)
    }

    /// What the metrics of a run of this setup are computed from: the run, and the settings
    /// they read (the metrics are a function of these alone).
    pub fn metrics_input<'a>(&'a self, trace: &'a Trace) -> MetricsInput<'a> {
        let planner = &self.preset.settings.planner;
        let run = &self.scenario.run;
        let controller = &run.controller;
        MetricsInput {
            trace,
            path: &self.path,
            map: Some(&self.map),
            grid: self.plan.as_ref().map(|p| &p.grid),
            robot_radius: planner.robot_radius,
            tool_radius: planner.tool_radius,
            unknown_is_free: planner.unknown_is_free,
            // A path tracker steers base_link itself, to a point up to its look-ahead away:
            // the metrics match the path within that much (see `metrics::path`).
            l: if controller.kind.is_path_tracker() {
                run.trackers.lookahead_m(controller.kind)
            } else {
                controller.pid.l
            },
            track_base_link: controller.pid.track_base_link || controller.kind.is_path_tracker(),
            preset: self.preset.name(),
        }
    }

    /// Total planned duration of the path: the sum of the section durations plus one
    /// interpolator tick per section (each section starts on the tick after the previous
    /// one ends) \[s\].
    pub fn planned_duration_s(&self) -> f64 {
        let tick = 1.0 / self.scenario.run.interp.rate;
        schedule(&self.path, &self.scenario.run.interp)
            .iter()
            .map(|s| s.duration_s() + tick)
            .sum()
    }
}

/// The costmap of `map` for a run of `preset` (`[costmap]`, the footprint a circle of
/// `planner.robot_radius`), when its controller reads one
/// ([`crate::track::ControllerKind::reads_costmap`]); built once per setup, shared by the runs
/// of its scenario.
pub fn costmap_for(preset: &Preset, map: &OccupancyGrid) -> Option<Arc<Costmap>> {
    let settings = &preset.settings;
    settings.run.controller.kind.reads_costmap().then(|| {
        let cfg = settings
            .costmap
            .with_robot_radius(settings.planner.robot_radius);
        Arc::new(Costmap::from_grid(map, &cfg))
    })
}

#[cfg(test)]
mod effects;
