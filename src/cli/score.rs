//! `covtune score`: a robot's real run, from its log, measured with the simulation's metrics.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use clap::ValueEnum;

use covtune::app::options::DEFAULT_PRESET;
use covtune_bag::{Bag, PathSelect};
use covtune_core::atomic::write_text;
use covtune_core::geom::Pose2;
use covtune_core::preset::Preset;
use covtune_core::score::{self, LoggedPose, LoggedRun, LoggedTarget, LoggedTwist, ScoreConfig};
use covtune_core::setup::Setup;

use super::robot_log::{self, LogFile, StampChoice};

/// Options of `covtune score`.
#[derive(clap::Args)]
pub struct Args {
    /// The robot's log: a ROS 1 bag, a ROS 2 bag (folder, `.db3`) or MCAP file, or a CSV with
    /// the columns `t_s` (or `t`, `time`), `x`, `y`, `yaw`, optionally `v`, `w` (measured
    /// speeds) and `goal_x`, `goal_y`, `goal_yaw`, `goal_v`, `goal_w` (the target).
    #[arg(long, value_name = "FILE")]
    log: PathBuf,
    /// Where the robot's poses come from (bags): a `nav_msgs/Odometry`,
    /// `geometry_msgs/PoseStamped` or `PoseWithCovarianceStamped` topic, or
    /// `tf:PARENT->CHILD` from `/tf` and `/tf_static` (e.g. `tf:map->base_link`). They must be
    /// in the path's frame.
    #[arg(long, value_name = "TOPIC", default_value = "/odom")]
    pose_topic: String,
    /// The measured forward speed and yaw rate (bags): a `nav_msgs/Odometry`, `Twist` or
    /// `TwistStamped` topic [default: the pose topic where it is an Odometry; else the poses'
    /// differences].
    #[arg(long, value_name = "TOPIC")]
    twist_topic: Option<String>,
    /// The target the robot was steered to (bags): tracking_pid's `traj_point` topic (its
    /// pose and velocity), or a pose topic (its speed from its poses' differences). Without
    /// it the tracking and speed-against-target metrics are n/a.
    #[arg(long, value_name = "TOPIC")]
    target_topic: Option<String>,
    /// The path the robot ran: a path file (CSV `x,y,yaw` or nav_msgs/Path YAML) [default:
    /// the path the preset plans, as `covtune run` runs it].
    #[arg(long, value_name = "FILE", conflicts_with = "path_topic")]
    path: Option<PathBuf>,
    /// The path the robot ran, from a `nav_msgs/Path` topic of the bag.
    #[arg(long, value_name = "TOPIC")]
    path_topic: Option<String>,
    /// Which message of `--path-topic`: the first or the last.
    #[arg(long, value_enum, default_value_t = Which::First, requires = "path_topic")]
    path_message: Which,
    /// The settings the run is measured with: the map (floor coverage), robot and tool
    /// radius, set speed and turn rates, the controller's control point; and the path, unless
    /// `--path` or `--path-topic` gives it.
    #[arg(long, value_name = "FILE", default_value = DEFAULT_PRESET)]
    preset: PathBuf,
    /// Override a preset key, e.g. `--set interpolator.target_x_vel=0.85` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// The time of each message (bags): `auto` takes `header.stamp` where a message has one.
    #[arg(long, value_enum, default_value_t = StampChoice::Auto)]
    stamp: StampChoice,
    /// Start this long after the log's first pose \[s\].
    #[arg(long, value_name = "S")]
    from: Option<f64>,
    /// End this long after the log's first pose \[s\].
    #[arg(long, value_name = "S")]
    to: Option<f64>,
    /// Write the metrics as JSON (as `covtune run --metrics`; `covtune check --metrics` and
    /// `covtune compare --real` read it).
    #[arg(long, value_name = "FILE")]
    metrics: Option<PathBuf>,
}

/// A message of a topic with several.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Which {
    /// The first (a coverage plan is published once, at the start).
    First,
    /// The last.
    Last,
}

impl Args {
    /// Reads the log, scores the run, prints the report and the metrics table.
    pub fn run(&self) -> Result<()> {
        let preset =
            Preset::load_with(&covtune_core::preset::locate(&self.preset), &self.overrides)?;
        let file = LogFile::open(&self.log)?;
        let (mut log, mut lines, topic_path) = match &file {
            LogFile::Bag(bag) => self.read_bag(bag)?,
            LogFile::Csv(path) => {
                let (log, lines) = read_csv(path)?;
                (log, lines, None)
            }
        };
        if self.path_topic.is_some() && topic_path.is_none() {
            bail!("--path-topic reads a bag; {} is a CSV", self.log.display());
        }
        self.window(&mut log, &mut lines)?;
        let setup = match (&self.path, topic_path) {
            (Some(file), _) => Setup::build(preset, Some(file))?,
            (None, Some(path)) => Setup::with_path(preset, path)?,
            (None, None) => Setup::build(preset, None)?,
        };
        // The metrics' own path-matching window (from the preset's control point).
        let empty = covtune_core::trace::Trace::default();
        let cfg = ScoreConfig::of(&setup.metrics_input(&empty), setup.scenario.run.interp);
        let (trace, report) = score::logged_trace(&log, &setup.path, &cfg)
            .with_context(|| format!("scoring {}", self.log.display()))?;
        let mut metrics = setup.metrics(&trace);
        metrics.preset = format!(
            "{} (real run: {})",
            setup.preset.name(),
            file_name(&self.log)
        );
        lines.extend(report.lines());
        let map = &setup.map;
        let off = trace
            .plant
            .iter()
            .filter(|s| {
                let p = s.world_from_robot;
                !(p.x >= map.origin_x
                    && p.x <= map.origin_x + map.size_x()
                    && p.y >= map.origin_y
                    && p.y <= map.origin_y + map.size_y())
            })
            .count();
        if off > 0 {
            lines.push(format!(
                "note: {:.1} % of the robot's poses lie outside the map of {} (floor coverage \
                 counts the map's cells only: are the poses in the map's frame?)",
                100.0 * off as f64 / trace.plant.len() as f64,
                self.preset.display()
            ));
        }
        for line in &lines {
            eprintln!("{line}");
        }
        print!("{}", metrics.table());
        if let Some(path) = &self.metrics {
            let json = serde_json::to_string_pretty(&metrics)?;
            write_text(path, &(json + "\n"))?;
            eprintln!("wrote {}", path.display());
        }
        Ok(())
    }

    /// The poses, speeds, target and path of a bag.
    fn read_bag(&self, bag: &Bag) -> Result<(LoggedRun, Vec<String>, Option<Vec<Pose2>>)> {
        let mut lines = Vec::new();
        let pose_stamp = if self.pose_topic.starts_with("tf:") {
            robot_log::stamp_for(bag, "/tf", self.stamp).unwrap_or(covtune_bag::Stamp::Record)
        } else {
            robot_log::stamp_for(bag, &self.pose_topic, self.stamp)?
        };
        let series = bag.poses(&self.pose_topic, pose_stamp)?;
        lines.push(format!(
            "poses: {} from {} ({})",
            series.t.len(),
            self.pose_topic,
            robot_log::stamp_words(pose_stamp)
        ));
        let poses = series
            .t
            .iter()
            .zip(&series.poses)
            .map(|(&t_s, p)| LoggedPose {
                t_s,
                pose: Pose2::new(p.x, p.y, p.yaw),
            })
            .collect();
        let twist_topic = match &self.twist_topic {
            Some(topic) => Some(topic.clone()),
            None => bag
                .topic(&self.pose_topic)
                .ok()
                .filter(|i| i.type_name == "nav_msgs/Odometry")
                .map(|_| self.pose_topic.clone()),
        };
        let twists = match &twist_topic {
            Some(topic) => {
                let (v_spec, w_spec) = robot_log::twist_fields(bag, topic, "--twist-topic")?;
                let (v, stamp) = robot_log::series(bag, &v_spec, self.stamp)?;
                let (w, _) = robot_log::series(bag, &w_spec, self.stamp)?;
                lines.push(format!(
                    "speeds: {v_spec} and {w_spec} ({})",
                    robot_log::stamp_words(stamp)
                ));
                v.iter()
                    .zip(&w)
                    .map(|(&(t_s, v), &(_, w))| LoggedTwist { t_s, v, w })
                    .collect()
            }
            None => Vec::new(),
        };
        let target = match &self.target_topic {
            Some(topic) => Some(self.read_target(bag, topic, &mut lines)?),
            None => None,
        };
        let path = match &self.path_topic {
            Some(topic) => {
                let select = match self.path_message {
                    Which::First => PathSelect::All,
                    Which::Last => PathSelect::Last,
                };
                let messages = bag.path_poses(topic, select)?;
                let count = messages.len();
                let chosen = match self.path_message {
                    Which::First => messages.into_iter().next(),
                    Which::Last => messages.into_iter().last(),
                }
                .with_context(|| {
                    format!("{}: topic {topic} has no messages", bag.path().display())
                })?;
                lines.push(format!(
                    "path: {} poses from {topic} (the {} of {count} messages, frame {:?}, at {:.3} s)",
                    chosen.poses.len(),
                    if self.path_message == Which::First { "first" } else { "last" },
                    chosen.frame_id,
                    chosen.time_s
                ));
                Some(
                    chosen
                        .poses
                        .iter()
                        .map(|p| Pose2::new(p.x, p.y, p.yaw))
                        .collect(),
                )
            }
            None => None,
        };
        Ok((
            LoggedRun {
                poses,
                twists,
                target,
            },
            lines,
            path,
        ))
    }

    /// The target's poses and speeds: a `traj_point`'s own, or a pose topic's differences.
    fn read_target(
        &self,
        bag: &Bag,
        topic: &str,
        lines: &mut Vec<String>,
    ) -> Result<Vec<LoggedTarget>> {
        let stamp = robot_log::stamp_for(bag, topic, self.stamp)?;
        let series = bag.poses(topic, stamp)?;
        let poses: Vec<(f64, Pose2)> = series
            .t
            .iter()
            .zip(&series.poses)
            .map(|(&t, p)| (t, Pose2::new(p.x, p.y, p.yaw)))
            .collect();
        let is_traj_point = bag
            .topic(topic)
            .is_ok_and(|i| i.type_name == "tracking_pid/traj_point");
        let out = if is_traj_point {
            let (v, _) = robot_log::series(bag, &format!("{topic}.velocity.linear.x"), self.stamp)?;
            let (w, _) =
                robot_log::series(bag, &format!("{topic}.velocity.angular.z"), self.stamp)?;
            lines.push(format!(
                "target: {} traj_points from {topic} (their pose and velocity)",
                poses.len()
            ));
            poses
                .iter()
                .zip(v.iter().zip(&w))
                .map(|(&(t_s, pose), (&(_, v), &(_, w)))| LoggedTarget { t_s, pose, v, w })
                .collect()
        } else {
            lines.push(format!(
                "target: {} poses from {topic} (its speed from their differences)",
                poses.len()
            ));
            score::target_from_poses(&poses)
        };
        Ok(out)
    }

    /// Keeps the part of the log between `--from` and `--to`.
    fn window(&self, log: &mut LoggedRun, lines: &mut Vec<String>) -> Result<()> {
        if self.from.is_none() && self.to.is_none() {
            return Ok(());
        }
        let Some(first) = log.poses.iter().map(|p| p.t_s).find(|t| t.is_finite()) else {
            return Ok(());
        };
        let (from, to) = (self.from.unwrap_or(0.0), self.to.unwrap_or(f64::INFINITY));
        if !(from >= 0.0 && to > from) {
            bail!("--from {from} s and --to {to} s: expected 0 <= from < to");
        }
        let keep = |t: f64| t >= first + from && t <= first + to;
        log.poses.retain(|p| keep(p.t_s));
        log.twists.retain(|p| keep(p.t_s));
        if let Some(target) = &mut log.target {
            target.retain(|p| keep(p.t_s));
        }
        lines.push(format!(
            "window: {from} s to {to} s after the first pose ({} poses in it)",
            log.poses.len()
        ));
        Ok(())
    }
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// A CSV log: its poses, speeds and target by their column names. A row gives a channel
/// (the pose `x, y, yaw`; the speeds `v, w`; the target `goal_*`) where it has all of the
/// channel's cells: PlotJuggler's CSV export leaves empty the cells of the topics that had no
/// message at a row's time. The time is `t_s`, `t`, `time`, PlotJuggler's `__time` \[s\] or
/// `%time` \[ns\]; a row without one is skipped.
fn read_csv(path: &Path) -> Result<(LoggedRun, Vec<String>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = rows.next() else {
        bail!("{}: empty: expected a header line and rows", path.display());
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |options: &[&str]| {
        options
            .iter()
            .find_map(|o| names.iter().position(|n| n == o))
    };
    let need = |options: &[&str]| {
        find(options).with_context(|| {
            format!(
                "{}: no column {} (the header has: {})",
                path.display(),
                options.join(" or "),
                names.join(", ")
            )
        })
    };
    let t = need(&["t_s", "t", "time", "__time", "%time"])?;
    let pose = [need(&["x"])?, need(&["y"])?, need(&["yaw"])?];
    let speeds = find(&["v"]).zip(find(&["w"])).map(|(v, w)| [v, w]);
    let goal = ["goal_x", "goal_y", "goal_yaw", "goal_v", "goal_w"].map(|c| find(&[c]));
    let goal = goal
        .iter()
        .all(Option::is_some)
        .then(|| goal.map(|c| c.unwrap_or(0)));
    let mut log = LoggedRun {
        target: goal.map(|_| Vec::new()),
        ..LoggedRun::default()
    };
    for (line, row) in rows {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        let cell = |c: usize| -> Result<Option<f64>> {
            let text = cells.get(c).copied().unwrap_or("");
            if text.is_empty() {
                return Ok(None);
            }
            text.parse().map(Some).with_context(|| {
                format!(
                    "{}:{}: column {}: {text:?} is not a number",
                    path.display(),
                    line + 1,
                    names[c]
                )
            })
        };
        // A channel's cells: all of them, none (no sample of it in this row), or an error.
        let channel = |columns: &[usize]| -> Result<Option<Vec<f64>>> {
            let values = columns
                .iter()
                .map(|&c| cell(c))
                .collect::<Result<Vec<_>>>()?;
            if values.iter().all(Option::is_none) {
                return Ok(None);
            }
            let all: Option<Vec<f64>> = values.iter().copied().collect();
            all.map(Some).with_context(|| {
                let names: Vec<&str> = columns.iter().map(|&c| names[c]).collect();
                format!(
                    "{}:{}: columns {}: some cells empty, expected all of them or none",
                    path.display(),
                    line + 1,
                    names.join(", ")
                )
            })
        };
        let Some(t_s) = cell(t)? else {
            continue;
        };
        let t_s = covtune_core::fit::log_seconds(names[t], t_s);
        if let Some(p) = channel(&pose)? {
            log.poses.push(LoggedPose {
                t_s,
                pose: Pose2::new(p[0], p[1], p[2]),
            });
        }
        if let Some(columns) = speeds
            && let Some(s) = channel(&columns)?
        {
            log.twists.push(LoggedTwist {
                t_s,
                v: s[0],
                w: s[1],
            });
        }
        if let (Some(columns), Some(target)) = (goal, &mut log.target)
            && let Some(g) = channel(&columns)?
        {
            target.push(LoggedTarget {
                t_s,
                pose: Pose2::new(g[0], g[1], g[2]),
                v: g[3],
                w: g[4],
            });
        }
    }
    let lines = vec![format!(
        "CSV: {} poses (time {}); speeds {}; target {}",
        log.poses.len(),
        names[t],
        if speeds.is_some() {
            format!("from v, w ({} rows)", log.twists.len())
        } else {
            "from the poses".to_owned()
        },
        match &log.target {
            Some(target) => format!("from goal_* ({} rows)", target.len()),
            None => "none".to_owned(),
        }
    )];
    Ok((log, lines))
}
