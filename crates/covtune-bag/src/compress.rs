//! Chunk decompression for the containers: bz2 and LZ4 frames (ROS 1), zstd and LZ4 frames
//! (MCAP, rosbag2's message compression), all in pure Rust.
//!
//! The size a container declares for the decompressed data is checked against a hard limit
//! before anything is allocated, the buffer grows only as data really comes out, and output
//! past the declared size is an error: a corrupt size field costs neither memory nor time.

use std::io::Read;

/// The largest decompressed chunk accepted \[bytes\]: rosbag writes 768 KiB chunks, MCAP writers
/// a few MiB; a size above this is taken as corrupt.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// A chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Compression {
    /// Stored as is.
    None,
    /// bzip2 (ROS 1 `bz2`).
    Bz2,
    /// LZ4 frame format (ROS 1 `lz4`, MCAP `lz4`).
    Lz4,
    /// Zstandard (MCAP `zstd`, rosbag2 `zstd`).
    Zstd,
}

impl Compression {
    /// The name the containers use (`none`, `bz2`, `lz4`, `zstd`).
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Bz2 => "bz2",
            Compression::Lz4 => "lz4",
            Compression::Zstd => "zstd",
        }
    }
}

/// Decompresses `src` that the container says holds `expected` bytes; the error says what
/// went wrong (the caller names the file and the chunk).
pub fn decompress(kind: Compression, src: &[u8], expected: u64) -> Result<Vec<u8>, String> {
    if expected > MAX_CHUNK_BYTES {
        return Err(format!(
            "declared size {expected} bytes is above the limit of {MAX_CHUNK_BYTES} bytes"
        ));
    }
    // `expected` <= 1 GiB fits in usize on every supported target.
    let expected = expected as usize;
    if kind == Compression::None {
        if src.len() != expected {
            return Err(format!(
                "uncompressed data of {} bytes where {expected} were declared",
                src.len()
            ));
        }
        return Ok(src.to_vec());
    }
    // Start with what the data can plausibly hold and let it grow as it really comes out.
    let mut out = Vec::with_capacity(expected.min(src.len().saturating_mul(8) + 4096));
    inflate(kind, src, expected as u64 + 1, &mut out)?;
    if out.len() > expected {
        return Err(format!(
            "{} data decompresses to more than the {expected} bytes declared",
            kind.name()
        ));
    }
    if out.len() < expected {
        return Err(format!(
            "{} data decompresses to {} bytes where {expected} were declared",
            kind.name(),
            out.len()
        ));
    }
    Ok(out)
}

/// Decompresses `src` whose decompressed size is not recorded (rosbag2's per-message
/// compression), up to [`MAX_CHUNK_BYTES`].
pub fn decompress_unsized(kind: Compression, src: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    inflate(kind, src, MAX_CHUNK_BYTES + 1, &mut out)?;
    if out.len() as u64 > MAX_CHUNK_BYTES {
        return Err(format!(
            "{} data decompresses to more than {MAX_CHUNK_BYTES} bytes",
            kind.name()
        ));
    }
    Ok(out)
}

/// Decompresses `src` into `out`, at most `limit` bytes.
fn inflate(kind: Compression, src: &[u8], limit: u64, out: &mut Vec<u8>) -> Result<(), String> {
    let res = match kind {
        Compression::None => src.take(limit).read_to_end(out),
        Compression::Bz2 => bzip2::read::MultiBzDecoder::new(src)
            .take(limit)
            .read_to_end(out),
        Compression::Lz4 => lz4_flex::frame::FrameDecoder::new(src)
            .take(limit)
            .read_to_end(out),
        Compression::Zstd => zstd_frames(src, limit, out),
    };
    res.map(|_| ())
        .map_err(|e| format!("{} data does not decompress: {e}", kind.name()))
}

/// Decodes consecutive zstd frames (writers may emit more than one) up to `limit` bytes.
fn zstd_frames(mut src: &[u8], limit: u64, out: &mut Vec<u8>) -> std::io::Result<usize> {
    let start = out.len();
    while !src.is_empty() && ((out.len() - start) as u64) < limit {
        let left = limit - (out.len() - start) as u64;
        let dec = ruzstd::decoding::StreamingDecoder::new(&mut src)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
        dec.take(left).read_to_end(out)?;
    }
    Ok(out.len() - start)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_declared_size_above_the_limit_is_refused_before_allocating() {
        let e = decompress(Compression::Bz2, &[0; 10], 4 << 30).unwrap_err();
        assert!(e.contains("above the limit"), "{e}");
    }

    #[test]
    fn garbage_is_an_error_for_every_compression() {
        for kind in [Compression::Bz2, Compression::Lz4, Compression::Zstd] {
            assert!(decompress(kind, b"not compressed at all", 100).is_err());
        }
    }

    #[test]
    fn lz4_frame_round_trips_and_a_wrong_declared_size_is_an_error() {
        let data: Vec<u8> = (0..5000u32).map(|i| (i % 251) as u8).collect();
        let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
        std::io::Write::write_all(&mut enc, &data).unwrap();
        let packed = enc.finish().unwrap();
        assert_eq!(decompress(Compression::Lz4, &packed, 5000).unwrap(), data);
        assert!(decompress(Compression::Lz4, &packed, 4999).is_err());
        assert!(decompress(Compression::Lz4, &packed, 5001).is_err());
    }

    #[test]
    fn uncompressed_data_must_have_the_declared_size() {
        assert_eq!(decompress(Compression::None, b"abc", 3).unwrap(), b"abc");
        assert!(decompress(Compression::None, b"abc", 4).is_err());
    }
}
