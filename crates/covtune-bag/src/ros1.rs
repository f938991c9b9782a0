//! ROS 1 bags, format 2.0 (wiki.ros.org/Bags/Format/2.0), read record by record.
//!
//! A bag is `#ROSBAG V2.0\n` then records: a `uint32` header length, header fields
//! (`uint32` length, `name=value`), a `uint32` data length, the data. The header field `op`
//! says what the record is: bag header (0x03), chunk (0x05: compression `none`/`bz2`/`lz4`
//! and the decompressed `size`, the data holding connection (0x07) and message data (0x02)
//! records), index data (0x04), chunk info (0x06), connection (0x07, repeated after the last
//! chunk). The scan reads every record front to back and so needs no index: a bag cut short
//! (recording killed) keeps its intact chunks, and the scan says where it stopped.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use crate::BagError;
use crate::compress::{self, Compression};
use crate::decode::Encoding;
use crate::schema::Dialect;
use crate::storage::{Block, Loc, Place, RawConn, Scan, chunk_summary};

/// The first bytes of a ROS 1 bag of format 2.0.
pub(crate) const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MSG_DATA: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX_DATA: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// Header fields of one record, `name=value`.
struct Header<'a> {
    fields: Vec<(&'a [u8], &'a [u8])>,
}

impl<'a> Header<'a> {
    fn parse(mut buf: &'a [u8]) -> Result<Header<'a>, String> {
        let mut fields = Vec::new();
        while !buf.is_empty() {
            let Some((len, rest)) = buf.split_first_chunk::<4>() else {
                return Err(format!(
                    "a header field length needs 4 bytes, {} left",
                    buf.len()
                ));
            };
            let len = u32::from_le_bytes(*len) as usize;
            if len > rest.len() {
                return Err(format!(
                    "a header field of {len} bytes, only {} left in the header",
                    rest.len()
                ));
            }
            let (field, rest) = rest.split_at(len);
            let eq = field
                .iter()
                .position(|&b| b == b'=')
                .ok_or_else(|| "a header field without `=`".to_string())?;
            fields.push((&field[..eq], &field[eq + 1..]));
            buf = rest;
        }
        Ok(Header { fields })
    }

    fn get(&self, name: &str) -> Option<&'a [u8]> {
        self.fields
            .iter()
            .find(|(n, _)| *n == name.as_bytes())
            .map(|(_, v)| *v)
    }

    fn require(&self, name: &str, len: usize) -> Result<&'a [u8], String> {
        match self.get(name) {
            Some(v) if v.len() == len => Ok(v),
            Some(v) => Err(format!(
                "header field `{name}` of {} bytes, expected {len}",
                v.len()
            )),
            None => Err(format!("header field `{name}` missing")),
        }
    }

    fn op(&self) -> Result<u8, String> {
        Ok(self.require("op", 1)?[0])
    }

    fn u32(&self, name: &str) -> Result<u32, String> {
        let v = self.require(name, 4)?;
        Ok(u32::from_le_bytes([v[0], v[1], v[2], v[3]]))
    }

    /// A ROS time field: `uint32` seconds then `uint32` nanoseconds, as \[ns\].
    fn time_ns(&self, name: &str) -> Result<u64, String> {
        let v = self.require(name, 8)?;
        let sec = u64::from(u32::from_le_bytes([v[0], v[1], v[2], v[3]]));
        let nsec = u64::from(u32::from_le_bytes([v[4], v[5], v[6], v[7]]));
        Ok(sec * 1_000_000_000 + nsec)
    }

    fn string(&self, name: &str) -> Option<String> {
        self.get(name)
            .map(|v| String::from_utf8_lossy(v).into_owned())
    }
}

/// One record inside a decompressed chunk: its header bytes and where its data is.
fn next_record(buf: &[u8], pos: usize) -> Result<(&[u8], usize, usize), String> {
    let u32_at = |at: usize| -> Result<usize, String> {
        buf.get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            .ok_or_else(|| format!("a length at byte {at} past the chunk's end"))
    };
    let hlen = u32_at(pos)?;
    let hstart = pos + 4;
    let header = buf
        .get(hstart..hstart.saturating_add(hlen))
        .ok_or_else(|| format!("a header of {hlen} bytes at byte {pos} past the chunk's end"))?;
    let dlen_at = hstart + hlen;
    let dlen = u32_at(dlen_at)?;
    let dstart = dlen_at + 4;
    if dstart.saturating_add(dlen) > buf.len() {
        return Err(format!(
            "a record at byte {pos} with {dlen} bytes of data past the chunk's end"
        ));
    }
    Ok((header, dstart, dlen))
}

/// The connection a connection record declares.
fn connection(header: &Header<'_>, data: &[u8]) -> Result<(u32, RawConn), String> {
    let id = header.u32("conn")?;
    let ch = Header::parse(data).map_err(|e| format!("connection {id}'s header: {e}"))?;
    let topic = header
        .string("topic")
        .or_else(|| ch.string("topic"))
        .ok_or_else(|| format!("connection {id}: no topic"))?;
    let type_name = ch
        .string("type")
        .ok_or_else(|| format!("connection {id} ({topic}): no `type` field"))?;
    Ok((
        id,
        RawConn {
            topic,
            type_name,
            encoding: Ok(Encoding::Ros1),
            dialect: Dialect::Ros1,
            definition: ch.string("message_definition").unwrap_or_default(),
        },
    ))
}

/// Reads up to `n` bytes; fewer only at the end of the file.
fn read_up_to(r: &mut impl Read, n: u64, out: &mut Vec<u8>) -> std::io::Result<usize> {
    out.clear();
    r.take(n).read_to_end(out)
}

/// Scans the bag at `path` as file number `file` of the storage, appending to `scan`.
/// Returns a short description of the file (`7 chunks: bz2 x7`).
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
    read_up_to(&mut r, MAGIC.len() as u64, &mut buf).map_err(io)?;
    if buf != MAGIC {
        return Err(BagError::Format {
            path: path.to_path_buf(),
            what: format!(
                "starts with {:?}: expected a ROS 1 bag of format 2.0 (`#ROSBAG V2.0`)",
                String::from_utf8_lossy(&buf)
            ),
        });
    }
    let mut pos = MAGIC.len() as u64;
    let mut ids: HashMap<u32, u32> = HashMap::new();
    let mut chunks: HashMap<Compression, usize> = HashMap::new();
    let mut header_buf = Vec::new();
    let mut stop = None;
    while pos < file_len {
        let left = file_len - pos;
        // Record header length, header, data length, data: each bounded by what is left.
        if left < 4 {
            stop = Some(format!("{left} stray bytes at byte {pos}"));
            break;
        }
        read_up_to(&mut r, 4, &mut buf).map_err(io)?;
        let hlen = u64::from(u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]));
        if hlen + 8 > left {
            stop = Some(format!(
                "the record at byte {pos} claims a {hlen}-byte header, {} bytes are left",
                left - 4
            ));
            break;
        }
        read_up_to(&mut r, hlen, &mut header_buf).map_err(io)?;
        read_up_to(&mut r, 4, &mut buf).map_err(io)?;
        let dlen = u64::from(u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]));
        let data_at = pos + 8 + hlen;
        if dlen > file_len - data_at {
            stop = Some(format!(
                "the record at byte {pos} claims {dlen} bytes of data, {} bytes are left",
                file_len - data_at
            ));
            break;
        }
        let at = || format!("record at byte {pos}");
        let header = Header::parse(&header_buf).map_err(|e| corrupt(at(), e))?;
        let op = header.op().map_err(|e| corrupt(at(), e))?;
        read_up_to(&mut r, dlen, &mut buf).map_err(io)?;
        match op {
            OP_CHUNK => {
                let at = || format!("chunk at byte {pos}");
                let compression = match header.get("compression") {
                    Some(b"none") => Compression::None,
                    Some(b"bz2") => Compression::Bz2,
                    Some(b"lz4") => Compression::Lz4,
                    other => {
                        return Err(corrupt(
                            at(),
                            format!(
                                "compression {:?}: expected none, bz2 or lz4",
                                other.map(String::from_utf8_lossy)
                            ),
                        ));
                    }
                };
                let size = header.u32("size").map_err(|e| corrupt(at(), e))?;
                let data = compress::decompress(compression, &buf, size.into())
                    .map_err(|e| corrupt(at(), e))?;
                if u32::try_from(scan.blocks.len()).is_err() {
                    return Err(corrupt(at(), "more than 2^32 chunks".into()));
                }
                let block = scan.blocks.len() as u32;
                let keep = Block {
                    file,
                    offset: data_at,
                    len: dlen,
                    compression,
                    size: size.into(),
                    data: None,
                };
                *chunks.entry(compression).or_default() += 1;
                chunk_records(&data, block, &mut ids, scan).map_err(|e| corrupt(at(), e))?;
                scan.push_block(keep, data);
            }
            OP_CONNECTION => {
                let (id, conn) = connection(&header, &buf).map_err(|e| corrupt(at(), e))?;
                ids.entry(id).or_insert_with(|| {
                    scan.conns.push(conn);
                    scan.conns.len() as u32 - 1
                });
            }
            OP_MSG_DATA => {
                // Not in chunks: format 2.0 writers never do this, but the layout is clear.
                let (conn, time) = message_header(&header, &ids).map_err(|e| corrupt(at(), e))?;
                scan.locs.push(Loc {
                    time,
                    conn,
                    len: dlen as u32,
                    place: Place::Direct {
                        file,
                        offset: data_at,
                    },
                });
            }
            OP_BAG_HEADER | OP_INDEX_DATA | OP_CHUNK_INFO => {}
            other => {
                return Err(corrupt(
                    at(),
                    format!("op {other:#04x}: expected a record type of format 2.0 (0x02..0x07)"),
                ));
            }
        }
        pos = data_at + dlen;
    }
    if let Some(why) = stop {
        if scan.locs.is_empty() {
            // Nothing intact before the break: not a bag cut short but a broken one.
            return Err(corrupt(
                format!("byte {pos}"),
                format!("{why}; no message before it"),
            ));
        }
        scan.truncated = Some(format!(
            "{why}: read {} messages in {} intact chunks before it",
            scan.locs.len(),
            scan.blocks.len()
        ));
    }
    Ok(format!("format 2.0, {}", chunk_summary(&chunks)))
}

fn message_header(header: &Header<'_>, ids: &HashMap<u32, u32>) -> Result<(u32, u64), String> {
    let id = header.u32("conn")?;
    let conn = *ids.get(&id).ok_or_else(|| {
        format!("a message of connection {id}, which the bag has not declared before it")
    })?;
    Ok((conn, header.time_ns("time")?))
}

/// Registers the connection and message records of one decompressed chunk.
fn chunk_records(
    data: &[u8],
    block: u32,
    ids: &mut HashMap<u32, u32>,
    scan: &mut Scan,
) -> Result<(), String> {
    let mut pos = 0;
    while pos < data.len() {
        let (hbytes, dstart, dlen) = next_record(data, pos)?;
        let ctx = |e: String| format!("record at byte {pos} of the decompressed chunk: {e}");
        let header = Header::parse(hbytes).map_err(ctx)?;
        match header.op().map_err(ctx)? {
            OP_CONNECTION => {
                let (id, conn) = connection(&header, &data[dstart..dstart + dlen]).map_err(ctx)?;
                ids.entry(id).or_insert_with(|| {
                    scan.conns.push(conn);
                    scan.conns.len() as u32 - 1
                });
            }
            OP_MSG_DATA => {
                let (conn, time) = message_header(&header, ids).map_err(ctx)?;
                scan.locs.push(Loc {
                    time,
                    conn,
                    // Both fit: the chunk is at most 4 GiB (its `size` is a uint32).
                    len: dlen as u32,
                    place: Place::Chunk {
                        block,
                        offset: dstart as u32,
                    },
                });
            }
            other => {
                return Err(ctx(format!(
                    "op {other:#04x}: expected a connection (0x07) or message data (0x02)"
                )));
            }
        }
        pos = dstart + dlen;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One record: header fields, then data.
    fn record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
        let mut header = Vec::new();
        for (name, value) in fields {
            let mut f = name.as_bytes().to_vec();
            f.push(b'=');
            f.extend_from_slice(value);
            header.extend((f.len() as u32).to_le_bytes());
            header.extend(f);
        }
        let mut out = (header.len() as u32).to_le_bytes().to_vec();
        out.extend(header);
        out.extend((data.len() as u32).to_le_bytes());
        out.extend(data);
        out
    }

    fn connection_record(id: u32) -> Vec<u8> {
        let conn_header = record(
            &[
                ("topic", b"/x"),
                ("type", b"std_msgs/Float64"),
                ("message_definition", b"float64 data\n"),
            ],
            &[],
        );
        // A connection's data is a header without the data part: drop the trailing length.
        let inner = &conn_header[4..conn_header.len() - 4];
        record(
            &[
                ("op", &[OP_CONNECTION]),
                ("conn", &id.to_le_bytes()),
                ("topic", b"/x"),
            ],
            inner,
        )
    }

    fn message_record(conn: u32, sec: u32, value: f64) -> Vec<u8> {
        let mut time = sec.to_le_bytes().to_vec();
        time.extend(5u32.to_le_bytes());
        record(
            &[
                ("op", &[OP_MSG_DATA]),
                ("conn", &conn.to_le_bytes()),
                ("time", &time),
            ],
            &value.to_le_bytes(),
        )
    }

    fn scan_bytes(bytes: &[u8]) -> Result<(Scan, String), BagError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.bag");
        std::fs::write(&path, bytes).unwrap();
        let mut found = Scan::default();
        let detail = super::scan(&path, 0, &mut found)?;
        Ok((found, detail))
    }

    #[test]
    fn messages_outside_chunks_are_found_with_their_times() {
        let mut bag = MAGIC.to_vec();
        bag.extend(connection_record(3));
        bag.extend(message_record(3, 10, 1.5));
        bag.extend(message_record(3, 11, 2.5));
        let (scan, detail) = scan_bytes(&bag).unwrap();
        assert_eq!(detail, "format 2.0, 0 chunks");
        assert_eq!(scan.conns.len(), 1);
        assert_eq!(scan.conns[0].type_name, "std_msgs/Float64");
        let times: Vec<u64> = scan.locs.iter().map(|l| l.time).collect();
        assert_eq!(times, [10_000_000_005, 11_000_000_005]);
        assert!(scan.truncated.is_none());
    }

    #[test]
    fn a_message_of_an_undeclared_connection_is_an_error_naming_the_record() {
        let mut bag = MAGIC.to_vec();
        bag.extend(message_record(9, 10, 1.5));
        let e = scan_bytes(&bag).err().unwrap().to_string();
        assert!(
            e.contains("record at byte 13") && e.contains("connection 9"),
            "{e}"
        );
    }

    #[test]
    fn a_cut_in_the_last_record_keeps_the_ones_before_and_says_where() {
        let mut bag = MAGIC.to_vec();
        bag.extend(connection_record(0));
        bag.extend(message_record(0, 10, 1.5));
        let cut_at = bag.len();
        bag.extend(message_record(0, 11, 2.5));
        bag.truncate(bag.len() - 3);
        let (scan, _) = scan_bytes(&bag).unwrap();
        assert_eq!(scan.locs.len(), 1);
        let why = scan.truncated.unwrap();
        assert!(why.contains(&format!("record at byte {cut_at}")), "{why}");
    }

    #[test]
    fn an_unknown_chunk_compression_is_an_error() {
        let mut bag = MAGIC.to_vec();
        bag.extend(record(
            &[
                ("op", &[OP_CHUNK]),
                ("compression", b"gzip"),
                ("size", &0u32.to_le_bytes()),
            ],
            &[],
        ));
        let e = scan_bytes(&bag).err().unwrap().to_string();
        assert!(
            e.contains("chunk at byte 13") && e.contains("expected none, bz2 or lz4"),
            "{e}"
        );
    }
}
