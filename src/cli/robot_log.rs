//! A robot's log read for `fit-plant`: a bag (ROS 1, ROS 2
//! SQLite or MCAP, through covtune-bag) or a CSV, turned into the plain series the core takes.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use clap::ValueEnum;

use covtune_bag::{Bag, Stamp};
use covtune_core::fit::Samples;

/// Which time each message is put at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum StampChoice {
    /// `header.stamp` for messages that have a header, the record time for those that do not
    /// (`geometry_msgs/Twist`).
    #[default]
    Auto,
    /// The record time: when the recorder received each message (one clock for all topics).
    Record,
    /// `header.stamp` (an error for a topic without a header).
    Header,
}

/// A log file: a bag, or a CSV (by its extension).
pub enum LogFile {
    /// A ROS 1 bag, a ROS 2 bag (folder or `.db3`) or an MCAP file.
    Bag(Box<Bag>),
    /// A CSV with a header.
    Csv(PathBuf),
}

impl LogFile {
    /// Opens `path`: a `.csv` file as a CSV, anything else as a bag (its format told by its
    /// content).
    pub fn open(path: &Path) -> Result<LogFile> {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        {
            return Ok(LogFile::Csv(path.to_owned()));
        }
        let bag = Bag::open(path)?;
        if let Some(cut) = bag.truncated() {
            eprintln!("note: {}: the file is cut short: {cut}", path.display());
        }
        Ok(LogFile::Bag(Box::new(bag)))
    }
}

/// Whether `topic`'s messages have a `header` (from the bag's definition).
pub fn has_header(bag: &Bag, topic: &str) -> Result<bool> {
    let schema = bag.schema(topic)?;
    Ok(schema
        .types
        .first()
        .is_some_and(|t| t.fields.iter().any(|f| &*f.name == "header")))
}

/// The stamp for `topic` by `choice`.
pub fn stamp_for(bag: &Bag, topic: &str, choice: StampChoice) -> Result<Stamp> {
    Ok(match choice {
        StampChoice::Record => Stamp::Record,
        StampChoice::Header => Stamp::Header,
        StampChoice::Auto => {
            if has_header(bag, topic)? {
                Stamp::Header
            } else {
                Stamp::Record
            }
        }
    })
}

/// The topic of a field spec (`/cmd_vel.linear.x` -> `/cmd_vel`).
pub fn topic_of(spec: &str) -> &str {
    spec.find(['.', '[']).map_or(spec, |cut| &spec[..cut])
}

/// One numeric field of a bag as samples, at the stamp `choice` gives its topic; and that
/// stamp.
pub fn series(bag: &Bag, spec: &str, choice: StampChoice) -> Result<(Samples, Stamp)> {
    let stamp = stamp_for(bag, topic_of(spec), choice)?;
    let s = bag.series(spec, stamp)?;
    Ok((s.t.into_iter().zip(s.v).collect(), stamp))
}

/// The words for a stamp, for reports.
pub fn stamp_words(stamp: Stamp) -> &'static str {
    match stamp {
        Stamp::Record => "record times",
        Stamp::Header => "header stamps",
    }
}

/// The fields of a velocity topic's forward speed and yaw rate, by its type: a command
/// (`geometry_msgs/Twist` or `TwistStamped`) or a measurement (`nav_msgs/Odometry`, or a
/// twist).
pub fn twist_fields(bag: &Bag, topic: &str, option: &str) -> Result<(String, String)> {
    let info = bag.topic(topic)?;
    let prefix = match info.type_name.as_str() {
        "geometry_msgs/Twist" => "",
        "geometry_msgs/TwistStamped" => "twist.",
        "nav_msgs/Odometry" | "geometry_msgs/TwistWithCovarianceStamped" => "twist.twist.",
        other => bail!(
            "{}: topic {topic} is {other}, not a Twist, TwistStamped or Odometry: name the \
             fields with {option} (e.g. `{topic}.some.field`)",
            bag.path().display()
        ),
    };
    Ok((
        format!("{topic}.{prefix}linear.x"),
        format!("{topic}.{prefix}angular.z"),
    ))
}

/// The median of `record time - header stamp` of `topic` \[s\]: how late its messages reached
/// the recorder; `None` without a header.
pub fn stamp_delay(bag: &Bag, topic: &str) -> Result<Option<f64>> {
    if !has_header(bag, topic)? {
        return Ok(None);
    }
    let s = bag
        .series(&format!("{topic}.header.stamp"), Stamp::Record)
        .with_context(|| format!("reading the stamps of {topic}"))?;
    let mut d: Vec<f64> = s.t.iter().zip(&s.v).map(|(r, h)| r - h).collect();
    if d.is_empty() {
        return Ok(None);
    }
    d.sort_by(f64::total_cmp);
    Ok(Some(d[d.len() / 2]))
}

/// The left and right wheel joints of a `sensor_msgs/JointState` topic: the indices of the
/// names with `left` and `right` in them, from its first message.
pub fn wheel_joints(bag: &Bag, topic: &str) -> Result<(usize, usize, String, String)> {
    let first = bag
        .messages(topic)?
        .next()
        .transpose()?
        .with_context(|| format!("{}: topic {topic} has no messages", bag.path().display()))?;
    let names: Vec<String> = match first.value.as_struct().and_then(|s| s.get("name")) {
        Some(covtune_bag::Value::Array(items)) => items
            .iter()
            .map(|v| v.as_str().unwrap_or("").to_owned())
            .collect(),
        _ => bail!(
            "{}: topic {topic} has no `name` array: is it a sensor_msgs/JointState?",
            bag.path().display()
        ),
    };
    let find = |side: &str| {
        names
            .iter()
            .position(|n| n.to_ascii_lowercase().contains(side))
    };
    match (find("left"), find("right")) {
        (Some(l), Some(r)) if l != r => Ok((l, r, names[l].clone(), names[r].clone())),
        _ => bail!(
            "{}: topic {topic}'s joints are {names:?}: none is named left and right; give the \
             wheel separation with --wheel-separation instead",
            bag.path().display()
        ),
    }
}
