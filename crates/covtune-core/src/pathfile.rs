//! Reference paths from files, an alternative to the planner stage: a CSV of `x,y,yaw` poses or
//! a `nav_msgs/Path` YAML dump as tracking_pid's trajectory files hold them. The output is the
//! same `Vec<Pose2>` the planner produces.

use std::path::{Path, PathBuf};

use serde_yaml_ng::Value;

use crate::geom::{Pose2, quaternion_from_yaw, yaw_from_quaternion};
use crate::rosparams::{yaml_float, yaml_quoted};

/// Why a path file could not be read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PathFileError {
    /// The extension is not one covtune reads.
    #[error("{}: unsupported extension {ext:?}: expected .csv, .yaml or .yml", path.display())]
    Extension {
        /// The file.
        path: PathBuf,
        /// The extension found (empty when there is none).
        ext: String,
    },
    /// The file could not be read.
    #[error("{}: cannot read path file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A CSV line is not three finite numbers.
    #[error("{}:{line}: {text:?}: {expected}", path.display())]
    CsvLine {
        /// The file.
        path: PathBuf,
        /// The line number, from 1.
        line: usize,
        /// The offending line, trimmed.
        text: String,
        /// What was expected.
        expected: String,
    },
    /// The file is not valid YAML (the message carries the line and column).
    #[error("{}: invalid YAML: {source}", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_yaml_ng::Error,
    },
    /// The YAML is not a `nav_msgs/Path` (nor an action goal holding one under `goal.path`).
    #[error(
        "{}: no `poses` list: expected a nav_msgs/Path (header, poses) or an action goal with goal.path.poses",
        path.display()
    )]
    NotAPath {
        /// The file.
        path: PathBuf,
    },
    /// A pose entry lacks a field or holds a non-number.
    #[error("{}: poses[{index}].{field}: {problem}", path.display())]
    PoseField {
        /// The file.
        path: PathBuf,
        /// Index of the pose in the `poses` list, from 0.
        index: usize,
        /// The field, e.g. `pose.orientation.w`.
        field: String,
        /// What is wrong, e.g. "missing: expected a number".
        problem: String,
    },
    /// The file holds no pose at all.
    #[error("{}: no poses: a path needs at least one pose", path.display())]
    NoPoses {
        /// The file.
        path: PathBuf,
    },
}

/// Reads a reference path: `.csv` (`x,y,yaw` per line [m, m, rad]) or `.yaml`/`.yml`
/// (a `nav_msgs/Path`, or an action goal with the path under `goal.path`, as in tracking_pid's
/// `trajectories/`). YAML yaws come from the pose quaternions via
/// [`yaw_from_quaternion`]; z and roll/pitch are discarded.
///
/// CSV rules: blank lines and lines starting with `#` are skipped, fields may carry surrounding
/// whitespace, and the first data line may be a header whose fields start with `x`, `y` and
/// `yaw` (e.g. `x,y,yaw` or `x \[m\], y \[m\], yaw \[rad\]`).
pub fn read_path(path: &Path) -> Result<Vec<Pose2>, PathFileError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let parse: fn(&str, &Path) -> Result<Vec<Pose2>, PathFileError> = match ext.as_str() {
        "csv" => parse_csv,
        "yaml" | "yml" => parse_yaml,
        _ => {
            return Err(PathFileError::Extension {
                path: path.to_path_buf(),
                ext,
            });
        }
    };
    let text = std::fs::read_to_string(path).map_err(|source| PathFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let poses = parse(&text, path)?;
    if poses.is_empty() {
        return Err(PathFileError::NoPoses {
            path: path.to_path_buf(),
        });
    }
    Ok(poses)
}

/// Whether a CSV line is a column header like `x,y,yaw` (units after the names allowed).
fn is_header(fields: &[&str]) -> bool {
    let starts = |f: &str, name: &str| f.to_ascii_lowercase().starts_with(name);
    fields.len() == 3
        && starts(fields[0], "x")
        && starts(fields[1], "y")
        && starts(fields[2], "yaw")
}

fn parse_csv(text: &str, path: &Path) -> Result<Vec<Pose2>, PathFileError> {
    let mut poses = Vec::new();
    let mut first = true;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let is_first = std::mem::replace(&mut first, false);
        let err = |expected: &str| PathFileError::CsvLine {
            path: path.to_path_buf(),
            line: n + 1,
            text: line.to_string(),
            expected: expected.to_string(),
        };
        if fields.len() != 3 {
            return Err(err(&format!(
                "expected 3 comma-separated numbers x,y,yaw [m, m, rad], found {} fields",
                fields.len()
            )));
        }
        // A field that is not a number is `None`, reported below with the line.
        let nums: Vec<Option<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        match nums[..] {
            [Some(x), Some(y), Some(yaw)] => {
                if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
                    return Err(err("expected finite numbers x,y,yaw [m, m, rad]"));
                }
                poses.push(Pose2::new(x, y, yaw));
            }
            _ if is_first && is_header(&fields) => {}
            _ => {
                return Err(err(
                    "expected 3 numeric fields x,y,yaw [m, m, rad] (a header is allowed only on the first line)",
                ));
            }
        }
    }
    Ok(poses)
}

fn parse_yaml(text: &str, path: &Path) -> Result<Vec<Pose2>, PathFileError> {
    let doc: Value = serde_yaml_ng::from_str(text).map_err(|source| PathFileError::Yaml {
        path: path.to_path_buf(),
        source,
    })?;
    let poses = doc
        .get("poses")
        .or_else(|| doc.get("goal")?.get("path")?.get("poses"))
        .ok_or_else(|| PathFileError::NotAPath {
            path: path.to_path_buf(),
        })?;
    let Value::Sequence(entries) = poses else {
        return Err(PathFileError::NotAPath {
            path: path.to_path_buf(),
        });
    };
    entries
        .iter()
        .enumerate()
        .map(|(index, entry)| {
            let field = |keys: &[&str]| -> Result<f64, PathFileError> {
                let name = keys.join(".");
                let problem = |p: String| PathFileError::PoseField {
                    path: path.to_path_buf(),
                    index,
                    field: name.clone(),
                    problem: p,
                };
                let v = keys
                    .iter()
                    .try_fold(entry, |v, k| v.get(k))
                    .ok_or_else(|| problem("missing: expected a number".to_string()))?;
                match v.as_f64() {
                    Some(x) if x.is_finite() => Ok(x),
                    _ => Err(problem(format!(
                        "{}: expected a finite number",
                        serde_yaml_ng::to_string(v).unwrap_or_default().trim_end()
                    ))),
                }
            };
            let x = field(&["pose", "position", "x"])?;
            let y = field(&["pose", "position", "y"])?;
            let q = [
                field(&["pose", "orientation", "x"])?,
                field(&["pose", "orientation", "y"])?,
                field(&["pose", "orientation", "z"])?,
                field(&["pose", "orientation", "w"])?,
            ];
            Ok(Pose2::new(x, y, yaw_from_quaternion(q)))
        })
        .collect()
}

/// The plan as a `nav_msgs/Path` YAML file in the layout of tracking_pid's `trajectories/`
/// (the `rostopic echo` layout, which `rostopic pub --file` publishes and [`read_path`] reads):
/// a header with `frame_id`, then one `PoseStamped` per pose with the same `frame_id`, its
/// position \[m\] (z = 0) and its yaw \[rad\] as a quaternion ([`quaternion_from_yaw`]).
/// Numbers are written so that they read back bit for bit; yaws read back wrapped into
/// (-pi, pi], through the quaternion. Stamps are zero, as in upstream's files.
pub fn write_path_yaml(poses: &[Pose2], frame_id: &str) -> String {
    let frame = yaml_quoted(frame_id);
    // Upstream's files carry seq 1 in the path's header and count the poses from 0.
    let mut out = format!(
        "header:\n  seq: 1\n  stamp:\n    secs: 0\n    nsecs:         0\n  frame_id: {frame}\n"
    );
    if poses.is_empty() {
        out.push_str("poses: []\n");
        return out;
    }
    out.push_str("poses:\n");
    for (seq, pose) in poses.iter().enumerate() {
        let [qx, qy, qz, qw] = quaternion_from_yaw(pose.yaw).map(yaml_float);
        let (x, y) = (yaml_float(pose.x), yaml_float(pose.y));
        out.push_str(&format!(
            "  -\n    header:\n      seq: {seq}\n      stamp:\n        secs: 0\n        \
             nsecs:         0\n      frame_id: {frame}\n    pose:\n      position:\n        \
             x: {x}\n        y: {y}\n        z: 0.0\n      orientation:\n        x: {qx}\n        \
             y: {qy}\n        z: {qz}\n        w: {qw}\n"
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn err(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
        read_path(&write(dir, name, text)).unwrap_err().to_string()
    }

    /// One `nav_msgs/PoseStamped` entry in rostopic-echo layout, indented by `indent` spaces.
    fn pose_entry(indent: usize, x: f64, y: f64, qz: f64, qw: f64) -> String {
        let entry = format!(
            "-\n  header:\n    seq: 0\n    stamp:\n      secs: 0\n      nsecs:         0\n    \
             frame_id: ''\n  pose:\n    position:\n      x: {x:?}\n      y: {y:?}\n      z: 0.0\n    \
             orientation:\n      x: 0.0\n      y: 0.0\n      z: {qz:?}\n      w: {qw:?}\n"
        );
        let pad = " ".repeat(indent);
        entry.lines().map(|l| format!("{pad}{l}\n")).collect()
    }

    const HEADER: &str =
        "header:\n  seq: 1\n  stamp:\n    secs: 0\n    nsecs:         0\n  frame_id: 'map'\n";

    #[test]
    fn csv_reads_poses_with_header_comments_and_blanks() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            &dir,
            "p.csv",
            "# a path\nx, y, yaw\n\n 0, 0, 0 \n1.5,-2,1.5707963267948966\n# end\n",
        );
        let poses = read_path(&p).unwrap();
        assert_eq!(
            poses,
            vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.5, -2.0, FRAC_PI_2)]
        );
    }

    #[test]
    fn csv_header_may_carry_units() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "p.CSV", "X [m],Y [m],yaw [rad]\n1,2,3\n");
        assert_eq!(read_path(&p).unwrap(), vec![Pose2::new(1.0, 2.0, 3.0)]);
    }

    #[test]
    fn csv_header_after_data_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.csv", "1,2,3\nx,y,yaw\n");
        assert!(msg.ends_with("p.csv:2: \"x,y,yaw\": expected 3 numeric fields x,y,yaw [m, m, rad] (a header is allowed only on the first line)"), "{msg}");
    }

    #[test]
    fn csv_wrong_field_count_names_line_and_text() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.csv", "0,0,0\n\n1,2\n");
        assert!(
            msg.ends_with("p.csv:3: \"1,2\": expected 3 comma-separated numbers x,y,yaw [m, m, rad], found 2 fields"),
            "{msg}"
        );
    }

    #[test]
    fn csv_non_numeric_field_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.csv", "0,0,0\n1,two,3\n");
        assert!(
            msg.contains("p.csv:2: \"1,two,3\": expected 3 numeric fields"),
            "{msg}"
        );
    }

    #[test]
    fn csv_non_finite_value_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.csv", "1,NaN,0\n");
        assert!(
            msg.contains("p.csv:1: \"1,NaN,0\": expected finite numbers"),
            "{msg}"
        );
        let msg = err(&dir, "q.csv", "inf,0,0\n");
        assert!(msg.contains("q.csv:1:"), "{msg}");
    }

    #[test]
    fn csv_with_only_a_header_has_no_poses() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.csv", "x,y,yaw\n# nothing\n");
        assert!(
            msg.ends_with("p.csv: no poses: a path needs at least one pose"),
            "{msg}"
        );
    }

    #[test]
    fn yaml_path_reads_positions_and_quaternion_yaw() {
        let dir = tempfile::tempdir().unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let text = format!(
            "{HEADER}poses:\n{}{}",
            pose_entry(2, 0.0, 0.0, 0.0, 1.0),
            pose_entry(2, 5.0, -1.0, h, h)
        );
        let poses = read_path(&write(&dir, "p.yaml", &text)).unwrap();
        assert_eq!(poses.len(), 2);
        assert_eq!((poses[1].x, poses[1].y), (5.0, -1.0));
        assert!((poses[1].yaw - FRAC_PI_2).abs() < 1e-12, "{}", poses[1].yaw);
    }

    #[test]
    fn yaml_action_goal_reads_goal_path() {
        let dir = tempfile::tempdir().unwrap();
        let text = format!(
            "header:\n  frame_id: ''\ngoal_id:\n  id: \"/axclient\"\ngoal:\n  path:\n    header:\n      \
             frame_id: \"map\"\n    poses:\n{}",
            pose_entry(6, 2.0, 3.0, 1.0, 0.0)
        );
        let poses = read_path(&write(&dir, "goal.yml", &text)).unwrap();
        assert_eq!(poses.len(), 1);
        assert_eq!((poses[0].x, poses[0].y), (2.0, 3.0));
        assert!((poses[0].yaw.abs() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn yaml_integer_coordinates_are_accepted() {
        let dir = tempfile::tempdir().unwrap();
        let text =
            "poses:\n  - pose: {position: {x: 1, y: 2}, orientation: {x: 0, y: 0, z: 0, w: 1}}\n";
        let poses = read_path(&write(&dir, "p.yaml", text)).unwrap();
        assert_eq!(poses, vec![Pose2::new(1.0, 2.0, 0.0)]);
    }

    #[test]
    fn yaml_empty_poses_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.yaml", &format!("{HEADER}poses: []\n"));
        assert!(
            msg.ends_with("p.yaml: no poses: a path needs at least one pose"),
            "{msg}"
        );
    }

    #[test]
    fn yaml_missing_orientation_field_names_pose_index() {
        let dir = tempfile::tempdir().unwrap();
        let second = pose_entry(2, 1.0, 0.0, 0.0, 1.0).replace("      w: 1.0\n", "");
        let text = format!(
            "{HEADER}poses:\n{}{second}",
            pose_entry(2, 0.0, 0.0, 0.0, 1.0)
        );
        let msg = err(&dir, "p.yaml", &text);
        assert!(
            msg.ends_with("p.yaml: poses[1].pose.orientation.w: missing: expected a number"),
            "{msg}"
        );
    }

    #[test]
    fn yaml_missing_position_names_pose_index() {
        let dir = tempfile::tempdir().unwrap();
        let text = "poses:\n  - pose: {orientation: {x: 0, y: 0, z: 0, w: 1}}\n";
        let msg = err(&dir, "p.yaml", text);
        assert!(
            msg.ends_with("p.yaml: poses[0].pose.position.x: missing: expected a number"),
            "{msg}"
        );
    }

    #[test]
    fn yaml_non_numeric_field_names_value() {
        let dir = tempfile::tempdir().unwrap();
        let text =
            "poses:\n  - pose: {position: {x: one, y: 0}, orientation: {x: 0, y: 0, z: 0, w: 1}}\n";
        let msg = err(&dir, "p.yaml", text);
        assert!(
            msg.ends_with("p.yaml: poses[0].pose.position.x: one: expected a finite number"),
            "{msg}"
        );
    }

    #[test]
    fn yaml_without_poses_is_not_a_path() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.yaml", "image: map.pgm\nresolution: 0.05\n");
        assert!(
            msg.starts_with(&format!(
                "{}: no `poses` list",
                dir.path().join("p.yaml").display()
            )),
            "{msg}"
        );
    }

    #[test]
    fn yaml_syntax_error_names_file() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.yaml", "poses: [unclosed\n");
        assert!(msg.contains("p.yaml: invalid YAML"), "{msg}");
    }

    #[test]
    fn unknown_extension_names_accepted_ones() {
        let dir = tempfile::tempdir().unwrap();
        let msg = err(&dir, "p.txt", "0,0,0\n");
        assert!(
            msg.ends_with("p.txt: unsupported extension \"txt\": expected .csv, .yaml or .yml"),
            "{msg}"
        );
    }

    #[test]
    fn missing_file_names_file() {
        let dir = tempfile::tempdir().unwrap();
        let msg = read_path(&dir.path().join("absent.csv"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("absent.csv: cannot read path file"), "{msg}");
    }

    #[test]
    fn written_yaml_path_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let poses = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(5.0, -1.25, FRAC_PI_2),
            Pose2::new(1.0 / 3.0, 2.0e-7, -3.0),
            Pose2::new(-4.5, 1e17, std::f64::consts::PI),
            Pose2::new(0.1, 0.2, 2.5),
        ];
        let text = write_path_yaml(&poses, "map");
        let back = read_path(&write(&dir, "plan.yaml", &text)).unwrap();
        assert_eq!(back.len(), poses.len());
        for (got, want) in back.iter().zip(&poses) {
            assert_eq!((got.x, got.y), (want.x, want.y), "{text}");
            let dyaw = crate::geom::normalize_angle(got.yaw - want.yaw);
            assert!(dyaw.abs() < 1e-12, "{want:?} read back as {got:?}");
        }
    }

    #[test]
    fn written_yaml_path_has_upstreams_layout() {
        // The header and first pose of upstream's trajectories/coverage_map.yaml, verbatim.
        let upstream = "header:\n  seq: 1\n  stamp:\n    secs: 0\n    nsecs:         0\n  \
                        frame_id: 'map'\nposes:\n  -\n    header:\n      seq: 0\n      stamp:\n        \
                        secs: 0\n        nsecs:         0\n      frame_id: 'map'\n    pose:\n      \
                        position:\n        x: 0.0\n        y: 0.0\n        z: 0.0\n      \
                        orientation:\n        x: 0.0\n        y: 0.0\n        z: 0.0\n        \
                        w: 1.0\n";
        assert_eq!(
            write_path_yaml(&[Pose2::new(0.0, 0.0, 0.0)], "map"),
            upstream
        );
        let two = write_path_yaml(
            &[Pose2::new(0.0, 0.0, 0.0), Pose2::new(5.0, 0.0, 0.0)],
            "map",
        );
        assert!(two.starts_with(upstream), "{two}");
        assert!(
            two[upstream.len()..].starts_with("  -\n    header:\n      seq: 1\n"),
            "{two}"
        );
        assert_eq!(
            write_path_yaml(&[], "it's"),
            "header:\n  seq: 1\n  stamp:\n    secs: 0\n    nsecs:         0\n  \
             frame_id: 'it''s'\nposes: []\n"
        );
    }
}
