//! Configuration of the pipeline: TOML presets under `presets/`, checked against one schema.
//!
//! A [`Preset`] holds every setting typed, in [`Settings`]: one typed config per preset
//! section ([`MapConfig`], [`PlannerConfig`], and the stages' [`RunConfig`]: [`InterpConfig`],
//! [`ControllerConfig`] with tracking_pid's [`PidConfig`], the path trackers'
//! [`TrackerConfig`], [`PlantConfig`], [`SimConfig`]), whose `Default`s are upstream's defaults
//! and the only place a default is written. The schema ([`SCHEMA`], in `schema.rs`) is the
//! table of every key: its section and name (upstream's where upstream has the parameter),
//! type, range, unit, whether it applies live or restarts the run, when it acts at all, the
//! group the app shows it in, and which typed field holds it (its default is that field's in
//! `Settings::default()`). Preset files, `--set` overrides and the app's widgets all go
//! through it; code reads the typed fields.

mod schema;

use std::path::{Path, PathBuf};

pub use schema::{
    Acts, Apply, CUTOFF_UNSET, Group, Kind, Origin, Param, SCHEMA, Section, Value, find,
};

use crate::costmap::CostmapConfig;
use crate::plan::PlannerConfig;
use crate::sim::RunConfig;
#[cfg(doc)]
use crate::{
    control::PidConfig,
    interp::InterpConfig,
    robot::PlantConfig,
    sim::{ControllerConfig, SimConfig},
    track::TrackerConfig,
};

/// The map of a preset that names none: covtune's hall.
pub const DEFAULT_MAP_FILE: &str = "assets/maps/hall.yaml";

/// `[map]`: the occupancy map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapConfig {
    /// `map.file`: the ROS map_server YAML file as the preset names it (see
    /// [`Preset::map_path`] for how it is found).
    pub file: String,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            file: DEFAULT_MAP_FILE.to_owned(),
        }
    }
}

/// Every setting, typed: one config per preset section.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settings {
    /// `[map]`.
    pub map: MapConfig,
    /// `[planner]`: the coverage planner and the start pose.
    pub planner: PlannerConfig,
    /// `[costmap]`: the costmap built from the map for the path trackers that read one.
    pub costmap: CostmapConfig,
    /// Every other section: the stages a run wires.
    pub run: RunConfig,
}

/// What can be wrong with a preset, an override or a setting's new value. Every variant names
/// the file (or `--set`) and, where there is one, the key.
#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The preset file.
        file: String,
        /// What the file system reported.
        source: std::io::Error,
    },
    /// The file is not TOML.
    #[error("{file}: not valid TOML: {message}")]
    Syntax {
        /// The preset file.
        file: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A table the schema does not have.
    #[error(
        "{file}: unknown section [{section}]; expected one of: {}",
        section_names()
    )]
    UnknownSection {
        /// The preset file (or `--set`).
        file: String,
        /// The section as written.
        section: String,
    },
    /// A section that is not a table.
    #[error("{file}: [{section}] must be a table")]
    NotATable {
        /// The preset file.
        file: String,
        /// The section.
        section: String,
    },
    /// A key the section does not have.
    #[error("{file}: unknown key {section}.{key}; keys of [{section}]: {known}")]
    UnknownKey {
        /// The preset file (or `--set`).
        file: String,
        /// The section.
        section: String,
        /// The key as written.
        key: String,
        /// The keys the section has.
        known: String,
    },
    /// A value of the wrong type or out of range.
    #[error("{file}: {section}.{key} = {value}: expected {expected}")]
    Invalid {
        /// The preset file (or `--set`, or the app).
        file: String,
        /// The section.
        section: &'static str,
        /// The key.
        key: &'static str,
        /// The value as written.
        value: String,
        /// The type and range ([`Kind::describe`]).
        expected: String,
    },
    /// A `--set` that is not `SECTION.KEY=VALUE`.
    #[error("--set {text}: expected SECTION.KEY=VALUE, e.g. controller.Kp_long=2")]
    SetSyntax {
        /// The argument as given.
        text: String,
    },
    /// Values that are each valid but not together.
    #[error("{file}: {message}")]
    Inconsistent {
        /// The preset file (or `--set`, or the app).
        file: String,
        /// Which keys, and what must hold between them.
        message: String,
    },
    /// A live change the running controller refuses, as upstream's parameter validation
    /// does (accepted when the run starts with it).
    #[error("{file}: {setting} = {value}: {reason}")]
    Refused {
        /// The preset (or the app).
        file: String,
        /// `section.key` of the refused setting.
        setting: String,
        /// The refused value.
        value: String,
        /// Why, and what to change first.
        reason: &'static str,
    },
}

fn section_names() -> String {
    Section::ALL.map(Section::name).join(", ")
}

/// The error for a key the schema does not know, listing the keys of its section.
fn unknown_key(file: &str, section: &str, key: &str) -> PresetError {
    if Section::from_name(section).is_none() {
        return PresetError::UnknownSection {
            file: file.to_owned(),
            section: section.to_owned(),
        };
    }
    PresetError::UnknownKey {
        file: file.to_owned(),
        section: section.to_owned(),
        key: key.to_owned(),
        known: SCHEMA
            .iter()
            .filter(|p| p.section.name() == section)
            .map(|p| p.key)
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A complete set of settings and where they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    /// Where the settings came from (file path, or "defaults"); names them in errors.
    pub source: String,
    /// The settings.
    pub settings: Settings,
}

impl Default for Preset {
    fn default() -> Self {
        Self {
            source: "defaults".to_owned(),
            settings: Settings::default(),
        }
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

/// Checks `value` against `param` and writes it into `settings`; `shown` is the value as the
/// user wrote it, for the error.
fn write(
    settings: &mut Settings,
    param: &'static Param,
    value: Option<Value>,
    shown: String,
    file: &str,
) -> Result<(), PresetError> {
    let invalid = || PresetError::Invalid {
        file: file.to_owned(),
        section: param.section.name(),
        key: param.key,
        value: shown.clone(),
        expected: param.kind.describe(),
    };
    let value = value
        .and_then(|v| param.kind.check(v))
        .ok_or_else(invalid)?;
    if param.put(settings, &value) {
        Ok(())
    } else {
        Err(invalid())
    }
}

/// Rules that involve more than one key.
fn check_consistency(settings: &Settings, file: &str) -> Result<(), PresetError> {
    // Every period is a whole number of microseconds (the simulation's clock), or the rate
    // is refused: ros::Rate and rospy keep a period in nanoseconds (30 Hz is 33333333 ns),
    // which the clock would round to 33333 us and so drift from upstream's schedule.
    for param in SCHEMA
        .iter()
        .filter(|p| p.unit == "Hz" && !matches!(p.kind, Kind::Cutoff { .. }))
    {
        if let Value::Float(rate) = param.get(settings) {
            let period_us = 1e6 / rate;
            if period_us.fract() != 0.0 {
                return Err(PresetError::Inconsistent {
                    file: file.to_owned(),
                    message: format!(
                        "{} = {rate} Hz: its period, {period_us:.3} us, is not a whole number \
                         of microseconds (the simulation's clock); use a rate that divides \
                         1000000 Hz, such as 20, 25, 40 or 50",
                        param.name()
                    ),
                });
            }
        }
    }
    let loop_rate = settings.run.controller.node.loop_rate;
    for param in SCHEMA
        .iter()
        .filter(|p| matches!(p.kind, Kind::Cutoff { .. }))
    {
        if let Value::Float(fc) = param.get(settings)
            && fc != CUTOFF_UNSET
            && fc >= loop_rate / 2.0
        {
            return Err(PresetError::Inconsistent {
                file: file.to_owned(),
                message: format!(
                    "{} = {fc} Hz: must be below half of controller.loop_rate ({} Hz)",
                    param.name(),
                    loop_rate / 2.0
                ),
            });
        }
    }
    Ok(())
}

impl Preset {
    /// Reads and checks a preset file.
    pub fn load(path: &Path) -> Result<Self, PresetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PresetError::Read {
            file: file.clone(),
            source,
        })?;
        Self::parse(&text, &file)
    }

    /// Reads a preset file and applies `overrides` (`SECTION.KEY=VALUE`, as `--set` gives
    /// them) in order: the one way every command loads its preset.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Self, PresetError> {
        let mut preset = Self::load(path)?;
        for text in overrides {
            preset.set_from_str(text)?;
        }
        Ok(preset)
    }

    /// Parses and checks preset text; `file` names it in errors. Keys left out keep their
    /// defaults.
    pub fn parse(text: &str, file: &str) -> Result<Self, PresetError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| PresetError::Syntax {
                    file: file.to_owned(),
                    message: e.to_string().trim_end().replace('\n', " "),
                })?;
        let mut settings = Settings::default();
        // Sections in schema order, whatever the file's: `[local_costmap]` comes before the
        // trackers whose unset distances it sets (their values equal to the derived ones
        // read back as unset).
        let mut sections = Vec::with_capacity(table.len());
        for (section, body) in &table {
            let Some(known) = Section::from_name(section) else {
                return Err(PresetError::UnknownSection {
                    file: file.to_owned(),
                    section: section.clone(),
                });
            };
            sections.push((known, section, body));
        }
        sections.sort_by_key(|(known, ..)| Section::ALL.iter().position(|s| s == known));
        for (_, section, body) in sections {
            let Some(body) = body.as_table() else {
                return Err(PresetError::NotATable {
                    file: file.to_owned(),
                    section: section.clone(),
                });
            };
            for (key, raw) in body {
                let param = find(section, key).ok_or_else(|| unknown_key(file, section, key))?;
                write(&mut settings, param, from_toml(raw), raw.to_string(), file)?;
            }
        }
        check_consistency(&settings, file)?;
        Ok(Self {
            source: file.to_owned(),
            settings,
        })
    }

    /// Applies `SECTION.KEY=VALUE` (a command-line override), checked as a preset file is.
    pub fn set_from_str(&mut self, text: &str) -> Result<(), PresetError> {
        let syntax = || PresetError::SetSyntax {
            text: text.to_owned(),
        };
        let (name, raw) = text.split_once('=').ok_or_else(syntax)?;
        let (section, key) = name.trim().split_once('.').ok_or_else(syntax)?;
        let file = "--set";
        let param = find(section, key).ok_or_else(|| unknown_key(file, section, key))?;
        let raw = raw.trim();
        // Text that does not parse is `None`, reported by `write` as "expected <kind>".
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
        let mut next = self.settings.clone();
        write(&mut next, param, parsed, raw.to_owned(), file)?;
        check_consistency(&next, file)?;
        self.settings = next;
        Ok(())
    }

    /// Sets one setting (the app's widgets), checked against its kind and the rules between
    /// keys; on an error nothing changes. (Whether a running controller takes the change live
    /// is [`Preset::check_live_change`]'s question, asked of the settings in force.)
    pub fn set(&mut self, param: &'static Param, value: Value) -> Result<(), PresetError> {
        let mut next = self.settings.clone();
        let shown = value.to_string();
        write(&mut next, param, Some(value), shown, &self.source)?;
        check_consistency(&next, &self.source)?;
        self.settings = next;
        Ok(())
    }

    /// `Err` when the controller running with these settings refuses to change to `next`
    /// live, as upstream validates a parameter change: Nav2 kilted's RPP refuses to turn
    /// `allow_reversing` on while `use_rotate_to_heading` is on
    /// ([`crate::track::rpp::live_refusal`]). A change that restarts the run (another
    /// `controller.kind`) is not refused.
    pub fn check_live_change(&self, next: &Settings) -> Result<(), PresetError> {
        let rpp = crate::track::ControllerKind::RegulatedPurePursuit;
        let (now, then) = (&self.settings.run, &next.run);
        if now.controller.kind != rpp || then.controller.kind != rpp {
            return Ok(());
        }
        match crate::track::rpp::live_refusal(&now.trackers.rpp, &then.trackers.rpp) {
            Some(reason) => Err(PresetError::Refused {
                file: self.source.clone(),
                setting: "regulated_pure_pursuit.allow_reversing".to_owned(),
                value: "true".to_owned(),
                reason,
            }),
            None => Ok(()),
        }
    }

    /// The value of one setting.
    pub fn value(&self, param: &Param) -> Value {
        param.get(&self.settings)
    }

    /// Name of the preset (file stem), for reports.
    pub fn name(&self) -> String {
        Path::new(&self.source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.source.clone())
    }

    /// The map file, resolved: absolute as given; relative against the preset's folder, the
    /// working directory, then covtune's own folder (the top of the source tree, where
    /// `assets/` ships). The first that exists wins; if none does, the path as given (whose
    /// loading then fails naming it).
    pub fn map_path(&self) -> PathBuf {
        let file = PathBuf::from(&self.settings.map.file);
        if file.is_absolute() {
            return file;
        }
        let mut candidates = Vec::new();
        if let Some(dir) = Path::new(&self.source).parent() {
            candidates.push(dir.join(&file));
        }
        candidates.push(file.clone());
        candidates.extend(own_folder().map(|dir| dir.join(&file)));
        candidates.into_iter().find(|c| c.exists()).unwrap_or(file)
    }

    /// The settings as a preset file (every key, in schema order).
    pub fn to_toml(&self) -> String {
        let mut out =
            String::from("# covtune preset; keys are upstream's names where upstream has them.\n");
        for section in Section::ALL {
            out.push_str(&format!("\n[{}]\n", section.name()));
            for param in SCHEMA.iter().filter(|p| p.section == section) {
                let value = match self.value(param) {
                    Value::Float(v) if v.fract() == 0.0 && v.abs() < 1e15 => format!("{v:.1}"),
                    other => other.to_string(),
                };
                out.push_str(&format!("{} = {}\n", param.key, value));
            }
        }
        out
    }

    /// Settings that differ from the schema's defaults, in schema order.
    pub fn differences_from_defaults(&self) -> Vec<(&'static Param, Value)> {
        SCHEMA
            .iter()
            .map(|p| (p, self.value(p)))
            .filter(|(p, v)| p.default_value() != *v)
            .collect()
    }
}

/// covtune's own folder: the top of the source tree this core was built from (two levels above
/// `crates/covtune-core`), where `assets/` and `presets/` ship.
pub fn own_folder() -> Option<&'static Path> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
}

/// `path` as given or, when it is relative and does not exist there, in covtune's own folder
/// (so that a default such as `presets/default.toml` is found from any working directory).
pub fn locate(path: &Path) -> PathBuf {
    if path.exists() || path.is_absolute() {
        return path.to_owned();
    }
    own_folder()
        .map(|dir| dir.join(path))
        .filter(|own| own.exists())
        .unwrap_or_else(|| path.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Algorithm, LaneAxis};
    use crate::robot::PlantModel;

    #[test]
    fn a_relative_preset_path_missing_here_is_found_in_covtunes_folder() {
        // The tests run in the core's folder, where `presets/` does not exist.
        let rel = Path::new("presets/default.toml");
        assert!(!rel.exists());
        let found = locate(rel);
        assert_eq!(found, own_folder().unwrap().join(rel));
        assert!(found.exists());
        // A path that exists nowhere, or an absolute one, is left as given (its error names it).
        for given in ["presets/no-such.toml", "/no/such/preset.toml"] {
            assert_eq!(locate(Path::new(given)), Path::new(given));
        }
        // A relative path that exists here is taken here.
        assert_eq!(locate(Path::new("Cargo.toml")), Path::new("Cargo.toml"));
    }

    #[test]
    fn the_defaults_differ_from_nothing_and_round_trip() {
        assert!(Preset::default().differences_from_defaults().is_empty());
        let text = Preset::default().to_toml();
        assert_eq!(
            Preset::parse(&text, "d").unwrap().settings,
            Settings::default()
        );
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
        let err = Preset::parse("[robot]\nseed = 1.5\n", "p.toml").unwrap_err();
        assert!(err.to_string().contains("an integer in [0, "), "{err}");
    }

    #[test]
    fn unknown_section_and_syntax_errors_name_the_file() {
        let err = Preset::parse("[plant]\nx = 1\n", "p.toml").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("p.toml: unknown section [plant]; expected one of: map, planner"),
            "{err}"
        );
        let err = Preset::parse("[controller\n", "p.toml").unwrap_err();
        assert!(
            err.to_string().starts_with("p.toml: not valid TOML"),
            "{err}"
        );
        let err = Preset::parse("controller = 3\n", "p.toml").unwrap_err();
        assert_eq!(err.to_string(), "p.toml: [controller] must be a table");
    }

    #[test]
    fn cutoff_accepts_minus_one_and_rejects_above_nyquist() {
        assert!(Preset::parse("[controller]\ncutoff_frequency_long = -1\n", "p").is_ok());
        assert!(Preset::parse("[controller]\ncutoff_frequency_long = 3\n", "p").is_ok());
        let err = Preset::parse("[controller]\ncutoff_frequency_long = 12\n", "p").unwrap_err();
        assert_eq!(
            err.to_string(),
            "p: controller.cutoff_frequency_long = 12 Hz: must be below half of \
             controller.loop_rate (10 Hz)"
        );
        assert!(Preset::parse("[controller]\ncutoff_frequency_ang = 0\n", "p").is_err());
        // The rule holds whichever key comes last: a lower loop rate refuses a cutoff too.
        let err = Preset::parse(
            "[controller]\ncutoff_frequency_lat = 3\nloop_rate = 5\n",
            "p",
        )
        .unwrap_err();
        assert!(err.to_string().contains("cutoff_frequency_lat"), "{err}");
    }

    #[test]
    fn set_overrides_reach_the_typed_fields() {
        let mut p = Preset::default();
        p.set_from_str("controller.Kp_long=2").unwrap();
        assert_eq!(p.settings.run.controller.pid.long.kp, 2.0);
        p.set_from_str("controller.track_base_link=true").unwrap();
        assert!(p.settings.run.controller.pid.track_base_link);
        p.set_from_str("planner.algorithm=lanes").unwrap();
        assert_eq!(p.settings.planner.algorithm, Algorithm::Lanes);
        p.set_from_str("planner.lane_axis=\"y\"").unwrap();
        assert_eq!(p.settings.planner.lane_axis, LaneAxis::Y);
        p.set_from_str("robot.model=realistic").unwrap();
        assert_eq!(p.settings.run.plant.model, PlantModel::Realistic);
        p.set_from_str("controller.cutoff_frequency_ang=2.5")
            .unwrap();
        assert_eq!(
            p.settings.run.controller.pid.cutoff_frequency,
            [None, None, Some(2.5)]
        );
        p.set_from_str("controller.controller_timeout=0.4").unwrap();
        assert_eq!(p.settings.run.controller.node.controller_timeout, 0.4);
        p.set_from_str("robot.seed=42").unwrap();
        assert_eq!(p.settings.run.plant.realistic.seed, 42);
        p.set_from_str("planner.start_y=7.5").unwrap();
        assert_eq!(p.settings.planner.start.y, 7.5);
    }

    #[test]
    fn bad_overrides_are_errors_that_change_nothing() {
        let mut p = Preset::default();
        let before = p.clone();
        for (text, needle) in [
            (
                "controller.Kp_long=abc",
                "controller.Kp_long = abc: expected a number in [0, 5]",
            ),
            ("Kp_long=2", "expected SECTION.KEY=VALUE"),
            ("controller.nope=2", "unknown key controller.nope"),
            ("plant.x=2", "unknown section [plant]"),
            ("controller.cutoff_frequency_long=11", "below half"),
        ] {
            let err = p.set_from_str(text).unwrap_err().to_string();
            assert!(err.contains(needle), "{text}: {err}");
            assert_eq!(p, before, "{text}");
        }
    }

    #[test]
    fn set_refuses_out_of_range_and_inconsistent_values_naming_the_preset() {
        let mut p = Preset::parse("", "mine.toml").unwrap();
        let kp = find("controller", "Kp_long").unwrap();
        p.set(kp, Value::Float(3.0)).unwrap();
        assert_eq!(p.settings.run.controller.pid.long.kp, 3.0);
        let err = p.set(kp, Value::Float(9.0)).unwrap_err();
        assert_eq!(
            err.to_string(),
            "mine.toml: controller.Kp_long = 9: expected a number in [0, 5]"
        );
        let cutoff = find("controller", "cutoff_frequency_long").unwrap();
        let err = p.set(cutoff, Value::Float(100.0)).unwrap_err();
        assert!(err.to_string().contains("below half"), "{err}");
        assert_eq!(p.settings.run.controller.pid.cutoff_frequency[0], None);
        assert_eq!(p.settings.run.controller.pid.long.kp, 3.0);
    }

    #[test]
    fn turning_allow_reversing_on_live_under_rotate_to_heading_is_refused_naming_the_key() {
        let mut running = Preset::parse("", "mine.toml").unwrap();
        running
            .set_from_str("controller.kind=regulated_pure_pursuit")
            .unwrap();
        // At start-up kilted takes both on (and so does a preset).
        let mut next = running.clone();
        next.set_from_str("regulated_pure_pursuit.allow_reversing=true")
            .unwrap();
        let err = running.check_live_change(&next.settings).unwrap_err();
        assert_eq!(
            err.to_string(),
            "mine.toml: regulated_pure_pursuit.allow_reversing = true: refused while \
             regulated_pure_pursuit.use_rotate_to_heading is true (Nav2 kilted rejects this \
             live change; turn use_rotate_to_heading off first)"
        );
        // With use_rotate_to_heading turned off in the same change, or off already, it passes.
        next.set_from_str("regulated_pure_pursuit.use_rotate_to_heading=false")
            .unwrap();
        running.check_live_change(&next.settings).unwrap();
        // Another controller is not RPP's concern.
        let mut pid = Preset::default();
        let mut pid_next = pid.clone();
        pid_next
            .set_from_str("regulated_pure_pursuit.allow_reversing=true")
            .unwrap();
        pid.check_live_change(&pid_next.settings).unwrap();
        pid.set_from_str("controller.kind=graceful").unwrap();
        pid.check_live_change(&pid_next.settings).unwrap();
    }

    #[test]
    fn a_distance_equal_to_the_costmaps_reads_back_whatever_the_section_order() {
        // [local_costmap] after the tracker in the file: the distances are still read against
        // the file's costmap (5 m at 0.1 m: 50 cells, (50 - 1 + 0.5) * 0.1 = 4.95 m, half
        // 2.475 m).
        let text = "[regulated_pure_pursuit]\nmax_robot_pose_search_dist = 2.475\n\
                    local_plan_extent = 1.0\n[local_costmap]\nwidth = 5\nresolution = 0.1\n";
        let p = Preset::parse(text, "mine.toml").unwrap();
        let rpp = &p.settings.run.trackers.rpp;
        assert_eq!(rpp.max_robot_pose_search_dist, None, "left to the costmap");
        assert_eq!(rpp.local_plan_extent, Some(1.0));
        let back = Preset::parse(&p.to_toml(), "saved.toml").unwrap();
        assert_eq!(back.settings, p.settings);
    }

    #[test]
    fn a_rate_whose_period_is_not_whole_microseconds_is_refused_naming_the_key() {
        let mut p = Preset::parse("", "mine.toml").unwrap();
        // 1e6 / 30 = 33333.333 us: ros::Rate would keep 33333333 ns.
        let err = p.set_from_str("interpolator.rate=30").unwrap_err();
        assert_eq!(
            err.to_string(),
            "--set: interpolator.rate = 30 Hz: its period, 33333.333 us, is not a whole \
             number of microseconds (the simulation's clock); use a rate that divides 1000000 \
             Hz, such as 20, 25, 40 or 50"
        );
        for bad in [
            "controller.loop_rate=3",
            "robot.feedback_rate=7",
            "sim.plant_rate=3000",
        ] {
            assert!(p.set_from_str(bad).is_err(), "{bad}");
        }
        assert_eq!(
            p,
            Preset::parse("", "mine.toml").unwrap(),
            "nothing changed"
        );
        // 80000 us, 2500 us, 31250 us, 200 us: whole.
        for good in [
            "interpolator.rate=12.5",
            "controller.loop_rate=400",
            "robot.feedback_rate=32",
            "sim.plant_rate=5000",
        ] {
            p.set_from_str(good).unwrap();
        }
        let text = "[controller]\nloop_rate = 30.0\n";
        let err = Preset::parse(text, "file.toml").unwrap_err().to_string();
        assert!(
            err.starts_with("file.toml: controller.loop_rate = 30 Hz"),
            "{err}"
        );
    }

    #[test]
    fn toml_round_trip_keeps_every_value() {
        let mut p = Preset::default();
        p.set_from_str("controller.Kp_long=2.5").unwrap();
        p.set_from_str("planner.algorithm=lanes").unwrap();
        p.set_from_str("robot.seed=42").unwrap();
        p.set_from_str("controller.cutoff_frequency_lat=4").unwrap();
        let text = p.to_toml();
        let back = Preset::parse(&text, "saved.toml").unwrap();
        assert_eq!(back.settings, p.settings);
        let changed: Vec<String> = back
            .differences_from_defaults()
            .iter()
            .map(|(param, value)| format!("{} = {value}", param.name()))
            .collect();
        assert_eq!(
            changed,
            [
                "planner.algorithm = \"lanes\"",
                "controller.Kp_long = 2.5",
                "controller.cutoff_frequency_lat = 4",
                "robot.seed = 42"
            ]
        );
    }

    #[test]
    fn the_default_map_is_found_from_any_working_directory() {
        let path = Preset::default().map_path();
        assert!(path.is_file(), "{}", path.display());
        assert!(path.ends_with(DEFAULT_MAP_FILE));
    }
}
