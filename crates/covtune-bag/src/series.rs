//! Numeric series out of a bag: one field of every message of a topic, over time.
//!
//! A field is named `/topic.path`: `/cmd_vel.linear.x`, `/odom.twist.twist.angular.z`,
//! `/wheel_states.velocity[0]`, `/tf.transforms[0].transform.translation.x`. The path is
//! checked against the topic's definition before any message is read, so a misspelt field is
//! one error that lists the fields at that level.

use crate::schema::{ArrayLen, ElemType, Primitive, Schema};
use crate::value::{PathSeg, Value, format_path, parse_path};
use crate::{Bag, BagError, Message};

/// Which time a sample is put at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stamp {
    /// The record time: when the recorder received the message.
    Record,
    /// The message's own `header.stamp` (an error for a type without one).
    Header,
}

/// One numeric field over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Sample times \[s\] (record times or header stamps), in record-time order.
    pub t: Vec<f64>,
    /// Sample values, in the field's unit (booleans as 0/1, times in \[s\]).
    pub v: Vec<f64>,
}

/// Splits `/topic.field[0].x` into the topic and the field path.
pub(crate) fn split_spec(spec: &str) -> Result<(&str, Vec<PathSeg>), BagError> {
    let cut = spec.find(['.', '[']).ok_or_else(|| BagError::Spec {
        spec: spec.to_string(),
        what: "expected `/topic.field`, e.g. `/cmd_vel.linear.x`".into(),
    })?;
    let (topic, path) = spec.split_at(cut);
    let path = path.strip_prefix('.').unwrap_or(path);
    let segs = parse_path(path).map_err(|e| BagError::Spec {
        spec: spec.to_string(),
        what: e.to_string(),
    })?;
    if topic.is_empty() || segs.is_empty() {
        return Err(BagError::Spec {
            spec: spec.to_string(),
            what: "expected `/topic.field`, e.g. `/cmd_vel.linear.x`".into(),
        });
    }
    Ok((topic, segs))
}

/// Where a path walk through a schema stands.
#[derive(Clone, Copy)]
enum At {
    Type(usize),
    Prim(Primitive),
    /// A ROS 1 time's `secs`/`nsecs`.
    TimePart,
    Array(ElemType, ArrayLen),
}

fn describe(schema: &Schema, at: At) -> String {
    match at {
        At::Type(t) => schema.types[t].name.to_string(),
        At::Prim(p) => p.name().to_string(),
        At::TimePart => "int64".to_string(),
        At::Array(e, len) => {
            let inner = match e {
                ElemType::Primitive(p) => p.name().to_string(),
                ElemType::Message(t) => schema.types[t].name.to_string(),
            };
            match len {
                ArrayLen::Fixed(n) => format!("{inner}[{n}]"),
                ArrayLen::Dynamic => format!("{inner}[]"),
            }
        }
    }
}

fn fields_of(schema: &Schema, t: usize) -> String {
    let fields = &schema.types[t].fields;
    if fields.is_empty() {
        return "no fields".into();
    }
    fields
        .iter()
        .map(|f| {
            let at = match (f.array, f.elem) {
                (Some(len), e) => At::Array(e, len),
                (None, ElemType::Message(m)) => At::Type(m),
                (None, ElemType::Primitive(p)) => At::Prim(p),
            };
            format!("{} ({})", f.name, describe(schema, at))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn of_elem(e: ElemType) -> At {
    match e {
        ElemType::Message(m) => At::Type(m),
        ElemType::Primitive(p) => At::Prim(p),
    }
}

/// Checks that `segs` names a number in `schema`; the error says what is wrong and what the
/// type has at the level where it went wrong.
pub(crate) fn check_numeric_path(schema: &Schema, segs: &[PathSeg]) -> Result<(), String> {
    let mut at = At::Type(0);
    for (k, seg) in segs.iter().enumerate() {
        let here = if k == 0 {
            format!("the message ({})", schema.types[0].name)
        } else {
            format!("`{}` ({})", format_path(&segs[..k]), describe(schema, at))
        };
        at = match (seg, at) {
            (PathSeg::Field(n), At::Type(t)) => {
                let f = schema.types[t]
                    .fields
                    .iter()
                    .find(|f| &*f.name == n)
                    .ok_or_else(|| {
                        format!("no field `{n}` in {here}; it has: {}", fields_of(schema, t))
                    })?;
                match f.array {
                    Some(len) => At::Array(f.elem, len),
                    None => of_elem(f.elem),
                }
            }
            (PathSeg::Field(n), At::Prim(Primitive::Time | Primitive::Duration))
                if matches!(n.as_str(), "secs" | "sec" | "nsecs" | "nanosec") =>
            {
                At::TimePart
            }
            (PathSeg::Index(i), At::Array(e, len)) => {
                if let ArrayLen::Fixed(n) = len
                    && *i >= n
                {
                    return Err(format!(
                        "index {i} past the end of {here}, which always has {n} elements"
                    ));
                }
                of_elem(e)
            }
            (PathSeg::Index(_), _) => return Err(format!("{here} is not an array")),
            (PathSeg::Field(n), At::Array(..)) => {
                return Err(format!(
                    "{here} is an array: index it (`{}[0].{n}`)",
                    format_path(&segs[..k])
                ));
            }
            (PathSeg::Field(n), _) => return Err(format!("no field `{n}` in {here}")),
        };
    }
    let numeric = match at {
        At::Prim(Primitive::String) => false,
        At::Prim(_) | At::TimePart => true,
        At::Type(t) => matches!(
            &*schema.types[t].name,
            "builtin_interfaces/Time" | "builtin_interfaces/Duration"
        ),
        At::Array(..) => false,
    };
    if !numeric {
        let what = match at {
            At::Type(t) => format!("a message, not a number; it has: {}", fields_of(schema, t)),
            other => format!("{}, not a number", describe(schema, other)),
        };
        return Err(format!("`{}` is {what}", format_path(segs)));
    }
    Ok(())
}

/// Why `segs` does not resolve in `value`: the step that fails (an index past an array's end).
fn diagnose(value: &Value, segs: &[PathSeg]) -> String {
    for k in 0..segs.len() {
        if value.get(&segs[..=k]).is_none() {
            let prefix = format_path(&segs[..k]);
            return match (&segs[k], value.get(&segs[..k])) {
                (PathSeg::Index(i), Some(arr)) => format!(
                    "`{prefix}` has {} elements: index {i} is past its end",
                    arr.array_len().unwrap_or(0)
                ),
                _ => format!("`{}` is not in the message", format_path(&segs[..=k])),
            };
        }
    }
    format!("`{}` is not a number", format_path(segs))
}

impl Bag {
    /// The series of one numeric field, `/topic.field.path`, at record times or header
    /// stamps. Errors: a topic the bag does not have (listing the topics it has), a field the
    /// type does not have (listing the fields it has at that level), an index past an array's
    /// end in some message (naming the message).
    pub fn series(&self, spec: &str, stamp: Stamp) -> Result<Series, BagError> {
        let (topic, segs) = split_spec(spec)?;
        let info = self.topic(topic)?;
        let schema = self.schema(topic)?;
        let field_err = |what: String| BagError::Field {
            path: self.path().to_path_buf(),
            topic: topic.to_string(),
            ty: info.type_name.clone(),
            what,
        };
        check_numeric_path(schema, &segs).map_err(field_err)?;
        if stamp == Stamp::Header {
            check_header(schema).map_err(field_err)?;
        }
        let mut out = Series {
            t: Vec::with_capacity(info.count as usize),
            v: Vec::with_capacity(info.count as usize),
        };
        for m in self.messages(topic)? {
            let m = m?;
            let v = m.value.get(&segs).and_then(|v| v.as_f64());
            let v = v.ok_or_else(|| self.missing(topic, &m, diagnose(&m.value, &segs)))?;
            out.t.push(self.stamp_of(topic, &m, stamp)?);
            out.v.push(v);
        }
        Ok(out)
    }

    /// The time of a message by `stamp` \[s\].
    pub(crate) fn stamp_of(&self, topic: &str, m: &Message, stamp: Stamp) -> Result<f64, BagError> {
        match stamp {
            Stamp::Record => Ok(m.time_s()),
            Stamp::Header => m
                .header_stamp()
                .map(|t| t.as_secs_f64())
                .ok_or_else(|| self.missing(topic, m, "no header.stamp".into())),
        }
    }

    pub(crate) fn missing(&self, topic: &str, m: &Message, what: String) -> BagError {
        BagError::Missing {
            path: self.path().to_path_buf(),
            topic: topic.to_string(),
            index: m.index,
            time_ns: m.time_ns,
            what,
        }
    }
}

/// Checks that a type has `header.stamp`.
pub(crate) fn check_header(schema: &Schema) -> Result<(), String> {
    let segs = [
        PathSeg::Field("header".into()),
        PathSeg::Field("stamp".into()),
    ];
    check_numeric_path(schema, &segs)
        .map_err(|e| format!("Stamp::Header needs `header.stamp`: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::Dialect;

    fn schema(ty: &str) -> Schema {
        Schema::builtin(ty, Dialect::Ros1).unwrap()
    }

    fn segs(p: &str) -> Vec<PathSeg> {
        parse_path(p).unwrap()
    }

    #[test]
    fn spec_splits_at_the_first_dot_or_bracket() {
        let (t, s) = split_spec("/wheel_states.velocity[0]").unwrap();
        assert_eq!(t, "/wheel_states");
        assert_eq!(s, segs("velocity[0]"));
        let (t, s) = split_spec("/tf.transforms[0].transform.translation.x").unwrap();
        assert_eq!(t, "/tf");
        assert_eq!(s.len(), 5);
        assert!(split_spec("/cmd_vel").is_err());
        assert!(split_spec("/cmd_vel.").is_err());
    }

    #[test]
    fn numeric_paths_pass_and_a_misspelt_field_lists_the_level() {
        let s = schema("nav_msgs/Odometry");
        check_numeric_path(&s, &segs("twist.twist.angular.z")).unwrap();
        check_numeric_path(&s, &segs("pose.covariance[35]")).unwrap();
        check_numeric_path(&s, &segs("header.stamp")).unwrap();
        check_numeric_path(&s, &segs("header.stamp.nsecs")).unwrap();
        let e = check_numeric_path(&s, &segs("twist.twist.angualr.z")).unwrap_err();
        assert!(
            e.contains("angualr") && e.contains("linear (geometry_msgs/Vector3)"),
            "{e}"
        );
        assert!(e.contains("`twist.twist` (geometry_msgs/Twist)"), "{e}");
    }

    #[test]
    fn non_numeric_ends_and_bad_indices_are_errors() {
        let s = schema("nav_msgs/Odometry");
        let e = check_numeric_path(&s, &segs("twist.twist")).unwrap_err();
        assert!(e.contains("a message, not a number"), "{e}");
        let e = check_numeric_path(&s, &segs("child_frame_id")).unwrap_err();
        assert!(e.contains("string, not a number"), "{e}");
        let e = check_numeric_path(&s, &segs("pose.covariance[36]")).unwrap_err();
        assert!(e.contains("always has 36 elements"), "{e}");
        let e = check_numeric_path(&s, &segs("pose[0]")).unwrap_err();
        assert!(e.contains("not an array"), "{e}");
        let j = schema("sensor_msgs/JointState");
        let e = check_numeric_path(&j, &segs("velocity.x")).unwrap_err();
        assert!(e.contains("is an array"), "{e}");
    }

    #[test]
    fn header_check_names_what_is_missing() {
        assert!(check_header(&schema("geometry_msgs/Twist")).is_err());
        check_header(&schema("geometry_msgs/TwistStamped")).unwrap();
        check_header(&Schema::builtin("geometry_msgs/TwistStamped", Dialect::Ros2).unwrap())
            .unwrap();
    }
}
