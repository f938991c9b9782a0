//! `covtune sweep`: a grid of settings run on every core, one CSV row per point.

use std::path::PathBuf;

use anyhow::{Context as _, Result};

use covtune_core::atomic::write_text;
use covtune_core::metrics::MetricKey;
use covtune_core::sweep::{self, Axis, Grid, Shard};

use super::{Input, ThreadsArg, progress};

/// Options of `covtune sweep`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: Input,
    /// A key and its values: SECTION.KEY=LO:HI:N (N values from LO to HI), or
    /// SECTION.KEY=LO:HI:N:log (evenly in the logarithm). Repeat for a 2-D (or larger)
    /// grid of every combination.
    #[arg(long = "vary", required = true, value_name = "KEY=LO:HI:N[:log]")]
    vary: Vec<String>,
    /// The CSV to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Print the best point by this metric: the smallest, or with `:max` the largest.
    #[arg(long, value_name = "METRIC[:max]")]
    objective: Option<String>,
    /// Draw the objective over the grid as a PNG: a curve for one key, a heatmap for two.
    #[arg(long, value_name = "FILE.png", requires = "objective")]
    plot: Option<PathBuf>,
    /// Run only one shard of the grid: K/N (the points numbered K modulo N, K from 0), or
    /// `auto` (from a Slurm job array's or a Kubernetes Indexed Job's environment).
    /// `covtune merge` joins the shards' CSVs.
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    #[command(flatten)]
    threads: ThreadsArg,
}

impl Args {
    /// Runs the grid (or its shard) and writes the CSV; the best point and its plot if asked.
    pub fn run(&self) -> Result<()> {
        let args = self;
        let threads = args.threads.start()?;
        let path_file = self.input.path.as_deref();
        let base = self.input.preset.load()?;
        let axes = args
            .vary
            .iter()
            .map(|text| Axis::parse(text))
            .collect::<Result<Vec<_>, _>>()?;
        let grid = Grid::new(axes)?;
        let shard = match args.shard.as_deref() {
            None => Shard::ALL,
            Some("auto") => Shard::from_env(|name| std::env::var(name).ok())?,
            Some(text) => Shard::parse(text)?,
        };
        // An unknown objective is an error before the runs, not after.
        let objective = match args.objective.as_deref() {
            None => None,
            Some(text) => {
                let (key, maximise) = match text.strip_suffix(":max") {
                    Some(key) => (key, true),
                    None => (text, false),
                };
                let key = key
                    .parse::<MetricKey>()
                    .with_context(|| format!("--objective {text}"))?;
                Some((key, maximise))
            }
        };
        let points = shard.points(grid.len()).count();
        eprintln!(
            "sweep of {} ({} points{}) on {threads}",
            base.name(),
            grid.len(),
            if shard == Shard::ALL {
                String::new()
            } else {
                format!("; shard {}/{}: {points} of them", shard.index, shard.count)
            },
        );
        let bar = progress(points as u64, "points");
        let results = sweep::run(&base, path_file, &grid, shard, &|done, _| {
            bar.set_position(done as u64);
        })?;
        bar.finish_and_clear();
        write_text(&args.out, &sweep::csv(&grid, &results))
            .with_context(|| format!("writing {}", args.out.display()))?;
        println!("wrote {} rows to {}", results.len(), args.out.display());
        if let Some((key, maximise)) = objective {
            match sweep::best(&results, key, maximise) {
                Some(index) => {
                    let result = results
                        .iter()
                        .find(|r| r.index == index)
                        .context("the best point is among the results")?;
                    let info = key.info();
                    println!(
                        "best by {key} ({}): point {index}: {} -> {} {}",
                        if maximise { "largest" } else { "smallest" },
                        grid.describe(index),
                        info.of(&result.metrics).text(),
                        info.unit
                    );
                }
                None => println!("best by {key}: no point (every run diverged or gave no value)"),
            }
            if let Some(path) = &args.plot {
                crate::plot::sweep_png(path, &grid, &results, key)?;
                println!("wrote the plot to {}", path.display());
            }
        }
        Ok(())
    }
}
