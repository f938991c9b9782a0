//! Configuration of the pipeline: TOML presets under `presets/`, checked against one schema.
//!
//! The schema ([`SCHEMA`]) is the single source of truth for every setting: its section, its
//! key (the upstream name where one exists), type, range, unit, upstream default, whether it
//! applies live or restarts the run, and what it does. Presets, `--set` overrides and the GUI
//! all go through it.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::control::{Gains, PidConfig};
use crate::interp::InterpConfig;
use crate::plan::{Algorithm, LaneAxis, PlannerConfig};
use crate::robot::{PlantModel, RealisticParams};
use crate::sim::Timing;

/// The type and allowed values of a setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A number in [min, max]; `log` suggests a logarithmic slider.
    Float { min: f64, max: f64, log: bool },
    /// A whole number in [min, max].
    Int { min: i64, max: i64 },
    /// `true` or `false`.
    Bool,
    /// One of a fixed set of words.
    Choice(&'static [&'static str]),
    /// A file path.
    File,
    /// A cutoff frequency: -1 (unset: upstream's fixed filter) or a value in (0, max].
    Cutoff { max: f64 },
}

/// When a change takes effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Apply {
    /// At the next tick of the running simulation.
    Live,
    /// The run restarts.
    Restart,
}

/// A setting's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Float(f64),
    Int(i64),
    Bool(bool),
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

/// One setting of the schema.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// TOML section (table).
    pub section: &'static str,
    /// Key within the section; the upstream parameter name where one exists.
    pub key: &'static str,
    /// Type and range.
    pub kind: Kind,
    /// Default (upstream's, where upstream has the setting).
    pub default: Default,
    /// Unit, for display ("" for none).
    pub unit: &'static str,
    /// When a change applies.
    pub apply: Apply,
    /// Whether upstream has this parameter (false for covtune's own settings and extensions).
    pub upstream: bool,
    /// What the setting does.
    pub doc: &'static str,
}

impl Param {
    /// The default, as text.
    pub fn default_text(&self) -> String {
        self.default.value().to_string()
    }
}

/// A default value that can live in a `static`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Default {
    Float(f64),
    Int(i64),
    Bool(bool),
    Text(&'static str),
}

impl Default {
    fn value(self) -> Value {
        match self {
            Default::Float(v) => Value::Float(v),
            Default::Int(v) => Value::Int(v),
            Default::Bool(v) => Value::Bool(v),
            Default::Text(v) => Value::Text(v.to_owned()),
        }
    }
}

#[allow(clippy::too_many_arguments)] // a table row, read positionally in SCHEMA
const fn f(
    section: &'static str,
    key: &'static str,
    min: f64,
    max: f64,
    default: f64,
    unit: &'static str,
    apply: Apply,
    upstream: bool,
    doc: &'static str,
) -> Param {
    Param {
        section,
        key,
        kind: Kind::Float {
            min,
            max,
            log: false,
        },
        default: Default::Float(default),
        unit,
        apply,
        upstream,
        doc,
    }
}

const fn gain(
    key: &'static str,
    max: f64,
    default: f64,
    unit: &'static str,
    doc: &'static str,
) -> Param {
    Param {
        section: "controller",
        key,
        kind: Kind::Float {
            min: 0.0,
            max,
            log: true,
        },
        default: Default::Float(default),
        unit,
        apply: Apply::Live,
        upstream: true,
        doc,
    }
}

const fn b(
    section: &'static str,
    key: &'static str,
    default: bool,
    apply: Apply,
    upstream: bool,
    doc: &'static str,
) -> Param {
    Param {
        section,
        key,
        kind: Kind::Bool,
        default: Default::Bool(default),
        unit: "",
        apply,
        upstream,
        doc,
    }
}

const fn choice(
    section: &'static str,
    key: &'static str,
    options: &'static [&'static str],
    default: &'static str,
    doc: &'static str,
) -> Param {
    Param {
        section,
        key,
        kind: Kind::Choice(options),
        default: Default::Text(default),
        unit: "",
        apply: Apply::Restart,
        upstream: false,
        doc,
    }
}

const fn cutoff(key: &'static str, doc: &'static str) -> Param {
    Param {
        section: "controller",
        key,
        kind: Kind::Cutoff { max: 1000.0 },
        default: Default::Float(-1.0),
        unit: "Hz",
        apply: Apply::Live,
        upstream: false,
        doc,
    }
}

use Apply::{Live, Restart};

/// Every setting covtune knows, in display and file order. (3.1416 is upstream's cfg limit.)
#[allow(clippy::approx_constant)]
pub static SCHEMA: &[Param] = &[
    Param {
        section: "map",
        key: "file",
        kind: Kind::File,
        default: Default::Text("assets/maps/hall.yaml"),
        unit: "",
        apply: Restart,
        upstream: false,
        doc: "ROS map_server YAML file; relative paths are tried against the preset's folder, the working directory and covtune's own folder",
    },
    choice(
        "planner",
        "algorithm",
        &["spiral", "lanes"],
        "spiral",
        "coverage pattern: FCPP's spiral or boustrophedon lanes on the same tile grid",
    ),
    f(
        "planner",
        "robot_radius",
        0.01,
        5.0,
        0.5,
        "m",
        Restart,
        true,
        "robot radius; sets the square collision window of each tile",
    ),
    f(
        "planner",
        "tool_radius",
        0.01,
        5.0,
        0.5,
        "m",
        Restart,
        true,
        "tool radius; the tile (and lane spacing) is one tool diameter",
    ),
    f(
        "planner",
        "start_x",
        -1e4,
        1e4,
        0.0,
        "m",
        Restart,
        false,
        "robot start position x in the map frame",
    ),
    f(
        "planner",
        "start_y",
        -1e4,
        1e4,
        5.0,
        "m",
        Restart,
        false,
        "robot start position y in the map frame",
    ),
    f(
        "planner",
        "start_yaw",
        -7.0,
        7.0,
        0.0,
        "rad",
        Restart,
        false,
        "robot start heading",
    ),
    b(
        "planner",
        "unknown_is_free",
        true,
        Restart,
        false,
        "treat unknown map cells as free (ROS1 FCPP does)",
    ),
    b(
        "planner",
        "drop_duplicates",
        false,
        Restart,
        false,
        "drop consecutive identical poses (FCPP keeps them; each costs one interpolator tick)",
    ),
    choice(
        "planner",
        "lane_axis",
        &["x", "y"],
        "x",
        "map axis the boustrophedon lanes run along",
    ),
    f(
        "interpolator",
        "target_x_vel",
        1e-9,
        10.0,
        0.5,
        "m/s",
        Live,
        true,
        "cruise speed of the target along each section",
    ),
    f(
        "interpolator",
        "target_x_acc",
        1e-9,
        100.0,
        0.2,
        "m/s^2",
        Live,
        true,
        "acceleration and deceleration of the target in each section",
    ),
    f(
        "interpolator",
        "target_yaw_vel",
        1e-9,
        10.0,
        0.5,
        "rad/s",
        Live,
        true,
        "cruise yaw rate of the target",
    ),
    f(
        "interpolator",
        "target_yaw_acc",
        1e-9,
        100.0,
        0.2,
        "rad/s^2",
        Live,
        true,
        "yaw acceleration and deceleration of the target",
    ),
    f(
        "interpolator",
        "rate",
        1.0,
        1000.0,
        50.0,
        "Hz",
        Restart,
        true,
        "interpolator timer rate",
    ),
    f(
        "controller",
        "l",
        -10.0,
        10.0,
        0.5,
        "m",
        Live,
        true,
        "distance of the control point ahead of base_link; negative tracks backwards",
    ),
    gain(
        "Kp_long",
        5.0,
        1.0,
        "1/s",
        "P gain on the filtered longitudinal error",
    ),
    gain(
        "Ki_long",
        2.0,
        0.0,
        "1/s^2",
        "I gain on the integral of the longitudinal error",
    ),
    gain(
        "Kd_long",
        5.0,
        0.0,
        "",
        "D gain on the filtered longitudinal error rate",
    ),
    gain(
        "Kp_lat",
        10.0,
        1.0,
        "1/s",
        "P gain on the lateral error (holonomic robots only)",
    ),
    gain(
        "Ki_lat",
        2.0,
        0.0,
        "1/s^2",
        "I gain on the lateral error (holonomic robots only)",
    ),
    gain(
        "Kd_lat",
        10.0,
        0.3,
        "",
        "D gain on the lateral error (holonomic robots only)",
    ),
    gain(
        "Kp_ang",
        10.0,
        1.0,
        "1/s",
        "P gain on the angular (bearing) error",
    ),
    gain("Ki_ang", 2.0, 0.0, "1/s^2", "I gain on the angular error"),
    gain("Kd_ang", 10.0, 0.3, "", "D gain on the angular error rate"),
    b(
        "controller",
        "feedback_long",
        true,
        Live,
        true,
        "include the longitudinal P+I+D",
    ),
    b(
        "controller",
        "feedback_lat",
        true,
        Live,
        true,
        "include the lateral P+I+D",
    ),
    b(
        "controller",
        "feedback_ang",
        true,
        Live,
        true,
        "include the angular P+I+D",
    ),
    b(
        "controller",
        "feedforward_long",
        true,
        Live,
        true,
        "upstream flag, no effect: upstream's feedforward is dead code",
    ),
    b(
        "controller",
        "feedforward_lat",
        true,
        Live,
        true,
        "upstream flag, no effect: upstream's feedforward is dead code",
    ),
    b(
        "controller",
        "feedforward_ang",
        false,
        Live,
        true,
        "upstream flag, no effect: upstream's feedforward is dead code",
    ),
    b(
        "controller",
        "coupling_ang_long",
        false,
        Live,
        true,
        "scale the forward command down with the angular error",
    ),
    f(
        "controller",
        "dead_zone_yaw_error_cal",
        0.0,
        3.1416,
        0.06,
        "rad",
        Live,
        true,
        "coupling: angular error below which the forward command is not scaled",
    ),
    f(
        "controller",
        "max_yaw_error_cal",
        0.0,
        3.1416,
        0.25,
        "rad",
        Live,
        true,
        "coupling: angular error at which the forward command is scaled to zero",
    ),
    f(
        "controller",
        "controller_timeout",
        0.0,
        10.0,
        0.2,
        "s",
        Live,
        true,
        "the controller goes idle when its setpoint is older than this",
    ),
    b(
        "controller",
        "track_base_link",
        false,
        Restart,
        true,
        "shift the goal by l along its heading so base_link ends on the path",
    ),
    b(
        "controller",
        "holonomic_robot",
        false,
        Restart,
        true,
        "command a lateral speed from the lateral loop; no sign(l) on the yaw rate",
    ),
    f(
        "controller",
        "loop_rate",
        1.0,
        1000.0,
        20.0,
        "Hz",
        Restart,
        true,
        "controller loop rate",
    ),
    cutoff(
        "cutoff_frequency_long",
        "extension: low-pass cutoff of the longitudinal loop; -1 = upstream's fixed filter at a quarter of the loop rate",
    ),
    cutoff(
        "cutoff_frequency_lat",
        "extension: low-pass cutoff of the lateral loop; -1 = upstream's fixed filter",
    ),
    cutoff(
        "cutoff_frequency_ang",
        "extension: low-pass cutoff of the angular loop; -1 = upstream's fixed filter",
    ),
    b(
        "controller",
        "velocity_feedforward",
        false,
        Live,
        false,
        "extension: add the target's speed and yaw rate to the commands (upstream's feedforward never worked)",
    ),
    choice(
        "robot",
        "model",
        &["ideal", "realistic"],
        "ideal",
        "plant: ideal integrates each command on arrival (mobile_robot_simulator); realistic adds lag, limits, latency and noise",
    ),
    f(
        "robot",
        "feedback_rate",
        1.0,
        1000.0,
        10.0,
        "Hz",
        Restart,
        false,
        "rate of the pose feedback (mobile_robot_simulator's TF: 10 Hz)",
    ),
    f(
        "robot",
        "feedback_latency",
        0.0,
        1.0,
        0.0,
        "s",
        Restart,
        false,
        "delay of the pose feedback",
    ),
    f(
        "robot",
        "max_vel",
        0.01,
        10.0,
        1.0,
        "m/s",
        Restart,
        false,
        "realistic plant: forward speed limit",
    ),
    f(
        "robot",
        "max_ang_vel",
        0.01,
        20.0,
        2.0,
        "rad/s",
        Restart,
        false,
        "realistic plant: yaw rate limit",
    ),
    f(
        "robot",
        "max_acc",
        0.01,
        100.0,
        1.0,
        "m/s^2",
        Restart,
        false,
        "realistic plant: forward acceleration limit",
    ),
    f(
        "robot",
        "max_ang_acc",
        0.01,
        200.0,
        3.0,
        "rad/s^2",
        Restart,
        false,
        "realistic plant: yaw acceleration limit",
    ),
    f(
        "robot",
        "tau_v",
        0.0,
        5.0,
        0.1,
        "s",
        Restart,
        false,
        "realistic plant: time constant of the forward-speed lag",
    ),
    f(
        "robot",
        "tau_w",
        0.0,
        5.0,
        0.1,
        "s",
        Restart,
        false,
        "realistic plant: time constant of the yaw-rate lag",
    ),
    f(
        "robot",
        "cmd_latency",
        0.0,
        1.0,
        0.0,
        "s",
        Restart,
        false,
        "realistic plant: delay before a command acts",
    ),
    f(
        "robot",
        "cmd_timeout",
        0.01,
        10.0,
        0.5,
        "s",
        Restart,
        false,
        "realistic plant: the base stops when no command came for this long",
    ),
    f(
        "robot",
        "odom_noise_lin",
        0.0,
        1.0,
        0.0,
        "m/s",
        Restart,
        false,
        "realistic plant: std of white noise on odometry speed",
    ),
    f(
        "robot",
        "odom_noise_ang",
        0.0,
        1.0,
        0.0,
        "rad/s",
        Restart,
        false,
        "realistic plant: std of white noise on odometry yaw rate",
    ),
    Param {
        section: "robot",
        key: "seed",
        kind: Kind::Int {
            min: 0,
            max: 9_007_199_254_740_992,
        },
        default: Default::Int(0),
        unit: "",
        apply: Restart,
        upstream: false,
        doc: "seed of the odometry noise",
    },
    f(
        "sim",
        "max_time",
        1.0,
        1e6,
        7200.0,
        "s",
        Restart,
        false,
        "the run stops at this simulated time",
    ),
    f(
        "sim",
        "plant_rate",
        1000.0,
        100_000.0,
        1000.0,
        "Hz",
        Restart,
        false,
        "plant integration rate",
    ),
];

/// The sections, in file order.
pub const SECTIONS: &[&str] = &[
    "map",
    "planner",
    "interpolator",
    "controller",
    "robot",
    "sim",
];

/// Index of `section.key` in [`SCHEMA`].
pub fn find(section: &str, key: &str) -> Option<usize> {
    SCHEMA
        .iter()
        .position(|p| p.section == section && p.key == key)
}

/// What can be wrong with a preset or an override.
#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not valid TOML: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: unknown section [{section}]; expected one of: {}", SECTIONS.join(", "))]
    UnknownSection { file: String, section: String },
    #[error("{file}: [{section}] must be a table")]
    NotATable { file: String, section: String },
    #[error("{file}: unknown key {section}.{key}; keys of [{section}]: {known}")]
    UnknownKey {
        file: String,
        section: String,
        key: String,
        known: String,
    },
    #[error("{file}: {section}.{key} = {value}: expected {expected}")]
    Invalid {
        file: String,
        section: &'static str,
        key: &'static str,
        value: String,
        expected: String,
    },
    #[error("--set {text}: expected SECTION.KEY=VALUE, e.g. controller.Kp_long=2")]
    SetSyntax { text: String },
    #[error("{file}: {message}")]
    Inconsistent { file: String, message: String },
}

/// The error for a key the schema does not know, listing the keys of its section.
fn unknown_key(file: &str, section: &str, key: &str) -> PresetError {
    PresetError::UnknownKey {
        file: file.to_owned(),
        section: section.to_owned(),
        key: key.to_owned(),
        known: SCHEMA
            .iter()
            .filter(|p| p.section == section)
            .map(|p| p.key)
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A complete set of settings: every schema entry has a value.
#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    /// Where the settings came from (file path, or "defaults").
    pub source: String,
    values: Vec<Value>,
}

fn expected(kind: &Kind) -> String {
    match kind {
        Kind::Float { min, max, .. } => format!("a number in [{min}, {max}]"),
        Kind::Int { min, max } => format!("an integer in [{min}, {max}]"),
        Kind::Bool => "true or false".to_owned(),
        Kind::Choice(options) => format!("one of {}", options.join(", ")),
        Kind::File => "a file path (string)".to_owned(),
        Kind::Cutoff { max } => format!("-1 (unset) or a frequency in (0, {max}]"),
    }
}

/// Checks a value against a kind; returns the normalised value.
fn check(kind: &Kind, value: Value) -> Result<Value, String> {
    let bad = || expected(kind);
    match (kind, value) {
        (Kind::Float { min, max, .. }, Value::Float(v))
            if v.is_finite() && v >= *min && v <= *max =>
        {
            Ok(Value::Float(v))
        }
        (Kind::Float { .. } | Kind::Cutoff { .. }, Value::Int(v)) => {
            check(kind, Value::Float(v as f64))
        }
        (Kind::Cutoff { max }, Value::Float(v)) if v == -1.0 || (v > 0.0 && v <= *max) => {
            Ok(Value::Float(v))
        }
        (Kind::Int { min, max }, Value::Int(v)) if v >= *min && v <= *max => Ok(Value::Int(v)),
        (Kind::Bool, Value::Bool(v)) => Ok(Value::Bool(v)),
        (Kind::Choice(options), Value::Text(v)) if options.contains(&v.as_str()) => {
            Ok(Value::Text(v))
        }
        (Kind::File, Value::Text(v)) if !v.is_empty() => Ok(Value::Text(v)),
        _ => Err(bad()),
    }
}

fn from_toml(value: &toml::Value) -> Option<Value> {
    match value {
        toml::Value::Float(v) => Some(Value::Float(*v)),
        toml::Value::Integer(v) => Some(Value::Int(*v)),
        toml::Value::Boolean(v) => Some(Value::Bool(*v)),
        toml::Value::String(v) => Some(Value::Text(v.clone())),
        _ => None,
    }
}

impl std::default::Default for Preset {
    fn default() -> Self {
        Self {
            source: "defaults".to_owned(),
            values: SCHEMA.iter().map(|p| p.default.value()).collect(),
        }
    }
}

impl Preset {
    /// Read and check a preset file.
    pub fn load(path: &Path) -> Result<Self, PresetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PresetError::Read {
            file: file.clone(),
            source,
        })?;
        Self::parse(&text, &file)
    }

    /// Parse and check preset text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, PresetError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| PresetError::Syntax {
                    file: file.to_owned(),
                    message: e.to_string().trim_end().replace('\n', " "),
                })?;
        let mut preset = Preset {
            source: file.to_owned(),
            ..Preset::default()
        };
        for (section, body) in &table {
            if !SECTIONS.contains(&section.as_str()) {
                return Err(PresetError::UnknownSection {
                    file: file.to_owned(),
                    section: section.clone(),
                });
            }
            let Some(body) = body.as_table() else {
                return Err(PresetError::NotATable {
                    file: file.to_owned(),
                    section: section.clone(),
                });
            };
            for (key, raw) in body {
                let Some(index) = find(section, key) else {
                    return Err(unknown_key(file, section, key));
                };
                let param = &SCHEMA[index];
                let invalid = |expected: String| PresetError::Invalid {
                    file: file.to_owned(),
                    section: param.section,
                    key: param.key,
                    value: raw.to_string(),
                    expected,
                };
                let value = from_toml(raw).ok_or_else(|| invalid(expected(&param.kind)))?;
                preset.values[index] = check(&param.kind, value).map_err(invalid)?;
            }
        }
        preset.check_consistency()?;
        Ok(preset)
    }

    /// Apply `SECTION.KEY=VALUE` (a command-line override).
    pub fn set_from_str(&mut self, text: &str) -> Result<(), PresetError> {
        let syntax = || PresetError::SetSyntax {
            text: text.to_owned(),
        };
        let (name, raw) = text.split_once('=').ok_or_else(syntax)?;
        let (section, key) = name.trim().split_once('.').ok_or_else(syntax)?;
        let file = "--set".to_owned();
        let Some(index) = find(section, key) else {
            if !SECTIONS.contains(&section) {
                return Err(PresetError::UnknownSection {
                    file,
                    section: section.to_owned(),
                });
            }
            return Err(unknown_key(&file, section, key));
        };
        let param = &SCHEMA[index];
        let raw = raw.trim();
        let parsed = match param.kind {
            Kind::Float { .. } | Kind::Cutoff { .. } => raw.parse::<f64>().ok().map(Value::Float),
            Kind::Int { .. } => raw.parse::<i64>().ok().map(Value::Int),
            Kind::Bool => match raw {
                "true" => Some(Value::Bool(true)),
                "false" => Some(Value::Bool(false)),
                _ => None,
            },
            Kind::Choice(_) | Kind::File => Some(Value::Text(raw.trim_matches('"').to_owned())),
        };
        let invalid = || PresetError::Invalid {
            file: file.clone(),
            section: param.section,
            key: param.key,
            value: raw.to_owned(),
            expected: expected(&param.kind),
        };
        let value = parsed.ok_or_else(invalid)?;
        self.values[index] = check(&param.kind, value).map_err(|_| invalid())?;
        self.check_consistency()
    }

    /// Set a value by schema index (GUI), checked.
    pub fn set(&mut self, index: usize, value: Value) -> Result<(), String> {
        let param = SCHEMA.get(index).ok_or("no such setting")?;
        self.values[index] = check(&param.kind, value)?;
        Ok(())
    }

    /// The value of schema entry `index`.
    pub fn value(&self, index: usize) -> &Value {
        &self.values[index]
    }

    /// Rules that involve more than one key.
    fn check_consistency(&self) -> Result<(), PresetError> {
        let loop_rate = self.f64("controller", "loop_rate");
        for key in [
            "cutoff_frequency_long",
            "cutoff_frequency_lat",
            "cutoff_frequency_ang",
        ] {
            let fc = self.f64("controller", key);
            if fc != -1.0 && fc >= loop_rate / 2.0 {
                return Err(PresetError::Inconsistent {
                    file: self.source.clone(),
                    message: format!(
                        "controller.{key} = {fc} Hz: must be below half of controller.loop_rate ({} Hz)",
                        loop_rate / 2.0
                    ),
                });
            }
        }
        Ok(())
    }

    fn get(&self, section: &str, key: &str) -> &Value {
        let index = find(section, key).unwrap_or_else(|| {
            // Only called with names from SCHEMA in this module.
            unreachable!("{section}.{key} is not in the schema")
        });
        &self.values[index]
    }

    /// A numeric setting (schema-checked, so the kind is known).
    pub fn f64(&self, section: &str, key: &str) -> f64 {
        match self.get(section, key) {
            Value::Float(v) => *v,
            Value::Int(v) => *v as f64,
            other => unreachable!("{section}.{key} is numeric, not {other}"),
        }
    }

    /// A boolean setting.
    pub fn bool(&self, section: &str, key: &str) -> bool {
        match self.get(section, key) {
            Value::Bool(v) => *v,
            other => unreachable!("{section}.{key} is a bool, not {other}"),
        }
    }

    /// A text setting (choice or path).
    pub fn text(&self, section: &str, key: &str) -> &str {
        match self.get(section, key) {
            Value::Text(v) => v,
            other => unreachable!("{section}.{key} is text, not {other}"),
        }
    }

    /// Name of the preset (file stem), for reports.
    pub fn name(&self) -> String {
        Path::new(&self.source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.source.clone())
    }

    /// The map file, resolved: absolute as given; relative against the preset's folder, the
    /// working directory, then covtune's own folder (where `assets/` ships).
    pub fn map_path(&self) -> PathBuf {
        let file = PathBuf::from(self.text("map", "file"));
        if file.is_absolute() {
            return file;
        }
        let mut candidates = Vec::new();
        if let Some(dir) = Path::new(&self.source).parent() {
            candidates.push(dir.join(&file));
        }
        candidates.push(file.clone());
        candidates.push(Path::new(env!("CARGO_MANIFEST_DIR")).join(&file));
        candidates
            .iter()
            .find(|c| c.exists())
            .cloned()
            .unwrap_or(file)
    }

    /// Planner settings.
    pub fn planner(&self) -> PlannerConfig {
        PlannerConfig {
            algorithm: match self.text("planner", "algorithm") {
                "lanes" => Algorithm::Lanes,
                _ => Algorithm::Spiral,
            },
            robot_radius: self.f64("planner", "robot_radius"),
            tool_radius: self.f64("planner", "tool_radius"),
            start: crate::geom::Pose2::new(
                self.f64("planner", "start_x"),
                self.f64("planner", "start_y"),
                self.f64("planner", "start_yaw"),
            ),
            unknown_is_free: self.bool("planner", "unknown_is_free"),
            drop_duplicates: self.bool("planner", "drop_duplicates"),
            lane_axis: match self.text("planner", "lane_axis") {
                "y" => LaneAxis::Y,
                _ => LaneAxis::X,
            },
        }
    }

    /// Interpolator settings.
    pub fn interp(&self) -> InterpConfig {
        InterpConfig {
            target_x_vel: self.f64("interpolator", "target_x_vel"),
            target_x_acc: self.f64("interpolator", "target_x_acc"),
            target_yaw_vel: self.f64("interpolator", "target_yaw_vel"),
            target_yaw_acc: self.f64("interpolator", "target_yaw_acc"),
        }
    }

    /// Controller settings.
    pub fn pid(&self) -> PidConfig {
        let c = |key| self.f64("controller", key);
        let on = |key| self.bool("controller", key);
        let cutoff = |key| Some(c(key)).filter(|&v| v != -1.0);
        PidConfig {
            l: c("l"),
            long: Gains {
                kp: c("Kp_long"),
                ki: c("Ki_long"),
                kd: c("Kd_long"),
            },
            lat: Gains {
                kp: c("Kp_lat"),
                ki: c("Ki_lat"),
                kd: c("Kd_lat"),
            },
            ang: Gains {
                kp: c("Kp_ang"),
                ki: c("Ki_ang"),
                kd: c("Kd_ang"),
            },
            feedback: [on("feedback_long"), on("feedback_lat"), on("feedback_ang")],
            feedforward: [
                on("feedforward_long"),
                on("feedforward_lat"),
                on("feedforward_ang"),
            ],
            coupling_ang_long: on("coupling_ang_long"),
            dead_zone_yaw_error_cal: c("dead_zone_yaw_error_cal"),
            max_yaw_error_cal: c("max_yaw_error_cal"),
            track_base_link: on("track_base_link"),
            holonomic_robot: on("holonomic_robot"),
            cutoff_frequency: [
                cutoff("cutoff_frequency_long"),
                cutoff("cutoff_frequency_lat"),
                cutoff("cutoff_frequency_ang"),
            ],
            velocity_feedforward: on("velocity_feedforward"),
        }
    }

    /// Plant model.
    pub fn plant(&self) -> PlantModel {
        match self.text("robot", "model") {
            "realistic" => PlantModel::Realistic,
            _ => PlantModel::Ideal,
        }
    }

    /// Realistic-plant parameters.
    pub fn realistic(&self) -> RealisticParams {
        let r = |key| self.f64("robot", key);
        RealisticParams {
            max_vel: r("max_vel"),
            max_ang_vel: r("max_ang_vel"),
            max_acc: r("max_acc"),
            max_ang_acc: r("max_ang_acc"),
            tau_v: r("tau_v"),
            tau_w: r("tau_w"),
            cmd_latency: r("cmd_latency"),
            cmd_timeout: r("cmd_timeout"),
            odom_noise_lin: r("odom_noise_lin"),
            odom_noise_ang: r("odom_noise_ang"),
            seed: r("seed") as u64,
        }
    }

    /// Scheduler settings.
    pub fn timing(&self) -> Timing {
        Timing {
            interp_rate: self.f64("interpolator", "rate"),
            loop_rate: self.f64("controller", "loop_rate"),
            controller_timeout: self.f64("controller", "controller_timeout"),
            feedback_rate: self.f64("robot", "feedback_rate"),
            feedback_latency: self.f64("robot", "feedback_latency"),
            plant_rate: self.f64("sim", "plant_rate"),
            max_time: self.f64("sim", "max_time"),
        }
    }

    /// The settings as a preset file (every key, in schema order).
    pub fn to_toml(&self) -> String {
        let mut out =
            String::from("# covtune preset; keys are upstream's names where upstream has them.\n");
        for section in SECTIONS {
            out.push_str(&format!("\n[{section}]\n"));
            for (param, value) in SCHEMA.iter().zip(&self.values) {
                if param.section == *section {
                    let value = match value {
                        Value::Float(v) if v.fract() == 0.0 && v.abs() < 1e15 => format!("{v:.1}"),
                        other => other.to_string(),
                    };
                    out.push_str(&format!("{} = {}\n", param.key, value));
                }
            }
        }
        out
    }

    /// Settings that differ from the defaults: (schema index, value).
    pub fn differences_from_defaults(&self) -> Vec<(usize, &Value)> {
        SCHEMA
            .iter()
            .zip(&self.values)
            .enumerate()
            .filter(|(_, (p, v))| p.default.value() != **v)
            .map(|(i, (_, v))| (i, v))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_upstream_defaults() {
        let p = Preset::default();
        let pid = p.pid();
        assert_eq!(pid, PidConfig::default());
        assert_eq!(p.interp(), InterpConfig::default());
        assert_eq!(p.timing(), Timing::default());
        assert_eq!(p.planner().robot_radius, 0.5);
    }

    #[test]
    fn unknown_key_names_file_key_and_the_known_ones() {
        let err = Preset::parse("[controller]\nKp_lng = 2\n", "x.toml").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("x.toml") && msg.contains("controller.Kp_lng") && msg.contains("Kp_long"),
            "{msg}"
        );
    }

    #[test]
    fn out_of_range_names_the_range() {
        let err = Preset::parse("[controller]\nKp_long = -1\n", "p.toml").unwrap_err();
        assert_eq!(
            err.to_string(),
            "p.toml: controller.Kp_long = -1: expected a number in [0, 5]"
        );
    }

    #[test]
    fn wrong_type_is_an_error() {
        let err = Preset::parse("[controller]\ntrack_base_link = 1\n", "p.toml").unwrap_err();
        assert!(err.to_string().contains("expected true or false"), "{err}");
        let err = Preset::parse("[planner]\nalgorithm = \"zigzag\"\n", "p.toml").unwrap_err();
        assert!(err.to_string().contains("one of spiral, lanes"), "{err}");
    }

    #[test]
    fn unknown_section_and_syntax_errors_name_the_file() {
        let err = Preset::parse("[plant]\nx = 1\n", "p.toml").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("p.toml: unknown section [plant]"),
            "{err}"
        );
        let err = Preset::parse("[controller\n", "p.toml").unwrap_err();
        assert!(
            err.to_string().starts_with("p.toml: not valid TOML"),
            "{err}"
        );
    }

    #[test]
    fn cutoff_accepts_minus_one_and_rejects_above_nyquist() {
        assert!(Preset::parse("[controller]\ncutoff_frequency_long = -1\n", "p").is_ok());
        assert!(Preset::parse("[controller]\ncutoff_frequency_long = 3\n", "p").is_ok());
        let err = Preset::parse("[controller]\ncutoff_frequency_long = 12\n", "p").unwrap_err();
        assert!(err.to_string().contains("below half"), "{err}");
        assert!(Preset::parse("[controller]\ncutoff_frequency_ang = 0\n", "p").is_err());
    }

    #[test]
    fn set_overrides_with_checks() {
        let mut p = Preset::default();
        p.set_from_str("controller.Kp_long=2").unwrap();
        assert_eq!(p.pid().long.kp, 2.0);
        p.set_from_str("controller.track_base_link=true").unwrap();
        assert!(p.pid().track_base_link);
        assert!(p.set_from_str("controller.Kp_long=abc").is_err());
        assert!(p.set_from_str("Kp_long=2").is_err());
        assert!(p.set_from_str("controller.nope=2").is_err());
    }

    #[test]
    fn toml_round_trip_keeps_every_value() {
        let mut p = Preset::default();
        p.set_from_str("controller.Kp_long=2.5").unwrap();
        p.set_from_str("planner.algorithm=lanes").unwrap();
        p.set_from_str("robot.seed=42").unwrap();
        let text = p.to_toml();
        let back = Preset::parse(&text, "saved.toml").unwrap();
        assert_eq!(back.values, p.values);
        assert_eq!(back.differences_from_defaults().len(), 3);
    }
}
