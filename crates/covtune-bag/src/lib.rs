//! Read robot logs: ROS 1 bags (`.bag`, format 2.0, chunks uncompressed, bz2 or lz4), ROS 2
//! SQLite bags (a folder with `metadata.yaml` and `.db3` files, or a `.db3` alone) and MCAP
//! files (chunks uncompressed, zstd or lz4, with or without a summary; `ros1` or `cdr`
//! messages), into decoded messages, numeric series and 2-D poses.
//!
//! This crate sits beside covtune's pipeline, not in it: it turns a real robot's log into the
//! plain numbers (`t`, `v`, `x`, `y`, `yaw`) that covtune's tools compare with a simulation,
//! and knows nothing of the simulation.
//!
//! ```no_run
//! use covtune_bag::{Bag, Stamp};
//! let bag = Bag::open("run.bag")?;
//! println!("{}", bag.info());
//! let v = bag.series("/cmd_vel.linear.x", Stamp::Record)?;
//! let odom = bag.poses("/odom", Stamp::Header)?;
//! let tf = bag.poses("tf:map->base_link", Stamp::Record)?;
//! # Ok::<(), covtune_bag::BagError>(())
//! ```
//!
//! Layers: the containers (`ros1`, `mcapfile`, `sqlite`) find the connections and where each
//! message is; [`schema`] parses the `.msg` definitions (the bag's, else [`builtin`] ones);
//! [`decode`] turns bytes into a [`Value`] tree; [`series`] and [`pose`] read numbers out of it.

#![warn(missing_docs)]

pub mod builtin;
mod compress;
pub mod decode;
mod info;
mod mcapfile;
pub mod pose;
mod ros1;
pub mod schema;
pub mod series;
mod sqlite;
mod storage;
pub mod value;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use compress::Compression;
pub use decode::{DecodeError, Decoder, Encoding};
pub use info::{BagInfo, Format};
pub use pose::{PathMessage, PathSelect, Pose2, PoseSeries};
pub use schema::{DefinitionSource, Dialect, Schema, SchemaError};
pub use series::{Series, Stamp};
pub use value::{PathError, PathSeg, RosTime, Struct, Value};

use storage::{Cache, Loc, RawConn, Scan, Storage};

/// Anything that goes wrong opening or reading a bag. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The file or folder cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// Not a bag of a format this crate reads.
    #[error("{path}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What was found and what was expected.
        what: String,
    },
    /// A bag whose structure is broken at a known place.
    #[error("{path}: {at}: {what}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Where: the record, chunk or byte offset, or the table.
        at: String,
        /// What is wrong there.
        what: String,
    },
    /// A SQLite error reading a rosbag2 database.
    #[error("{path}: {what}: {source}")]
    Sqlite {
        /// The database file.
        path: PathBuf,
        /// What was being read.
        what: String,
        /// SQLite's error.
        source: rusqlite::Error,
    },
    /// A topic the bag does not have.
    #[error("{path}: no topic {topic:?}; the bag has: {have}")]
    NoTopic {
        /// The bag.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The topics the bag has, with their types.
        have: String,
    },
    /// A topic whose definition cannot be used.
    #[error("{path}: topic {topic} ({ty}): {what}")]
    Definition {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type.
        ty: String,
        /// Why its messages cannot be decoded.
        what: String,
    },
    /// A message that does not decode with its definition.
    #[error("{path}: topic {topic}, message {index} (record time {time_ns} ns): {source}")]
    Decode {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// 0-based number of the message on its topic, in time order.
        index: usize,
        /// Its record time \[ns\].
        time_ns: u64,
        /// What is wrong.
        source: DecodeError,
    },
    /// A field path that is not well formed, or a series spec without a field.
    #[error("{spec:?}: {what}")]
    Spec {
        /// The spec as given (`/topic.field`, `tf:parent->child`).
        spec: String,
        /// What was expected.
        what: String,
    },
    /// A field a type does not have (or an index into a field that is not an array).
    #[error("{path}: topic {topic} ({ty}): {what}")]
    Field {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type.
        ty: String,
        /// What is missing, and what the type has at that level.
        what: String,
    },
    /// A value that is not there in one message (an index past an array's end).
    #[error("{path}: topic {topic}, message {index} (record time {time_ns} ns): {what}")]
    Missing {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// 0-based number of the message on its topic, in time order.
        index: usize,
        /// Its record time \[ns\].
        time_ns: u64,
        /// What is missing.
        what: String,
    },
}

/// One topic of a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/cmd_vel`.
    pub name: String,
    /// Message type, normalised to `pkg/Type`.
    pub type_name: String,
    /// Number of messages.
    pub count: u64,
    /// Record time of the first message \[ns\], `None` without messages.
    pub first_ns: Option<u64>,
    /// Record time of the last message \[ns\], `None` without messages.
    pub last_ns: Option<u64>,
    /// Message encoding as the bag names it (`ros1`, `cdr`, ...).
    pub encoding: String,
    /// Where the definition came from, or why there is none.
    pub definition: Definition,
}

impl TopicInfo {
    /// Mean rate over the topic's own span \[Hz\]: (count - 1) / (last - first). `None` with
    /// fewer than two messages or a zero span.
    pub fn mean_rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.first_ns?, self.last_ns?);
        (self.count >= 2 && last > first)
            .then(|| (self.count - 1) as f64 / ((last - first) as f64 * 1e-9))
    }
}

/// Where a topic's message definition came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Definition {
    /// All of it from the bag.
    Bag,
    /// All of it built in ([`builtin`]): the bag has none.
    BuiltIn,
    /// From the bag, with these dependencies filled in from the built-ins.
    BagAndBuiltIn(Vec<String>),
    /// None usable: why (messages of the topic cannot be decoded).
    Unavailable(String),
}

impl std::fmt::Display for Definition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Definition::Bag => f.write_str("bag"),
            Definition::BuiltIn => f.write_str("built-in"),
            Definition::BagAndBuiltIn(t) => write!(f, "bag + built-in {}", t.join(", ")),
            Definition::Unavailable(why) => write!(f, "unavailable: {why}"),
        }
    }
}

/// One decoded message.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// 0-based number of the message on its topic, in time order.
    pub index: usize,
    /// Record (receive) time \[ns\]: when the recorder got it.
    pub time_ns: u64,
    /// The decoded message.
    pub value: Value,
}

impl Message {
    /// Record time \[s\].
    pub fn time_s(&self) -> f64 {
        self.time_ns as f64 * 1e-9
    }

    /// `header.stamp`, if the message has one.
    pub fn header_stamp(&self) -> Option<RosTime> {
        match &self.value {
            Value::Struct(s) => s.get("header")?.as_struct()?.get("stamp")?.as_ros_time(),
            _ => None,
        }
    }
}

/// A decoder per connection, or why there is none.
type ConnDecoder = Result<Decoder, String>;

struct Topic {
    info: TopicInfo,
    /// Messages in time order (stable: equal times keep file order).
    locs: Vec<Loc>,
}

/// An open bag: its topics, and where each message is. Messages are decoded when read.
pub struct Bag {
    path: PathBuf,
    format: Format,
    detail: String,
    truncated: Option<String>,
    storage: Storage,
    /// rosbag2's per-message compression, if the bag uses it.
    message_compression: Option<Compression>,
    conns: Vec<RawConn>,
    decoders: Vec<ConnDecoder>,
    topics: Vec<Topic>,
    infos: Vec<TopicInfo>,
}

const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
const ZSTD_MAGIC: &[u8] = &[0x28, 0xb5, 0x2f, 0xfd];

impl Bag {
    /// Opens a bag, telling the format by content: a folder (or its `metadata.yaml`) is a
    /// ROS 2 bag of `.db3` or `.mcap` files; a file starting `#ROSBAG V2.0` a ROS 1 bag, one
    /// starting with the MCAP magic an MCAP file, one starting `SQLite format 3` a rosbag2
    /// database. Reads every record once to list the topics and where each message is; a
    /// file cut short keeps what is intact before the cut ([`Bag::truncated`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Bag, BagError> {
        let path = path.as_ref();
        let meta = std::fs::metadata(path).map_err(|source| BagError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let is_metadata = path.file_name().is_some_and(|n| n == "metadata.yaml");
        if meta.is_dir() || is_metadata {
            let dir = if is_metadata {
                path.parent().unwrap_or(Path::new("."))
            } else {
                path
            };
            return sqlite::open_folder(dir);
        }
        let mut head = Vec::new();
        {
            use std::io::Read;
            let f = std::fs::File::open(path).map_err(|source| BagError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            f.take(16)
                .read_to_end(&mut head)
                .map_err(|source| BagError::Io {
                    path: path.to_path_buf(),
                    source,
                })?;
        }
        type ScanFn = fn(&Path, u32, &mut Scan) -> Result<String, BagError>;
        let file_format: Option<(Format, ScanFn)> = if head.starts_with(ros1::MAGIC) {
            Some((Format::Ros1, ros1::scan))
        } else if head.starts_with(mcapfile::MAGIC) {
            Some((Format::Mcap, mcapfile::scan))
        } else {
            None
        };
        if let Some((format, scan_file)) = file_format {
            let mut scan = Scan::default();
            let detail = scan_file(path, 0, &mut scan)?;
            let storage = Storage::Files {
                paths: vec![path.to_path_buf()],
                blocks: Vec::new(),
            };
            Ok(Bag::from_scan(path, format, detail, scan, storage))
        } else if head.starts_with(SQLITE_MAGIC) {
            sqlite::open_db3(path)
        } else {
            let looks = if head.starts_with(b"#ROSBAG V") {
                format!(
                    "a ROS bag of version {:?}: only format 2.0 is read",
                    String::from_utf8_lossy(&head[9..head.len().min(13)])
                )
            } else if head.starts_with(ZSTD_MAGIC) {
                "zstd-compressed as a whole (rosbag2 file compression): decompress it first \
                 (`zstd -d`)"
                    .to_string()
            } else {
                format!("starts with {head:02x?}")
            };
            Err(BagError::Format {
                path: path.to_path_buf(),
                what: format!(
                    "{looks}; expected a ROS 1 bag (`#ROSBAG V2.0`), an MCAP file, a rosbag2 \
                     SQLite database (`SQLite format 3`) or a ROS 2 bag folder with \
                     metadata.yaml"
                ),
            })
        }
    }

    /// Builds the bag from a container scan: topics, their time order, their decoders.
    pub(crate) fn from_scan(
        path: &Path,
        format: Format,
        detail: String,
        mut scan: Scan,
        mut storage: Storage,
    ) -> Bag {
        if let Storage::Files { blocks, .. } = &mut storage {
            *blocks = std::mem::take(&mut scan.blocks);
        }
        let decoders: Vec<ConnDecoder> = scan.conns.iter().map(make_decoder).collect();
        let mut topics: Vec<Topic> = Vec::new();
        let mut topic_of_conn = Vec::with_capacity(scan.conns.len());
        for (i, c) in scan.conns.iter().enumerate() {
            let t = match topics.iter().position(|t| t.info.name == c.topic) {
                Some(t) => t,
                None => {
                    topics.push(Topic {
                        info: TopicInfo {
                            name: c.topic.clone(),
                            type_name: schema::normalize_type_name(&c.type_name)
                                .unwrap_or_else(|_| c.type_name.clone()),
                            count: 0,
                            first_ns: None,
                            last_ns: None,
                            encoding: match &c.encoding {
                                Ok(e) => e.name().to_string(),
                                Err(name) => name.clone(),
                            },
                            definition: definition_of(&decoders[i]),
                        },
                        locs: Vec::new(),
                    });
                    topics.len() - 1
                }
            };
            topic_of_conn.push(t);
        }
        for loc in scan.locs {
            let t = &mut topics[topic_of_conn[loc.conn as usize]];
            t.locs.push(loc);
        }
        for t in &mut topics {
            t.locs.sort_by_key(|l| l.time);
            t.info.count = t.locs.len() as u64;
            t.info.first_ns = t.locs.first().map(|l| l.time);
            t.info.last_ns = t.locs.last().map(|l| l.time);
        }
        topics.sort_by(|a, b| a.info.name.cmp(&b.info.name));
        let infos = topics.iter().map(|t| t.info.clone()).collect();
        Bag {
            path: path.to_path_buf(),
            format,
            detail,
            truncated: scan.truncated,
            storage,
            message_compression: None,
            conns: scan.conns,
            decoders,
            topics,
            infos,
        }
    }

    /// The path the bag was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The container format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The topics, sorted by name.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.infos
    }

    /// The topic called `name`.
    pub fn topic(&self, name: &str) -> Result<&TopicInfo, BagError> {
        Ok(&self.topics[self.topic_index(name)?].info)
    }

    /// Where and why reading stopped before the end of a file cut short, and how far it got;
    /// `None` for a complete file.
    pub fn truncated(&self) -> Option<&str> {
        self.truncated.as_deref()
    }

    /// A summary like `rosbag info` / `ros2 bag info` (print it with `{}`).
    pub fn info(&self) -> BagInfo {
        BagInfo::new(self)
    }

    fn topic_index(&self, name: &str) -> Result<usize, BagError> {
        self.topics
            .iter()
            .position(|t| t.info.name == name)
            .ok_or_else(|| BagError::NoTopic {
                path: self.path.clone(),
                topic: name.to_string(),
                have: self.topic_list(),
            })
    }

    /// `"/a (pkg/A), /b (pkg/B)"`, for errors.
    pub(crate) fn topic_list(&self) -> String {
        if self.topics.is_empty() {
            return "no topics".to_string();
        }
        self.topics
            .iter()
            .map(|t| format!("{} ({})", t.info.name, t.info.type_name))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The schema of a topic's first connection, or why it has none.
    pub fn schema(&self, topic: &str) -> Result<&Arc<Schema>, BagError> {
        let t = &self.topics[self.topic_index(topic)?];
        let conn = t
            .locs
            .first()
            .map(|l| l.conn as usize)
            .or_else(|| self.conns.iter().position(|c| c.topic == t.info.name));
        let dec = conn.and_then(|c| self.decoders.get(c));
        match dec {
            Some(Ok(d)) => Ok(d.schema()),
            Some(Err(why)) => Err(BagError::Definition {
                path: self.path.clone(),
                topic: t.info.name.clone(),
                ty: t.info.type_name.clone(),
                what: why.clone(),
            }),
            None => Err(BagError::Definition {
                path: self.path.clone(),
                topic: t.info.name.clone(),
                ty: t.info.type_name.clone(),
                what: "no connection".into(),
            }),
        }
    }

    /// The messages of `topic` in time order (by record time), decoded one by one.
    pub fn messages(&self, topic: &str) -> Result<Messages<'_>, BagError> {
        let t = self.topic_index(topic)?;
        Ok(Messages {
            bag: self,
            topic: &self.topics[t],
            next: 0,
            cache: Cache::default(),
        })
    }

    /// The messages of several topics merged in record-time order, as `(topic, message)`.
    pub fn messages_of(
        &self,
        topics: &[&str],
    ) -> Result<impl Iterator<Item = Result<(String, Message), BagError>> + '_, BagError> {
        let mut all: Vec<(u64, usize, usize)> = Vec::new();
        for name in topics {
            let t = self.topic_index(name)?;
            all.extend(
                self.topics[t]
                    .locs
                    .iter()
                    .enumerate()
                    .map(|(i, l)| (l.time, t, i)),
            );
        }
        all.sort_by_key(|&(time, _, _)| time);
        let mut cache = Cache::default();
        Ok(all.into_iter().map(move |(_, t, i)| {
            let topic = &self.topics[t];
            self.decode_at(topic, i, &mut cache)
                .map(|m| (topic.info.name.clone(), m))
        }))
    }

    fn decode_at(&self, topic: &Topic, i: usize, cache: &mut Cache) -> Result<Message, BagError> {
        let loc = topic.locs[i];
        let decoder = match &self.decoders[loc.conn as usize] {
            Ok(d) => d,
            Err(why) => {
                return Err(BagError::Definition {
                    path: self.path.clone(),
                    topic: topic.info.name.clone(),
                    ty: topic.info.type_name.clone(),
                    what: why.clone(),
                });
            }
        };
        let bytes = self.storage.read(&loc, cache)?;
        let inflated;
        let bytes = match self.message_compression {
            None => bytes,
            Some(kind) => {
                inflated =
                    sqlite::decompress_message(kind, bytes).map_err(|what| BagError::Corrupt {
                        path: self.path.clone(),
                        at: format!("topic {}, message {i}", topic.info.name),
                        what,
                    })?;
                &inflated[..]
            }
        };
        let value = decoder.decode(bytes).map_err(|source| BagError::Decode {
            path: self.path.clone(),
            topic: topic.info.name.clone(),
            index: i,
            time_ns: loc.time,
            source,
        })?;
        Ok(Message {
            index: i,
            time_ns: loc.time,
            value,
        })
    }

    pub(crate) fn set_message_compression(&mut self, kind: Option<Compression>) {
        self.message_compression = kind;
        if let Some(kind) = kind {
            self.detail
                .push_str(&format!(", messages compressed with {}", kind.name()));
        }
    }

    pub(crate) fn detail(&self) -> &str {
        &self.detail
    }
}

/// The messages of one topic in time order; see [`Bag::messages`].
pub struct Messages<'b> {
    bag: &'b Bag,
    topic: &'b Topic,
    next: usize,
    cache: Cache,
}

impl Iterator for Messages<'_> {
    type Item = Result<Message, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.topic.locs.len() {
            return None;
        }
        let i = self.next;
        self.next += 1;
        Some(self.bag.decode_at(self.topic, i, &mut self.cache))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.topic.locs.len() - self.next;
        (n, Some(n))
    }
}

fn make_decoder(c: &RawConn) -> ConnDecoder {
    let encoding = c
        .encoding
        .clone()
        .map_err(|name| format!("message encoding {name:?} is not decoded (only ros1 and cdr)"))?;
    let schema = Schema::parse(&c.type_name, &c.definition, c.dialect)
        .map_err(|e| format!("message definition: {e}"))?;
    Ok(Decoder::new(Arc::new(schema), encoding))
}

fn definition_of(d: &ConnDecoder) -> Definition {
    match d {
        Err(why) => Definition::Unavailable(why.clone()),
        Ok(d) => match d.schema().source() {
            Some(DefinitionSource::Bag) => Definition::Bag,
            Some(DefinitionSource::BuiltIn) => Definition::BuiltIn,
            None => Definition::BagAndBuiltIn(
                d.schema()
                    .builtin_types()
                    .into_iter()
                    .map(String::from)
                    .collect(),
            ),
        },
    }
}
