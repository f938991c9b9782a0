//! `covtune fit-plant`: the realistic plant's lags, latency and limits fitted to a robot's log.

use std::path::PathBuf;

use anyhow::Result;

use covtune_core::atomic::write_text;

/// Options of `covtune fit-plant`.
#[derive(clap::Args)]
pub struct Args {
    /// The log: CSV with a header (covtune's own `--csv`, a PlotJuggler export, or
    /// `rostopic echo -p` output).
    #[arg(long, value_name = "FILE.csv")]
    log: PathBuf,
    /// The time column [s] (`%time` is read in nanoseconds) [default: t, t_s, time,
    /// __time or %time].
    #[arg(long, value_name = "NAME")]
    t: Option<String>,
    /// The commanded forward speed column [m/s] [default: v_cmd].
    #[arg(long, value_name = "NAME")]
    v_cmd: Option<String>,
    /// The commanded yaw rate column [rad/s] [default: w_cmd].
    #[arg(long, value_name = "NAME")]
    w_cmd: Option<String>,
    /// The measured forward speed column [m/s] [default: v].
    #[arg(long, value_name = "NAME")]
    v: Option<String>,
    /// The measured yaw rate column [rad/s] [default: w].
    #[arg(long, value_name = "NAME")]
    w: Option<String>,
    /// Write the `[robot]` section here (a preset fragment) instead of to standard output.
    #[arg(long, value_name = "FILE.toml")]
    out: Option<PathBuf>,
}

impl Args {
    /// Fits the log; the table on standard error, the section to `--out` or standard output.
    pub fn run(&self) -> Result<()> {
        let log = self.log.as_path();
        let columns = &covtune_core::fit::Columns {
            t: self.t.clone(),
            v_cmd: self.v_cmd.clone(),
            w_cmd: self.w_cmd.clone(),
            v: self.v.clone(),
            w: self.w.clone(),
        };
        let out = self.out.as_deref();
        use covtune_core::fit;
        let data = fit::Log::load(log, columns)?;
        let f = fit::fit(&data, log)?;
        let limit = |x: Option<f64>, seen: f64| match x {
            Some(x) => format!("{x:.4} (reached)"),
            None => format!(">= {seen:.4} (not reached)"),
        };
        eprintln!(
            "fitted {} samples every {:.4} s from {}",
            f.samples,
            f.dt,
            log.display()
        );
        eprintln!("{:<14} {:>22}  unit", "parameter", "value");
        eprintln!(
            "{:<14} {:>22}  s",
            "cmd_latency",
            format!("{:.4}", f.latency)
        );
        for (name, c, unit) in [("v", &f.v, "m/s"), ("w", &f.w, "rad/s")] {
            let (tau, vel, acc) = if name == "v" {
                ("tau_v", "max_vel", "max_acc")
            } else {
                ("tau_w", "max_ang_vel", "max_ang_acc")
            };
            eprintln!("{tau:<14} {:>22}  s", format!("{:.4}", c.tau));
            eprintln!("{vel:<14} {:>22}  {unit}", limit(c.max_vel, c.largest_vel));
            eprintln!(
                "{acc:<14} {:>22}  {unit}/s",
                limit(c.max_acc, c.largest_acc)
            );
            eprintln!(
                "{:<14} {:>22}  R2 {:.4}, replay RMS {:.4} {unit}, {} steps at the acceleration limit",
                format!("fit of {name}"),
                "",
                c.r2,
                c.replay_rms,
                c.limited_steps
            );
        }
        let section = f.robot_section(&log.display().to_string());
        match out {
            Some(path) => {
                write_text(path, &section)?;
                eprintln!("wrote {}", path.display());
            }
            None => print!("{section}"),
        }
        Ok(())
    }
}
