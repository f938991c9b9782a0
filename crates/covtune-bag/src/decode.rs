//! Message decoders: the bytes of one message, with its [`Schema`], into a [`Value`] tree.
//!
//! Two serialisations:
//! - ROS 1: little-endian, no padding, `string` and `T[]` prefixed by a `uint32` length,
//!   `time`/`duration` as two 32-bit integers.
//! - CDR (ROS 2): a 4-byte encapsulation header (`00 00` big-endian or `00 01` little-endian,
//!   two option bytes), then each primitive aligned to its size (8 at most) counted from the
//!   byte after the header; `string` is a `uint32` length that counts a trailing NUL; `T[]`
//!   a `uint32` count; a message type without fields is one byte.
//!
//! Every length read from the data is checked against the bytes left before anything is
//! allocated, so a corrupt length is an error, never a huge allocation.

use std::sync::Arc;

use crate::schema::{ArrayLen, ElemType, Primitive, Schema};
use crate::value::{RosTime, Struct, Value};

/// How a message's bytes are serialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Encoding {
    /// ROS 1 serialisation (ROS 1 bags, MCAP `ros1` channels).
    Ros1,
    /// CDR with its encapsulation header (ROS 2 bags, MCAP `cdr` channels).
    Cdr,
}

impl Encoding {
    /// The name MCAP gives it (`ros1`, `cdr`).
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Ros1 => "ros1",
            Encoding::Cdr => "cdr",
        }
    }
}

/// Why a message's bytes do not decode with its schema.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The data ends before a field does.
    #[error(
        "field `{field}` at byte {offset}: the message ends there ({have} bytes left, {need} needed)"
    )]
    Truncated {
        /// Path of the field being read.
        field: String,
        /// Offset in the message data \[bytes\].
        offset: usize,
        /// Bytes needed.
        need: usize,
        /// Bytes left.
        have: usize,
    },
    /// A length or count on the wire that cannot fit in the bytes left.
    #[error(
        "field `{field}` at byte {offset}: length {len} cannot fit in the {have} bytes left \
         (corrupt data or a definition that does not match the data)"
    )]
    BadLength {
        /// Path of the field.
        field: String,
        /// Offset of the length \[bytes\].
        offset: usize,
        /// The length or count read.
        len: u64,
        /// Bytes left after it.
        have: usize,
    },
    /// Bytes left over after the last field.
    #[error(
        "{extra} bytes left over after the last field of {ty} ({total} bytes in all): \
         the definition does not match the data"
    )]
    Trailing {
        /// The message type.
        ty: String,
        /// Bytes not consumed.
        extra: usize,
        /// Message size \[bytes\].
        total: usize,
    },
    /// A CDR encapsulation other than plain little/big-endian CDR.
    #[error(
        "CDR encapsulation header {found:02x?}: expected 00 00 (big-endian CDR) or 00 01 \
         (little-endian CDR)"
    )]
    Encapsulation {
        /// The first two bytes.
        found: Vec<u8>,
    },
}

impl DecodeError {
    /// Prefixes the field path with `name` (or `[i]`), as the error unwinds.
    fn within(mut self, name: &str, index: Option<usize>) -> Self {
        let (DecodeError::Truncated { field, .. } | DecodeError::BadLength { field, .. }) =
            &mut self
        else {
            return self;
        };
        let mut p = String::from(name);
        if let Some(i) = index {
            p.push_str(&format!("[{i}]"));
        }
        if !field.is_empty() && !field.starts_with('[') {
            p.push('.');
        }
        p.push_str(field);
        *field = p;
        self
    }
}

/// Arrays of zero-size elements (ROS 1 messages without fields) would cost nothing on the wire
/// whatever their length; above this count they are taken as corrupt.
const MAX_ZERO_SIZE_ELEMENTS: u64 = 1 << 16;

/// A decoder for one schema and encoding, reused across the messages of a topic.
#[derive(Debug, Clone)]
pub struct Decoder {
    schema: Arc<Schema>,
    encoding: Encoding,
    /// Least wire size of each type \[bytes\]: the guard against lengths that cannot fit.
    min_size: Vec<usize>,
}

impl Decoder {
    /// A decoder of `schema` in `encoding`.
    pub fn new(schema: Arc<Schema>, encoding: Encoding) -> Decoder {
        // Types are acyclic and a type's dependencies come after it: fill from the back.
        let mut min_size = vec![0usize; schema.types.len()];
        for t in (0..schema.types.len()).rev() {
            let mut size: usize = 0;
            for f in &schema.types[t].fields {
                let elem = match f.elem {
                    ElemType::Primitive(p) => prim_min_size(p),
                    ElemType::Message(m) => min_size.get(m).copied().unwrap_or(0),
                };
                let s = match f.array {
                    None => elem,
                    Some(ArrayLen::Fixed(n)) => elem.saturating_mul(n),
                    Some(ArrayLen::Dynamic) => 4,
                };
                size = size.saturating_add(s);
            }
            if size == 0 && encoding == Encoding::Cdr {
                size = 1;
            }
            min_size[t] = size;
        }
        Decoder {
            schema,
            encoding,
            min_size,
        }
    }

    /// The schema.
    pub fn schema(&self) -> &Arc<Schema> {
        &self.schema
    }

    /// The encoding.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// Decodes one message.
    pub fn decode(&self, data: &[u8]) -> Result<Value, DecodeError> {
        let mut r = match self.encoding {
            Encoding::Ros1 => Reader {
                buf: data,
                pos: 0,
                origin: 0,
                cdr: false,
                big_endian: false,
            },
            Encoding::Cdr => {
                let Some(head) = data.get(..4) else {
                    return Err(DecodeError::Truncated {
                        field: "(CDR encapsulation header)".into(),
                        offset: 0,
                        need: 4,
                        have: data.len(),
                    });
                };
                let big_endian = match (head[0], head[1]) {
                    (0, 0) => true,
                    (0, 1) => false,
                    _ => {
                        return Err(DecodeError::Encapsulation {
                            found: head[..2].to_vec(),
                        });
                    }
                };
                Reader {
                    buf: data,
                    pos: 4,
                    origin: 4,
                    cdr: true,
                    big_endian,
                }
            }
        };
        let v = self.decode_struct(&mut r, 0)?;
        let extra = data.len().saturating_sub(r.pos);
        // CDR writers may pad the end to a multiple of 4 or 8.
        let allowed = if r.cdr { 7 } else { 0 };
        if extra > allowed {
            return Err(DecodeError::Trailing {
                ty: self.schema.types[0].name.to_string(),
                extra,
                total: data.len(),
            });
        }
        Ok(v)
    }

    fn decode_struct(&self, r: &mut Reader<'_>, ty: usize) -> Result<Value, DecodeError> {
        let t = &self.schema.types[ty];
        if t.fields.is_empty() && r.cdr {
            // rosidl gives an empty message one `uint8 structure_needs_at_least_one_member`.
            r.take(1, 1)?;
        }
        let mut fields = Vec::with_capacity(t.fields.len());
        for f in &t.fields {
            let v = match f.array {
                None => self.decode_elem(r, f.elem),
                Some(len) => self.decode_array(r, f.elem, len),
            }
            .map_err(|e| e.within(&f.name, None))?;
            fields.push((f.name.clone(), v));
        }
        Ok(Value::Struct(Struct {
            type_name: t.name.clone(),
            fields,
        }))
    }

    fn elem_min_size(&self, elem: ElemType) -> usize {
        match elem {
            ElemType::Primitive(p) => prim_min_size(p),
            ElemType::Message(m) => self.min_size[m],
        }
    }

    fn decode_array(
        &self,
        r: &mut Reader<'_>,
        elem: ElemType,
        len: ArrayLen,
    ) -> Result<Value, DecodeError> {
        let at = r.pos;
        let n = match len {
            ArrayLen::Fixed(n) => n as u64,
            ArrayLen::Dynamic => u64::from(r.u32()?),
        };
        let min = self.elem_min_size(elem) as u64;
        let have = r.remaining();
        let fits = if min == 0 {
            n <= MAX_ZERO_SIZE_ELEMENTS
        } else {
            n.checked_mul(min).is_some_and(|need| need <= have as u64)
        };
        if !fits {
            return Err(DecodeError::BadLength {
                field: String::new(),
                offset: at,
                len: n,
                have,
            });
        }
        // `fits` bounds n by the bytes left (or the zero-size limit): it fits in usize.
        let n = n as usize;
        if elem == ElemType::Primitive(Primitive::U8) {
            return Ok(Value::Bytes(r.take(n, 1)?.to_vec()));
        }
        let mut items = Vec::with_capacity(n);
        for i in 0..n {
            items.push(
                self.decode_elem(r, elem)
                    .map_err(|e| e.within("", Some(i)))?,
            );
        }
        Ok(Value::Array(items))
    }

    fn decode_elem(&self, r: &mut Reader<'_>, elem: ElemType) -> Result<Value, DecodeError> {
        let p = match elem {
            ElemType::Message(m) => return self.decode_struct(r, m),
            ElemType::Primitive(p) => p,
        };
        Ok(match p {
            Primitive::Bool => Value::Bool(r.take(1, 1)?[0] != 0),
            Primitive::I8 => Value::Int(i64::from(r.take(1, 1)?[0] as i8)),
            Primitive::U8 => Value::UInt(u64::from(r.take(1, 1)?[0])),
            Primitive::I16 => Value::Int(i64::from(r.uint::<2>()? as u16 as i16)),
            Primitive::U16 => Value::UInt(r.uint::<2>()?),
            Primitive::I32 => Value::Int(i64::from(r.u32()? as i32)),
            Primitive::U32 => Value::UInt(u64::from(r.u32()?)),
            Primitive::I64 => Value::Int(r.uint::<8>()? as i64),
            Primitive::U64 => Value::UInt(r.uint::<8>()?),
            Primitive::F32 => Value::Float(f64::from(f32::from_bits(r.u32()?))),
            Primitive::F64 => Value::Float(f64::from_bits(r.uint::<8>()?)),
            Primitive::String => Value::String(r.string()?),
            Primitive::Time => {
                let sec = i64::from(r.u32()?);
                let nsec = i64::from(r.u32()?);
                Value::Time(RosTime { sec, nsec })
            }
            Primitive::Duration => {
                let sec = i64::from(r.u32()? as i32);
                let nsec = i64::from(r.u32()? as i32);
                Value::Duration(RosTime { sec, nsec })
            }
        })
    }
}

fn prim_min_size(p: Primitive) -> usize {
    match p {
        Primitive::Bool | Primitive::I8 | Primitive::U8 => 1,
        Primitive::I16 | Primitive::U16 => 2,
        Primitive::I32 | Primitive::U32 | Primitive::F32 | Primitive::String => 4,
        Primitive::I64
        | Primitive::U64
        | Primitive::F64
        | Primitive::Time
        | Primitive::Duration => 8,
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    /// Where CDR alignment counts from (just after the encapsulation header).
    origin: usize,
    cdr: bool,
    big_endian: bool,
}

impl<'a> Reader<'a> {
    fn remaining(&self) -> usize {
        self.buf.len().saturating_sub(self.pos)
    }

    /// `n` bytes, after aligning to `align` in CDR.
    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], DecodeError> {
        if self.cdr && align > 1 {
            let rel = self.pos - self.origin;
            self.pos += (align - rel % align) % align;
        }
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        match end {
            Some(end) => {
                let s = &self.buf[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(DecodeError::Truncated {
                field: String::new(),
                offset: self.pos,
                need: n,
                have: self.remaining(),
            }),
        }
    }

    /// An unsigned integer of `N` bytes (2, 4 or 8), aligned to `N` in CDR.
    fn uint<const N: usize>(&mut self) -> Result<u64, DecodeError> {
        let b = self.take(N, N)?;
        let mut v: u64 = 0;
        if self.big_endian {
            for &x in b {
                v = (v << 8) | u64::from(x);
            }
        } else {
            for &x in b.iter().rev() {
                v = (v << 8) | u64::from(x);
            }
        }
        Ok(v)
    }

    fn u32(&mut self) -> Result<u32, DecodeError> {
        // uint::<4> holds at most 32 bits.
        Ok(self.uint::<4>()? as u32)
    }

    fn string(&mut self) -> Result<String, DecodeError> {
        let at = self.pos;
        let len = self.u32()? as usize;
        if len > self.remaining() {
            return Err(DecodeError::BadLength {
                field: String::new(),
                offset: at,
                len: len as u64,
                have: self.remaining(),
            });
        }
        let bytes = self.take(len, 1)?;
        // CDR counts the terminating NUL in the length.
        let bytes = match (self.cdr, bytes.split_last()) {
            (true, Some((0, head))) => head,
            _ => bytes,
        };
        Ok(String::from_utf8_lossy(bytes).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::Dialect;

    fn decoder(root: &str, text: &str, dialect: Dialect, enc: Encoding) -> Decoder {
        Decoder::new(Arc::new(Schema::parse(root, text, dialect).unwrap()), enc)
    }

    fn get(v: &Value, path: &str) -> Value {
        v.get(&crate::value::parse_path(path).unwrap())
            .unwrap_or_else(|| panic!("no {path} in {v:?}"))
    }

    #[test]
    fn ros1_bytes_decode_little_endian_without_padding() {
        // uint8 a, float64 b, string s, int16[] v, time t, bool f
        let d = decoder(
            "p/A",
            "uint8 a\nfloat64 b\nstring s\nint16[] v\ntime t\nbool f\n",
            Dialect::Ros1,
            Encoding::Ros1,
        );
        let mut bytes = vec![7u8];
        bytes.extend(1.5f64.to_le_bytes());
        bytes.extend(2u32.to_le_bytes());
        bytes.extend(b"hi");
        bytes.extend(2u32.to_le_bytes());
        bytes.extend((-3i16).to_le_bytes());
        bytes.extend(4i16.to_le_bytes());
        bytes.extend(10u32.to_le_bytes());
        bytes.extend(20u32.to_le_bytes());
        bytes.push(1);
        let v = d.decode(&bytes).unwrap();
        assert_eq!(get(&v, "a"), Value::UInt(7));
        assert_eq!(get(&v, "b"), Value::Float(1.5));
        assert_eq!(get(&v, "s"), Value::String("hi".into()));
        assert_eq!(get(&v, "v[0]"), Value::Int(-3));
        assert_eq!(get(&v, "v[1]"), Value::Int(4));
        assert_eq!(get(&v, "t").as_f64(), Some(10.000_000_02));
        assert_eq!(get(&v, "f").as_f64(), Some(1.0));
    }

    #[test]
    fn cdr_little_endian_aligns_from_after_the_header() {
        // uint8 a, float64 b (aligned to 8 after the header), string s, uint16 c
        let d = decoder(
            "p/A",
            "uint8 a\nfloat64 b\nstring s\nuint16 c\n",
            Dialect::Ros2,
            Encoding::Cdr,
        );
        let mut bytes = vec![0, 1, 0, 0, 9];
        bytes.extend([0; 7]);
        bytes.extend((-2.25f64).to_le_bytes());
        bytes.extend(3u32.to_le_bytes());
        bytes.extend(b"ab\0");
        bytes.push(0); // pad to 2 for c
        bytes.extend(513u16.to_le_bytes());
        let v = d.decode(&bytes).unwrap();
        assert_eq!(get(&v, "a"), Value::UInt(9));
        assert_eq!(get(&v, "b"), Value::Float(-2.25));
        assert_eq!(get(&v, "s"), Value::String("ab".into()));
        assert_eq!(get(&v, "c"), Value::UInt(513));
    }

    #[test]
    fn cdr_big_endian_reads_numbers_most_significant_first() {
        let d = decoder(
            "p/A",
            "int32 a\nfloat32[2] f\n",
            Dialect::Ros2,
            Encoding::Cdr,
        );
        let mut bytes = vec![0, 0, 0, 0];
        bytes.extend((-5i32).to_be_bytes());
        bytes.extend(0.5f32.to_be_bytes());
        bytes.extend(4.0f32.to_be_bytes());
        let v = d.decode(&bytes).unwrap();
        assert_eq!(get(&v, "a"), Value::Int(-5));
        assert_eq!(get(&v, "f[1]"), Value::Float(4.0));
    }

    #[test]
    fn cdr_ros2_header_stamp_reads_as_seconds() {
        let d = decoder(
            "p/A",
            "std_msgs/Header header\n",
            Dialect::Ros2,
            Encoding::Cdr,
        );
        let mut bytes = vec![0, 1, 0, 0];
        bytes.extend(12i32.to_le_bytes());
        bytes.extend(250_000_000u32.to_le_bytes());
        bytes.extend(4u32.to_le_bytes());
        bytes.extend(b"map\0");
        let v = d.decode(&bytes).unwrap();
        assert_eq!(get(&v, "header.stamp").as_f64(), Some(12.25));
        assert_eq!(get(&v, "header.frame_id"), Value::String("map".into()));
    }

    #[test]
    fn a_length_past_the_end_is_an_error_naming_the_field_not_an_allocation() {
        let d = decoder("p/A", "float64[] big\n", Dialect::Ros1, Encoding::Ros1);
        let mut bytes = u32::MAX.to_le_bytes().to_vec();
        bytes.extend([0; 16]);
        let e = d.decode(&bytes).unwrap_err();
        assert!(
            matches!(&e, DecodeError::BadLength { field, len, .. } if field == "big" && *len == u64::from(u32::MAX)),
            "{e}"
        );
    }

    #[test]
    fn truncated_data_names_the_nested_field() {
        let d = decoder("geometry_msgs/Twist", "", Dialect::Ros1, Encoding::Ros1);
        let e = d.decode(&[0; 40]).unwrap_err();
        assert!(
            matches!(&e, DecodeError::Truncated { field, offset: 40, .. } if field == "angular.z"),
            "{e}"
        );
    }

    #[test]
    fn leftover_bytes_in_ros1_are_an_error() {
        let d = decoder("std_msgs/Float64", "", Dialect::Ros1, Encoding::Ros1);
        let e = d.decode(&[0; 9]).unwrap_err();
        assert!(matches!(e, DecodeError::Trailing { extra: 1, .. }), "{e}");
    }

    #[test]
    fn unsupported_cdr_encapsulation_is_an_error() {
        let d = decoder("std_msgs/Float64", "", Dialect::Ros2, Encoding::Cdr);
        let e = d.decode(&[0, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]).unwrap_err();
        assert!(matches!(e, DecodeError::Encapsulation { .. }), "{e}");
    }

    #[test]
    fn empty_message_is_one_byte_in_cdr_and_none_in_ros1() {
        let text = "Empty[] e\nuint8 after\n===\nMSG: p/Empty\n";
        let r1 = decoder("p/A", text, Dialect::Ros1, Encoding::Ros1);
        let v = r1.decode(&[2, 0, 0, 0, 5]).unwrap();
        assert_eq!(get(&v, "e").array_len(), Some(2));
        assert_eq!(get(&v, "after"), Value::UInt(5));
        let cdr = decoder("p/A", text, Dialect::Ros2, Encoding::Cdr);
        let v = cdr.decode(&[0, 1, 0, 0, 2, 0, 0, 0, 0, 0, 5]).unwrap();
        assert_eq!(get(&v, "after"), Value::UInt(5));
    }

    #[test]
    fn huge_count_of_empty_messages_is_an_error() {
        let text = "Empty[] e\n===\nMSG: p/Empty\n";
        let r1 = decoder("p/A", text, Dialect::Ros1, Encoding::Ros1);
        assert!(r1.decode(&u32::MAX.to_le_bytes()).is_err());
    }
}
