//! A preset's tracking_pid settings as the ROS parameters of upstream's two nodes, out and in:
//! next to [`preset`](crate::preset), for taking a tuning from covtune to a robot
//! (`rosparam load`) and a robot's tuning into covtune (`rosparam dump`).
//!
//! The parameters are the rows of the preset schema that are upstream's
//! ([`Origin::Upstream`]) in the sections `[interpolator]` and `[controller]`; their keys are
//! upstream's names (nobleo/tracking_pid at f2b94a0):
//! - the controller node: `cfg/Pid.cfg` (its dynamic reconfigure, read from the node's private
//!   namespace at start) and the `~holonomic_robot`, `~track_base_link` and `~loop_rate` of
//!   `src/controller_node.cpp`;
//! - the interpolator node: `cfg/TargetVelocity.cfg` (`~target_x_vel` ... `~target_yaw_acc`)
//!   and the `~rate` of `src/tracking_pid/path_interpolator.py`.
//!
//! covtune's extensions (per-loop cutoffs, velocity feedforward) and the settings of the
//! simulated world have no upstream parameter and are not exported.

use serde_yaml_ng::Value as Yaml;

use crate::preset::{Origin, Param, Preset, PresetError, SCHEMA, Section, Value};

/// One of upstream's two nodes whose parameters a preset holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RosNode {
    /// tracking_pid's `path_interpolator` (node `interpolator`): drags the target pose along
    /// the path.
    Interpolator,
    /// tracking_pid's `controller` (node `controller`): the PID controller.
    Controller,
}

impl RosNode {
    /// Both nodes, in the order of upstream's launch files (and of the export).
    pub const ALL: [RosNode; 2] = [RosNode::Interpolator, RosNode::Controller];

    /// The node's name in upstream's launch files (e.g. tracking_pid's
    /// `test/tracking_pid/test_tracking_pid.test`, full_coverage_path_planner's
    /// `test/full_coverage_path_planner/test_full_coverage_path_planner.launch`), which is the
    /// namespace of its private parameters: `/interpolator/rate`, `/controller/Kp_long`. The
    /// interpolator itself reaches the controller's dynamic reconfigure under `controller`.
    pub const fn name(self) -> &'static str {
        match self {
            RosNode::Interpolator => "interpolator",
            RosNode::Controller => "controller",
        }
    }

    /// Every namespace that [`import_ros`] reads as this node: the launch files' name, then the
    /// name the node gives itself when started without a launch file (`rospy.init_node(
    /// "path_interpolator")` in `nodes/path_interpolator`, `ros::init(argc, argv,
    /// "pid_controller")` in `src/controller_node.cpp`).
    pub const fn aliases(self) -> &'static [&'static str] {
        match self {
            RosNode::Interpolator => &["interpolator", "path_interpolator"],
            RosNode::Controller => &["controller", "pid_controller"],
        }
    }

    /// The preset section that holds the node's parameters.
    pub const fn section(self) -> Section {
        match self {
            RosNode::Interpolator => Section::Interpolator,
            RosNode::Controller => Section::Controller,
        }
    }

    /// The schema rows that are parameters of this node, in schema order: the upstream rows of
    /// its section. Their keys are the parameter names.
    pub fn params(self) -> impl Iterator<Item = &'static Param> {
        SCHEMA
            .iter()
            .filter(move |p| p.section == self.section() && p.origin == Origin::Upstream)
    }

    /// The node whose namespace is called `name`, if any.
    fn from_alias(name: &str) -> Option<RosNode> {
        RosNode::ALL
            .into_iter()
            .find(|node| node.aliases().contains(&name))
    }
}

/// The node a schema row is a ROS parameter of; `None` for settings upstream's nodes do not
/// have (covtune's extensions, the planner, the simulated world).
pub fn ros_node(param: &Param) -> Option<RosNode> {
    RosNode::ALL.into_iter().find(|node| {
        node.params()
            .any(|p| p.section == param.section && p.key == param.key)
    })
}

/// What can be wrong with a ROS parameter file. Every variant names the file and, where there
/// is one, the parameter as the file writes it.
#[derive(Debug, thiserror::Error)]
pub enum RosParamsError {
    /// The text is not YAML.
    #[error("{file}: not valid YAML: {message}")]
    Syntax {
        /// The parameter file.
        file: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// The document is not a map of names (a list, a number...).
    #[error(
        "{file}: expected a map of parameter names at the top level (as rosparam dump writes), found {found}"
    )]
    NotAMap {
        /// The parameter file.
        file: String,
        /// What the document is, e.g. "a list".
        found: &'static str,
    },
    /// A value of the wrong type or out of the schema's range.
    #[error("{file}: {path} = {value}: expected {expected}")]
    Invalid {
        /// The parameter file.
        file: String,
        /// The parameter's full name in the file, e.g. `/robot/controller/Kp_long`.
        path: String,
        /// The setting it was read as, `section.key` (e.g. `controller.Kp_long`).
        setting: String,
        /// The value as written.
        value: String,
        /// The type and range ([`Kind::describe`](crate::preset::Kind::describe)).
        expected: String,
    },
    /// One parameter set to different values in several places (two robots in one dump).
    #[error(
        "{file}: {node}/{key} has different values at {}: expected one value (keep one namespace)",
        paths.join(", ")
    )]
    Ambiguous {
        /// The parameter file.
        file: String,
        /// The node, by its launch-file name.
        node: &'static str,
        /// The parameter.
        key: &'static str,
        /// Every full name that sets it.
        paths: Vec<String>,
    },
    /// Values that are each valid but not together (see [`Preset::set`]).
    #[error(transparent)]
    Preset(#[from] PresetError),
}

/// A preset read from a ROS parameter file.
#[derive(Clone, Debug, PartialEq)]
pub struct Imported {
    /// covtune's defaults with every recognised parameter's value; its source is the file.
    pub preset: Preset,
    /// Every key that was not read as a parameter of upstream's nodes, by its full name
    /// (`/robot/controller/map_frame`, `/rosdistro`), in file order. Includes upstream's
    /// parameters covtune does not simulate (`controller_debug_enabled`, `map_frame`, ...).
    pub unknown: Vec<String>,
}

/// The interpolator's and the controller's parameters of `preset` as a YAML file for
/// `rosparam load`: one top-level map per node, named as upstream's launch files name the
/// nodes ([`RosNode::name`]), each holding every parameter of the node (defaults included),
/// in schema order with its unit in a comment. Numbers are written so that they read back
/// bit for bit, both by ROS's PyYAML and by [`import_ros`]. A header comment names the preset,
/// covtune's version and any covtune extension that is set but cannot be exported.
pub fn export_ros(preset: &Preset) -> String {
    let oneline = |s: &str| s.replace(['\n', '\r'], " ");
    let mut out = format!(
        "# tracking_pid parameters of covtune preset \"{}\" ({}), exported by covtune {}.\n\
         # Load with `rosparam load <this file>` before starting the nodes; the top-level names\n\
         # are the node names of upstream's launch files.\n",
        oneline(&preset.name()),
        oneline(&preset.source),
        env!("CARGO_PKG_VERSION"),
    );
    for (param, value) in preset.differences_from_defaults() {
        if param.origin == Origin::Extension
            && matches!(param.section, Section::Interpolator | Section::Controller)
        {
            out.push_str(&format!(
                "# not exported (covtune extension, no upstream parameter): {} = {value}\n",
                param.name()
            ));
        }
    }
    for node in RosNode::ALL {
        out.push_str(&format!("{}:\n", node.name()));
        for param in node.params() {
            let value = yaml_scalar(&preset.value(param));
            let unit = if param.unit.is_empty() {
                String::new()
            } else {
                format!("  # [{}]", param.unit)
            };
            out.push_str(&format!("  {}: {value}{unit}\n", param.key));
        }
    }
    out
}

/// Reads a ROS parameter file: [`export_ros`]'s output or a `rosparam dump` of a robot, whose
/// keys may sit under any namespace and be nested maps, slash-separated names
/// (`/robot/controller/Kp_long: 2.0`) or both. `file` names it in errors.
///
/// A key is read as a parameter by its last name component: under a namespace named as a
/// node ([`RosNode::aliases`]) as that node's parameter only; elsewhere, by name alone, but only
/// while the document has no namespace of the node the name belongs to. Values are checked
/// against the schema's types and ranges (a whole number is taken for a float); a parameter
/// given twice with different values is an error. Every other key is listed in
/// [`Imported::unknown`]. Settings the file does not set keep covtune's defaults.
pub fn import_ros(text: &str, file: &str) -> Result<Imported, RosParamsError> {
    let doc: Yaml = serde_yaml_ng::from_str(text).map_err(|e| RosParamsError::Syntax {
        file: file.to_owned(),
        message: e.to_string().trim_end().replace('\n', " "),
    })?;
    let mut leaves = Vec::new();
    match untagged(&doc) {
        Yaml::Null => {}
        Yaml::Mapping(_) => flatten(Vec::new(), &doc, &mut leaves),
        other => {
            return Err(RosParamsError::NotAMap {
                file: file.to_owned(),
                found: kind_of(other),
            });
        }
    }
    let known_nodes: Vec<RosNode> = RosNode::ALL
        .into_iter()
        .filter(|node| leaves.iter().any(|l| l.node == Some(*node)))
        .collect();
    let mut used = vec![false; leaves.len()];
    let mut preset = Preset {
        source: file.to_owned(),
        ..Preset::default()
    };
    for node in RosNode::ALL {
        let known = known_nodes.contains(&node);
        for param in node.params() {
            // By name alone only where the name is no other node's parameter too.
            let unique = RosNode::ALL
                .into_iter()
                .filter(|n| *n != node)
                .all(|n| n.params().all(|p| p.key != param.key));
            let matches: Vec<usize> = (0..leaves.len())
                .filter(|&i| {
                    let leaf = &leaves[i];
                    leaf.name() == Some(param.key)
                        && if known {
                            leaf.node == Some(node)
                        } else {
                            leaf.node.is_none() && unique
                        }
                })
                .collect();
            let mut values = Vec::with_capacity(matches.len());
            for &i in &matches {
                let leaf = &leaves[i];
                let value = scalar(leaf.value)
                    .and_then(|v| param.kind.check(v))
                    .ok_or_else(|| RosParamsError::Invalid {
                        file: file.to_owned(),
                        path: leaf.full_name(),
                        setting: param.name(),
                        value: shown(leaf.value),
                        expected: param.kind.describe(),
                    })?;
                values.push(value);
            }
            let Some(value) = values.first().cloned() else {
                continue;
            };
            // Equal values (1 and 1.0 alike, after the check) are one setting given twice.
            if values.iter().any(|v| *v != value) {
                return Err(RosParamsError::Ambiguous {
                    file: file.to_owned(),
                    node: node.name(),
                    key: param.key,
                    paths: matches.iter().map(|&i| leaves[i].full_name()).collect(),
                });
            }
            preset.set(param, value)?;
            for i in matches {
                used[i] = true;
            }
        }
    }
    let unknown = leaves
        .iter()
        .zip(used)
        .filter(|(_, used)| !used)
        .map(|(leaf, _)| leaf.full_name())
        .collect();
    Ok(Imported { preset, unknown })
}

/// A value of the document that is not a non-empty map, with its full name.
struct Leaf<'a> {
    /// The name's components, without empty ones.
    path: Vec<String>,
    /// The node whose namespace holds the key (its parent component is an alias).
    node: Option<RosNode>,
    value: &'a Yaml,
}

impl Leaf<'_> {
    /// The last name component, the parameter's own name.
    fn name(&self) -> Option<&str> {
        self.path.last().map(String::as_str)
    }

    /// The ROS global name: `/robot/controller/Kp_long`.
    fn full_name(&self) -> String {
        format!("/{}", self.path.join("/"))
    }
}

/// Collects the leaves under `value` (a map's keys split at `/`), in document order.
fn flatten<'a>(path: Vec<String>, value: &'a Yaml, out: &mut Vec<Leaf<'a>>) {
    let value = untagged(value);
    match value {
        Yaml::Mapping(map) if !map.is_empty() => {
            for (key, child) in map {
                let mut child_path = path.clone();
                child_path.extend(
                    key_text(key)
                        .split('/')
                        .filter(|c| !c.is_empty())
                        .map(str::to_owned),
                );
                flatten(child_path, child, out);
            }
        }
        _ => {
            let node = path
                .len()
                .checked_sub(2)
                .and_then(|i| RosNode::from_alias(&path[i]));
            out.push(Leaf { path, node, value });
        }
    }
}

/// A map key as text (YAML allows numbers and booleans as keys).
fn key_text(key: &Yaml) -> String {
    match untagged(key) {
        Yaml::String(s) => s.clone(),
        other => shown(other),
    }
}

/// The value under any YAML tags.
fn untagged(value: &Yaml) -> &Yaml {
    match value {
        Yaml::Tagged(tagged) => untagged(&tagged.value),
        other => other,
    }
}

/// A YAML scalar as a setting's value; `None` for null, lists and maps.
fn scalar(value: &Yaml) -> Option<Value> {
    match untagged(value) {
        Yaml::Bool(v) => Some(Value::Bool(*v)),
        Yaml::Number(n) => n
            .as_i64()
            .map(Value::Int)
            .or_else(|| n.as_f64().map(Value::Float)),
        Yaml::String(s) => Some(Value::Text(s.clone())),
        _ => None,
    }
}

/// A YAML value on one line, as errors show it.
fn shown(value: &Yaml) -> String {
    serde_yaml_ng::to_string(value)
        .unwrap_or_default()
        .trim_end()
        .replace('\n', " ")
}

/// What a YAML value is, in words.
fn kind_of(value: &Yaml) -> &'static str {
    match value {
        Yaml::Null => "nothing",
        Yaml::Bool(_) => "a boolean",
        Yaml::Number(_) => "a number",
        Yaml::String(_) => "a string",
        Yaml::Sequence(_) => "a list",
        Yaml::Mapping(_) => "a map",
        Yaml::Tagged(tagged) => kind_of(&tagged.value),
    }
}

/// A setting's value as a YAML scalar that ROS reads back unchanged.
fn yaml_scalar(value: &Value) -> String {
    match value {
        Value::Float(v) => yaml_float(*v),
        Value::Int(v) => v.to_string(),
        Value::Bool(v) => v.to_string(),
        Value::Text(v) => yaml_quoted(v),
    }
}

/// `v` as a YAML float that reads back bit for bit: Rust's shortest round-trip digits, always
/// with a decimal point and a signed exponent (`2.0`, `1.0e-9`, `1.5e+16`), because ROS's
/// PyYAML (YAML 1.1) reads `1e-9` as a string; `.nan`, `.inf`, `-.inf` for the rest.
pub(crate) fn yaml_float(v: f64) -> String {
    if v.is_nan() {
        return ".nan".to_owned();
    }
    if v.is_infinite() {
        return if v > 0.0 { ".inf" } else { "-.inf" }.to_owned();
    }
    let digits = format!("{v:?}");
    match digits.split_once('e') {
        None => digits,
        Some((mantissa, exponent)) => {
            let point = if mantissa.contains('.') { "" } else { ".0" };
            let sign = if exponent.starts_with('-') { "" } else { "+" };
            format!("{mantissa}{point}e{sign}{exponent}")
        }
    }
}

/// `s` as a single-quoted YAML string (quotes doubled), as `rostopic echo` writes frame ids.
pub(crate) fn yaml_quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', "''"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::preset::{Kind, find};
    use proptest::prelude::*;

    /// The parameters of upstream's nodes that covtune simulates, as upstream names them
    /// (nobleo/tracking_pid f2b94a0): `cfg/TargetVelocity.cfg` and `~rate` in
    /// `src/tracking_pid/path_interpolator.py`; `cfg/Pid.cfg` (without
    /// `controller_debug_enabled`) and `~holonomic_robot`, `~track_base_link`, `~loop_rate` in
    /// `src/controller_node.cpp`.
    const INTERPOLATOR_NAMES: [&str; 5] = [
        "target_x_vel",
        "target_x_acc",
        "target_yaw_vel",
        "target_yaw_acc",
        "rate",
    ];
    const CONTROLLER_NAMES: [&str; 23] = [
        "l",
        "Kp_long",
        "Ki_long",
        "Kd_long",
        "Kp_lat",
        "Ki_lat",
        "Kd_lat",
        "Kp_ang",
        "Ki_ang",
        "Kd_ang",
        "feedback_long",
        "feedback_lat",
        "feedback_ang",
        "feedforward_long",
        "feedforward_lat",
        "feedforward_ang",
        "max_yaw_error_cal",
        "dead_zone_yaw_error_cal",
        "coupling_ang_long",
        "controller_timeout",
        "holonomic_robot",
        "track_base_link",
        "loop_rate",
    ];

    fn sorted(names: impl IntoIterator<Item = &'static str>) -> Vec<&'static str> {
        let mut v: Vec<_> = names.into_iter().collect();
        v.sort_unstable();
        v
    }

    /// A preset with every exported parameter moved to a non-default value inside its range.
    fn everything_changed() -> Preset {
        let mut preset = Preset::default();
        for node in RosNode::ALL {
            for param in node.params() {
                let other = match (param.kind, preset.value(param)) {
                    // A rate with a whole-microsecond period (the preset refuses others).
                    (Kind::Float { .. }, _) if param.unit == "Hz" => Value::Float(40.0),
                    (Kind::Float { min, max, .. }, _) => Value::Float(min + (max - min) / 3.0),
                    (Kind::Bool, Value::Bool(v)) => Value::Bool(!v),
                    (kind, value) => panic!("{}: {kind:?} {value:?}", param.name()),
                };
                assert_ne!(other, preset.value(param), "{}", param.name());
                preset.set(param, other).unwrap();
            }
        }
        preset
    }

    fn exported_values(preset: &Preset) -> Vec<(String, Value)> {
        RosNode::ALL
            .into_iter()
            .flat_map(|node| node.params())
            .map(|p| (p.name(), preset.value(p)))
            .collect()
    }

    fn import(text: &str) -> Imported {
        import_ros(text, "robot.yaml").unwrap()
    }

    fn err(text: &str) -> String {
        import_ros(text, "robot.yaml").unwrap_err().to_string()
    }

    fn float(imported: &Imported, section: &str, key: &str) -> f64 {
        match imported.preset.value(find(section, key).unwrap()) {
            Value::Float(v) => v,
            other => panic!("{section}.{key}: {other:?}"),
        }
    }

    fn boolean(imported: &Imported, section: &str, key: &str) -> bool {
        match imported.preset.value(find(section, key).unwrap()) {
            Value::Bool(v) => v,
            other => panic!("{section}.{key}: {other:?}"),
        }
    }

    #[test]
    fn nodes_hold_exactly_upstreams_parameter_names() {
        let names = |node: RosNode| sorted(node.params().map(|p| p.key));
        assert_eq!(names(RosNode::Interpolator), sorted(INTERPOLATOR_NAMES));
        assert_eq!(names(RosNode::Controller), sorted(CONTROLLER_NAMES));
        assert_eq!(
            ros_node(find("controller", "Kp_long").unwrap()),
            Some(RosNode::Controller)
        );
        assert_eq!(
            ros_node(find("interpolator", "rate").unwrap()),
            Some(RosNode::Interpolator)
        );
        assert_eq!(
            ros_node(find("controller", "velocity_feedforward").unwrap()),
            None
        );
        assert_eq!(ros_node(find("planner", "robot_radius").unwrap()), None);
    }

    #[test]
    fn export_has_one_map_per_launch_file_node_with_every_parameter() {
        let doc: Yaml = serde_yaml_ng::from_str(&export_ros(&Preset::default())).unwrap();
        let Yaml::Mapping(top) = doc else {
            panic!("{doc:?}")
        };
        let nodes: Vec<_> = top.keys().map(|k| k.as_str().unwrap()).collect();
        assert_eq!(nodes, ["interpolator", "controller"]);
        for node in RosNode::ALL {
            let keys: Vec<_> = top
                .get(node.name())
                .and_then(Yaml::as_mapping)
                .unwrap()
                .keys()
                .map(|k| k.as_str().unwrap())
                .collect();
            let schema_keys: Vec<_> = node.params().map(|p| p.key).collect();
            assert_eq!(keys, schema_keys, "{node:?}");
        }
    }

    #[test]
    fn export_header_names_preset_and_version_and_writes_units() {
        let preset = Preset::parse("[controller]\nKp_long = 2.5\n", "presets/fast.toml").unwrap();
        let text = export_ros(&preset);
        assert!(
            text.starts_with(&format!(
                "# tracking_pid parameters of covtune preset \"fast\" (presets/fast.toml), \
                 exported by covtune {}.\n",
                env!("CARGO_PKG_VERSION")
            )),
            "{text}"
        );
        assert!(text.contains("\n  Kp_long: 2.5  # [1/s]\n"), "{text}");
        assert!(text.contains("\n  track_base_link: false\n"), "{text}");
        assert!(text.contains("\n  rate: 50.0  # [Hz]\n"), "{text}");
    }

    #[test]
    fn set_extensions_are_named_in_a_comment_not_exported() {
        let mut preset = Preset::default();
        preset
            .set_from_str("controller.velocity_feedforward=true")
            .unwrap();
        preset
            .set_from_str("controller.cutoff_frequency_ang=2")
            .unwrap();
        let text = export_ros(&preset);
        assert!(
            text.contains(
                "# not exported (covtune extension, no upstream parameter): \
                 controller.velocity_feedforward = true\n"
            ),
            "{text}"
        );
        assert!(
            text.contains("controller.cutoff_frequency_ang = 2\n"),
            "{text}"
        );
        assert!(!text.contains("\n  velocity_feedforward:"), "{text}");
        assert!(!text.contains("\n  cutoff_frequency"), "{text}");
        assert!(!export_ros(&Preset::default()).contains("not exported"));
    }

    #[test]
    fn default_preset_round_trips() {
        let back = import(&export_ros(&Preset::default()));
        assert_eq!(back.preset.settings, Preset::default().settings);
        assert_eq!(back.preset.source, "robot.yaml");
        assert!(back.unknown.is_empty(), "{:?}", back.unknown);
    }

    #[test]
    fn every_changed_parameter_round_trips_bit_for_bit() {
        let preset = everything_changed();
        let text = export_ros(&preset);
        let back = import(&text);
        assert_eq!(
            exported_values(&back.preset),
            exported_values(&preset),
            "{text}"
        );
        assert!(back.unknown.is_empty(), "{:?}", back.unknown);
        // Nothing else is carried: every other setting is covtune's default.
        let defaults = Preset::default();
        for p in SCHEMA.iter().filter(|p| ros_node(p).is_none()) {
            assert_eq!(back.preset.value(p), defaults.value(p), "{}", p.name());
        }
    }

    #[test]
    fn unknown_keys_are_listed_with_their_full_names() {
        let back = import(
            "controller:\n  Kp_long: 2.0\n  Kp_lng: 3.0\n  controller_debug_enabled: true\n\
             rosdistro: noetic\n",
        );
        assert_eq!(float(&back, "controller", "Kp_long"), 2.0);
        assert_eq!(
            back.unknown,
            [
                "/controller/Kp_lng",
                "/controller/controller_debug_enabled",
                "/rosdistro"
            ]
        );
    }

    #[test]
    fn out_of_range_value_names_file_key_and_range() {
        assert_eq!(
            err("controller:\n  Kp_long: 9\n"),
            "robot.yaml: /controller/Kp_long = 9: expected a number in [0, 5]"
        );
        assert_eq!(
            err("/robot/interpolator/target_x_vel: 0.0\n"),
            "robot.yaml: /robot/interpolator/target_x_vel = 0.0: expected a number in [0.01, 10]"
        );
        match import_ros("controller:\n  l: -11\n", "r.yaml").unwrap_err() {
            RosParamsError::Invalid { setting, .. } => assert_eq!(setting, "controller.l"),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn wrong_type_names_what_was_expected() {
        assert_eq!(
            err("controller:\n  track_base_link: 1\n"),
            "robot.yaml: /controller/track_base_link = 1: expected true or false"
        );
        assert_eq!(
            err("controller:\n  Kp_long: '2.0'\n"),
            "robot.yaml: /controller/Kp_long = '2.0': expected a number in [0, 5]"
        );
        assert!(err("controller:\n  Kp_long: [1, 2]\n").contains("expected a number in [0, 5]"),);
        assert!(err("controller:\n  Kp_long:\n").contains("/controller/Kp_long = null"));
    }

    #[test]
    fn whole_numbers_are_taken_for_floats() {
        let back = import("controller:\n  loop_rate: 40\n  Kp_long: 2\n");
        assert_eq!(float(&back, "controller", "loop_rate"), 40.0);
        assert_eq!(float(&back, "controller", "Kp_long"), 2.0);
    }

    #[test]
    fn malformed_yaml_and_non_maps_name_the_file() {
        let msg = err("controller: [unclosed\n");
        assert!(msg.starts_with("robot.yaml: not valid YAML: "), "{msg}");
        assert_eq!(
            err("- Kp_long: 2\n"),
            "robot.yaml: expected a map of parameter names at the top level (as rosparam dump \
             writes), found a list"
        );
        let empty = import("# nothing\n");
        assert_eq!(empty.preset.settings, Preset::default().settings);
        assert!(empty.unknown.is_empty());
    }

    #[test]
    fn nested_rosparam_dump_under_a_namespace_is_read() {
        // `rosparam dump` of a robot whose stack runs under /robot: nested maps, plus a key
        // written flattened, plus the parameters of other nodes and of the master.
        let back = import(
            "robot:\n\
             \x20 controller:\n\
             \x20   Kp_long: 2.5\n\
             \x20   Kd_ang: 0.4\n\
             \x20   track_base_link: true\n\
             \x20   map_frame: map\n\
             \x20 interpolator:\n\
             \x20   target_x_vel: 0.8\n\
             \x20 fake_odometry:\n\
             \x20   publish_rate: 10.0\n\
             /robot/controller/loop_rate: 40\n\
             /robot/interpolator/rate: 25.0\n\
             rosdistro: 'noetic\n\n  '\n\
             roslaunch:\n\
             \x20 uris:\n\
             \x20   host_robot__41295: http://robot:41295/\n",
        );
        assert_eq!(float(&back, "controller", "Kp_long"), 2.5);
        assert_eq!(float(&back, "controller", "Kd_ang"), 0.4);
        assert!(boolean(&back, "controller", "track_base_link"));
        assert_eq!(float(&back, "controller", "loop_rate"), 40.0);
        assert_eq!(float(&back, "interpolator", "target_x_vel"), 0.8);
        assert_eq!(float(&back, "interpolator", "rate"), 25.0);
        assert_eq!(
            back.unknown,
            [
                "/robot/controller/map_frame",
                "/robot/fake_odometry/publish_rate",
                "/rosdistro",
                "/roslaunch/uris/host_robot__41295"
            ]
        );
    }

    #[test]
    fn node_namespaces_are_read_under_their_default_names_too() {
        let back = import("pid_controller:\n  Kp_ang: 2.0\npath_interpolator:\n  rate: 20\n");
        assert_eq!(float(&back, "controller", "Kp_ang"), 2.0);
        assert_eq!(float(&back, "interpolator", "rate"), 20.0);
        assert!(back.unknown.is_empty(), "{:?}", back.unknown);
    }

    #[test]
    fn without_a_node_namespace_names_alone_are_read() {
        // The controller runs under a name of the robot's own: its keys are known by name.
        let back = import("robot:\n  tracking:\n    Kp_long: 1.5\n    rate: 40.0\n");
        assert_eq!(float(&back, "controller", "Kp_long"), 1.5);
        assert_eq!(float(&back, "interpolator", "rate"), 40.0);
        assert!(back.unknown.is_empty(), "{:?}", back.unknown);
    }

    #[test]
    fn with_a_node_namespace_names_elsewhere_are_unknown() {
        let back = import(
            "controller:\n  Kp_long: 1.5\ncamera:\n  Kp_long: 3.0\n  rate: 15.0\n\
             interpolator:\n  Kp_lat: 2.0\n",
        );
        assert_eq!(float(&back, "controller", "Kp_long"), 1.5);
        assert_eq!(float(&back, "controller", "Kp_lat"), 1.0);
        // `rate` is no controller parameter, and the interpolator has its namespace.
        assert_eq!(float(&back, "interpolator", "rate"), 50.0);
        assert_eq!(
            back.unknown,
            ["/camera/Kp_long", "/camera/rate", "/interpolator/Kp_lat"]
        );
    }

    #[test]
    fn a_parameter_given_twice_must_agree() {
        assert_eq!(
            err(
                "robot1:\n  controller:\n    Kp_long: 1.0\nrobot2:\n  controller:\n    Kp_long: 2.0\n"
            ),
            "robot.yaml: controller/Kp_long has different values at /robot1/controller/Kp_long, \
             /robot2/controller/Kp_long: expected one value (keep one namespace)"
        );
        let back = import("a:\n  controller:\n    l: 0.3\nb:\n  controller:\n    l: 0.3\n");
        assert_eq!(float(&back, "controller", "l"), 0.3);
        assert!(back.unknown.is_empty(), "{:?}", back.unknown);
    }

    #[test]
    fn full_coverage_path_planner_system_test_launch_values_import() {
        // Transcribed from nobleo/full_coverage_path_planner (cb8767d)
        // test/full_coverage_path_planner/test_full_coverage_path_planner.launch, with the args
        // test_full_coverage_path_planner.test passes (target_x_vel 0.5, target_yaw_vel 0.4):
        // the <param>s of its nodes `interpolator` and `controller`, as rosparam would hold them.
        let back = import(
            "interpolator:\n\
             \x20 target_x_vel: 0.5\n\
             \x20 target_yaw_vel: 0.4\n\
             controller:\n\
             \x20 controller_debug_enabled: True\n\
             \x20 track_base_link: true\n\
             \x20 l: 0.5\n\
             \x20 Ki_long: 0.0\n\
             \x20 Kp_long: 2.0\n\
             \x20 Kd_long: 0.5\n\
             \x20 Ki_lat: 0.0\n\
             \x20 Kp_lat: 4.0\n\
             \x20 Kd_lat: 0.3\n",
        );
        assert_eq!(back.unknown, ["/controller/controller_debug_enabled"]);
        let mut expected = Preset {
            source: "robot.yaml".to_owned(),
            ..Preset::default()
        };
        for set in [
            "interpolator.target_x_vel=0.5",
            "interpolator.target_yaw_vel=0.4",
            "controller.track_base_link=true",
            "controller.l=0.5",
            "controller.Ki_long=0.0",
            "controller.Kp_long=2.0",
            "controller.Kd_long=0.5",
            "controller.Ki_lat=0.0",
            "controller.Kp_lat=4.0",
            "controller.Kd_lat=0.3",
        ] {
            expected.set_from_str(set).unwrap();
        }
        assert_eq!(back.preset, expected);
    }

    #[test]
    fn tracking_pid_test_launch_values_import() {
        // Transcribed from nobleo/tracking_pid (f2b94a0) test/tracking_pid/test_tracking_pid.test:
        // the <param>s of its nodes `interpolator` and `controller`.
        let back = import(
            "interpolator:\n  target_x_vel: 0.7\n  target_x_acc: 100.0\n\
             controller:\n  controller_debug_enabled: True\n  l: 0.5\n",
        );
        assert_eq!(float(&back, "interpolator", "target_x_vel"), 0.7);
        assert_eq!(float(&back, "interpolator", "target_x_acc"), 100.0);
        assert_eq!(float(&back, "controller", "l"), 0.5);
        assert_eq!(back.unknown, ["/controller/controller_debug_enabled"]);

        // Transcribed from nobleo/tracking_pid (f2b94a0)
        // test/tracking_pid/test_tracking_pid_cpp.launch (its interpolator gets only the
        // target_x_vel and target_yaw_vel args, defaults 0.4 and 0.7).
        let back = import(
            "interpolator:\n  target_x_vel: 0.4\n  target_yaw_vel: 0.7\n\
             controller:\n  track_base_link: true\n  l: 0.5\n  Ki_long: 0.0\n  Kp_long: 2.0\n  \
             Kd_long: 0.5\n  Ki_lat: 0.0\n  Kp_lat: 4.0\n  Kd_lat: 0.3\n",
        );
        assert_eq!(float(&back, "interpolator", "target_x_vel"), 0.4);
        assert_eq!(float(&back, "interpolator", "target_yaw_vel"), 0.7);
        assert_eq!(float(&back, "interpolator", "target_x_acc"), 0.2);
        assert!(boolean(&back, "controller", "track_base_link"));
        assert_eq!(float(&back, "controller", "Kp_long"), 2.0);
        assert_eq!(float(&back, "controller", "Kd_long"), 0.5);
        assert_eq!(float(&back, "controller", "Kp_lat"), 4.0);
        assert_eq!(float(&back, "controller", "Kd_lat"), 0.3);
        assert!(back.unknown.is_empty(), "{:?}", back.unknown);
    }

    /// Whether `s` is a float to PyYAML's (YAML 1.1) resolver, in its decimal form:
    /// `[-+]?[0-9][0-9_]*\.[0-9_]*([eE][-+][0-9]+)?`, or `.inf`/`-.inf`/`.nan`.
    fn pyyaml_reads_as_float(s: &str) -> bool {
        if matches!(s, ".inf" | "-.inf" | "+.inf" | ".nan") {
            return true;
        }
        let s = s.strip_prefix(['-', '+']).unwrap_or(s);
        let (mantissa, exponent) = match s.split_once(['e', 'E']) {
            Some((m, e)) => (m, Some(e)),
            None => (s, None),
        };
        let Some((int, frac)) = mantissa.split_once('.') else {
            return false;
        };
        let digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit() || b == b'_');
        let int_ok = int.bytes().next().is_some_and(|b| b.is_ascii_digit()) && digits(int);
        let exp_ok = exponent.is_none_or(|e| {
            e.strip_prefix(['-', '+'])
                .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
        });
        int_ok && digits(frac) && exp_ok
    }

    #[test]
    fn floats_are_written_for_pyyaml() {
        for (v, text) in [
            (2.0, "2.0"),
            (0.1, "0.1"),
            (-0.5, "-0.5"),
            (1e-9, "1.0e-9"),
            (1.5e16, "1.5e+16"),
            (1e300, "1.0e+300"),
            (1.0 / 3.0, "0.3333333333333333"),
            (f64::INFINITY, ".inf"),
            (f64::NEG_INFINITY, "-.inf"),
            (f64::NAN, ".nan"),
        ] {
            assert_eq!(yaml_float(v), text);
            assert!(pyyaml_reads_as_float(text), "{text}");
        }
        assert!(!pyyaml_reads_as_float("1e-9"));
        assert_eq!(yaml_quoted("it's"), "'it''s'");
    }

    proptest! {
        #[test]
        fn any_finite_float_reads_back_bit_for_bit(v in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
            let text = yaml_float(v);
            prop_assert!(pyyaml_reads_as_float(&text), "{}", text);
            let back: f64 = serde_yaml_ng::from_str(&text).unwrap();
            prop_assert_eq!(back.to_bits(), v.to_bits());
        }
    }
}
