//! `covtune plan`: the path's poses and the interpolator's section schedule.

use std::io::Write as _;

use anyhow::Result;
use clap::ValueEnum;

use covtune_core::interp::{Section, schedule};

use super::Input;

/// Options of `covtune plan`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: Input,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Text,
    Csv,
    Json,
    /// The path as a `nav_msgs/Path` YAML file, the layout of tracking_pid's trajectory files.
    PathYaml,
}

fn yaw_text(yaw: f64) -> String {
    format!("{yaw:.9}")
}

impl Args {
    /// Prints the path and its schedule in the chosen format.
    pub fn run(&self) -> Result<()> {
        let setup = self.input.setup()?;
        let sections = schedule(&setup.path, &setup.scenario.run.interp);
        let duration = |s: &Section| {
            format!(
                "{}.{:09}",
                s.duration_ns / 1_000_000_000,
                s.duration_ns % 1_000_000_000
            )
        };
        let mut out = String::new();
        match self.format {
            Format::Text => {
                out.push_str(&format!("poses: {}\n", setup.path.len()));
                out.push_str(&format!(
                    "{:>6} {:>12} {:>12} {:>12}\n",
                    "index", "x [m]", "y [m]", "yaw [rad]"
                ));
                for (i, p) in setup.path.iter().enumerate() {
                    out.push_str(&format!(
                        "{i:>6} {:>12.6} {:>12.6} {:>12}\n",
                        p.x,
                        p.y,
                        yaw_text(p.yaw)
                    ));
                }
                out.push_str(&format!("\nsections: {}\n", sections.len()));
                out.push_str(&format!(
                    "{:>6} {:>11} {:>11} {:>12} {:>11} {:>11} {:>12} {:>12} {:>13} {:>16}\n",
                    "index",
                    "from x",
                    "from y",
                    "from yaw",
                    "to x",
                    "to y",
                    "to yaw",
                    "length [m]",
                    "dyaw [rad]",
                    "duration [s]"
                ));
                for s in &sections {
                    out.push_str(&format!(
                    "{:>6} {:>11.6} {:>11.6} {:>12} {:>11.6} {:>11.6} {:>12} {:>12.6} {:>13} {:>16}\n",
                    s.index, s.world_from_start.x, s.world_from_start.y,
                    yaw_text(s.world_from_start.yaw), s.world_from_end.x, s.world_from_end.y,
                    yaw_text(s.world_from_end.yaw), s.length, yaw_text(s.yaw_change), duration(s)
                ));
                }
                let total: i64 = sections.iter().map(|s| s.duration_ns).sum();
                out.push_str(&format!(
                    "total section time: {}.{:09} s; zero-duration sections: {}\n",
                    total / 1_000_000_000,
                    total % 1_000_000_000,
                    sections.iter().filter(|s| s.duration_ns == 0).count()
                ));
            }
            Format::PathYaml => {
                out.push_str(&covtune_core::pathfile::write_path_yaml(&setup.path, "map"));
            }
            Format::Csv => {
                out.push_str("index,from_x,from_y,from_yaw,to_x,to_y,to_yaw,length_m,yaw_change_rad,duration_s\n");
                for s in &sections {
                    out.push_str(&format!(
                        "{},{},{},{},{},{},{},{},{},{}\n",
                        s.index,
                        s.world_from_start.x,
                        s.world_from_start.y,
                        s.world_from_start.yaw,
                        s.world_from_end.x,
                        s.world_from_end.y,
                        s.world_from_end.yaw,
                        s.length,
                        s.yaw_change,
                        duration(s)
                    ));
                }
            }
            Format::Json => {
                let poses: Vec<_> = setup
                    .path
                    .iter()
                    .map(|p| serde_json::json!({"x": p.x, "y": p.y, "yaw": p.yaw}))
                    .collect();
                let sections: Vec<_> = sections
                    .iter()
                    .map(|s| {
                        let (from, to) = (s.world_from_start, s.world_from_end);
                        serde_json::json!({
                            "index": s.index,
                            "from": {"x": from.x, "y": from.y, "yaw": from.yaw},
                            "to": {"x": to.x, "y": to.y, "yaw": to.yaw},
                            "length_m": s.length,
                            "yaw_change_rad": s.yaw_change,
                            "duration_s": duration(s),
                        })
                    })
                    .collect();
                let doc = serde_json::json!({"poses": poses, "sections": sections});
                out.push_str(&serde_json::to_string_pretty(&doc)?);
                out.push('\n');
            }
        }
        std::io::stdout().write_all(out.as_bytes())?;
        Ok(())
    }
}
