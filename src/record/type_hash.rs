//! RIHS01 type description hashes (ROS 2 REP 2011, "Evolving Message Types": type description
//! and type hash), computed from the rosbag2 "ros2msg" schema texts the recorder writes.
//!
//! REP 2011 names a message type by `RIHS01_<64 hex>`: the SHA-256 of a canonical JSON form of
//! its `type_description_interfaces/msg/TypeDescription`, the type's own field list plus the
//! field lists of every type it references (transitively), sorted by type name. Per field the
//! description holds the name and a `FieldType` (type id, array capacity, string capacity, nested
//! type name); constants, comments and default values are not part of it. The JSON layout is the
//! one rosidl's `generate_type_hash` hashes: keys in message order, `", "` and `": "` separators,
//! no indentation, ASCII only.
//!
//! Hashing the schema text itself (rather than a separate type table) keeps the hash in
//! metadata.yaml and the definition embedded in the MCAP file from ever disagreeing.

use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};

/// The REP 2011 version-1 prefix of a type hash string.
pub const RIHS01_PREFIX: &str = "RIHS01_";

/// Field type ids of `type_description_interfaces/msg/FieldType` (REP 2011). Array variants
/// are the element id plus [`ARRAY`], [`BOUNDED_SEQUENCE`] or [`UNBOUNDED_SEQUENCE`].
pub mod type_id {
    pub const NESTED_TYPE: u8 = 1;
    pub const INT8: u8 = 2;
    pub const UINT8: u8 = 3;
    pub const INT16: u8 = 4;
    pub const UINT16: u8 = 5;
    pub const INT32: u8 = 6;
    pub const UINT32: u8 = 7;
    pub const INT64: u8 = 8;
    pub const UINT64: u8 = 9;
    pub const FLOAT: u8 = 10;
    pub const DOUBLE: u8 = 11;
    pub const BOOLEAN: u8 = 15;
    pub const BYTE: u8 = 16;
    pub const STRING: u8 = 17;
    pub const WSTRING: u8 = 18;
    pub const BOUNDED_STRING: u8 = 21;
    pub const BOUNDED_WSTRING: u8 = 22;
    /// Offset of fixed-size arrays (`T[N]`).
    pub const ARRAY: u8 = 48;
    /// Offset of bounded sequences (`T[<=N]`).
    pub const BOUNDED_SEQUENCE: u8 = 96;
    /// Offset of unbounded sequences (`T[]`).
    pub const UNBOUNDED_SEQUENCE: u8 = 144;
}

/// `type_description_interfaces/msg/FieldType`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldType {
    pub type_id: u8,
    /// Array size (`T[N]`) or sequence bound (`T[<=N]`); 0 otherwise.
    pub capacity: u64,
    /// Bound of `string<=N` / `wstring<=N` (also as array elements); 0 otherwise.
    pub string_capacity: u64,
    /// `pkg/msg/Type` of a nested (or nested-array) field; empty otherwise.
    pub nested_type_name: String,
}

/// `type_description_interfaces/msg/Field`, without `default_value` (never hashed).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub field_type: FieldType,
}

/// `type_description_interfaces/msg/IndividualTypeDescription`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IndividualTypeDescription {
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// In declaration order.
    pub fields: Vec<Field>,
}

/// `type_description_interfaces/msg/TypeDescription`: a type and everything it references.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypeDescription {
    pub type_description: IndividualTypeDescription,
    /// Every type reachable through nested fields, each once, sorted by type name.
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}

impl TypeDescription {
    /// The canonical JSON that REP 2011 version 1 hashes (rosidl `calculate_type_hash`: Python
    /// `json.dumps` with `separators=(", ", ": ")`, `ensure_ascii=True`, keys in message order).
    pub fn hashable_json(&self) -> String {
        let mut out = String::with_capacity(1024);
        out.push_str("{\"type_description\": ");
        individual_json(&self.type_description, &mut out);
        out.push_str(", \"referenced_type_descriptions\": [");
        for (i, t) in self.referenced_type_descriptions.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            individual_json(t, &mut out);
        }
        out.push_str("]}");
        out
    }

    /// `RIHS01_` + the lower-case hex SHA-256 of [`Self::hashable_json`] (REP 2011).
    pub fn rihs01(&self) -> String {
        let digest = Sha256::digest(self.hashable_json().as_bytes());
        let mut s = String::with_capacity(RIHS01_PREFIX.len() + 64);
        s.push_str(RIHS01_PREFIX);
        for b in digest {
            s.push_str(&format!("{b:02x}"));
        }
        s
    }
}

fn individual_json(t: &IndividualTypeDescription, out: &mut String) {
    out.push_str("{\"type_name\": ");
    json_string(&t.type_name, out);
    out.push_str(", \"fields\": [");
    for (i, f) in t.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        json_string(&f.name, out);
        let ft = &f.field_type;
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": ",
            ft.type_id, ft.capacity, ft.string_capacity
        ));
        json_string(&ft.nested_type_name, out);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// A JSON string as Python's `json.dumps(..., ensure_ascii=True)` writes it: the short escapes
/// for `"` `\` and \b \f \n \r \t, `\u00XX` for other control characters, and `\uXXXX` (UTF-16,
/// surrogate pairs above the BMP) for everything outside ASCII. Names in valid .msg files are
/// ASCII; this only keeps the hash defined, and equal to rosidl's, for anything else.
fn json_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{08}' => out.push_str("\\b"),
            '\u{0c}' => out.push_str("\\f"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for unit in c.encode_utf16(&mut buf) {
                    out.push_str(&format!("\\u{unit:04x}"));
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// `pkg/Type` or `pkg/msg/Type` → `pkg/msg/Type`; a bare `Type` is in the package `context`
/// (the .msg rule: unqualified names refer to the defining package).
fn qualify(name: &str, context: &str) -> Result<String, String> {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [t] if !context.is_empty() && !t.is_empty() => Ok(format!("{context}/msg/{t}")),
        [p, t] | [p, "msg", t] if !p.is_empty() && !t.is_empty() => Ok(format!("{p}/msg/{t}")),
        _ => Err(format!("bad type name {name:?}")),
    }
}

fn parse_bound(s: &str, what: &str, line: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("bad {what} {s:?} in {line:?}"))
}

/// The element type id of a primitive .msg type, after rosidl_adapter's .msg → IDL mapping:
/// `byte` is `octet` (BYTE), and `char` is an alias of `uint8` (UINT8, not CHAR).
fn primitive_id(base: &str) -> Option<u8> {
    use type_id::*;
    Some(match base {
        "bool" => BOOLEAN,
        "byte" => BYTE,
        "char" | "uint8" => UINT8,
        "int8" => INT8,
        "int16" => INT16,
        "uint16" => UINT16,
        "int32" => INT32,
        "uint32" => UINT32,
        "int64" => INT64,
        "uint64" => UINT64,
        "float32" => FLOAT,
        "float64" => DOUBLE,
        "string" => STRING,
        "wstring" => WSTRING,
        _ => return None,
    })
}

/// The [`FieldType`] of one .msg type token (`float64`, `string<=8`, `Pose[]`, `uint8[<=4]`,
/// `std_msgs/Header`, `float64[36]`, ...) in the package `package`.
fn field_type(token: &str, package: &str, line: &str) -> Result<FieldType, String> {
    // array suffix: the last '[' (a bounded string base has none of its own)
    let (base, offset, capacity) = match token.strip_suffix(']') {
        Some(head) => {
            let open = head.rfind('[').ok_or_else(|| format!("bad array type in {line:?}"))?;
            let (base, inner) = (&head[..open], &head[open + 1..]);
            if inner.is_empty() {
                (base, type_id::UNBOUNDED_SEQUENCE, 0)
            } else if let Some(n) = inner.strip_prefix("<=") {
                (base, type_id::BOUNDED_SEQUENCE, parse_bound(n, "sequence bound", line)?)
            } else {
                (base, type_id::ARRAY, parse_bound(inner, "array size", line)?)
            }
        }
        None => (token, 0, 0),
    };
    let (id, string_capacity, nested) = if let Some((s, n)) = base.split_once("<=") {
        let bound = parse_bound(n, "string bound", line)?;
        match s {
            "string" => (type_id::BOUNDED_STRING, bound, String::new()),
            "wstring" => (type_id::BOUNDED_WSTRING, bound, String::new()),
            _ => return Err(format!("only strings take a bound, in {line:?}")),
        }
    } else if let Some(id) = primitive_id(base) {
        (id, 0, String::new())
    } else {
        (type_id::NESTED_TYPE, 0, qualify(base, package)?)
    };
    Ok(FieldType {
        type_id: id + offset,
        capacity,
        string_capacity,
        nested_type_name: nested,
    })
}

/// The fields of one .msg definition of `type_name` (`pkg/msg/Type`): constants (`TYPE NAME=V`),
/// comments and default values are left out, as REP 2011 leaves them out of the hash.
pub fn parse_msg(type_name: &str, text: &str) -> Result<IndividualTypeDescription, String> {
    let type_name = qualify(type_name, "")?;
    let package = type_name.split('/').next().unwrap_or("");
    let mut fields = Vec::new();
    for raw in text.lines() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (token, rest) = line
            .split_once(char::is_whitespace)
            .ok_or_else(|| format!("{type_name}: no field name in {line:?}"))?;
        // a field name is [A-Za-z0-9_]; what follows is a default, '=' (a constant) or a comment
        let rest = rest.trim_start();
        let end = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(end);
        if name.is_empty() {
            return Err(format!("{type_name}: no field name in {line:?}"));
        }
        if after.trim_start().starts_with('=') {
            continue;
        }
        let field_type = field_type(token, package, line).map_err(|e| format!("{type_name}: {e}"))?;
        fields.push(Field {
            name: name.to_string(),
            field_type,
        });
    }
    if fields.is_empty() {
        // rosidl gives an empty message this one member (rosidl_parser
        // EMPTY_STRUCTURE_REQUIRED_MEMBER_NAME), and the type description lists it
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            field_type: FieldType {
                type_id: type_id::UINT8,
                capacity: 0,
                string_capacity: 0,
                nested_type_name: String::new(),
            },
        });
    }
    Ok(IndividualTypeDescription { type_name, fields })
}

/// The [`TypeDescription`] of `type_name` from a rosbag2 "ros2msg" full text (the root
/// definition, then each dependency after a line of 80 '=' and `MSG: pkg/msg/Type`, as
/// [`super::schema::full_text`] writes it). Err names a referenced type without a definition.
pub fn describe_full_text(type_name: &str, full_text: &str) -> Result<TypeDescription, String> {
    let separator = "=".repeat(80);
    let mut sections: Vec<(String, String)> = vec![(type_name.to_string(), String::new())];
    let mut lines = full_text.lines();
    while let Some(line) = lines.next() {
        if line.trim_end() == separator {
            let header = lines.next().unwrap_or("");
            let name = header
                .trim()
                .strip_prefix("MSG:")
                .ok_or_else(|| format!("no `MSG: type` line after a separator: {header:?}"))?;
            sections.push((name.trim().to_string(), String::new()));
        } else if let Some((_, text)) = sections.last_mut() {
            text.push_str(line);
            text.push('\n');
        }
    }
    let mut by_name = BTreeMap::new();
    for (name, text) in &sections {
        let t = parse_msg(name, text)?;
        by_name.entry(t.type_name.clone()).or_insert(t);
    }
    let root_name = qualify(type_name, "")?;
    let root = by_name
        .get(&root_name)
        .cloned()
        .ok_or_else(|| format!("no definition of {root_name}"))?;
    // transitive closure over nested field types; BTreeSet gives rosidl's sorted(...) order
    let mut referenced = BTreeSet::new();
    let mut queue: Vec<String> = nested_names(&root).collect();
    while let Some(n) = queue.pop() {
        if n == root_name || !referenced.insert(n.clone()) {
            continue;
        }
        let t = by_name
            .get(&n)
            .ok_or_else(|| format!("no definition of {n} (used by {root_name})"))?;
        queue.extend(nested_names(t));
    }
    Ok(TypeDescription {
        type_description: root,
        referenced_type_descriptions: referenced.iter().map(|n| by_name[n].clone()).collect(),
    })
}

fn nested_names(t: &IndividualTypeDescription) -> impl Iterator<Item = String> + '_ {
    t.fields
        .iter()
        .map(|f| f.field_type.nested_type_name.clone())
        .filter(|n| !n.is_empty())
}

/// The RIHS01 hash (REP 2011) of `type_name` from its rosbag2 "ros2msg" full text.
pub fn rihs01_of_full_text(type_name: &str, full_text: &str) -> Result<String, String> {
    describe_full_text(type_name, full_text).map(|d| d.rihs01())
}

/// The RIHS01 hash (REP 2011) of a type with a built-in definition, or of one whose definition
/// and dependencies not built in are in `extra` (`pkg/msg/Type`, .msg text).
pub fn rihs01(type_name: &str, extra: &[(String, String)]) -> Result<String, String> {
    let text = super::schema::full_text(type_name, extra).map_err(|t| format!("no definition of {t}"))?;
    rihs01_of_full_text(type_name, &text)
}

#[cfg(test)]
#[path = "type_hash_tests.rs"]
mod tests;
