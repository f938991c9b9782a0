//! ROS 2 bags: a folder with `metadata.yaml` and its storage files (`.db3` SQLite databases,
//! or `.mcap` files read by [`crate::mcapfile`]), or a `.db3` file alone.
//!
//! A rosbag2 database has the tables `topics(id, name, type, serialization_format,
//! offered_qos_profiles[, type_description_hash])` and `messages(id, topic_id, timestamp,
//! data)`, with `timestamp` the record time \[ns\]. From Jazzy on a table
//! `message_definitions(topic_type, encoding, encoded_message_definition, ...)` holds the
//! `.msg` texts; older bags have none, and their types come from the built-in definitions.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags};

use crate::compress::{self, Compression};
use crate::decode::Encoding;
use crate::info::Format;
use crate::schema::{self, Dialect};
use crate::storage::{Loc, Place, RawConn, Scan, Storage};
use crate::{Bag, BagError, mcapfile};

/// The open databases of a bag, to read message data by row id.
pub(crate) struct Databases {
    dbs: Vec<(PathBuf, Connection)>,
}

impl Databases {
    /// The `data` of row `id` of database `file`, into `out`.
    pub fn read(&self, file: u32, id: i64, out: &mut Vec<u8>) -> Result<(), BagError> {
        let (path, db) = &self.dbs[file as usize];
        let err = |source| BagError::Sqlite {
            path: path.clone(),
            what: format!("reading message row {id}"),
            source,
        };
        let mut stmt = db
            .prepare_cached("SELECT data FROM messages WHERE id = ?1")
            .map_err(err)?;
        let mut rows = stmt.query([id]).map_err(err)?;
        let row = rows.next().map_err(err)?.ok_or_else(|| BagError::Corrupt {
            path: path.clone(),
            at: format!("messages row {id}"),
            what: "the row is gone (the database changed since it was opened)".into(),
        })?;
        let data = row.get_ref(0).map_err(err)?;
        out.clear();
        out.extend_from_slice(data.as_blob().map_err(|e| err(e.into()))?);
        Ok(())
    }
}

#[derive(serde::Deserialize, Default)]
#[serde(default)]
struct Metadata {
    rosbag2_bagfile_information: BagfileInformation,
}

#[derive(serde::Deserialize, Default)]
#[serde(default)]
struct BagfileInformation {
    version: u32,
    storage_identifier: String,
    relative_file_paths: Vec<String>,
    compression_format: String,
    compression_mode: String,
}

/// The `rosbag2_bagfile_information` of a `metadata.yaml`, `None` if there is no such file.
fn read_metadata(meta_path: &Path) -> Result<Option<BagfileInformation>, BagError> {
    if !meta_path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(meta_path).map_err(|source| BagError::Io {
        path: meta_path.to_path_buf(),
        source,
    })?;
    let m: Metadata = serde_yaml_ng::from_str(&text).map_err(|e| BagError::Format {
        path: meta_path.to_path_buf(),
        what: format!("not a rosbag2 metadata.yaml: {e}"),
    })?;
    Ok(Some(m.rosbag2_bagfile_information))
}

/// rosbag2's per-message compression as metadata.yaml states it; an error for whole-file
/// compression, which would need the files decompressed first.
fn message_compression(
    meta: Option<&BagfileInformation>,
    meta_path: &Path,
) -> Result<Option<Compression>, BagError> {
    let Some(m) = meta else { return Ok(None) };
    let mode = m.compression_mode.to_ascii_lowercase();
    match (mode.as_str(), m.compression_format.as_str()) {
        ("" | "none", _) => Ok(None),
        ("message", "zstd") => Ok(Some(Compression::Zstd)),
        ("file", format) => Err(BagError::Format {
            path: meta_path.to_path_buf(),
            what: format!(
                "compression_mode FILE ({format}): the storage files are compressed as a \
                 whole; decompress them first (`zstd -d`) and edit metadata.yaml"
            ),
        }),
        (mode, format) => Err(BagError::Format {
            path: meta_path.to_path_buf(),
            what: format!(
                "compression_mode {mode:?} with format {format:?}: expected none, or message \
                 with zstd"
            ),
        }),
    }
}

/// Opens one `.db3` file, with the per-message compression of its folder's metadata.yaml if
/// it has one.
pub(crate) fn open_db3(path: &Path) -> Result<Bag, BagError> {
    let meta_path = path
        .parent()
        .unwrap_or(Path::new("."))
        .join("metadata.yaml");
    let meta = read_metadata(&meta_path)?;
    let compression = message_compression(meta.as_ref(), &meta_path)?;
    let mut bag = open_files(path, &[path.to_path_buf()], meta.map(|m| m.version))?;
    bag.set_message_compression(compression);
    Ok(bag)
}

/// Opens a ROS 2 bag folder.
pub(crate) fn open_folder(dir: &Path) -> Result<Bag, BagError> {
    let meta_path = dir.join("metadata.yaml");
    let io = |path: &Path, source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = read_metadata(&meta_path)?;
    let files: Vec<PathBuf> = match &meta {
        Some(m) if !m.relative_file_paths.is_empty() => {
            m.relative_file_paths.iter().map(|p| dir.join(p)).collect()
        }
        _ => {
            let mut found = Vec::new();
            for e in std::fs::read_dir(dir).map_err(|e| io(dir, e))? {
                let p = e.map_err(|e| io(dir, e))?.path();
                if p.extension().is_some_and(|x| x == "db3" || x == "mcap") {
                    found.push(p);
                }
            }
            found.sort_by_key(|p| split_index(p));
            found
        }
    };
    if files.is_empty() {
        return Err(BagError::Format {
            path: dir.to_path_buf(),
            what: "a folder without .db3 or .mcap files (nor metadata.yaml listing them): \
                   expected a ROS 2 bag folder"
                .into(),
        });
    }
    let message_compression = message_compression(meta.as_ref(), &meta_path)?;
    // A file listed but missing is an error naming it.
    for f in &files {
        if !f.exists() {
            return Err(BagError::Io {
                path: f.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "listed in metadata.yaml but not in the folder",
                ),
            });
        }
    }
    let is_mcap = match &meta {
        Some(m) if !m.storage_identifier.is_empty() => m.storage_identifier == "mcap",
        _ => files[0].extension().is_some_and(|x| x == "mcap"),
    };
    let version = meta.as_ref().map(|m| m.version).unwrap_or(0);
    let mut bag = if is_mcap {
        let mut scan = Scan::default();
        let mut details = Vec::new();
        for (i, f) in files.iter().enumerate() {
            details.push(mcapfile::scan(f, i as u32, &mut scan)?);
        }
        let detail = format!(
            "{}{} file{}: {}",
            if version > 0 {
                format!("version {version}, ")
            } else {
                String::new()
            },
            files.len(),
            if files.len() == 1 { "" } else { "s" },
            details.join("; ")
        );
        Bag::from_scan(
            dir,
            Format::Ros2Mcap,
            detail,
            scan,
            Storage::Files {
                paths: files,
                blocks: Vec::new(),
            },
        )
    } else {
        open_files(dir, &files, (version > 0).then_some(version))?
    };
    bag.set_message_compression(message_compression);
    Ok(bag)
}

/// `name_12.db3` -> 12, for ordering split files without metadata.yaml.
fn split_index(p: &Path) -> (u64, PathBuf) {
    let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    let n = stem
        .rsplit('_')
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    (n, p.to_path_buf())
}

/// Opens rosbag2 SQLite databases as one bag (`path` is what the user named).
pub(crate) fn open_files(
    path: &Path,
    files: &[PathBuf],
    version: Option<u32>,
) -> Result<Bag, BagError> {
    let mut scan = Scan::default();
    let mut dbs = Vec::new();
    let mut with_defs = 0;
    for (i, f) in files.iter().enumerate() {
        let db = Connection::open_with_flags(
            f,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|source| BagError::Sqlite {
            path: f.clone(),
            what: "opening the database".into(),
            source,
        })?;
        if scan_db(f, &db, i as u32, &mut scan)? {
            with_defs += 1;
        }
        dbs.push((f.clone(), db));
    }
    let detail = format!(
        "{}{} database{}, {}",
        version
            .map(|v| format!("version {v}, "))
            .unwrap_or_default(),
        files.len(),
        if files.len() == 1 { "" } else { "s" },
        if with_defs > 0 {
            "with message definitions"
        } else {
            "no message definitions (built-in ones used)"
        }
    );
    Ok(Bag::from_scan(
        path,
        Format::Ros2Sqlite,
        detail,
        scan,
        Storage::Sqlite(Databases { dbs }),
    ))
}

/// Reads the topics and message rows of one database; true if it has message definitions.
fn scan_db(path: &Path, db: &Connection, file: u32, scan: &mut Scan) -> Result<bool, BagError> {
    let err = |what: &str| {
        let what = what.to_string();
        let path = path.to_path_buf();
        move |source| BagError::Sqlite {
            path: path.clone(),
            what: what.clone(),
            source,
        }
    };
    let tables: Vec<String> = db
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table'")
        .and_then(|mut s| s.query_map([], |r| r.get(0))?.collect())
        .map_err(err("listing the tables"))?;
    let has = |t: &str| tables.iter().any(|n| n == t);
    if !has("topics") || !has("messages") {
        return Err(BagError::Format {
            path: path.to_path_buf(),
            what: format!(
                "a SQLite database with the tables [{}]: expected rosbag2's `topics` and \
                 `messages`",
                tables.join(", ")
            ),
        });
    }
    let mut defs: Vec<(String, String, String)> = Vec::new();
    if has("message_definitions") {
        defs = db
            .prepare(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
            )
            .and_then(|mut s| {
                s.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))?
                    .collect()
            })
            .map_err(err("reading table message_definitions"))?;
    }
    let topics: Vec<(i64, String, String, String)> = db
        .prepare("SELECT id, name, type, serialization_format FROM topics")
        .and_then(|mut s| {
            s.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?
                .collect()
        })
        .map_err(err("reading table topics"))?;
    let mut conn_of = std::collections::HashMap::new();
    for (id, name, ty, format) in topics {
        let norm = schema::normalize_type_name(&ty).unwrap_or_else(|_| ty.clone());
        let definition = defs
            .iter()
            .find(|(t, enc, _)| {
                enc == "ros2msg" && schema::normalize_type_name(t).is_ok_and(|t| t == norm)
            })
            .map(|(_, _, text)| text.clone())
            .unwrap_or_default();
        scan.conns.push(RawConn {
            topic: name,
            type_name: ty,
            encoding: match format.as_str() {
                "cdr" => Ok(Encoding::Cdr),
                other => Err(other.to_string()),
            },
            dialect: Dialect::Ros2,
            definition,
        });
        conn_of.insert(id, scan.conns.len() as u32 - 1);
    }
    let mut stmt = db
        .prepare("SELECT id, topic_id, timestamp, length(data) FROM messages")
        .map_err(err("reading table messages"))?;
    let mut rows = stmt.query([]).map_err(err("reading table messages"))?;
    while let Some(row) = rows.next().map_err(err("reading table messages"))? {
        let id: i64 = row.get(0).map_err(err("reading table messages"))?;
        let topic: i64 = row.get(1).map_err(err("reading table messages"))?;
        let time: i64 = row.get(2).map_err(err("reading table messages"))?;
        let len: i64 = row.get(3).map_err(err("reading table messages"))?;
        let bad = |what: String| BagError::Corrupt {
            path: path.to_path_buf(),
            at: format!("messages row {id}"),
            what,
        };
        let conn = *conn_of.get(&topic).ok_or_else(|| {
            bad(format!(
                "topic_id {topic}, which table topics does not have"
            ))
        })?;
        let time = u64::try_from(time)
            .map_err(|_| bad(format!("timestamp {time}: expected nanoseconds >= 0")))?;
        let len = u32::try_from(len)
            .map_err(|_| bad(format!("data of {len} bytes: expected under 4 GiB")))?;
        scan.locs.push(Loc {
            time,
            conn,
            len,
            place: Place::Row { file, id },
        });
    }
    Ok(!defs.is_empty())
}

/// Decompresses one message of a bag with rosbag2's per-message compression.
pub(crate) fn decompress_message(kind: Compression, data: &[u8]) -> Result<Vec<u8>, String> {
    compress::decompress_unsized(kind, data)
}
