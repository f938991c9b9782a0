//! `covtune bag`: what a robot's log holds, so that a user finds the topics and fields to name
//! in `fit-plant`.

use std::path::PathBuf;

use anyhow::Result;

/// Options of `covtune bag`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: BagCommand,
}

#[derive(clap::Subcommand)]
enum BagCommand {
    /// Topics, their types, message counts and rates, the bag's start, end and duration
    /// (as `rosbag info` / `ros2 bag info` print them); a ROS 1 bag (`.bag`), a ROS 2 bag
    /// folder or `.db3`, or an MCAP file.
    Info {
        /// The bag: a `.bag` file, a ROS 2 bag folder (with `metadata.yaml`), a `.db3` or an
        /// `.mcap` file.
        #[arg(value_name = "FILE")]
        file: PathBuf,
    },
}

impl Args {
    /// Prints what was asked.
    pub fn run(&self) -> Result<()> {
        match &self.command {
            BagCommand::Info { file } => {
                let bag = covtune_bag::Bag::open(file)?;
                print!("{}", bag.info());
                Ok(())
            }
        }
    }
}
