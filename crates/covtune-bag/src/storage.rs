//! What the container readers ([`crate::ros1`], [`crate::mcapfile`], [`crate::sqlite`]) hand
//! to [`crate::Bag`]: the connections, where each message is, and how to fetch its bytes again.

use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::BagError;
use crate::compress::{self, Compression};
use crate::decode::Encoding;
use crate::schema::Dialect;

/// A connection (ROS 1), channel (MCAP) or topic (rosbag2) as the file declares it.
#[derive(Clone, Debug)]
pub(crate) struct RawConn {
    /// Topic name.
    pub topic: String,
    /// Type as written (`pkg/Type` or `pkg/msg/Type`).
    pub type_name: String,
    /// Message encoding; `Err(name)` for one this crate does not decode.
    pub encoding: Result<Encoding, String>,
    /// Dialect of the definition text.
    pub dialect: Dialect,
    /// The definition text, empty when the file has none.
    pub definition: String,
}

/// Where one message's bytes are.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Place {
    /// Inside decompressed chunk `block` at `offset`.
    Chunk { block: u32, offset: u32 },
    /// Directly in file `file` at byte `offset`.
    Direct { file: u32, offset: u64 },
    /// Row `id` of the `messages` table of database `file`.
    Row { file: u32, id: i64 },
}

/// One message: its record time, connection and place.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Loc {
    /// Record (receive) time \[ns since the epoch, or since the simulation start\].
    pub time: u64,
    /// Index into [`Scan::conns`].
    pub conn: u32,
    /// Length of the serialised message \[bytes\].
    pub len: u32,
    /// Where it is.
    pub place: Place,
}

/// A compressed chunk of a file.
#[derive(Clone, Debug)]
pub(crate) struct Block {
    /// Index into the storage's files.
    pub file: u32,
    /// Byte offset of the compressed data in the file.
    pub offset: u64,
    /// Compressed length \[bytes\].
    pub len: u64,
    /// How it is compressed.
    pub compression: Compression,
    /// Decompressed length \[bytes\].
    pub size: u64,
    /// The decompressed data, kept from the scan while the bag's chunks fit in
    /// [`KEEP_DECOMPRESSED_BYTES`]; else decompressed again when read.
    pub data: Option<Arc<[u8]>>,
}

/// How many decompressed bytes a bag keeps from its scan \[bytes\], so that reading its
/// messages does not decompress its chunks again.
pub(crate) const KEEP_DECOMPRESSED_BYTES: u64 = 256 << 20;

/// What a container reader found.
#[derive(Default)]
pub(crate) struct Scan {
    pub conns: Vec<RawConn>,
    pub locs: Vec<Loc>,
    pub blocks: Vec<Block>,
    /// Why and where reading stopped early, if it did (a truncated file).
    pub truncated: Option<String>,
    /// Decompressed bytes kept in `blocks` so far.
    pub kept: u64,
}

impl Scan {
    /// Adds a chunk, keeping its decompressed data while the budget allows.
    pub fn push_block(&mut self, mut block: Block, data: Vec<u8>) -> u32 {
        if self.kept + data.len() as u64 <= KEEP_DECOMPRESSED_BYTES {
            self.kept += data.len() as u64;
            block.data = Some(data.into());
        }
        self.blocks.push(block);
        (self.blocks.len() - 1) as u32
    }
}

/// `7 chunks: bz2 x7` (or `1 chunk: none x1`, `0 chunks`) from the chunk count per
/// compression, for a bag's storage description.
pub(crate) fn chunk_summary(chunks: &HashMap<Compression, usize>) -> String {
    let n: usize = chunks.values().sum();
    let mut kinds: Vec<_> = chunks.iter().collect();
    kinds.sort();
    let kinds: Vec<String> = kinds
        .iter()
        .map(|(c, k)| format!("{} x{k}", c.name()))
        .collect();
    format!(
        "{n} chunk{}{}{}",
        if n == 1 { "" } else { "s" },
        if kinds.is_empty() { "" } else { ": " },
        kinds.join(", ")
    )
}

/// How to read message bytes again after the scan.
pub(crate) enum Storage {
    /// ROS 1 bags and MCAP files.
    Files {
        paths: Vec<PathBuf>,
        blocks: Vec<Block>,
    },
    /// rosbag2 SQLite databases.
    Sqlite(crate::sqlite::Databases),
}

/// Per-iterator state: the open file, and the chunk decompressed last.
#[derive(Default)]
pub(crate) struct Cache {
    file: Option<(u32, File)>,
    block: Option<u32>,
    data: Vec<u8>,
    scratch: Vec<u8>,
}

/// Reads `len` bytes at `offset` of an open file, with the file named in the error.
pub(crate) fn read_at(
    path: &Path,
    file: &mut File,
    offset: u64,
    len: u64,
    out: &mut Vec<u8>,
) -> Result<(), BagError> {
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    file.seek(SeekFrom::Start(offset)).map_err(io)?;
    out.clear();
    let got = file.by_ref().take(len).read_to_end(out).map_err(io)?;
    if (got as u64) < len {
        return Err(BagError::Corrupt {
            path: path.to_path_buf(),
            at: format!("byte {offset}"),
            what: format!("{len} bytes expected, the file ends after {got}"),
        });
    }
    Ok(())
}

impl Storage {
    /// The bytes of the message at `loc`.
    pub fn read<'a>(&'a self, loc: &Loc, cache: &'a mut Cache) -> Result<&'a [u8], BagError> {
        let len = loc.len as usize;
        match (self, loc.place) {
            (Storage::Files { paths, blocks }, Place::Chunk { block, offset }) => {
                let b = &blocks[block as usize];
                let path = &paths[b.file as usize];
                let start = offset as usize;
                if let Some(data) = &b.data {
                    return data
                        .get(start..start + len)
                        .ok_or_else(|| BagError::Corrupt {
                            path: path.clone(),
                            at: format!("chunk at byte {}", b.offset),
                            what: "a message lies past the chunk's end".into(),
                        });
                }
                if cache.block != Some(block) {
                    cache.block = None;
                    let file = open_cached(paths, b.file, &mut cache.file)?;
                    read_at(path, file, b.offset, b.len, &mut cache.scratch)?;
                    cache.data = compress::decompress(b.compression, &cache.scratch, b.size)
                        .map_err(|what| BagError::Corrupt {
                            path: path.clone(),
                            at: format!("chunk at byte {}", b.offset),
                            what,
                        })?;
                    cache.block = Some(block);
                }
                cache
                    .data
                    .get(start..start + len)
                    .ok_or_else(|| BagError::Corrupt {
                        path: path.clone(),
                        at: format!("chunk at byte {}", b.offset),
                        what: "a message lies past the chunk's end".into(),
                    })
            }
            (Storage::Files { paths, .. }, Place::Direct { file, offset }) => {
                let path = &paths[file as usize];
                let f = open_cached(paths, file, &mut cache.file)?;
                read_at(path, f, offset, loc.len.into(), &mut cache.data)?;
                cache.block = None;
                Ok(&cache.data)
            }
            (Storage::Sqlite(db), Place::Row { file, id }) => {
                db.read(file, id, &mut cache.data)?;
                cache.block = None;
                Ok(&cache.data)
            }
            (_, place) => Err(BagError::Corrupt {
                path: PathBuf::new(),
                at: format!("{place:?}"),
                what: "internal: a message place that its storage does not have".into(),
            }),
        }
    }
}

fn open_cached<'f>(
    paths: &[PathBuf],
    file: u32,
    slot: &'f mut Option<(u32, File)>,
) -> Result<&'f mut File, BagError> {
    if !matches!(slot, Some((i, _)) if *i == file) {
        let path = &paths[file as usize];
        let f = File::open(path).map_err(|source| BagError::Io {
            path: path.clone(),
            source,
        })?;
        *slot = Some((file, f));
    }
    match slot {
        Some((_, f)) => Ok(f),
        None => Err(BagError::Corrupt {
            path: paths[file as usize].clone(),
            at: "open".into(),
            what: "internal: the file was not kept open".into(),
        }),
    }
}
