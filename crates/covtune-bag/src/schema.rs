//! Message definitions: the `.msg` text a bag carries (or a built-in one) parsed into a
//! [`Schema`] that the decoders in [`crate::decode`] walk.
//!
//! The text is the one ROS 1 writes into a connection's `message_definition` and MCAP into a
//! `ros1msg`/`ros2msg` schema: the root type's fields, then each dependency after a line of
//! `=` and a line `MSG: pkg/Type` (or `MSG: pkg/msg/Type`, as rosbag2 writes it). Field lines
//! are `type name`, with the types of ROS 1 and ROS 2 `.msg` files: primitives, `time` and
//! `duration`, `string` and `string<=N`, arrays `T[N]`, `T[]` and `T[<=N]`, nested types named
//! `pkg/Type`, `pkg/msg/Type`, relative to the package (`Point`), or `Header`
//! (`std_msgs/Header`). Constants (`int32 X=1`) are not in the wire data and are skipped; a
//! ROS 2 default value after the name is ignored.

use std::collections::HashMap;
use std::sync::Arc;

use crate::builtin;

/// Which ROS generation wrote a definition: it decides what `byte` and `char` mean and which
/// built-in definitions fill in a missing dependency.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dialect {
    /// ROS 1: `byte` is `int8`, `char` is `uint8`, `Header` has `uint32 seq`, `time` is
    /// `uint32 secs` + `uint32 nsecs`.
    Ros1,
    /// ROS 2: `byte` and `char` are `uint8`, `std_msgs/Header` has no `seq`,
    /// `builtin_interfaces/Time` is `int32 sec` + `uint32 nanosec`.
    Ros2,
}

/// A primitive field type of the `.msg` language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Primitive {
    /// `bool`: one byte, 0 or 1.
    Bool,
    /// `int8` (and ROS 1 `byte`).
    I8,
    /// `uint8` (and `char`, ROS 2 `byte`).
    U8,
    /// `int16`.
    I16,
    /// `uint16`.
    U16,
    /// `int32`.
    I32,
    /// `uint32`.
    U32,
    /// `int64`.
    I64,
    /// `uint64`.
    U64,
    /// `float32`.
    F32,
    /// `float64`.
    F64,
    /// `string` (and bounded `string<=N`).
    String,
    /// ROS 1 `time`: `uint32 secs`, `uint32 nsecs`.
    Time,
    /// ROS 1 `duration`: `int32 secs`, `int32 nsecs`.
    Duration,
}

impl Primitive {
    fn from_name(name: &str, dialect: Dialect) -> Option<Primitive> {
        Some(match name {
            "bool" => Primitive::Bool,
            "int8" => Primitive::I8,
            "byte" if dialect == Dialect::Ros1 => Primitive::I8,
            "uint8" | "char" | "byte" => Primitive::U8,
            "int16" => Primitive::I16,
            "uint16" => Primitive::U16,
            "int32" => Primitive::I32,
            "uint32" => Primitive::U32,
            "int64" => Primitive::I64,
            "uint64" => Primitive::U64,
            "float32" => Primitive::F32,
            "float64" => Primitive::F64,
            "string" => Primitive::String,
            "time" => Primitive::Time,
            "duration" => Primitive::Duration,
            _ => return None,
        })
    }

    /// The `.msg` name of the type, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Primitive::Bool => "bool",
            Primitive::I8 => "int8",
            Primitive::U8 => "uint8",
            Primitive::I16 => "int16",
            Primitive::U16 => "uint16",
            Primitive::I32 => "int32",
            Primitive::U32 => "uint32",
            Primitive::I64 => "int64",
            Primitive::U64 => "uint64",
            Primitive::F32 => "float32",
            Primitive::F64 => "float64",
            Primitive::String => "string",
            Primitive::Time => "time",
            Primitive::Duration => "duration",
        }
    }
}

/// The element type of a field: a primitive or a nested message type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElemType {
    /// A primitive.
    Primitive(Primitive),
    /// A nested message: an index into [`Schema::types`].
    Message(usize),
}

/// Whether a field is an array, and of which length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArrayLen {
    /// `T[N]`: exactly N elements, no length on the wire.
    Fixed(usize),
    /// `T[]` or `T[<=N]`: a length on the wire, then the elements (the bound is not checked:
    /// the wire says how many there are).
    Dynamic,
}

/// One field of a message type.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    /// The field's name as in the `.msg` file (shared with every decoded value).
    pub name: Arc<str>,
    /// The element type.
    pub elem: ElemType,
    /// `None` for a single value, else the array kind.
    pub array: Option<ArrayLen>,
}

/// Where a message type's definition came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DefinitionSource {
    /// The bag's own text (connection header, MCAP schema, rosbag2 definitions table).
    Bag,
    /// covtune's built-in definitions ([`builtin`]).
    BuiltIn,
}

/// One message type of a schema.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MessageType {
    /// Normalised name `pkg/Type` (never `pkg/msg/Type`), shared with every decoded value.
    pub name: Arc<str>,
    /// The fields, in wire order, constants left out.
    pub fields: Vec<Field>,
    /// Where this type's text came from.
    pub source: DefinitionSource,
}

/// A root message type and every type it contains, resolved and free of cycles.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schema {
    /// The types; index 0 is the root.
    pub types: Vec<MessageType>,
    /// The dialect the definition was read in.
    pub dialect: Dialect,
}

/// A definition that cannot be parsed or resolved.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    /// A field line that is not `type name`.
    #[error("definition of {ty}, line {line}: {text:?}: {expected}")]
    BadLine {
        /// The type whose section the line is in.
        ty: String,
        /// 1-based line number within the whole definition text.
        line: usize,
        /// The offending line.
        text: String,
        /// What was expected.
        expected: String,
    },
    /// A dependency found neither in the text nor among the built-in definitions.
    #[error(
        "definition of {ty} (field {field} of {parent}) is neither in the bag nor built in; \
         the bag's definition has: {have}"
    )]
    Missing {
        /// The missing type.
        ty: String,
        /// The type that uses it.
        parent: String,
        /// The field that uses it.
        field: String,
        /// The types the text does define.
        have: String,
    },
    /// A type that contains itself (directly or through others): it would never end.
    #[error("definition of {ty} contains itself (through {chain}): not a valid message type")]
    Cycle {
        /// The type.
        ty: String,
        /// The chain of types leading back to it.
        chain: String,
    },
    /// A definition beyond the limits of any real message type.
    #[error("definition of {ty}: too large: {limit}")]
    TooLarge {
        /// The type at which the limit was reached.
        ty: String,
        /// The limit.
        limit: String,
    },
    /// A section separator not followed by `MSG: pkg/Type`.
    #[error("definition text line {line}: {text:?}: expected `MSG: pkg/Type` after a `===` line")]
    BadSection {
        /// 1-based line number.
        line: usize,
        /// The line found.
        text: String,
    },
    /// A root type name that is not `pkg/Type` or `pkg/msg/Type`.
    #[error("type name {0:?}: expected `pkg/Type` or `pkg/msg/Type`")]
    BadTypeName(String),
}

/// Normalises `pkg/msg/Type` to `pkg/Type`; `pkg/Type` stays.
pub fn normalize_type_name(name: &str) -> Result<String, SchemaError> {
    let parts: Vec<&str> = name.trim().split('/').collect();
    let ok = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match parts.as_slice() {
        [pkg, ty] if ok(pkg) && ok(ty) => Ok(format!("{pkg}/{ty}")),
        [pkg, "msg", ty] if ok(pkg) && ok(ty) => Ok(format!("{pkg}/{ty}")),
        _ => Err(SchemaError::BadTypeName(name.to_string())),
    }
}

/// A field as written, its type not yet resolved.
struct RawField {
    name: String,
    ty: String,
    array: Option<ArrayLen>,
    line: usize,
}

struct RawSection {
    fields: Vec<RawField>,
    source: DefinitionSource,
}

/// Lines of a definition text with their 1-based numbers.
type Lines<'t> = Vec<(usize, &'t str)>;

/// Splits a definition text into `(type name, section text lines with their numbers)`.
fn sections<'t>(root: &str, text: &'t str) -> Result<Vec<(String, Lines<'t>)>, SchemaError> {
    let mut out: Vec<(String, Lines<'t>)> = vec![(root.to_string(), Vec::new())];
    let mut expect_header = false;
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let t = line.trim();
        if t.len() >= 3 && t.bytes().all(|b| b == b'=') {
            expect_header = true;
            continue;
        }
        if expect_header {
            if t.is_empty() {
                continue;
            }
            let name = t
                .strip_prefix("MSG:")
                .ok_or_else(|| SchemaError::BadSection {
                    line: n,
                    text: line.to_string(),
                })?;
            let name = normalize_type_name(name).map_err(|_| SchemaError::BadSection {
                line: n,
                text: line.to_string(),
            })?;
            out.push((name, Vec::new()));
            expect_header = false;
            continue;
        }
        if let Some(last) = out.last_mut() {
            last.1.push((n, line));
        }
    }
    Ok(out)
}

/// Parses the field lines of one section (constants and comments dropped).
fn parse_fields(ty: &str, lines: &[(usize, &str)]) -> Result<Vec<RawField>, SchemaError> {
    let bad = |line: usize, text: &str, expected: &str| SchemaError::BadLine {
        ty: ty.to_string(),
        line,
        text: text.to_string(),
        expected: expected.to_string(),
    };
    let mut fields = Vec::new();
    for &(n, line) in lines {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let Some(split) = t.find(char::is_whitespace) else {
            return Err(bad(n, line, "`type name`"));
        };
        let (type_token, rest) = t.split_at(split);
        let rest = rest.trim_start();
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '=' || c == '#')
            .unwrap_or(rest.len());
        let name = &rest[..name_end];
        if rest[name_end..].trim_start().starts_with('=') {
            continue; // a constant: not in the wire data
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad(n, line, "a field name of letters, digits and `_`"));
        }
        let (base, array) = match type_token.find('[') {
            None => (type_token, None),
            Some(open) => {
                let inside = type_token[open + 1..]
                    .strip_suffix(']')
                    .ok_or_else(|| bad(n, line, "an array type `T[N]`, `T[]` or `T[<=N]`"))?;
                let array = if inside.is_empty() || inside.starts_with("<=") {
                    ArrayLen::Dynamic
                } else {
                    let len = inside
                        .parse::<usize>()
                        .map_err(|_| bad(n, line, "an array length: a number"))?;
                    ArrayLen::Fixed(len)
                };
                (&type_token[..open], Some(array))
            }
        };
        // `string<=N`: a bounded string is a string on the wire.
        let base = match base.find("<=") {
            Some(at) => &base[..at],
            None => base,
        };
        if base.is_empty() {
            return Err(bad(n, line, "a type name before the field name"));
        }
        fields.push(RawField {
            name: name.to_string(),
            ty: base.to_string(),
            array,
            line: n,
        });
    }
    Ok(fields)
}

/// Resolves a field's type name as written to a full `pkg/Type` (or a primitive).
fn resolve_name(written: &str, package: &str, dialect: Dialect) -> Result<Resolved, SchemaError> {
    if let Some(p) = Primitive::from_name(written, dialect) {
        return Ok(Resolved::Primitive(p));
    }
    if written == "Header" {
        return Ok(Resolved::Message("std_msgs/Header".to_string()));
    }
    if written.contains('/') {
        return normalize_type_name(written).map(Resolved::Message);
    }
    normalize_type_name(&format!("{package}/{written}")).map(Resolved::Message)
}

enum Resolved {
    Primitive(Primitive),
    Message(String),
}

/// Limit on how deep types may nest: real messages nest less than 10 deep; the decoders
/// recurse once per level.
const MAX_DEPTH: usize = 64;

/// Limit on the number of distinct types a schema may hold: a guard against absurd input,
/// far above any real message (a PointCloud2 has 4).
const MAX_TYPES: usize = 4096;

impl Schema {
    /// Parses the definition text of type `root` (`pkg/Type` or `pkg/msg/Type`). Dependencies
    /// the text lacks are taken from the built-in definitions of `dialect`; an empty text makes
    /// the whole schema built-in (rosbag2 SQLite bags before Jazzy carry no definitions).
    pub fn parse(root: &str, text: &str, dialect: Dialect) -> Result<Schema, SchemaError> {
        let root = normalize_type_name(root)?;
        let mut raw: HashMap<String, RawSection> = HashMap::new();
        let mut order = Vec::new();
        if !text.trim().is_empty() {
            for (name, lines) in sections(&root, text)? {
                let fields = parse_fields(&name, &lines)?;
                order.push(name.clone());
                // The first section of a name wins, as in genpy.
                raw.entry(name).or_insert(RawSection {
                    fields,
                    source: DefinitionSource::Bag,
                });
            }
        }
        let have = if order.is_empty() {
            "nothing".to_string()
        } else {
            order.join(", ")
        };
        let mut builder = Builder {
            raw,
            dialect,
            types: Vec::new(),
            index: HashMap::new(),
            stack: Vec::new(),
            have,
        };
        builder.resolve(&root, "", "")?;
        Ok(Schema {
            types: builder.types,
            dialect,
        })
    }

    /// Parses a built-in definition of `root` (`pkg/Type`) alone.
    pub fn builtin(root: &str, dialect: Dialect) -> Result<Schema, SchemaError> {
        Schema::parse(root, "", dialect)
    }

    /// The root type.
    pub fn root(&self) -> &MessageType {
        &self.types[0]
    }

    /// Whether every type came from the bag, all from the built-ins, or a mix (`None`).
    pub fn source(&self) -> Option<DefinitionSource> {
        let first = self.types[0].source;
        self.types
            .iter()
            .all(|t| t.source == first)
            .then_some(first)
    }

    /// The names of types that came from the built-in definitions.
    pub fn builtin_types(&self) -> Vec<&str> {
        self.types
            .iter()
            .filter(|t| t.source == DefinitionSource::BuiltIn)
            .map(|t| &*t.name)
            .collect()
    }
}

struct Builder {
    raw: HashMap<String, RawSection>,
    dialect: Dialect,
    types: Vec<MessageType>,
    index: HashMap<String, usize>,
    stack: Vec<String>,
    have: String,
}

impl Builder {
    /// Resolves `name` and its dependencies, returning its index in `types`.
    fn resolve(&mut self, name: &str, parent: &str, field: &str) -> Result<usize, SchemaError> {
        if let Some(&i) = self.index.get(name) {
            return Ok(i);
        }
        if let Some(at) = self.stack.iter().position(|s| s == name) {
            let mut chain = self.stack[at..].to_vec();
            chain.push(name.to_string());
            return Err(SchemaError::Cycle {
                ty: name.to_string(),
                chain: chain.join(" -> "),
            });
        }
        if self.types.len() >= MAX_TYPES || self.stack.len() >= MAX_DEPTH {
            return Err(SchemaError::TooLarge {
                ty: name.to_string(),
                limit: format!("at most {MAX_TYPES} types nested at most {MAX_DEPTH} deep"),
            });
        }
        let section = match self.raw.remove(name) {
            Some(s) => s,
            None => {
                let text = builtin::definition(name, self.dialect).ok_or_else(|| {
                    SchemaError::Missing {
                        ty: name.to_string(),
                        parent: parent.to_string(),
                        field: field.to_string(),
                        have: self.have.clone(),
                    }
                })?;
                let lines: Vec<(usize, &str)> =
                    text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
                RawSection {
                    fields: parse_fields(name, &lines)?,
                    source: DefinitionSource::BuiltIn,
                }
            }
        };
        let package = name.split('/').next().unwrap_or_default().to_string();
        // Reserve the slot first so the root stays at index 0.
        let slot = self.types.len();
        self.types.push(MessageType {
            name: name.into(),
            fields: Vec::new(),
            source: section.source,
        });
        self.stack.push(name.to_string());
        let mut fields = Vec::with_capacity(section.fields.len());
        for f in &section.fields {
            let elem = match resolve_name(&f.ty, &package, self.dialect).map_err(|_| {
                SchemaError::BadLine {
                    ty: name.to_string(),
                    line: f.line,
                    text: format!("{} {}", f.ty, f.name),
                    expected: "a primitive or a type `pkg/Type`".to_string(),
                }
            })? {
                Resolved::Primitive(p) => ElemType::Primitive(p),
                Resolved::Message(m) => ElemType::Message(self.resolve(&m, name, &f.name)?),
            };
            fields.push(Field {
                name: f.name.as_str().into(),
                elem,
                array: f.array,
            });
        }
        self.stack.pop();
        self.types[slot].fields = fields;
        self.index.insert(name.to_string(), slot);
        Ok(slot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field<'s>(s: &'s Schema, ty: usize, name: &str) -> &'s Field {
        s.types[ty]
            .fields
            .iter()
            .find(|f| &*f.name == name)
            .unwrap()
    }

    #[test]
    fn ros1_text_with_dependencies_resolves_relative_and_header_types() {
        let text = "Header header\nPose pose\n\
            ================================================================================\n\
            MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
            ================================================================================\n\
            MSG: geometry_msgs/Pose\nPoint position\n\
            ================================================================================\n\
            MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
        let s = Schema::parse("geometry_msgs/PoseStamped", text, Dialect::Ros1).unwrap();
        assert_eq!(&*s.root().name, "geometry_msgs/PoseStamped");
        let ElemType::Message(h) = field(&s, 0, "header").elem else {
            panic!()
        };
        assert_eq!(&*s.types[h].name, "std_msgs/Header");
        assert_eq!(
            field(&s, h, "stamp").elem,
            ElemType::Primitive(Primitive::Time)
        );
        let ElemType::Message(p) = field(&s, 0, "pose").elem else {
            panic!()
        };
        let ElemType::Message(pt) = field(&s, p, "position").elem else {
            panic!()
        };
        assert_eq!(&*s.types[pt].name, "geometry_msgs/Point");
        assert_eq!(s.source(), Some(DefinitionSource::Bag));
    }

    #[test]
    fn constants_comments_defaults_and_bounds_are_handled() {
        let text = "# a comment\nint32 MODE_A=1\nint32 MODE_B = 2 # b\nstring S=a#b\n\
            uint8 mode # the mode\nfloat64[36] covariance\nint32[] dyn\nint32[<=5] bounded\n\
            string<=10 short_name\nstring<=5[<=3] names\nint32 with_default 7\n";
        let s = Schema::parse("pkg/Thing", text, Dialect::Ros2).unwrap();
        let f = &s.root().fields;
        let names: Vec<&str> = f.iter().map(|f| &*f.name).collect();
        assert_eq!(
            names,
            [
                "mode",
                "covariance",
                "dyn",
                "bounded",
                "short_name",
                "names",
                "with_default"
            ]
        );
        assert_eq!(f[1].array, Some(ArrayLen::Fixed(36)));
        assert_eq!(f[2].array, Some(ArrayLen::Dynamic));
        assert_eq!(f[3].array, Some(ArrayLen::Dynamic));
        assert_eq!(f[4].elem, ElemType::Primitive(Primitive::String));
        assert_eq!(f[5].array, Some(ArrayLen::Dynamic));
    }

    #[test]
    fn ros2_sections_with_msg_in_the_name_resolve() {
        let text = "geometry_msgs/Vector3 linear\n\
            ================================================================================\n\
            MSG: geometry_msgs/msg/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
        let s = Schema::parse("geometry_msgs/msg/Twist2", text, Dialect::Ros2).unwrap();
        assert_eq!(&*s.root().name, "geometry_msgs/Twist2");
        assert_eq!(&*s.types[1].name, "geometry_msgs/Vector3");
        assert_eq!(s.types[1].fields.len(), 3);
    }

    #[test]
    fn missing_dependency_falls_back_to_builtin_and_says_so() {
        let s = Schema::parse("pkg/Stamped", "Header header\nfloat64 v\n", Dialect::Ros2).unwrap();
        assert_eq!(s.source(), None);
        assert!(s.builtin_types().contains(&"std_msgs/Header"));
        // ROS 2 header: stamp (builtin_interfaces/Time) and frame_id, no seq.
        let ElemType::Message(h) = s.root().fields[0].elem else {
            panic!()
        };
        let names: Vec<&str> = s.types[h].fields.iter().map(|f| &*f.name).collect();
        assert_eq!(names, ["stamp", "frame_id"]);
    }

    #[test]
    fn unknown_dependency_is_an_error_naming_it_and_its_user() {
        let e = Schema::parse("pkg/A", "other_pkg/Nope thing\n", Dialect::Ros1).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("other_pkg/Nope") && msg.contains("thing") && msg.contains("pkg/A"));
    }

    #[test]
    fn a_type_containing_itself_is_an_error() {
        let text = "B b\n===\nMSG: pkg/B\nA a\n";
        let e = Schema::parse("pkg/A", text, Dialect::Ros1).unwrap_err();
        assert!(matches!(e, SchemaError::Cycle { .. }), "{e}");
    }

    #[test]
    fn a_line_without_a_name_is_an_error_with_its_line_number() {
        let e = Schema::parse("pkg/A", "float64 x\nfloat64\n", Dialect::Ros1).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn ros1_byte_is_signed_and_ros2_byte_is_unsigned() {
        let r1 = Schema::parse("p/A", "byte b\nchar c\n", Dialect::Ros1).unwrap();
        let r2 = Schema::parse("p/A", "byte b\nchar c\n", Dialect::Ros2).unwrap();
        assert_eq!(r1.root().fields[0].elem, ElemType::Primitive(Primitive::I8));
        assert_eq!(r1.root().fields[1].elem, ElemType::Primitive(Primitive::U8));
        assert_eq!(r2.root().fields[0].elem, ElemType::Primitive(Primitive::U8));
    }

    #[test]
    fn every_builtin_definition_parses_in_both_dialects() {
        for name in builtin::names() {
            for d in [Dialect::Ros1, Dialect::Ros2] {
                let s = Schema::builtin(name, d).unwrap();
                assert_eq!(s.source(), Some(DefinitionSource::BuiltIn), "{name}");
            }
        }
    }
}
