//! 2-D poses out of a bag: from odometry, pose topics, the TF tree, and `nav_msgs/Path`.
//!
//! Poses are `x`, `y` \[m\] and `yaw` \[rad\] in the message's frame, yaw taken from the
//! quaternion as tf's `getYaw` does: `atan2(2 (w z + x y), 1 - 2 (y² + z²))`. TF chains are
//! composed in 3-D (a tilted link still moves the child correctly) and projected at the end.

use std::collections::HashMap;

use crate::series::check_header;
use crate::value::{PathSeg, Value};
use crate::{Bag, BagError, Message, Stamp};

/// A pose in the plane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    /// Position along the frame's x axis \[m\].
    pub x: f64,
    /// Position along the frame's y axis \[m\].
    pub y: f64,
    /// Heading about z \[rad\], in (-pi, pi].
    pub yaw: f64,
}

/// Poses over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseSeries {
    /// Sample times \[s\] (record times or header stamps), in record-time order.
    pub t: Vec<f64>,
    /// The poses.
    pub poses: Vec<Pose2>,
}

/// Which messages of a `nav_msgs/Path` topic [`Bag::path_poses`] returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathSelect {
    /// Only the last message (the plan in force at the end).
    Last,
    /// Every message.
    All,
}

/// One `nav_msgs/Path` message.
#[derive(Clone, Debug, PartialEq)]
pub struct PathMessage {
    /// Record time \[s\].
    pub time_s: f64,
    /// `header.stamp` \[s\].
    pub stamp_s: f64,
    /// `header.frame_id`.
    pub frame_id: String,
    /// The poses of the path, in order.
    pub poses: Vec<Pose2>,
}

/// Yaw of a quaternion (x, y, z, w) \[rad\], as tf's `getYaw`.
pub fn yaw_from_quaternion(x: f64, y: f64, z: f64, w: f64) -> f64 {
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

fn num(v: &Value, path: &[&str]) -> Option<f64> {
    let segs: Vec<PathSeg> = path.iter().map(|s| PathSeg::Field((*s).into())).collect();
    v.get_ref(&segs)?.as_f64()
}

/// A 3-D transform: translation and unit quaternion (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tf {
    t: [f64; 3],
    q: [f64; 4],
}

impl Tf {
    const IDENTITY: Tf = Tf {
        t: [0.0; 3],
        q: [0.0, 0.0, 0.0, 1.0],
    };

    /// From a `geometry_msgs/Pose` (`position`, `orientation`) or `Transform`
    /// (`translation`, `rotation`).
    fn from_value(v: &Value, pos: &str, rot: &str) -> Option<Tf> {
        Some(Tf {
            t: [
                num(v, &[pos, "x"])?,
                num(v, &[pos, "y"])?,
                num(v, &[pos, "z"])?,
            ],
            q: [
                num(v, &[rot, "x"])?,
                num(v, &[rot, "y"])?,
                num(v, &[rot, "z"])?,
                num(v, &[rot, "w"])?,
            ],
        })
    }

    fn pose2(&self) -> Pose2 {
        let [x, y, z, w] = self.q;
        Pose2 {
            x: self.t[0],
            y: self.t[1],
            yaw: yaw_from_quaternion(x, y, z, w),
        }
    }

    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z).
        let [x, y, z, w] = q;
        let u = [x, y, z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let c = cross(u, v);
        let cc = cross(u, c);
        [
            v[0] + 2.0 * (w * c[0] + cc[0]),
            v[1] + 2.0 * (w * c[1] + cc[1]),
            v[2] + 2.0 * (w * c[2] + cc[2]),
        ]
    }

    /// `self * other`: first `other`, then `self` (a_from_c = a_from_b * b_from_c).
    fn then(&self, other: &Tf) -> Tf {
        let r = Tf::rotate(self.q, other.t);
        let [ax, ay, az, aw] = self.q;
        let [bx, by, bz, bw] = other.q;
        Tf {
            t: [self.t[0] + r[0], self.t[1] + r[1], self.t[2] + r[2]],
            q: [
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
                aw * bw - ax * bx - ay * by - az * bz,
            ],
        }
    }

    fn inverse(&self) -> Tf {
        let [x, y, z, w] = self.q;
        let qi = [-x, -y, -z, w];
        let t = Tf::rotate(qi, self.t);
        Tf {
            t: [-t[0], -t[1], -t[2]],
            q: qi,
        }
    }
}

/// The TF tree as last heard: each child frame's parent and parent_from_child.
#[derive(Default)]
struct TfTree {
    edges: HashMap<String, (String, Tf)>,
}

impl TfTree {
    /// Frames from `frame` up to its root, with root_from_frame at each step:
    /// `[(frame, I), (parent, parent_from_frame), ...]`.
    fn up(&self, frame: &str) -> Vec<(String, Tf)> {
        let mut out = vec![(frame.to_string(), Tf::IDENTITY)];
        let mut cur = frame.to_string();
        let mut acc = Tf::IDENTITY;
        // At most one step per edge: a loop in a corrupt tree ends.
        for _ in 0..self.edges.len() {
            let Some((parent, tf)) = self.edges.get(&cur) else {
                break;
            };
            acc = tf.then(&acc);
            cur = parent.clone();
            out.push((cur.clone(), acc));
        }
        out
    }

    /// parent_from_child through their common ancestor, and the child frames of the edges
    /// used; `None` while the two are not connected.
    fn chain(&self, parent: &str, child: &str) -> Option<(Tf, Vec<String>)> {
        let from_child = self.up(child);
        let from_parent = self.up(parent);
        for (i, (frame, anc_from_child)) in from_child.iter().enumerate() {
            if let Some(j) = from_parent.iter().position(|(f, _)| f == frame) {
                let anc_from_parent = from_parent[j].1;
                let used = from_child[..i]
                    .iter()
                    .chain(&from_parent[..j])
                    .map(|(f, _)| f.clone())
                    .collect();
                return Some((anc_from_parent.inverse().then(anc_from_child), used));
            }
        }
        None
    }
}

fn frame(s: &str) -> String {
    s.trim_start_matches('/').to_string()
}

/// The TF topics a bag has (`/tf`, `/tf_static`).
const TF_TOPICS: [&str; 2] = ["/tf", "/tf_static"];

impl Bag {
    /// Poses over time from `source`: a topic of `nav_msgs/Odometry` (`pose.pose`),
    /// `geometry_msgs/PoseStamped` (`pose`), `geometry_msgs/PoseWithCovarianceStamped`
    /// (`pose.pose`) or tracking_pid's `traj_point` (`pose.pose`: the interpolator's target;
    /// its header is inside `pose`, so its time is the record time); or `tf:parent->child` (e.g. `tf:map->base_link`), the pose of `child`
    /// in `parent` from `/tf` and `/tf_static`: each time a transform on the chain between
    /// them arrives, the chain composed from the latest transform of each link (no
    /// interpolation). With [`Stamp::Header`] a TF sample is at the arriving transform's
    /// header stamp.
    pub fn poses(&self, source: &str, stamp: Stamp) -> Result<PoseSeries, BagError> {
        if let Some(spec) = source.strip_prefix("tf:") {
            let (parent, child) = spec.split_once("->").ok_or_else(|| BagError::Spec {
                spec: source.to_string(),
                what: "expected `tf:parent->child`, e.g. `tf:map->base_link`".into(),
            })?;
            return self.tf_poses(&frame(parent.trim()), &frame(child.trim()), stamp);
        }
        let info = self.topic(source)?;
        let pose_path: &[&str] = match info.type_name.as_str() {
            "nav_msgs/Odometry"
            | "geometry_msgs/PoseWithCovarianceStamped"
            | "tracking_pid/traj_point" => &["pose", "pose"],
            "geometry_msgs/PoseStamped" => &["pose"],
            other => {
                return Err(BagError::Field {
                    path: self.path().to_path_buf(),
                    topic: source.to_string(),
                    ty: other.to_string(),
                    what: "poses come from nav_msgs/Odometry, geometry_msgs/PoseStamped, \
                           geometry_msgs/PoseWithCovarianceStamped, tracking_pid/traj_point \
                           or `tf:parent->child`"
                        .into(),
                });
            }
        };
        if stamp == Stamp::Header {
            check_header(self.schema(source)?).map_err(|what| BagError::Field {
                path: self.path().to_path_buf(),
                topic: source.to_string(),
                ty: info.type_name.clone(),
                what,
            })?;
        }
        let segs: Vec<PathSeg> = pose_path
            .iter()
            .map(|s| PathSeg::Field((*s).into()))
            .collect();
        let mut out = PoseSeries::default();
        for m in self.messages(source)? {
            let m = m?;
            let tf = m
                .value
                .get_ref(&segs)
                .and_then(|p| Tf::from_value(p, "position", "orientation"))
                .ok_or_else(|| {
                    self.missing(source, &m, format!("no pose at `{}`", pose_path.join(".")))
                })?;
            out.t.push(self.stamp_of(source, &m, stamp)?);
            out.poses.push(tf.pose2());
        }
        Ok(out)
    }

    fn tf_poses(&self, parent: &str, child: &str, stamp: Stamp) -> Result<PoseSeries, BagError> {
        let topics: Vec<&str> = TF_TOPICS
            .into_iter()
            .filter(|t| self.topic(t).is_ok())
            .collect();
        if topics.is_empty() {
            return Err(BagError::NoTopic {
                path: self.path().to_path_buf(),
                topic: "/tf or /tf_static".into(),
                have: self.topic_list(),
            });
        }
        let mut tree = TfTree::default();
        let mut out = PoseSeries::default();
        for item in self.messages_of(&topics)? {
            let (topic, m) = item?;
            let transforms = tf_transforms(&m).ok_or_else(|| {
                self.missing(
                    &topic,
                    &m,
                    "no `transforms` of geometry_msgs/TransformStamped".into(),
                )
            })?;
            let mut arrived = Vec::new();
            for (p, c, tf, stamp_s) in transforms {
                tree.edges.insert(c.clone(), (p, tf));
                arrived.push((c, stamp_s));
            }
            let Some((tf, used)) = tree.chain(parent, child) else {
                continue;
            };
            let on_chain = arrived.iter().rev().find(|(c, _)| used.contains(c));
            let Some((_, stamp_s)) = on_chain else {
                continue;
            };
            out.t.push(match stamp {
                Stamp::Record => m.time_s(),
                Stamp::Header => *stamp_s,
            });
            out.poses.push(tf.pose2());
        }
        if out.t.is_empty() {
            let mut frames: Vec<String> = tree
                .edges
                .iter()
                .map(|(c, (p, _))| format!("{p}->{c}"))
                .collect();
            frames.sort();
            return Err(BagError::Spec {
                spec: format!("tf:{parent}->{child}"),
                what: format!(
                    "{} never connect {parent} to {child}; their transforms are: {}",
                    topics.join(" and "),
                    if frames.is_empty() {
                        "none".to_string()
                    } else {
                        frames.join(", ")
                    }
                ),
            });
        }
        Ok(out)
    }

    /// The poses of the `nav_msgs/Path` messages of `topic` (the last message, or all).
    pub fn path_poses(&self, topic: &str, which: PathSelect) -> Result<Vec<PathMessage>, BagError> {
        let info = self.topic(topic)?;
        if info.type_name != "nav_msgs/Path" {
            return Err(BagError::Field {
                path: self.path().to_path_buf(),
                topic: topic.to_string(),
                ty: info.type_name.clone(),
                what: "expected nav_msgs/Path".into(),
            });
        }
        let mut out = Vec::new();
        let skip = match which {
            PathSelect::All => 0,
            PathSelect::Last => (info.count as usize).saturating_sub(1),
        };
        for m in self.messages(topic)?.skip(skip) {
            let m = m?;
            let poses = match m.value.get_ref(&[PathSeg::Field("poses".into())]) {
                Some(Value::Array(a)) => a
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        p.get_ref(&[PathSeg::Field("pose".into())])
                            .and_then(|p| Tf::from_value(p, "position", "orientation"))
                            .map(|tf| tf.pose2())
                            .ok_or_else(|| {
                                self.missing(topic, &m, format!("poses[{i}] has no pose"))
                            })
                    })
                    .collect::<Result<Vec<_>, _>>()?,
                _ => return Err(self.missing(topic, &m, "no `poses` array".into())),
            };
            out.push(PathMessage {
                time_s: m.time_s(),
                stamp_s: m
                    .header_stamp()
                    .map(|t| t.as_secs_f64())
                    .unwrap_or(f64::NAN),
                frame_id: header_frame(&m.value).unwrap_or_default(),
                poses,
            });
        }
        Ok(out)
    }
}

fn header_frame(v: &Value) -> Option<String> {
    v.as_struct()?
        .get("header")?
        .as_struct()?
        .get("frame_id")?
        .as_str()
        .map(String::from)
}

/// `(parent, child, parent_from_child, header stamp [s])` of each transform of a TF message.
fn tf_transforms(m: &Message) -> Option<Vec<(String, String, Tf, f64)>> {
    let Value::Array(items) = m.value.as_struct()?.get("transforms")? else {
        return None;
    };
    items
        .iter()
        .map(|t| {
            let s = t.as_struct()?;
            let header = s.get("header")?.as_struct()?;
            let parent = frame(header.get("frame_id")?.as_str()?);
            let stamp = header.get("stamp")?.as_ros_time()?.as_secs_f64();
            let child = frame(s.get("child_frame_id")?.as_str()?);
            let tf = Tf::from_value(s.get("transform")?, "translation", "rotation")?;
            Some((parent, child, tf, stamp))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn yaw_tf(x: f64, y: f64, yaw: f64) -> Tf {
        Tf {
            t: [x, y, 0.0],
            q: [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
        }
    }

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12 && (a.yaw - b.yaw).abs() < 1e-12
    }

    #[test]
    fn yaw_matches_tf_get_yaw() {
        assert_eq!(yaw_from_quaternion(0.0, 0.0, 0.0, 1.0), 0.0);
        let (s, c) = (0.3f64.sin(), 0.3f64.cos());
        assert!((yaw_from_quaternion(0.0, 0.0, s, c) - 0.6).abs() < 1e-15);
    }

    #[test]
    fn composing_a_chain_moves_and_turns_the_child() {
        // map->odom: (1, 0) turned 90 deg; odom->base: (2, 0). base in map: (1, 2), 90 deg.
        let mut tree = TfTree::default();
        tree.edges
            .insert("odom".into(), ("map".into(), yaw_tf(1.0, 0.0, FRAC_PI_2)));
        tree.edges
            .insert("base_link".into(), ("odom".into(), yaw_tf(2.0, 0.0, 0.0)));
        let (tf, used) = tree.chain("map", "base_link").unwrap();
        assert!(close(
            tf.pose2(),
            Pose2 {
                x: 1.0,
                y: 2.0,
                yaw: FRAC_PI_2
            }
        ));
        assert_eq!(used, ["base_link", "odom"]);
        // The other way round: map in base_link.
        let (inv, _) = tree.chain("base_link", "map").unwrap();
        let back = inv.then(&tf).pose2();
        assert!(close(back, Pose2::default()));
    }

    #[test]
    fn siblings_connect_through_their_common_parent() {
        let mut tree = TfTree::default();
        tree.edges
            .insert("a".into(), ("root".into(), yaw_tf(1.0, 0.0, 0.0)));
        tree.edges
            .insert("b".into(), ("root".into(), yaw_tf(0.0, 1.0, 0.0)));
        let (tf, used) = tree.chain("a", "b").unwrap();
        assert!(close(
            tf.pose2(),
            Pose2 {
                x: -1.0,
                y: 1.0,
                yaw: 0.0
            }
        ));
        assert_eq!(used, ["b", "a"]);
        assert!(tree.chain("a", "elsewhere").is_none());
    }

    #[test]
    fn a_loop_in_a_corrupt_tree_ends() {
        let mut tree = TfTree::default();
        tree.edges.insert("a".into(), ("b".into(), Tf::IDENTITY));
        tree.edges.insert("b".into(), ("a".into(), Tf::IDENTITY));
        assert!(tree.chain("c", "a").is_none());
    }
}
