//! `covtune bench`: the wall-clock speed of the core on whole runs, and of a sweep.

use anyhow::Result;

use covtune_core::sweep::{self, Axis, Grid, Shard};

use covtune_core::threads::Threads;

use super::{Input, ThreadsArg};

/// Options of `covtune bench`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: Input,
    /// Number of timed runs.
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Also time a sweep of this many runs of the preset on every core (as `covtune sweep`
    /// runs them) and report its throughput in runs per second.
    #[arg(long, value_name = "N")]
    sweep: Option<usize>,
    #[command(flatten)]
    threads: ThreadsArg,
}

impl Args {
    /// Times the runs, then the sweep if asked.
    pub fn run(&self) -> Result<()> {
        // The metrics of a run use the pool too, so it is sized before the first.
        let threads = self.threads.start()?;
        self.runs(&threads)?;
        match self.sweep {
            Some(n) => self.sweep(n, &threads),
            None => Ok(()),
        }
    }

    /// Times `runs` whole runs: map and plan, simulation, metrics (alone, and with what the
    /// runs of a sweep share, worked out once beforehand as a sweep does); prints their
    /// medians.
    fn runs(&self, threads: &Threads) -> Result<()> {
        let (mut setup_times, mut run_times, mut metric_times, mut shared_times) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        // The metrics' cost where every core runs a point of a sweep: on one thread.
        let mut one_thread_times = Vec::new();
        let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
        let mut simulated = 0.0;
        // Controller ticks that computed a command (MPPI's cycles: its cost).
        let mut ticks = 0;
        let mut name = String::new();
        for _ in 0..self.runs.max(1) {
            let start = std::time::Instant::now();
            let setup = self.input.setup()?;
            setup_times.push(start.elapsed().as_secs_f64());
            let start = std::time::Instant::now();
            let trace = setup.run(&mut |_| {});
            run_times.push(start.elapsed().as_secs_f64());
            let start = std::time::Instant::now();
            let metrics = setup.metrics(&trace);
            metric_times.push(start.elapsed().as_secs_f64());
            std::hint::black_box(metrics);
            let shared = setup.shared_metrics();
            let start = std::time::Instant::now();
            let metrics = setup.metrics_shared(&trace, &shared);
            shared_times.push(start.elapsed().as_secs_f64());
            std::hint::black_box(metrics);
            let start = std::time::Instant::now();
            let metrics = one_thread.install(|| setup.metrics_shared(&trace, &shared));
            one_thread_times.push(start.elapsed().as_secs_f64());
            std::hint::black_box(metrics);
            simulated = trace.end_s;
            ticks = trace.ticks.len();
            name = setup.preset.name();
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let setup_median = median(&mut setup_times);
        let run_median = median(&mut run_times);
        let metrics_median = median(&mut metric_times);
        let shared_median = median(&mut shared_times);
        let one_thread_median = median(&mut one_thread_times);
        println!(
            "{name}: {} runs on {threads}; map + plan: median {setup_median:.4} s; simulation of {simulated:.1} s: min {:.4} s, median {run_median:.4} s, max {:.4} s wall time ({:.0}x real time; {ticks} controller ticks, {:.3} ms of simulation each); metrics: median {metrics_median:.4} s ({:.0} % of the simulation), in a sweep (what its runs share worked out once) {shared_median:.4} s ({:.0} %), and so on one thread (a sweep's runs use every core) {one_thread_median:.4} s ({:.0} %)",
            run_times.len(),
            run_times[0],
            run_times[run_times.len() - 1],
            simulated / run_median,
            1e3 * run_median / ticks.max(1) as f64,
            100.0 * metrics_median / run_median,
            100.0 * shared_median / run_median,
            100.0 * one_thread_median / run_median
        );
        Ok(())
    }

    /// `--sweep N`: `n` runs of the preset (a grid of `n` equal points) on every core; their
    /// throughput.
    fn sweep(&self, n: usize, threads: &Threads) -> Result<()> {
        let base = self.input.preset.load()?;
        // A key every run reads, at the preset's own value at every point.
        let t = base.settings.run.sim.max_time;
        let grid = Grid::new(vec![Axis::parse(&format!(
            "sim.max_time={t}:{t}:{}",
            n.max(1)
        ))?])?;
        let start = std::time::Instant::now();
        let results = sweep::run(
            &base,
            self.input.path.as_deref(),
            &grid,
            Shard::ALL,
            &|_, _| {},
        )?;
        let elapsed = start.elapsed().as_secs_f64();
        println!(
            "sweep of {} runs of {} on {threads}: {elapsed:.2} s wall time, {:.1} runs per second",
            results.len(),
            base.name(),
            results.len() as f64 / elapsed
        );
        Ok(())
    }
}
