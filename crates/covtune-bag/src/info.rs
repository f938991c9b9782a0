//! A bag's summary, printed like `rosbag info` / `ros2 bag info`.

use std::fmt;
use std::path::PathBuf;

use crate::{Bag, TopicInfo};

/// The container format of a bag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A ROS 1 bag (`.bag`, format 2.0).
    Ros1,
    /// An MCAP file.
    Mcap,
    /// A ROS 2 bag stored in SQLite (`.db3` files, with or without their folder).
    Ros2Sqlite,
    /// A ROS 2 bag folder of MCAP files.
    Ros2Mcap,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Ros1 => "ROS 1 bag",
            Format::Mcap => "MCAP",
            Format::Ros2Sqlite => "ROS 2 bag (sqlite3)",
            Format::Ros2Mcap => "ROS 2 bag (mcap)",
        })
    }
}

/// A bag's summary: what `rosbag info` / `ros2 bag info` print.
#[derive(Clone, Debug, PartialEq)]
pub struct BagInfo {
    /// The path the bag was opened from.
    pub path: PathBuf,
    /// Its container format.
    pub format: Format,
    /// Storage details: chunks and their compression, files, summary.
    pub storage: String,
    /// Record time of the first message \[ns\], `None` without messages.
    pub start_ns: Option<u64>,
    /// Record time of the last message \[ns\], `None` without messages.
    pub end_ns: Option<u64>,
    /// Number of messages on all topics.
    pub message_count: u64,
    /// Where reading stopped in a file cut short, and how far it got.
    pub truncated: Option<String>,
    /// The topics, sorted by name.
    pub topics: Vec<TopicInfo>,
}

impl BagInfo {
    pub(crate) fn new(bag: &Bag) -> BagInfo {
        let topics = bag.topics().to_vec();
        BagInfo {
            path: bag.path().to_path_buf(),
            format: bag.format(),
            storage: bag.detail().to_string(),
            start_ns: topics.iter().filter_map(|t| t.first_ns).min(),
            end_ns: topics.iter().filter_map(|t| t.last_ns).max(),
            message_count: topics.iter().map(|t| t.count).sum(),
            truncated: bag.truncated().map(String::from),
            topics,
        }
    }

    /// From the first to the last message \[s\]; 0 without messages.
    pub fn duration_s(&self) -> f64 {
        match (self.start_ns, self.end_ns) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        }
    }
}

/// Times after 2001-09-09 (1e9 s) look like wall-clock time; earlier ones like a simulated
/// clock (Gazebo's starts at 0).
const WALL_TIME_FROM_NS: u64 = 1_000_000_000 * 1_000_000_000;

/// `123.456789 s`, with the UTC date and time when it looks like wall time.
pub(crate) fn format_time(ns: u64) -> String {
    let s = ns as f64 * 1e-9;
    if ns < WALL_TIME_FROM_NS {
        return format!("{s:.6} s");
    }
    let secs = ns / 1_000_000_000;
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    let rem = secs % 86_400;
    format!(
        "{s:.6} s ({y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{:03} UTC)",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        ns % 1_000_000_000 / 1_000_000
    )
}

/// Days since 1970-01-01 to (year, month, day), after Howard Hinnant's `civil_from_days`.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

impl fmt::Display for BagInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "path:        {}", self.path.display())?;
        writeln!(f, "format:      {} ({})", self.format, self.storage)?;
        if let Some(t) = &self.truncated {
            writeln!(f, "truncated:   {t}")?;
        }
        writeln!(f, "duration:    {:.3} s", self.duration_s())?;
        if let (Some(a), Some(b)) = (self.start_ns, self.end_ns) {
            writeln!(f, "start:       {}", format_time(a))?;
            writeln!(f, "end:         {}", format_time(b))?;
        }
        writeln!(f, "messages:    {}", self.message_count)?;
        let name_w = self.topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
        let type_w = self
            .topics
            .iter()
            .map(|t| t.type_name.len())
            .max()
            .unwrap_or(0);
        let count_w = self
            .topics
            .iter()
            .map(|t| t.count.to_string().len())
            .max()
            .unwrap_or(0);
        writeln!(f, "topics:      {}", self.topics.len())?;
        for t in &self.topics {
            let rate = match t.mean_rate_hz() {
                Some(r) => format!("{r:8.2} Hz"),
                None => format!("{:>8} Hz", "-"),
            };
            writeln!(
                f,
                "  {:name_w$}  {:type_w$}  {:>count_w$} msgs  {rate}  {}  definition: {}",
                t.name, t.type_name, t.count, t.encoding, t.definition
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_time_prints_as_seconds_and_wall_time_with_its_date() {
        assert_eq!(format_time(112_540_000_000), "112.540000 s");
        // 2021-03-04 05:06:07.089 UTC = 1614834367 s.
        assert_eq!(
            format_time(1_614_834_367_089_000_000),
            "1614834367.089000 s (2021-03-04 05:06:07.089 UTC)"
        );
    }

    #[test]
    fn civil_dates_cross_leap_years() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(19_782), (2024, 2, 29));
    }
}
