//! MCAP files (mcap.dev/spec), read record by record from the front.
//!
//! After the 8-byte magic, every record is an opcode (`uint8`), a length (`uint64`) and the
//! body. The scan keeps schemas (0x03), channels (0x04), messages (0x05) and chunks (0x06:
//! compression `""`, `zstd` or `lz4`, holding schema, channel and message records), and
//! skips the rest (indexes, statistics, attachments, metadata). Reading front to back needs
//! no summary section or index, so a file without one reads the same, and a file cut short
//! keeps its intact chunks (the scan says where it stopped). The summary section, which only
//! repeats and indexes the data section, is skipped.
//!
//! The records are parsed here rather than by the `mcap` crate: six record layouts, with every
//! length checked against its record before anything is allocated (the crate reserves a
//! string's claimed length up front), and none of the crate's proc-macro build cost.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use crate::BagError;
use crate::compress::{self, Compression};
use crate::decode::Encoding;
use crate::schema::Dialect;
use crate::storage::{Block, Loc, Place, RawConn, Scan, chunk_summary};

/// The first (and last) 8 bytes of an MCAP file.
pub(crate) const MAGIC: &[u8] = &[0x89, b'M', b'C', b'A', b'P', 0x30, b'\r', b'\n'];

const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_DATA_END: u8 = 0x0f;

/// A cursor over one record body; every read is checked against the body's end.
struct Body<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Body<'a> {
    fn new(buf: &'a [u8]) -> Self {
        Body { buf, pos: 0 }
    }

    fn bytes(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.buf.len() - self.pos;
        if n > left as u64 {
            return Err(format!(
                "{what}: {n} bytes claimed at byte {} of the record, {left} left",
                self.pos
            ));
        }
        let s = &self.buf[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    fn u16(&mut self, what: &str) -> Result<u16, String> {
        let b = self.bytes(2, what)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.bytes(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let b = self.bytes(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    fn string(&mut self, what: &str) -> Result<String, String> {
        let n = self.u32(what)?;
        let b = self.bytes(n.into(), what)?;
        String::from_utf8(b.to_vec()).map_err(|_| format!("{what}: not UTF-8"))
    }

    fn rest(&mut self) -> &'a [u8] {
        let s = &self.buf[self.pos..];
        self.pos = self.buf.len();
        s
    }
}

struct SchemaRec {
    name: String,
    encoding: String,
    data: String,
}

struct ChannelRec {
    schema: u16,
    topic: String,
    encoding: String,
}

/// What one file's records declare, by their ids in that file.
#[derive(Default)]
struct Decls {
    schemas: HashMap<u16, SchemaRec>,
    channels: HashMap<u16, ChannelRec>,
    /// Channel id of each loc pushed for this file (resolved to connections at the end).
    loc_channels: Vec<u16>,
}

impl Decls {
    /// Handles a schema, channel or message record; `place` is where a message's data is.
    fn record(
        &mut self,
        op: u8,
        body: &[u8],
        place: impl FnOnce(usize) -> Place,
        locs: &mut Vec<Loc>,
    ) -> Result<(), String> {
        let mut b = Body::new(body);
        match op {
            OP_SCHEMA => {
                let id = b.u16("schema id")?;
                let name = b.string("schema name")?;
                let encoding = b.string("schema encoding")?;
                let n = b.u32("schema data")?;
                let data = String::from_utf8_lossy(b.bytes(n.into(), "schema data")?).into_owned();
                self.schemas.entry(id).or_insert(SchemaRec {
                    name,
                    encoding,
                    data,
                });
            }
            OP_CHANNEL => {
                let id = b.u16("channel id")?;
                let schema = b.u16("channel schema id")?;
                let topic = b.string("channel topic")?;
                let encoding = b.string("channel message encoding")?;
                // The metadata map (QoS profiles) follows; nothing here needs it.
                self.channels.entry(id).or_insert(ChannelRec {
                    schema,
                    topic,
                    encoding,
                });
            }
            OP_MESSAGE => {
                let channel = b.u16("message channel id")?;
                let _sequence = b.u32("message sequence")?;
                let log_time = b.u64("message log time")?;
                let _publish_time = b.u64("message publish time")?;
                let start = b.pos;
                let data = b.rest();
                let len = u32::try_from(data.len())
                    .map_err(|_| format!("a message of {} bytes (over 4 GiB)", data.len()))?;
                locs.push(Loc {
                    time: log_time,
                    conn: 0, // resolved in `finish`
                    len,
                    place: place(start),
                });
                self.loc_channels.push(channel);
            }
            _ => {}
        }
        Ok(())
    }

    /// Turns this file's channels into connections and points its locs at them.
    fn finish(self, path: &Path, first_loc: usize, scan: &mut Scan) -> Result<(), BagError> {
        let mut conn_of: HashMap<u16, u32> = HashMap::new();
        let mut ids: Vec<&u16> = self.channels.keys().collect();
        ids.sort();
        for id in ids {
            let ch = &self.channels[id];
            let schema = self.schemas.get(&ch.schema);
            let encoding = match ch.encoding.as_str() {
                "ros1" => Ok(Encoding::Ros1),
                "cdr" => Ok(Encoding::Cdr),
                other => Err(other.to_string()),
            };
            let (type_name, definition, dialect) = match schema {
                Some(s) => {
                    let dialect = match (s.encoding.as_str(), &encoding) {
                        ("ros1msg", _) | (_, Ok(Encoding::Ros1)) => Dialect::Ros1,
                        _ => Dialect::Ros2,
                    };
                    // Another schema language (ros2idl, protobuf, ...) leaves the built-ins.
                    let text = if matches!(s.encoding.as_str(), "ros1msg" | "ros2msg") {
                        s.data.clone()
                    } else {
                        String::new()
                    };
                    (s.name.clone(), text, dialect)
                }
                None => (String::new(), String::new(), Dialect::Ros2),
            };
            scan.conns.push(RawConn {
                topic: ch.topic.clone(),
                type_name,
                encoding,
                dialect,
                definition,
            });
            conn_of.insert(*id, scan.conns.len() as u32 - 1);
        }
        for (k, ch) in self.loc_channels.iter().enumerate() {
            let conn = conn_of.get(ch).ok_or_else(|| BagError::Corrupt {
                path: path.to_path_buf(),
                at: format!("message {k} of the file"),
                what: format!("channel {ch}, which the file never declares"),
            })?;
            scan.locs[first_loc + k].conn = *conn;
        }
        Ok(())
    }
}

/// Scans the MCAP file at `path` as file number `file` of the storage, appending to `scan`.
/// Returns a short description (`3 chunks: zstd x3, summary`).
pub(crate) fn scan(path: &Path, file: u32, scan: &mut Scan) -> Result<String, BagError> {
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let corrupt = |at: String, what: String| BagError::Corrupt {
        path: path.to_path_buf(),
        at,
        what,
    };
    let f = File::open(path).map_err(io)?;
    let file_len = f.metadata().map_err(io)?.len();
    let mut r = BufReader::new(f);
    let mut buf = Vec::new();
    r.by_ref()
        .take(MAGIC.len() as u64)
        .read_to_end(&mut buf)
        .map_err(io)?;
    if buf != MAGIC {
        return Err(BagError::Format {
            path: path.to_path_buf(),
            what: format!("starts with {buf:02x?}: expected the MCAP magic {MAGIC:02x?}"),
        });
    }
    let first_loc = scan.locs.len();
    let mut decls = Decls::default();
    let mut pos = MAGIC.len() as u64;
    let mut chunks: HashMap<Compression, usize> = HashMap::new();
    let mut direct = 0usize;
    let mut profile = String::new();
    let mut after_data_end = false;
    let mut summary = false;
    let mut footer = false;
    let mut stop = None;
    while pos < file_len {
        let left = file_len - pos;
        if left < 9 {
            stop = Some(format!("{left} stray bytes at byte {pos}"));
            break;
        }
        buf.clear();
        r.by_ref().take(9).read_to_end(&mut buf).map_err(io)?;
        let op = buf[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&buf[1..9]);
        let len = u64::from_le_bytes(len_bytes);
        if len > left - 9 {
            stop = Some(format!(
                "the record (opcode {op:#04x}) at byte {pos} claims {len} bytes, {} are left",
                left - 9
            ));
            break;
        }
        let body_at = pos + 9;
        buf.clear();
        r.by_ref().take(len).read_to_end(&mut buf).map_err(io)?;
        let at = || format!("record (opcode {op:#04x}) at byte {pos}");
        match op {
            OP_HEADER => {
                profile = Body::new(&buf)
                    .string("header profile")
                    .map_err(|e| corrupt(at(), e))?;
            }
            OP_FOOTER => {
                footer = true;
                pos = body_at + len;
                break;
            }
            OP_DATA_END => after_data_end = true,
            OP_CHUNK => {
                let at = || format!("chunk at byte {pos}");
                let mut b = Body::new(&buf);
                let head = (|| -> Result<_, String> {
                    let _start = b.u64("chunk start time")?;
                    let _end = b.u64("chunk end time")?;
                    let size = b.u64("chunk uncompressed size")?;
                    let crc = b.u32("chunk uncompressed crc")?;
                    let compression = b.string("chunk compression")?;
                    let n = b.u64("chunk records")?;
                    let data_at = b.pos;
                    let data = b.bytes(n, "chunk records")?;
                    Ok((size, crc, compression, data_at, data))
                })();
                let (size, crc, compression, data_at, data) = head.map_err(|e| corrupt(at(), e))?;
                let compression = match compression.as_str() {
                    "" => Compression::None,
                    "zstd" => Compression::Zstd,
                    "lz4" => Compression::Lz4,
                    other => {
                        return Err(corrupt(
                            at(),
                            format!("compression {other:?}: expected \"\", zstd or lz4"),
                        ));
                    }
                };
                let records =
                    compress::decompress(compression, data, size).map_err(|e| corrupt(at(), e))?;
                if crc != 0 && crc32fast::hash(&records) != crc {
                    return Err(corrupt(
                        at(),
                        format!("CRC of the decompressed records is not the {crc:#010x} recorded"),
                    ));
                }
                if u32::try_from(scan.blocks.len()).is_err() {
                    return Err(corrupt(at(), "more than 2^32 chunks".into()));
                }
                let block = scan.blocks.len() as u32;
                let keep = Block {
                    file,
                    offset: body_at + data_at as u64,
                    len: data.len() as u64,
                    compression,
                    size,
                    data: None,
                };
                *chunks.entry(compression).or_default() += 1;
                chunk_records(&records, block, &mut decls, &mut scan.locs)
                    .map_err(|e| corrupt(at(), e))?;
                scan.push_block(keep, records);
            }
            // The summary repeats what the data section declared (channels and schemas must
            // come before their messages there): a linear read needs none of it, and a
            // damaged summary does not stop the messages from being read.
            _ if after_data_end => summary = true,
            OP_SCHEMA | OP_CHANNEL | OP_MESSAGE => {
                if op == OP_MESSAGE {
                    direct += 1;
                }
                decls
                    .record(
                        op,
                        &buf,
                        |start| Place::Direct {
                            file,
                            offset: body_at + start as u64,
                        },
                        &mut scan.locs,
                    )
                    .map_err(|e| corrupt(at(), e))?;
            }
            _ => {}
        }
        pos = body_at + len;
    }
    if stop.is_none() && !footer {
        stop = Some(format!("no footer: the file ends at byte {pos}"));
    }
    if footer && pos + MAGIC.len() as u64 > file_len {
        stop = Some(format!("no closing magic after the footer at byte {pos}"));
    }
    let n_chunks = scan.blocks.iter().filter(|b| b.file == file).count();
    if let Some(why) = stop {
        if scan.locs.len() == first_loc {
            // Nothing intact before the break: not a file cut short but a broken one.
            return Err(corrupt(
                format!("byte {pos}"),
                format!("{why}; no message before it"),
            ));
        }
        scan.truncated = Some(format!(
            "{why}: read {} messages in {n_chunks} intact chunks before it",
            scan.locs.len() - first_loc
        ));
    }
    decls.finish(path, first_loc, scan)?;
    let mut detail = if profile.is_empty() {
        String::new()
    } else {
        format!("profile {profile}, ")
    };
    detail.push_str(&chunk_summary(&chunks));
    if direct > 0 {
        detail.push_str(&format!(", {direct} messages outside chunks"));
    }
    detail.push_str(if summary { ", summary" } else { ", no summary" });
    Ok(detail)
}

/// Registers the schema, channel and message records of one decompressed chunk.
fn chunk_records(
    data: &[u8],
    block: u32,
    decls: &mut Decls,
    locs: &mut Vec<Loc>,
) -> Result<(), String> {
    let mut pos = 0usize;
    while pos < data.len() {
        let head = data
            .get(pos..pos + 9)
            .ok_or_else(|| format!("a record header at byte {pos} past the chunk's end"))?;
        let op = head[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&head[1..9]);
        let len = u64::from_le_bytes(len_bytes);
        let start = pos + 9;
        if len > (data.len() - start) as u64 {
            return Err(format!(
                "the record (opcode {op:#04x}) at byte {pos} of the decompressed chunk claims \
                 {len} bytes, {} are left",
                data.len() - start
            ));
        }
        let end = start + len as usize;
        decls
            .record(
                op,
                &data[start..end],
                |at| Place::Chunk {
                    block,
                    // A chunk is at most 1 GiB (compress::MAX_CHUNK_BYTES).
                    offset: (start + at) as u32,
                },
                locs,
            )
            .map_err(|e| format!("record at byte {pos} of the decompressed chunk: {e}"))?;
        pos = end;
    }
    Ok(())
}
