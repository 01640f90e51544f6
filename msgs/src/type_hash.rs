//! RIHS01 type hashes (REP 2011), as ROS 2 Jazzy computes them
//! (`rosidl_generator_type_description.calculate_type_hash`, and rcl's
//! `rcl_calculate_type_hash` at run time): the SHA-256 of the
//! [`TypeDescription`] in one canonical JSON form, written `RIHS01_<64 hex>`.
//!
//! The JSON is Python's `json.dumps(d, ensure_ascii=True, indent=None,
//! separators=(', ', ': '), sort_keys=False)` of
//! `{"type_description": T, "referenced_type_descriptions": [T, …]}`, each `T`
//! `{"type_name": …, "fields": [{"name": …, "type": {"type_id": …, "capacity":
//! …, "string_capacity": …, "nested_type_name": …}}, …]}` in that key order;
//! the fields' `default_value` is left out.
//!
//! ```
//! use msgs::type_hash::{type_hash, hashable_json};
//! use msgs::{RosMessage, builtin_interfaces::Time};
//! let d = msgs::type_description::describe(Time::DEFINITION).unwrap();
//! assert_eq!(
//!     hashable_json(&d),
//!     r#"{"type_description": {"type_name": "builtin_interfaces/msg/Time", "fields": [{"name": "sec", "type": {"type_id": 6, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}, {"name": "nanosec", "type": {"type_id": 7, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}]}, "referenced_type_descriptions": []}"#
//! );
//! let h = type_hash(Time::DEFINITION).unwrap();
//! assert!(h.to_string().starts_with("RIHS01_"));
//! assert_eq!(h.to_string().len(), 7 + 64);
//! assert_eq!(h.to_string().parse::<msgs::type_hash::TypeHash>().unwrap(), h);
//! ```
//!
//! The tests (`tests/type_hash.rs`) check every type of the crate against
//! rosbags' independent `hash_rihs01`.

use std::fmt;
use std::str::FromStr;

use sha2::{Digest, Sha256};

use crate::type_description::{
    describe, DescriptionError, IndividualTypeDescription, TypeDescription,
};
use crate::MessageDefinition;

/// The prefix of a version 1 hash string.
pub const RIHS01_PREFIX: &str = "RIHS01_";

/// A RIHS01 type hash: version 1, 32 bytes of SHA-256.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TypeHash(pub [u8; 32]);

impl TypeHash {
    /// The 32 hash bytes.
    pub fn bytes(&self) -> &[u8; 32] {
        &self.0
    }
}

impl fmt::Display for TypeHash {
    /// `RIHS01_` and 64 lower-case hex digits.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(RIHS01_PREFIX)?;
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

/// A string that is not `RIHS01_` and 64 hex digits.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("`{0}` is not a RIHS01 type hash (RIHS01_ and 64 lower-case hex digits)")]
pub struct ParseTypeHashError(pub String);

impl FromStr for TypeHash {
    type Err = ParseTypeHashError;
    fn from_str(s: &str) -> Result<TypeHash, ParseTypeHashError> {
        let bad = || ParseTypeHashError(s.to_string());
        let hex = s.strip_prefix(RIHS01_PREFIX).ok_or_else(bad)?;
        if hex.len() != 64 || !hex.bytes().all(|c| matches!(c, b'0'..=b'9' | b'a'..=b'f')) {
            return Err(bad());
        }
        let mut out = [0u8; 32];
        for (i, o) in out.iter_mut().enumerate() {
            *o = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).map_err(|_| bad())?;
        }
        Ok(TypeHash(out))
    }
}

/// The RIHS01 hash of a type description.
pub fn hash_description(d: &TypeDescription) -> TypeHash {
    TypeHash(Sha256::digest(hashable_json(d).as_bytes()).into())
}

/// The RIHS01 hash of a message type from its definition.
pub fn type_hash(def: &MessageDefinition) -> Result<TypeHash, DescriptionError> {
    Ok(hash_description(&describe(def)?))
}

/// The canonical JSON that is hashed (see the module documentation).
pub fn hashable_json(d: &TypeDescription) -> String {
    let mut out = String::from("{\"type_description\": ");
    push_individual(&mut out, &d.type_description);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, t) in d.referenced_type_descriptions.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        push_individual(&mut out, t);
    }
    out.push_str("]}");
    out
}

fn push_individual(out: &mut String, t: &IndividualTypeDescription) {
    out.push_str("{\"type_name\": ");
    push_string(out, &t.type_name);
    out.push_str(", \"fields\": [");
    for (i, f) in t.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        push_string(out, &f.name);
        let ft = &f.field_type;
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": ",
            ft.type_id, ft.capacity, ft.string_capacity
        ));
        push_string(out, &ft.nested_type_name);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// A JSON string as Python's `json.dumps(..., ensure_ascii=True)` writes it.
fn push_string(out: &mut String, s: &str) {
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
            ' '..='~' => out.push(c),
            _ => {
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    out.push_str(&format!("\\u{u:04x}"));
                }
            }
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_escaped_as_python_json_dumps_does() {
        // Expected values as CPython's json.dumps('a"\\\n\x01é😀') gives them.
        let mut s = String::new();
        push_string(&mut s, "a\"\\\n\u{1}é😀");
        assert_eq!(s, r#""a\"\\\n\u0001\u00e9\ud83d\ude00""#);
    }

    #[test]
    fn a_malformed_hash_string_is_refused() {
        for bad in [
            "RIHS01_",
            "RIHS02_0000000000000000000000000000000000000000000000000000000000000000",
            "RIHS01_000000000000000000000000000000000000000000000000000000000000000",
            "RIHS01_000000000000000000000000000000000000000000000000000000000000000G",
            "RIHS01_00000000000000000000000000000000000000000000000000000000000000A0",
        ] {
            assert!(bad.parse::<TypeHash>().is_err(), "{bad}");
        }
    }
}
