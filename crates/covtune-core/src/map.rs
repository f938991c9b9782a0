//! First stage of the pipeline: ROS map_server occupancy maps (a YAML file naming a PNG or a
//! PNM image: PBM, PGM or PPM), read exactly as map_server reads them.

use std::path::{Path, PathBuf};

use image::DynamicImage;
use serde_yaml_ng::Value;

/// Value of a free cell, as in `nav_msgs/OccupancyGrid`.
pub const FREE: i8 = 0;
/// Value of an occupied cell.
pub const OCCUPIED: i8 = 100;
/// Value of an unknown cell.
pub const UNKNOWN: i8 = -1;

/// An occupancy grid in map_server's layout: row 0 is the **bottom** row of the image (lowest y).
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// Number of columns (image width) \[cells\].
    pub width: usize,
    /// Number of rows (image height) \[cells\].
    pub height: usize,
    /// Cell edge length [m/cell]. Typical 0.05.
    pub resolution: f64,
    /// World position of the lower-left corner of cell (0, 0) \[m\].
    pub origin_x: f64,
    /// World position of the lower-left corner of cell (0, 0) \[m\].
    pub origin_y: f64,
    /// Cell values, row-major from the bottom row: 0 free, 100 occupied, -1 unknown,
    /// 1..=99 in `scale` mode; raw grey values in `raw` mode.
    pub data: Vec<i8>,
}

impl OccupancyGrid {
    /// The value of cell (`ix` column, `iy` row from the bottom).
    pub fn get(&self, ix: usize, iy: usize) -> i8 {
        self.data[iy * self.width + ix]
    }

    /// World coordinates of the centre of cell (`ix`, `iy`) \[m\].
    pub fn cell_center(&self, ix: usize, iy: usize) -> (f64, f64) {
        (
            self.origin_x + (ix as f64 + 0.5) * self.resolution,
            self.origin_y + (iy as f64 + 0.5) * self.resolution,
        )
    }

    /// The cell containing world point (`x`, `y`) \[m\], or `None` outside the map.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = ((x - self.origin_x) / self.resolution).floor();
        let fy = ((y - self.origin_y) / self.resolution).floor();
        if fx < 0.0 || fy < 0.0 || fx >= self.width as f64 || fy >= self.height as f64 {
            return None;
        }
        Some((fx as usize, fy as usize))
    }

    /// Map extent along x \[m\].
    pub fn size_x(&self) -> f64 {
        self.width as f64 * self.resolution
    }

    /// Map extent along y \[m\].
    pub fn size_y(&self) -> f64 {
        self.height as f64 * self.resolution
    }
}

/// How map_server turns a pixel's grey level into a cell value (the YAML `mode` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MapMode {
    /// Free (0), occupied (100) or unknown (-1). map_server's default.
    #[default]
    Trinary,
    /// Free, occupied, and 0..=99 in between (unknown only where alpha is 0).
    Scale,
    /// The averaged grey level itself, 0..=255 stored as `i8` by wrapping (200 reads as -56),
    /// as map_server's `unsigned char` -> `int8` assignment does.
    Raw,
}

/// The contents of a map_server YAML file, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct MapMetadata {
    /// The image file, already resolved against the YAML file's directory.
    pub image: PathBuf,
    /// Cell edge length [m/cell]. Must be > 0; typical 0.05.
    pub resolution: f64,
    /// World x of the lower-left corner of the image (`origin[0]`) \[m\].
    pub origin_x: f64,
    /// World y of the lower-left corner of the image (`origin[1]`) \[m\].
    pub origin_y: f64,
    /// Whether white means occupied and black free.
    pub negate: bool,
    /// Occupancy probability above which a cell is occupied [-]. In 0..1; typical 0.65.
    pub occupied_thresh: f64,
    /// Occupancy probability below which a cell is free [-]. In 0..1; typical 0.196.
    pub free_thresh: f64,
    /// How grey levels become cell values.
    pub mode: MapMode,
}

/// Why a map could not be loaded. Every variant names the file the user can fix.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The YAML file could not be read.
    #[error("{}: cannot read map file: {source}", path.display())]
    Io {
        /// The YAML file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The YAML file is not valid YAML (the message carries the line and column).
    #[error("{}: invalid YAML: {source}", path.display())]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// The parser's error.
        source: serde_yaml_ng::Error,
    },
    /// The YAML document is not a mapping of keys to values.
    #[error("{}: expected a mapping of map_server keys (image, resolution, origin, ...), found {found}", path.display())]
    NotAMapping {
        /// The YAML file.
        path: PathBuf,
        /// What was found instead, as YAML.
        found: String,
    },
    /// A required key is absent.
    #[error("{}: missing key `{key}`: expected {expected}", path.display())]
    MissingKey {
        /// The YAML file.
        path: PathBuf,
        /// The key that is missing.
        key: &'static str,
        /// What the key should hold.
        expected: &'static str,
    },
    /// A key holds a value of the wrong type or out of range.
    #[error("{}: {key} = {value}: expected {expected}", path.display())]
    InvalidValue {
        /// The YAML file.
        path: PathBuf,
        /// The key (with an index for list elements, e.g. `origin[2]`).
        key: String,
        /// The offending value, as YAML.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// The image file could not be opened or decoded.
    #[error("{}: image {}: {source}", yaml.display(), image.display())]
    Image {
        /// The YAML file naming the image.
        yaml: PathBuf,
        /// The image file.
        image: PathBuf,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// The image is a PNM file (P1 to P6) that map_server cannot load: SDL_image 1.2 refuses it.
    #[error(
        "{}: image {}: {found}: expected {expected} (map_server's SDL_image 1.2 fails: \"{reason}\")",
        yaml.display(),
        image.display()
    )]
    Pnm {
        /// The YAML file naming the image.
        yaml: PathBuf,
        /// The image file.
        image: PathBuf,
        /// What the file holds where SDL_image stops, e.g. `maxval 65535`.
        found: String,
        /// What SDL_image needs there.
        expected: String,
        /// SDL_image's own message, which map_server reports.
        reason: &'static str,
    },
}

/// A decoded image as map_server (SDL_image) lays it out: `channels` bytes per pixel,
/// top row first.
struct SdlPixels {
    width: usize,
    height: usize,
    channels: usize,
    /// Whether the last channel is alpha (SDL's `Amask != 0`).
    has_alpha: bool,
    bytes: Vec<u8>,
}

/// The high byte of a 16-bit sample, as libpng's `png_set_strip_16` (used by SDL_image) keeps.
fn strip_16(v: u16) -> u8 {
    (v >> 8) as u8
}

/// The first bytes of every PNG file.
const PNG_SIGNATURE: [u8; 8] = [137, 80, 78, 71, 13, 10, 26, 10];

/// The `i`-th sample of a PNG scanline of `depth`-bit samples (packed most significant first
/// below 8 bits, big-endian at 16).
fn png_sample(row: &[u8], i: usize, depth: u8) -> u16 {
    match depth {
        16 => u16::from_be_bytes([row[2 * i], row[2 * i + 1]]),
        8 => u16::from(row[i]),
        _ => {
            let per_byte = usize::from(8 / depth);
            let shift = 8 - depth * (1 + (i % per_byte) as u8);
            u16::from((row[i / per_byte] >> shift) & ((1u8 << depth) - 1))
        }
    }
}

/// A sample as the 8 bits libpng leaves of it: `png_set_expand` scales grey below 8 bits,
/// `png_set_strip_16` keeps the high byte of 16.
fn png_sample8(v: u16, depth: u8) -> u8 {
    match depth {
        1 => (v * 255) as u8,
        2 => (v * 0x55) as u8,
        4 => (v * 0x11) as u8,
        16 => (v >> 8) as u8,
        _ => v as u8,
    }
}

/// Whether SDL_image keeps a palette PNG as palette indices (a colour key at most): no tRNS, or
/// one that makes exactly one entry fully transparent and the rest it lists opaque (or none
/// transparent). Otherwise it expands the palette to RGBA.
fn sdl_keeps_indices(trns: Option<&[u8]>) -> bool {
    let Some(trns) = trns else {
        return true;
    };
    let mut transparent = 0;
    for &a in trns {
        match a {
            0 => {
                transparent += 1;
                if transparent > 1 {
                    return false;
                }
            }
            255 => {}
            _ => return false,
        }
    }
    true
}

/// Why SDL_image 1.2 refuses a PNM file: its message (`reason`) and what covtune can say more.
struct PnmError {
    found: String,
    expected: String,
    reason: &'static str,
}

/// Why SDL_image 1.2's `ReadNumber` returns -1.
enum BadNumber {
    /// The file ends before the number, or right after its last digit.
    End,
    /// The byte at this offset, after whitespace and comments, is no digit.
    NotDigit(u8, usize),
    /// Too many digits: SDL stops once the number reaches `INT_MAX / 10`.
    TooLarge,
}

impl std::fmt::Display for BadNumber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::End => write!(f, "the end of the file"),
            Self::NotDigit(b, at) => write!(f, "'{}' at byte {at}", b.escape_ascii()),
            Self::TooLarge => write!(f, "a number too large for a C int"),
        }
    }
}

/// A header number as the error messages show it.
fn shown(n: &Result<u32, BadNumber>) -> String {
    match n {
        Ok(n) => n.to_string(),
        Err(e) => format!("none ({e})"),
    }
}

/// A PNM file read byte by byte, as `IMG_LoadPNM_RW` reads its `SDL_RWops`.
struct PnmReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl PnmReader<'_> {
    fn byte(&mut self) -> Option<u8> {
        let b = *self.bytes.get(self.pos)?;
        self.pos += 1;
        Some(b)
    }

    /// SDL_image 1.2's `ReadNumber`: skips C `isspace` bytes (space, \t, \n, \v, \f, \r) and
    /// `#` comments up to a \r or \n, reads decimal digits, and consumes the byte after the last
    /// one, whatever it is: a comment cannot start right after a number, and the file must not
    /// end there.
    fn number(&mut self) -> Result<u32, BadNumber> {
        let mut b = loop {
            let mut b = self.byte().ok_or(BadNumber::End)?;
            if b == b'#' {
                while !matches!(b, b'\r' | b'\n') {
                    b = self.byte().ok_or(BadNumber::End)?;
                }
            }
            if !matches!(b, b' ' | b'\t'..=b'\r') {
                break b;
            }
        };
        if !b.is_ascii_digit() {
            return Err(BadNumber::NotDigit(b, self.pos - 1));
        }
        let mut n = 0u32;
        while b.is_ascii_digit() {
            // `if (number >= INT_MAX / 10) return -1;` before every digit.
            if n >= (i32::MAX / 10).unsigned_abs() {
                return Err(BadNumber::TooLarge);
            }
            n = 10 * n + u32::from(b - b'0');
            b = self.byte().ok_or(BadNumber::End)?;
        }
        Ok(n)
    }
}

impl SdlPixels {
    /// Decodes a PNM file exactly as SDL_image 1.2 hands it to map_server, or `None` if SDL
    /// would not take it for one (`IMG_isPNM`: "P1" to "P6"; a P7 PAM is no PNM to it). A PGM
    /// or PBM is one byte a pixel (an 8-bit palettised surface, whose palette map_server never
    /// reads), a PPM three (R, G, B). Below a maxval of 255 every sample is scaled by
    /// `v * 255 / maxval` in integers and kept modulo 256, as SDL's `Uint8` keeps it; a PBM
    /// gives its bits, 0 (white) or 1 (black), unscaled.
    fn from_pnm(bytes: &[u8]) -> Option<Result<Self, PnmError>> {
        let [b'P', magic @ b'1'..=b'6', ..] = *bytes else {
            return None;
        };
        Some(Self::read_pnm(bytes, magic))
    }

    /// The body of [`SdlPixels::from_pnm`], `IMG_LoadPNM_RW` line by line.
    fn read_pnm(bytes: &[u8], magic: u8) -> Result<Self, PnmError> {
        // `kind = magic[1] - '1'; if(kind >= 3) { ascii = 0; kind -= 3; }`: PBM, PGM, PPM.
        let ascii = magic <= b'3';
        let kind = (magic - b'1') % 3;
        let (pbm, ppm) = (kind == 0, kind == 2);
        let mut r = PnmReader { bytes, pos: 2 };
        let (w, h) = (r.number(), r.number());
        let (width, height) = match (&w, &h) {
            (Ok(w @ 1..), Ok(h @ 1..)) => (*w as usize, *h as usize),
            _ => {
                return Err(PnmError {
                    found: format!("width {}, height {}", shown(&w), shown(&h)),
                    expected: "a width and a height > 0 after the magic number".into(),
                    reason: "Unable to read image width and height",
                });
            }
        };
        // `if(maxval <= 0 || maxval > 255)`; a PBM has none and is never scaled.
        let maxval = match if pbm { Ok(255) } else { r.number() } {
            Ok(m @ 1..=255) => m,
            m => {
                return Err(PnmError {
                    found: format!("maxval {}", shown(&m)),
                    expected: "a maxval in 1..=255".into(),
                    reason: "unsupported PNM format",
                });
            }
        };
        // The single byte after the last header number went with it: binary data starts here.
        let channels = if ppm { 3 } else { 1 };
        let samples = width.saturating_mul(channels);
        // A binary bitmap packs each row into whole bytes: `bpl = (width + 7) >> 3`.
        let row_bytes = if pbm { width.div_ceil(8) } else { samples };
        let expected = match (ascii, pbm) {
            (true, true) => format!("{width} digits 0 or 1 a row"),
            (true, false) => format!("{samples} numbers a row, each followed by a byte"),
            (false, _) => format!("{row_bytes} bytes a row after the header"),
        };
        let mut px = Vec::with_capacity(samples.saturating_mul(height).min(8 * bytes.len()));
        for y in 0..height {
            let truncated = |found: String| PnmError {
                found: format!("{found} in row {} of {height}", y + 1),
                expected: expected.clone(),
                reason: "file truncated",
            };
            let start = px.len();
            if ascii && pbm {
                for _ in 0..width {
                    // `do { ...; ch -= '0'; } while(ch > 1);`: every other byte is skipped.
                    let bit = loop {
                        let b = r
                            .byte()
                            .ok_or_else(|| truncated(BadNumber::End.to_string()))?;
                        if let v @ 0..=1 = b.wrapping_sub(b'0') {
                            break v;
                        }
                    };
                    px.push(bit);
                }
            } else if ascii {
                for _ in 0..samples {
                    // `row[i] = c;`: an int into a Uint8, so 300 reads 44.
                    let n = r.number().map_err(|e| truncated(e.to_string()))?;
                    px.push(n as u8);
                }
            } else {
                let left = bytes.len() - r.pos;
                let Some(row) = bytes.get(r.pos..r.pos.saturating_add(row_bytes)) else {
                    return Err(truncated(format!("{left} of its {row_bytes} bytes")));
                };
                r.pos += row_bytes;
                if pbm {
                    // `row[i] = (buf[i >> 3] >> bit) & 1;`, `bit = 7 - (i & 7)`.
                    px.extend((0..width).map(|i| (row[i / 8] >> (7 - i % 8)) & 1));
                } else {
                    px.extend_from_slice(row);
                }
            }
            if maxval < 255 {
                // `row[i] = row[i] * 255 / maxval;`: int arithmetic, stored back in a Uint8.
                for v in &mut px[start..] {
                    *v = (u32::from(*v) * 255 / maxval) as u8;
                }
            }
        }
        Ok(Self {
            width,
            height,
            channels,
            has_alpha: false,
            bytes: px,
        })
    }

    /// Decodes a PNG as SDL_image 1.2's `IMG_LoadPNG_RW` hands it to map_server: libpng with
    /// `png_set_strip_16` and `png_set_packing` always; grey expanded to 8 bits with
    /// `png_set_expand`, which also turns a tRNS chunk into a second, alpha byte (a 2-byte
    /// pixel SDL does not flag as alpha); grey+alpha turned into (g, g, g, a); RGB kept as three
    /// bytes whatever its tRNS chunk (SDL sets a colour key, map_server never sees it); a palette
    /// image kept as its indices unless its tRNS has translucent or several transparent entries,
    /// in which case it is expanded to RGBA.
    fn from_png(bytes: &[u8]) -> Result<Self, png::DecodingError> {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::IDENTITY);
        let mut reader = decoder.read_info()?;
        let size = reader.output_buffer_size().ok_or_else(|| {
            png::DecodingError::IoError(std::io::Error::other("the image is too large"))
        })?;
        let mut raw = vec![0u8; size];
        let frame = reader.next_frame(&mut raw)?;
        let info = reader.info();
        let (width, height) = (frame.width as usize, frame.height as usize);
        let depth = frame.bit_depth as u8;
        let trns = info.trns.as_deref();
        let palette = info.palette.as_deref().unwrap_or(&[]);
        let rows = raw.chunks_exact(frame.line_size.max(1)).take(height);
        let (channels, has_alpha) = match frame.color_type {
            png::ColorType::Grayscale if trns.is_some() => (2, false),
            png::ColorType::Grayscale => (1, false),
            png::ColorType::Rgb => (3, false),
            png::ColorType::Indexed if sdl_keeps_indices(trns) => (1, false),
            png::ColorType::GrayscaleAlpha | png::ColorType::Rgba | png::ColorType::Indexed => {
                (4, true)
            }
        };
        let per_pixel = frame.color_type.samples();
        let mut bytes = Vec::with_capacity(width * height * channels);
        for row in rows {
            for i in 0..width {
                let s = |k: usize| png_sample(row, i * per_pixel + k, depth);
                let high = |k: usize| png_sample8(s(k), depth);
                match frame.color_type {
                    png::ColorType::Grayscale => {
                        bytes.push(high(0));
                        if let Some(t) = trns {
                            // The transparent grey, compared with the raw sample before it is
                            // scaled (the png crate keeps one byte below 16 bits, two above).
                            let key = match t {
                                [hi, lo] => u16::from_be_bytes([*hi, *lo]),
                                [v] => u16::from(*v),
                                _ => u16::MAX,
                            };
                            bytes.push(if s(0) == key { 0 } else { 255 });
                        }
                    }
                    png::ColorType::GrayscaleAlpha => {
                        let g = high(0);
                        bytes.extend([g, g, g, high(1)]);
                    }
                    png::ColorType::Rgb => bytes.extend([high(0), high(1), high(2)]),
                    png::ColorType::Rgba => bytes.extend([high(0), high(1), high(2), high(3)]),
                    png::ColorType::Indexed => {
                        let index = s(0) as usize;
                        if channels == 1 {
                            bytes.push(index as u8);
                        } else {
                            let rgb = palette.get(3 * index..3 * index + 3).unwrap_or(&[0, 0, 0]);
                            let a = trns.and_then(|t| t.get(index)).copied().unwrap_or(255);
                            bytes.extend([rgb[0], rgb[1], rgb[2], a]);
                        }
                    }
                }
            }
        }
        Ok(Self {
            width,
            height,
            channels,
            has_alpha,
            bytes,
        })
    }

    /// Lays out a decoded image with SDL_image's channel rules: grey -> 1 channel,
    /// grey+alpha -> 4 (g, g, g, a), RGB -> 3, RGBA -> 4. 16-bit samples keep their high byte.
    fn from_image(img: DynamicImage) -> Self {
        let (width, height) = (img.width() as usize, img.height() as usize);
        let (channels, has_alpha, bytes) = match img {
            DynamicImage::ImageLuma8(b) => (1, false, b.into_raw()),
            DynamicImage::ImageLuma16(b) => {
                (1, false, b.into_raw().into_iter().map(strip_16).collect())
            }
            DynamicImage::ImageLumaA8(b) => (4, true, grey_alpha_to_rgba(b.into_raw())),
            DynamicImage::ImageLumaA16(b) => (
                4,
                true,
                grey_alpha_to_rgba(b.into_raw().into_iter().map(strip_16).collect()),
            ),
            DynamicImage::ImageRgb16(b) => {
                (3, false, b.into_raw().into_iter().map(strip_16).collect())
            }
            DynamicImage::ImageRgba16(b) => {
                (4, true, b.into_raw().into_iter().map(strip_16).collect())
            }
            other if other.color().has_alpha() => (4, true, other.into_rgba8().into_raw()),
            other => (3, false, other.into_rgb8().into_raw()),
        };
        Self {
            width,
            height,
            channels,
            has_alpha,
            bytes,
        }
    }
}

fn grey_alpha_to_rgba(la: Vec<u8>) -> Vec<u8> {
    la.chunks_exact(2)
        .flat_map(|p| [p[0], p[0], p[0], p[1]])
        .collect()
}

impl OccupancyGrid {
    /// Loads a ROS map_server map: the YAML file at `yaml_path` and the PNG or PNM (PBM, PGM,
    /// PPM) image it names, exactly as ROS1 map_server's `loadMapFromFile` reads them with
    /// SDL_image 1.2 (see [`MapMetadata`] for the keys and [`OccupancyGrid::from_image`] for the
    /// pixel rules). A PNM that SDL_image refuses (a maxval above 255, truncated data, ...) is
    /// refused with SDL_image's reason, [`MapError::Pnm`].
    ///
    /// Departure: a non-zero origin yaw is rejected, because covtune's planner needs an
    /// axis-aligned map (map_server stores it in the origin quaternion and most users ignore it).
    pub fn load(yaml_path: &Path) -> Result<OccupancyGrid, MapError> {
        let meta = MapMetadata::load(yaml_path)?;
        let image_error = |source| MapError::Image {
            yaml: yaml_path.to_path_buf(),
            image: meta.image.clone(),
            source,
        };
        let bytes =
            std::fs::read(&meta.image).map_err(|e| image_error(image::ImageError::IoError(e)))?;
        let pixels = if bytes.starts_with(&PNG_SIGNATURE) {
            SdlPixels::from_png(&bytes).map_err(|e| {
                image_error(image::ImageError::Decoding(
                    image::error::DecodingError::new(image::ImageFormat::Png.into(), e),
                ))
            })?
        } else if let Some(pnm) = SdlPixels::from_pnm(&bytes) {
            pnm.map_err(|e| MapError::Pnm {
                yaml: yaml_path.to_path_buf(),
                image: meta.image.clone(),
                found: e.found,
                expected: e.expected,
                reason: e.reason,
            })?
        } else {
            SdlPixels::from_image(image::load_from_memory(&bytes).map_err(image_error)?)
        };
        Ok(Self::from_pixels(pixels, &meta))
    }

    /// Converts a decoded image into a grid with map_server's pixel rules.
    ///
    /// Channels are laid out as SDL_image does for a decoded image (grey 1, grey+alpha 4 as
    /// g, g, g, a, RGB 3, RGBA 4; 16-bit samples keep their high byte); [`OccupancyGrid::load`]
    /// reads PNG and PNM files itself, as SDL_image 1.2 does (palette indices and tRNS rules
    /// included; a PBM as its bits, 0 and 1). For each pixel the channels are averaged: all of
    /// them in trinary mode or when there is no alpha (so in trinary mode an RGBA image averages
    /// its alpha in, a quirk of map_server reproduced on purpose), otherwise all but alpha. Then
    /// `negate` flips the average, `occ = (255 - avg) / 255`, and `occ > occupied_thresh` is
    /// occupied, `occ < free_thresh` free, otherwise unknown in trinary mode or where alpha is
    /// below 1 (the last channel of a pixel of two or more), else
    /// `1 + 98 * (occ - free) / (occupied - free)` truncated (scale mode, as Noetic's map_server
    /// computes it). Image row 0 (top) becomes grid row `height - 1`. `meta.image` is not read.
    pub fn from_image(img: DynamicImage, meta: &MapMetadata) -> OccupancyGrid {
        Self::from_pixels(SdlPixels::from_image(img), meta)
    }

    /// The grid of SDL-laid-out pixels; see [`OccupancyGrid::from_image`].
    fn from_pixels(px: SdlPixels, meta: &MapMetadata) -> OccupancyGrid {
        let avg_channels = if meta.mode == MapMode::Trinary || !px.has_alpha {
            px.channels
        } else {
            px.channels - 1
        };
        let mut data = vec![UNKNOWN; px.width * px.height];
        // `max(1)`: chunks_exact(0) panics, and a zero-width image has no rows to visit anyway.
        let stride = (px.width * px.channels).max(1);
        for (j, row) in px.bytes.chunks_exact(stride).enumerate() {
            let out_row = px.height - 1 - j;
            for (i, p) in row.chunks_exact(px.channels).enumerate() {
                let sum: u32 = p[..avg_channels].iter().map(|&c| u32::from(c)).sum();
                let mut avg = f64::from(sum) / avg_channels as f64;
                // map_server: alpha = 1 for one-channel images, else the last channel.
                let alpha = if px.channels == 1 {
                    1
                } else {
                    p[px.channels - 1]
                };
                if meta.negate {
                    avg = 255.0 - avg;
                }
                data[out_row * px.width + i] = cell_value(avg, alpha, meta);
            }
        }
        OccupancyGrid {
            width: px.width,
            height: px.height,
            resolution: meta.resolution,
            origin_x: meta.origin_x,
            origin_y: meta.origin_y,
            data,
        }
    }
}

/// map_server's per-pixel rule, from the averaged (and possibly negated) grey level.
fn cell_value(avg: f64, alpha: u8, meta: &MapMetadata) -> i8 {
    if meta.mode == MapMode::Raw {
        // `unsigned char value = color_avg;` then stored into an int8 array.
        return (avg as u8) as i8;
    }
    let occ = (255.0 - avg) / 255.0;
    if occ > meta.occupied_thresh {
        OCCUPIED
    } else if occ < meta.free_thresh {
        FREE
    } else if meta.mode == MapMode::Trinary || alpha == 0 {
        UNKNOWN
    } else {
        let ratio = (occ - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
        // Noetic (map_server commit a377ad4c): `value = 1 + 98 * ratio;` into an unsigned char,
        // truncating; ratio is in [0, 1] here, so values are 1..=99.
        (1.0 + 98.0 * ratio) as i8
    }
}

impl MapMetadata {
    /// Reads and checks a map_server YAML file; the image path is resolved against the file's
    /// directory unless absolute.
    pub fn load(yaml_path: &Path) -> Result<MapMetadata, MapError> {
        let text = std::fs::read_to_string(yaml_path).map_err(|source| MapError::Io {
            path: yaml_path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, yaml_path)
    }

    /// Checks the YAML text of a map_server map; `yaml_path` names the file in errors and
    /// anchors a relative image path. Unknown keys are ignored, as map_server ignores them.
    pub fn parse(text: &str, yaml_path: &Path) -> Result<MapMetadata, MapError> {
        let path = || yaml_path.to_path_buf();
        let doc: Value = serde_yaml_ng::from_str(text).map_err(|source| MapError::Yaml {
            path: path(),
            source,
        })?;
        let Value::Mapping(map) = &doc else {
            return Err(MapError::NotAMapping {
                path: path(),
                found: show(&doc),
            });
        };
        let get = |key: &'static str, expected: &'static str| {
            map.get(key).ok_or(MapError::MissingKey {
                path: path(),
                key,
                expected,
            })
        };
        let invalid = |key: &str, value: &Value, expected: &str| MapError::InvalidValue {
            path: path(),
            key: key.to_string(),
            value: show(value),
            expected: expected.to_string(),
        };

        const IMAGE: &str = "the image file name (a non-empty string)";
        let image = match get("image", IMAGE)? {
            Value::String(s) if !s.is_empty() => PathBuf::from(s),
            v => return Err(invalid("image", v, IMAGE)),
        };
        let image = if image.is_absolute() {
            image
        } else {
            yaml_path
                .parent()
                .unwrap_or_else(|| Path::new(""))
                .join(image)
        };

        const RES: &str = "a number > 0 [m/cell]";
        let res_v = get("resolution", RES)?;
        let resolution = number(res_v)
            .filter(|r| *r > 0.0 && r.is_finite())
            .ok_or_else(|| invalid("resolution", res_v, RES))?;

        const ORIGIN: &str = "[x, y, yaw], three numbers [m, m, rad]";
        let origin_v = get("origin", ORIGIN)?;
        let origin = match origin_v {
            Value::Sequence(s) if s.len() == 3 => {
                let mut o = [0.0; 3];
                for (k, (slot, v)) in o.iter_mut().zip(s).enumerate() {
                    *slot = number(v)
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| invalid(&format!("origin[{k}]"), v, "a finite number"))?;
                }
                o
            }
            v => return Err(invalid("origin", v, ORIGIN)),
        };
        if origin[2] != 0.0 {
            return Err(invalid(
                "origin[2]",
                &origin_v.as_sequence().map_or(Value::Null, |s| s[2].clone()),
                "0 (covtune needs an axis-aligned map: rotate the image instead of the origin)",
            ));
        }

        const NEGATE: &str = "0 or 1 (or false/true)";
        let negate = match get("negate", NEGATE)? {
            Value::Bool(b) => *b,
            v => match v.as_i64() {
                Some(0) => false,
                Some(1) => true,
                _ => return Err(invalid("negate", v, NEGATE)),
            },
        };

        const THRESH: &str = "a number in [0, 1]";
        let thresh = |key: &'static str| -> Result<f64, MapError> {
            let v = get(key, THRESH)?;
            number(v)
                .filter(|t| (0.0..=1.0).contains(t))
                .ok_or_else(|| invalid(key, v, THRESH))
        };
        let occupied_thresh = thresh("occupied_thresh")?;
        let free_thresh = thresh("free_thresh")?;
        if free_thresh >= occupied_thresh {
            return Err(invalid(
                "free_thresh",
                &map["free_thresh"],
                &format!("less than occupied_thresh ({occupied_thresh})"),
            ));
        }

        const MODE: &str = "one of trinary, scale, raw";
        let mode = match map.get("mode") {
            None => MapMode::Trinary,
            Some(Value::String(s)) if s == "trinary" => MapMode::Trinary,
            Some(Value::String(s)) if s == "scale" => MapMode::Scale,
            Some(Value::String(s)) if s == "raw" => MapMode::Raw,
            Some(v) => return Err(invalid("mode", v, MODE)),
        };

        Ok(MapMetadata {
            image,
            resolution,
            origin_x: origin[0],
            origin_y: origin[1],
            negate,
            occupied_thresh,
            free_thresh,
            mode,
        })
    }
}

/// A YAML number as f64; yaml-cpp (map_server's parser) also reads a quoted numeric scalar.
fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        // Not a number: `None`, which the caller reports naming the key.
        Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

/// A YAML value on one line, for error messages.
fn show(v: &Value) -> String {
    match v {
        Value::Null => "null (empty)".to_string(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("{s:?}"),
        Value::Sequence(s) => format!("[{}]", s.iter().map(show).collect::<Vec<_>>().join(", ")),
        Value::Mapping(m) => format!(
            "{{{}}}",
            m.iter()
                .map(|(k, v)| format!("{}: {}", show(k), show(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Value::Tagged(t) => format!("{} {}", t.tag, show(&t.value)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayAlphaImage, GrayImage, RgbaImage};

    const STANDARD: &str = "resolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n\
                            occupied_thresh: 0.65\nfree_thresh: 0.196\n";

    /// Writes `map.yaml` naming `image` with the standard keys plus `extra`, returns its path.
    fn yaml(dir: &Path, image: &str, extra: &str) -> PathBuf {
        let p = dir.join("map.yaml");
        std::fs::write(&p, format!("image: {image}\n{STANDARD}{extra}")).unwrap();
        p
    }

    /// Writes a binary PGM (P5) with the given rows (top first).
    fn pgm(dir: &Path, name: &str, rows: &[&[u8]]) {
        let mut bytes = format!("P5\n{} {}\n255\n", rows[0].len(), rows.len()).into_bytes();
        for r in rows {
            bytes.extend_from_slice(r);
        }
        std::fs::write(dir.join(name), bytes).unwrap();
    }

    fn load_err(path: &Path) -> String {
        OccupancyGrid::load(path).unwrap_err().to_string()
    }

    #[test]
    fn top_image_row_becomes_last_grid_row() {
        let dir = tempfile::tempdir().unwrap();
        pgm(dir.path(), "m.pgm", &[&[0, 254], &[254, 254], &[254, 0]]);
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.pgm", "")).unwrap();
        assert_eq!((g.width, g.height), (2, 3));
        assert_eq!((g.origin_x, g.origin_y, g.resolution), (-1.0, 2.0, 0.05));
        // Image top-left black -> grid (0, 2); image bottom-right black -> grid (1, 0).
        assert_eq!(g.data, vec![FREE, OCCUPIED, FREE, FREE, OCCUPIED, FREE]);
    }

    #[test]
    fn ascii_pgm_reads_like_binary() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("m.pgm"),
            "P2\n# comment\n3 1\n255\n0 128 255\n",
        )
        .unwrap();
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.pgm", "")).unwrap();
        assert_eq!(g.data, vec![OCCUPIED, UNKNOWN, FREE]);
    }

    #[test]
    fn thresholds_are_strict_on_both_sides() {
        let dir = tempfile::tempdir().unwrap();
        // occ = (255 - v) / 255: 89 -> 0.651 (occupied), 90 -> 0.647, 205 -> 0.196078 (not < 0.196),
        // 206 -> 0.192 (free).
        pgm(dir.path(), "m.pgm", &[&[89, 90, 205, 206]]);
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.pgm", "")).unwrap();
        assert_eq!(g.data, vec![OCCUPIED, UNKNOWN, UNKNOWN, FREE]);
    }

    #[test]
    fn negate_makes_white_occupied() {
        let dir = tempfile::tempdir().unwrap();
        pgm(dir.path(), "m.pgm", &[&[0, 255]]);
        let p = dir.path().join("n.yaml");
        let text = STANDARD.replace("negate: 0", "negate: true");
        std::fs::write(&p, format!("image: m.pgm\n{text}")).unwrap();
        assert_eq!(OccupancyGrid::load(&p).unwrap().data, vec![FREE, OCCUPIED]);
    }

    /// Like [`yaml`], with `(from, to)` replacements made in the standard keys.
    fn yaml_edited(dir: &Path, image: &str, edits: &[(&str, &str)], extra: &str) -> PathBuf {
        let p = dir.join("map.yaml");
        let text = edits
            .iter()
            .fold(STANDARD.to_string(), |t, (from, to)| t.replace(from, to));
        std::fs::write(&p, format!("image: {image}\n{text}{extra}")).unwrap();
        p
    }

    /// Thresholds 0.64 and 0.19: grey 91 (occ 0.6431) is occupied and 92 (0.6392) unknown;
    /// 206 (0.1922) is unknown and 207 (0.1882) free.
    const TIGHT: [(&str, &str); 2] = [("0.65", "0.64"), ("0.196", "0.19")];

    #[test]
    fn pgm_below_maxval_255_is_scaled_by_integer_division() {
        // SDL_image 1.2: `row[i] = row[i] * 255 / maxval;` in ints. Maxval 100:
        // 81 -> 20655 / 100 = 206 (rounding 206.55 gives 207): occ 0.1922, not < 0.19: unknown.
        // 36 -> 9180 / 100 = 91 (rounding 91.8 gives 92): occ 0.6431 > 0.64: occupied.
        // 100 -> 255: free. 0 -> 0: occupied.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.pgm"), b"P5\n4 1\n100\n\x51\x24\x64\x00").unwrap();
        let g = OccupancyGrid::load(&yaml_edited(dir.path(), "m.pgm", &TIGHT, "")).unwrap();
        assert_eq!(g.data, vec![UNKNOWN, OCCUPIED, FREE, OCCUPIED]);
    }

    #[test]
    fn pgm_sample_above_maxval_wraps_into_a_byte() {
        // Maxval 100: 81 -> 206 (-50 as i8); 200 -> 51000 / 100 = 510, kept as SDL's Uint8
        // keeps it: 510 - 256 = 254 (-2 as i8).
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.pgm"), b"P5\n2 1\n100\n\x51\xc8").unwrap();
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.pgm", "mode: raw\n")).unwrap();
        assert_eq!(g.data, vec![-50, -2]);
    }

    #[test]
    fn ascii_pgm_takes_comments_wherever_a_number_may_start() {
        // SDL's ReadNumber skips C whitespace (\v included) and `#` comments before every
        // number, pixel values included. Maxval 100: 81 -> 206 unknown, 36 -> 91 occupied.
        let dir = tempfile::tempdir().unwrap();
        let text =
            "P2\n# by hand\n2 # width\n1\n100 # maxval\n81 # first pixel\n# own line\n\t\x0b36\n";
        std::fs::write(dir.path().join("m.pgm"), text).unwrap();
        let g = OccupancyGrid::load(&yaml_edited(dir.path(), "m.pgm", &TIGHT, "")).unwrap();
        assert_eq!(g.data, vec![UNKNOWN, OCCUPIED]);
    }

    #[test]
    fn ppm_channels_are_scaled_then_averaged() {
        // Maxval 100, each channel `v * 255 / 100` in ints, then the three averaged:
        // (100, 81, 62) -> (255, 206, 158): 619 / 3 = 206.33, occ 0.1908, not < 0.19: unknown
        // (rounding each channel gives (255, 207, 158): 206.67, occ 0.1895: free).
        // (36, 36, 36) -> 91: occupied. (0, 100, 100) -> (0, 255, 255): 170, occ 0.333: unknown.
        let dir = tempfile::tempdir().unwrap();
        let mut p6 = b"P6\n3 1\n100\n".to_vec();
        p6.extend_from_slice(&[100, 81, 62, 36, 36, 36, 0, 100, 100]);
        let p3 = b"P3 3 1 100\n100 81 62  36 36 36\n0 100 100\n".to_vec();
        for (name, bytes) in [("m6.ppm", p6), ("m3.ppm", p3)] {
            std::fs::write(dir.path().join(name), bytes).unwrap();
            let g = OccupancyGrid::load(&yaml_edited(dir.path(), name, &TIGHT, "")).unwrap();
            assert_eq!(g.data, vec![UNKNOWN, OCCUPIED, UNKNOWN], "{name}");
        }
    }

    #[test]
    fn pbm_reaches_map_server_as_raw_zeros_and_ones() {
        // SDL_image 1.2 loads a bitmap as an 8-bit palettised surface whose pixels are the bits
        // (`row[i] = (buf[i >> 3] >> bit) & 1;`), and map_server reads the pixels, not the
        // palette: grey 0 and 1. Trinary: occ 255/255 and 254/255, both > 0.65: every cell
        // occupied. Negated: 255 and 254, occ 0 and 0.0039, both < 0.196: every cell free.
        // P1 skips every byte but '0' and '1' (`while(ch > 1)`), so "1 0 1 0 0" and "00001"
        // read alike; P4 pads each row to whole bytes, most significant bit first.
        let dir = tempfile::tempdir().unwrap();
        let p1 = b"P1\n# by hand\n10 1\n1 0 1 0 0\n00001\n".to_vec();
        let mut p4 = b"P4\n10 1\n".to_vec();
        p4.extend_from_slice(&[0b1010_0000, 0b0100_0000]);
        let bits = vec![1, 0, 1, 0, 0, 0, 0, 0, 0, 1];
        for (name, bytes) in [("m1.pbm", p1), ("m4.pbm", p4)] {
            std::fs::write(dir.path().join(name), bytes).unwrap();
            let raw = OccupancyGrid::load(&yaml(dir.path(), name, "mode: raw\n")).unwrap();
            assert_eq!(raw.data, bits, "{name}");
            let g = OccupancyGrid::load(&yaml(dir.path(), name, "")).unwrap();
            assert_eq!(g.data, vec![OCCUPIED; 10], "{name}");
            let negate = [("negate: 0", "negate: 1")];
            let g = OccupancyGrid::load(&yaml_edited(dir.path(), name, &negate, "")).unwrap();
            assert_eq!(g.data, vec![FREE; 10], "{name} negated");
        }
    }

    #[test]
    fn maxval_outside_1_to_255_is_rejected_as_map_server_does() {
        // SDL_image 1.2: `if(maxval <= 0 || maxval > 255) ERROR("unsupported PNM format");`
        let dir = tempfile::tempdir().unwrap();
        for maxval in ["65535", "256", "0"] {
            let mut bytes = format!("P5\n2 1\n{maxval}\n").into_bytes();
            bytes.extend_from_slice(&[0x00, 0xff, 0xff, 0xf0]);
            std::fs::write(dir.path().join("m.pgm"), bytes).unwrap();
            let msg = load_err(&yaml(dir.path(), "m.pgm", ""));
            assert!(
                msg.contains("map.yaml: image ")
                    && msg.contains(&format!(
                        "m.pgm: maxval {maxval}: expected a maxval in 1..=255"
                    ))
                    && msg.contains("\"unsupported PNM format\""),
                "{msg}"
            );
        }
    }

    #[test]
    fn truncated_pixel_data_is_rejected_as_map_server_does() {
        // SDL_image 1.2 fails with "file truncated" when a row's bytes, numbers or bits run
        // out; its ReadNumber also reads the byte after a number's last digit, so an ASCII file
        // must not end right after its last number.
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, &[u8], &str); 6] = [
            ("m.pgm", b"P5\n2 2\n255\n\x00\x01\x02", "row 2 of 2"),
            ("m.ppm", b"P6\n1 1\n255\n\x00\x01", "row 1 of 1"),
            ("m.pbm", b"P4\n9 2\n\xff\x80\xff", "row 2 of 2"),
            ("a.pgm", b"P2\n2 1\n255\n7\n", "row 1 of 1"),
            ("b.pgm", b"P2\n2 1\n255\n7 8", "row 1 of 1"),
            ("a.pbm", b"P1\n3 1\n1 0\n", "row 1 of 1"),
        ];
        for (name, bytes, row) in cases {
            std::fs::write(dir.path().join(name), bytes).unwrap();
            let msg = load_err(&yaml(dir.path(), name, ""));
            assert!(
                msg.contains("map.yaml: image ")
                    && msg.contains(name)
                    && msg.contains(row)
                    && msg.contains("\"file truncated\""),
                "{name}: {msg}"
            );
        }
    }

    #[test]
    fn unreadable_width_or_height_is_rejected_as_map_server_does() {
        // `if(width <= 0 || height <= 0) ERROR("Unable to read image width and height");`
        // ReadNumber takes a comment only where a number may start: the `#` right after "3"
        // ends that number, and "c" is then no number.
        let dir = tempfile::tempdir().unwrap();
        for text in [
            "P5\n0 1\n255\n\x00",
            "P2\n3#c\n1\n255\n0 0 0\n",
            "P5 -1 1 255 \x00",
        ] {
            std::fs::write(dir.path().join("m.pgm"), text).unwrap();
            let msg = load_err(&yaml(dir.path(), "m.pgm", ""));
            assert!(
                msg.contains("m.pgm: width ")
                    && msg.contains("\"Unable to read image width and height\""),
                "{text:?}: {msg}"
            );
        }
    }

    #[test]
    fn grey_png_loads_with_one_channel() {
        let dir = tempfile::tempdir().unwrap();
        GrayImage::from_raw(3, 1, vec![0, 150, 255])
            .unwrap()
            .save(dir.path().join("m.png"))
            .unwrap();
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "mode: scale\n")).unwrap();
        // 150: occ = 0.4118, ratio = (0.4118 - 0.196) / 0.454 = 0.4753, 99 * ratio = 47.05.
        assert_eq!(g.data, vec![OCCUPIED, 47, FREE]);
    }

    #[test]
    fn trinary_rgba_averages_alpha_in() {
        let dir = tempfile::tempdir().unwrap();
        let px = [
            [255, 255, 255, 0],   // (765 + 0) / 4 = 191.25 -> occ 0.25: unknown
            [0, 0, 0, 255],       // 63.75 -> occ 0.75: occupied
            [254, 254, 254, 255], // 254.25: free
            [60, 60, 60, 255],    // 108.75 -> occ 0.5735: unknown (RGB alone would be occupied)
        ];
        RgbaImage::from_raw(4, 1, px.concat())
            .unwrap()
            .save(dir.path().join("m.png"))
            .unwrap();
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "")).unwrap();
        assert_eq!(g.data, vec![UNKNOWN, OCCUPIED, FREE, UNKNOWN]);
    }

    #[test]
    fn scale_rgba_ignores_alpha_in_average_but_transparent_grey_is_unknown() {
        let dir = tempfile::tempdir().unwrap();
        let px = [
            [255, 255, 255, 0],   // avg 255: free even though transparent
            [150, 150, 150, 0],   // between thresholds and transparent: unknown
            [150, 150, 150, 255], // between thresholds, opaque: 47
            [60, 60, 60, 255],    // occ 0.765: occupied
        ];
        RgbaImage::from_raw(4, 1, px.concat())
            .unwrap()
            .save(dir.path().join("m.png"))
            .unwrap();
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "mode: scale\n")).unwrap();
        assert_eq!(g.data, vec![FREE, UNKNOWN, 47, OCCUPIED]);
    }

    #[test]
    fn grey_alpha_png_reads_as_four_channels() {
        let dir = tempfile::tempdir().unwrap();
        // SDL_image expands grey+alpha to (g, g, g, a): trinary averages (3 * 255 + 0) / 4.
        GrayAlphaImage::from_raw(2, 1, vec![255, 0, 255, 255])
            .unwrap()
            .save(dir.path().join("m.png"))
            .unwrap();
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "")).unwrap();
        assert_eq!(g.data, vec![UNKNOWN, FREE]);
    }

    /// Writes a PNG with the given layout, palette and tRNS chunk.
    fn png_file(
        path: &Path,
        (width, height): (u32, u32),
        (color, depth): (png::ColorType, png::BitDepth),
        data: &[u8],
        palette: Option<&[u8]>,
        trns: Option<&[u8]>,
    ) {
        let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        let mut encoder = png::Encoder::new(file, width, height);
        encoder.set_color(color);
        encoder.set_depth(depth);
        if let Some(p) = palette {
            encoder.set_palette(p.to_vec());
        }
        if let Some(t) = trns {
            encoder.set_trns(t.to_vec());
        }
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(data).unwrap();
    }

    #[test]
    fn scale_mode_is_noetics_one_plus_98_ratio() {
        // Grey 128: occ = 127/255 = 0.4980, ratio = 0.6653; Noetic 1 + 98 * ratio = 66.2 -> 66
        // (which FCPP's > 65 blocks), Melodic's 99 * ratio gave 65. Grey 100: ratio = 0.9071,
        // 89.9 -> 89. Grey 199: occ = 0.2196, ratio = 0.0520 -> 6.1 -> 6 (Melodic: 5).
        let dir = tempfile::tempdir().unwrap();
        pgm(dir.path(), "m.pgm", &[&[128, 100, 199]]);
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.pgm", "mode: scale\n")).unwrap();
        assert_eq!(g.data, vec![66, 89, 6]);
        assert!(g.data[0] > crate::plan::OCCUPIED_THRESHOLD);
    }

    #[test]
    fn rgb_png_with_trns_keeps_three_channels_as_sdl_gives_them() {
        // SDL_image sets a colour key for an RGB tRNS and hands map_server 3 bytes a pixel:
        // (240, 240, 240) averages 240 -> occ 0.059: free. Read with alpha it would average
        // (720 + 0) / 4 = 180 -> unknown.
        let dir = tempfile::tempdir().unwrap();
        let key = [0, 240, 0, 240, 0, 240];
        png_file(
            &dir.path().join("m.png"),
            (2, 1),
            (png::ColorType::Rgb, png::BitDepth::Eight),
            &[240, 240, 240, 10, 10, 10],
            None,
            Some(&key),
        );
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "")).unwrap();
        assert_eq!(g.data, vec![FREE, OCCUPIED]);
    }

    #[test]
    fn grey_png_with_trns_gains_an_unflagged_alpha_byte() {
        // png_set_expand turns the tRNS into a second byte, which SDL does not flag as alpha:
        // map_server averages both. Grey 160, opaque: (160 + 255) / 2 = 207.5 -> occ 0.186, free
        // (160 alone: occ 0.373, unknown). Grey 0 is the transparent key: (0 + 0) / 2 -> occupied.
        let dir = tempfile::tempdir().unwrap();
        png_file(
            &dir.path().join("m.png"),
            (2, 1),
            (png::ColorType::Grayscale, png::BitDepth::Eight),
            &[160, 0],
            None,
            Some(&[0, 0]),
        );
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "")).unwrap();
        assert_eq!(g.data, vec![FREE, OCCUPIED]);
        // In scale mode the second byte is the alpha map_server tests: the transparent pixel is
        // occupied all the same (its average is 0), an opaque grey in between is scaled.
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "mode: scale\n")).unwrap();
        assert_eq!(g.data, vec![FREE, OCCUPIED]);
    }

    #[test]
    fn palette_png_reads_as_its_indices_as_sdl_gives_them() {
        // No tRNS (or one colour key): SDL keeps the 8-bit indices and map_server averages
        // them. Palette [white, black, grey 128]: index 0 (white) reads 0 -> occupied, index 1
        // (black) reads 1 -> occupied, index 2 reads 2 -> occupied.
        let dir = tempfile::tempdir().unwrap();
        let palette = [255, 255, 255, 0, 0, 0, 128, 128, 128];
        png_file(
            &dir.path().join("m.png"),
            (3, 1),
            (png::ColorType::Indexed, png::BitDepth::Eight),
            &[0, 1, 2],
            Some(&palette),
            Some(&[255, 0]),
        );
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "mode: raw\n")).unwrap();
        assert_eq!(g.data, vec![0, 1, 2]);
    }

    #[test]
    fn palette_png_with_translucent_trns_expands_to_rgba() {
        // A translucent entry makes SDL expand the palette: white at alpha 128 averages
        // (765 + 128) / 4 = 223.25 in trinary mode -> occ 0.125: free; opaque black occupied.
        let dir = tempfile::tempdir().unwrap();
        png_file(
            &dir.path().join("m.png"),
            (2, 1),
            (png::ColorType::Indexed, png::BitDepth::Eight),
            &[0, 1],
            Some(&[255, 255, 255, 0, 0, 0]),
            Some(&[128, 255]),
        );
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "")).unwrap();
        assert_eq!(g.data, vec![FREE, OCCUPIED]);
    }

    #[test]
    fn low_bit_depth_grey_png_is_scaled_to_eight_bits() {
        // 1-bit grey: 1 is white (255), 0 black.
        let dir = tempfile::tempdir().unwrap();
        png_file(
            &dir.path().join("m.png"),
            (3, 1),
            (png::ColorType::Grayscale, png::BitDepth::One),
            &[0b1010_0000],
            None,
            None,
        );
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.png", "mode: raw\n")).unwrap();
        assert_eq!(g.data, vec![-1, 0, -1]);
    }

    #[test]
    fn raw_mode_wraps_grey_into_i8() {
        let dir = tempfile::tempdir().unwrap();
        pgm(dir.path(), "m.pgm", &[&[0, 100, 200, 255]]);
        let g = OccupancyGrid::load(&yaml(dir.path(), "m.pgm", "mode: raw\n")).unwrap();
        assert_eq!(g.data, vec![0, 100, -56, -1]);
    }

    #[test]
    fn unknown_keys_are_ignored_and_absolute_image_paths_kept() {
        let dir = tempfile::tempdir().unwrap();
        pgm(dir.path(), "m.pgm", &[&[0]]);
        let abs = dir.path().join("m.pgm");
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let p = sub.join("map.yaml");
        std::fs::write(
            &p,
            format!("image: {}\n{STANDARD}extra_key: 3\n", abs.display()),
        )
        .unwrap();
        assert_eq!(OccupancyGrid::load(&p).unwrap().data, vec![OCCUPIED]);
        assert_eq!(MapMetadata::load(&p).unwrap().image, abs);
    }

    #[test]
    fn missing_key_names_file_and_key() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.yaml");
        std::fs::write(&p, STANDARD.replace("resolution: 0.05\n", "")).unwrap();
        let msg = load_err(&p);
        assert!(
            msg.contains("map.yaml") && msg.contains("missing key `image`"),
            "{msg}"
        );
        std::fs::write(
            &p,
            format!("image: m.pgm\n{}", STANDARD.replace("negate: 0\n", "")),
        )
        .unwrap();
        let msg = load_err(&p);
        assert!(msg.contains("missing key `negate`"), "{msg}");
    }

    #[test]
    fn wrong_type_names_key_value_and_expectation() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.yaml");
        std::fs::write(
            &p,
            format!("image: m.pgm\n{}", STANDARD.replace("0.05", "fine")),
        )
        .unwrap();
        let msg = load_err(&p);
        assert!(
            msg.contains("map.yaml: resolution = \"fine\": expected a number > 0"),
            "{msg}"
        );
        std::fs::write(
            &p,
            format!(
                "image: m.pgm\n{}",
                STANDARD.replace("[-1.0, 2.0, 0.0]", "[1, 2]")
            ),
        )
        .unwrap();
        let msg = load_err(&p);
        assert!(
            msg.contains("origin = [1, 2]: expected [x, y, yaw]"),
            "{msg}"
        );
    }

    #[test]
    fn out_of_range_values_are_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (
                "resolution: 0.05",
                "resolution: -0.05",
                "resolution = -0.05",
            ),
            ("negate: 0", "negate: 2", "negate = 2: expected 0 or 1"),
            (
                "free_thresh: 0.196",
                "free_thresh: 1.5",
                "free_thresh = 1.5: expected a number in [0, 1]",
            ),
            (
                "free_thresh: 0.196",
                "free_thresh: 0.7",
                "free_thresh = 0.7: expected less than occupied_thresh (0.65)",
            ),
        ];
        for (from, to, want) in cases {
            let p = dir.path().join("map.yaml");
            std::fs::write(&p, format!("image: m.pgm\n{}", STANDARD.replace(from, to))).unwrap();
            let msg = load_err(&p);
            assert!(msg.contains(want), "{to}: {msg}");
        }
    }

    #[test]
    fn rotated_origin_is_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("map.yaml");
        std::fs::write(
            &p,
            format!(
                "image: m.pgm\n{}",
                STANDARD.replace("2.0, 0.0]", "2.0, 0.1]")
            ),
        )
        .unwrap();
        let msg = load_err(&p);
        assert!(
            msg.contains("origin[2] = 0.1: expected 0 (covtune needs an axis-aligned"),
            "{msg}"
        );
    }

    #[test]
    fn invalid_mode_is_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let msg = load_err(&yaml(dir.path(), "m.pgm", "mode: binary\n"));
        assert!(
            msg.contains("mode = \"binary\": expected one of trinary, scale, raw"),
            "{msg}"
        );
    }

    #[test]
    fn unreadable_or_malformed_files_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let msg = load_err(&dir.path().join("absent.yaml"));
        assert!(msg.contains("absent.yaml: cannot read map file"), "{msg}");
        let p = dir.path().join("bad.yaml");
        std::fs::write(&p, "image: [unclosed\n").unwrap();
        assert!(load_err(&p).contains("bad.yaml: invalid YAML"));
        std::fs::write(&p, "- a list\n").unwrap();
        assert!(load_err(&p).contains("bad.yaml: expected a mapping"));
    }

    #[test]
    fn missing_or_corrupt_image_names_yaml_and_image() {
        let dir = tempfile::tempdir().unwrap();
        let msg = load_err(&yaml(dir.path(), "nothere.pgm", ""));
        assert!(
            msg.contains("map.yaml: image ") && msg.contains("nothere.pgm"),
            "{msg}"
        );
        std::fs::write(dir.path().join("junk.pgm"), b"P5\n2 2\n255\n\x00").unwrap();
        let msg = load_err(&yaml(dir.path(), "junk.pgm", ""));
        assert!(
            msg.contains("map.yaml: image ") && msg.contains("junk.pgm"),
            "{msg}"
        );
    }
}
