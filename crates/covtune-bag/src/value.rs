//! Decoded messages as a dynamic tree, and field paths into it (`twist.twist.angular.z`,
//! `velocity[0]`, `transforms[0].transform.translation.x`).

use std::fmt;
use std::sync::Arc;

/// A time or duration as two integers, as ROS keeps it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RosTime {
    /// Whole seconds \[s\] (ROS 1 `secs`, ROS 2 `sec`).
    pub sec: i64,
    /// Nanoseconds \[ns\], 0..1e9 for a time (ROS 1 `nsecs`, ROS 2 `nanosec`).
    pub nsec: i64,
}

impl RosTime {
    /// Seconds as a float \[s\].
    pub fn as_secs_f64(self) -> f64 {
        self.sec as f64 + self.nsec as f64 * 1e-9
    }

    /// Nanoseconds in total \[ns\] (saturating).
    pub fn as_nanos(self) -> i128 {
        i128::from(self.sec) * 1_000_000_000 + i128::from(self.nsec)
    }
}

/// A decoded value: a message, a field of one, or an element of an array.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `bool`.
    Bool(bool),
    /// A signed integer (`int8` .. `int64`).
    Int(i64),
    /// An unsigned integer (`uint8` .. `uint64`).
    UInt(u64),
    /// A float (`float32` is widened exactly).
    Float(f64),
    /// A string (invalid UTF-8 replaced by U+FFFD).
    String(String),
    /// ROS 1 `time`.
    Time(RosTime),
    /// ROS 1 `duration`.
    Duration(RosTime),
    /// An array of `uint8` (images, point clouds: kept compact).
    Bytes(Vec<u8>),
    /// Any other array.
    Array(Vec<Value>),
    /// A message.
    Struct(Struct),
}

/// A decoded message: its type and its fields in wire order.
#[derive(Clone, Debug, PartialEq)]
pub struct Struct {
    /// The type, `pkg/Type`.
    pub type_name: Arc<str>,
    /// `(name, value)` of each field.
    pub fields: Vec<(Arc<str>, Value)>,
}

impl Struct {
    /// The field called `name`.
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.fields
            .iter()
            .find(|(n, _)| &**n == name)
            .map(|(_, v)| v)
    }
}

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PathSeg {
    /// `.name`: a field of a message.
    Field(String),
    /// `[i]`: an element of an array.
    Index(usize),
}

impl fmt::Display for PathSeg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PathSeg::Field(n) => write!(f, ".{n}"),
            PathSeg::Index(i) => write!(f, "[{i}]"),
        }
    }
}

/// A field path that is not `name(.name|[i])*`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("field path {path:?}, at character {at}: {expected}")]
pub struct PathError {
    /// The path as given.
    pub path: String,
    /// 0-based character position of the problem.
    pub at: usize,
    /// What was expected there.
    pub expected: &'static str,
}

/// Parses a field path below a message, e.g. `twist.twist.angular.z`, `velocity[0]` or
/// `transforms[0].transform.translation.x`. A leading `.` is allowed; an empty path is the
/// message itself.
pub fn parse_path(path: &str) -> Result<Vec<PathSeg>, PathError> {
    let err = |at: usize, expected| PathError {
        path: path.to_string(),
        at,
        expected,
    };
    let b = path.as_bytes();
    let mut segs = Vec::new();
    let mut i = 0;
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    while i < b.len() {
        match b[i] {
            b'[' => {
                let start = i + 1;
                let mut j = start;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                if j == start || j >= b.len() || b[j] != b']' {
                    return Err(err(i, "`[` then an index (digits) then `]`"));
                }
                let n = path[start..j]
                    .parse()
                    .map_err(|_| err(start, "an index that fits in usize"))?;
                segs.push(PathSeg::Index(n));
                i = j + 1;
            }
            b'.' if i + 1 < b.len() && ident(b[i + 1]) => i += 1,
            c if ident(c) && (i == 0 || b[i - 1] == b'.') => {
                let start = i;
                while i < b.len() && ident(b[i]) {
                    i += 1;
                }
                segs.push(PathSeg::Field(path[start..i].to_string()));
            }
            _ => return Err(err(i, "a field name after `.`, or `[index]`")),
        }
    }
    Ok(segs)
}

/// Formats a path back to text (`a.b[0].c`).
pub fn format_path(segs: &[PathSeg]) -> String {
    let mut s = String::new();
    for (k, seg) in segs.iter().enumerate() {
        match seg {
            PathSeg::Field(n) if k == 0 => s.push_str(n),
            other => s.push_str(&other.to_string()),
        }
    }
    s
}

impl Value {
    /// The number this value reads as: integers, floats, booleans (0/1), a time or duration
    /// in seconds \[s\] (ROS 1 `time`, or a ROS 2 `builtin_interfaces/Time`/`Duration`
    /// message). `None` for strings, arrays and other messages.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            Value::Int(i) => Some(*i as f64),
            Value::UInt(u) => Some(*u as f64),
            Value::Float(f) => Some(*f),
            Value::Time(t) | Value::Duration(t) => Some(t.as_secs_f64()),
            Value::Struct(s) => s.as_ros_time().map(RosTime::as_secs_f64),
            _ => None,
        }
    }

    /// The time this value holds: a ROS 1 `time`/`duration`, or a ROS 2
    /// `builtin_interfaces/Time`/`Duration` message.
    pub fn as_ros_time(&self) -> Option<RosTime> {
        match self {
            Value::Time(t) | Value::Duration(t) => Some(*t),
            Value::Struct(s) => s.as_ros_time(),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// The message, if this is one.
    pub fn as_struct(&self) -> Option<&Struct> {
        match self {
            Value::Struct(s) => Some(s),
            _ => None,
        }
    }

    /// The field `name` of a message. On a ROS 1 `time`/`duration`, `secs`/`sec` and
    /// `nsecs`/`nanosec` give its two integers.
    pub fn field(&self, name: &str) -> Option<Value> {
        match self {
            Value::Struct(s) => s.get(name).cloned(),
            Value::Time(t) | Value::Duration(t) => match name {
                "secs" | "sec" => Some(Value::Int(t.sec)),
                "nsecs" | "nanosec" => Some(Value::Int(t.nsec)),
                _ => None,
            },
            _ => None,
        }
    }

    /// The length of an array (`None` if this is not one).
    pub fn array_len(&self) -> Option<usize> {
        match self {
            Value::Array(a) => Some(a.len()),
            Value::Bytes(b) => Some(b.len()),
            _ => None,
        }
    }

    /// Element `i` of an array.
    pub fn index(&self, i: usize) -> Option<Value> {
        match self {
            Value::Array(a) => a.get(i).cloned(),
            Value::Bytes(b) => b.get(i).map(|&x| Value::UInt(u64::from(x))),
            _ => None,
        }
    }

    /// Follows a path from this value: `None` where a step does not exist.
    pub fn get(&self, path: &[PathSeg]) -> Option<Value> {
        let mut cur = self;
        for (k, seg) in path.iter().enumerate() {
            cur = match (seg, cur) {
                (PathSeg::Field(n), Value::Struct(s)) => s.get(n)?,
                (PathSeg::Index(i), Value::Array(a)) => a.get(*i)?,
                // Into a ROS 1 time or a uint8[]: the value is made, not borrowed.
                _ => {
                    let mut owned = match seg {
                        PathSeg::Field(n) => cur.field(n)?,
                        PathSeg::Index(i) => cur.index(*i)?,
                    };
                    for seg in &path[k + 1..] {
                        owned = match seg {
                            PathSeg::Field(n) => owned.field(n)?,
                            PathSeg::Index(i) => owned.index(*i)?,
                        };
                    }
                    return Some(owned);
                }
            };
        }
        Some(cur.clone())
    }

    /// Follows a path by reference where each step is a message field or an array element
    /// (faster than [`Value::get`]; `None` also for steps into a ROS 1 `time` or `uint8[]`).
    pub fn get_ref(&self, path: &[PathSeg]) -> Option<&Value> {
        let mut cur = self;
        for seg in path {
            cur = match (seg, cur) {
                (PathSeg::Field(n), Value::Struct(s)) => s.get(n)?,
                (PathSeg::Index(i), Value::Array(a)) => a.get(*i)?,
                _ => return None,
            };
        }
        Some(cur)
    }
}

impl Struct {
    fn as_ros_time(&self) -> Option<RosTime> {
        match &*self.type_name {
            "builtin_interfaces/Time" | "builtin_interfaces/Duration" => {
                let sec = self.get("sec")?.as_i64()?;
                let nsec = self.get("nanosec")?.as_i64()?;
                Some(RosTime { sec, nsec })
            }
            _ => None,
        }
    }
}

impl Value {
    fn as_i64(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            Value::UInt(u) => i64::try_from(*u).ok(),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_fields_and_indices() {
        assert_eq!(
            parse_path("transforms[0].transform.translation.x").unwrap(),
            vec![
                PathSeg::Field("transforms".into()),
                PathSeg::Index(0),
                PathSeg::Field("transform".into()),
                PathSeg::Field("translation".into()),
                PathSeg::Field("x".into()),
            ]
        );
        assert_eq!(
            parse_path(".velocity[12]").unwrap(),
            vec![PathSeg::Field("velocity".into()), PathSeg::Index(12)]
        );
        assert_eq!(parse_path("").unwrap(), vec![]);
    }

    #[test]
    fn malformed_paths_are_errors_with_a_position() {
        for (p, at) in [
            ("a..b", 1),
            ("a[x]", 1),
            ("a[1", 1),
            ("a b", 1),
            ("a[1]b", 4),
        ] {
            let e = parse_path(p).unwrap_err();
            assert_eq!(e.at, at, "{p}: {e}");
        }
    }

    #[test]
    fn path_formats_back_to_text() {
        let p = parse_path("a[3].b.c[0]").unwrap();
        assert_eq!(format_path(&p), "a[3].b.c[0]");
    }

    #[test]
    fn booleans_times_and_ros2_time_messages_read_as_numbers() {
        assert_eq!(Value::Bool(true).as_f64(), Some(1.0));
        assert_eq!(Value::Bool(false).as_f64(), Some(0.0));
        let t = Value::Time(RosTime {
            sec: 3,
            nsec: 500_000_000,
        });
        assert_eq!(t.as_f64(), Some(3.5));
        assert_eq!(t.field("nsecs"), Some(Value::Int(500_000_000)));
        let ros2 = Value::Struct(Struct {
            type_name: "builtin_interfaces/Time".into(),
            fields: vec![
                ("sec".into(), Value::Int(-2)),
                ("nanosec".into(), Value::UInt(250_000_000)),
            ],
        });
        assert_eq!(ros2.as_f64(), Some(-1.75));
        assert_eq!(Value::String("x".into()).as_f64(), None);
    }
}
