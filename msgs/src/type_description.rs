//! The REP 2011 type description of a message type, as ROS 2 Jazzy builds it
//! (`type_description_interfaces/msg/TypeDescription`): the type's own fields and
//! the descriptions of every type it uses, directly or not, sorted by name.
//!
//! It is built from the `.msg` texts of [`MessageDefinition`] as rosidl does from
//! the IDL it generates out of them (rosidl_adapter, then
//! `rosidl_generator_type_description`):
//!
//! - each field line `TYPE NAME [DEFAULT]` is one field; constant lines
//!   (`TYPE NAME = VALUE`), comments and default values are not part of it;
//! - `.msg` `byte` is IDL `octet` (type id `BYTE`), `char` is `uint8`, `float32`
//!   and `float64` are `float` and `double`;
//! - a structure without fields gets the one field `uint8
//!   structure_needs_at_least_one_member` (as `std_srvs/srv/Trigger_Request`);
//! - `T[N]` is an array (`capacity` N), `T[<=N]` a bounded sequence (`capacity`
//!   N), `T[]` an unbounded sequence; `string<=N` a bounded string
//!   (`string_capacity` N);
//! - a nested type `pkg/Name` (or `Name`, from the same package) is the full name
//!   `pkg/msg/Name` of one of the definition's dependencies.
//!
//! Checked against rosidl's `jazzy` branch: `rosidl_adapter/msg/__init__.py`
//! (`MSG_TYPE_TO_IDL`), `rosidl_generator_type_description/__init__.py`
//! (`FIELD_VALUE_TYPE_NAMES`, `field_type_capacity`: an array's size or a bounded
//! sequence's maximum size), `rosidl_adapter/resource/struct.idl.em` (the
//! placeholder member).
//!
//! The field type ids are those of `type_description_interfaces/msg/FieldType.msg`
//! ([`field_type`]): a base id, plus 48 for an array, 96 for a bounded and 144 for
//! an unbounded sequence.
//!
//! ```
//! use msgs::type_description::{describe, field_type};
//! use msgs::{RosMessage, std_msgs::Header};
//! let d = describe(Header::DEFINITION).unwrap();
//! assert_eq!(d.type_description.type_name, "std_msgs/msg/Header");
//! let stamp = &d.type_description.fields[0];
//! assert_eq!((stamp.name.as_str(), stamp.field_type.type_id), ("stamp", field_type::NESTED_TYPE));
//! assert_eq!(stamp.field_type.nested_type_name, "builtin_interfaces/msg/Time");
//! assert_eq!(d.type_description.fields[1].field_type.type_id, field_type::STRING);
//! assert_eq!(d.referenced_type_descriptions.len(), 1);
//! assert_eq!(d.referenced_type_descriptions[0].fields[1].field_type.type_id, field_type::UINT32);
//! ```

use std::collections::BTreeMap;

use crate::MessageDefinition;

/// The type ids of `type_description_interfaces/msg/FieldType.msg` (ROS 2 Jazzy).
pub mod field_type {
    pub const NOT_SET: u8 = 0;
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
    pub const LONG_DOUBLE: u8 = 12;
    pub const CHAR: u8 = 13;
    pub const WCHAR: u8 = 14;
    pub const BOOLEAN: u8 = 15;
    pub const BYTE: u8 = 16;
    pub const STRING: u8 = 17;
    pub const WSTRING: u8 = 18;
    pub const FIXED_STRING: u8 = 19;
    pub const FIXED_WSTRING: u8 = 20;
    pub const BOUNDED_STRING: u8 = 21;
    pub const BOUNDED_WSTRING: u8 = 22;
    /// Added to a base id for a fixed-size array (`T[N]`).
    pub const ARRAY_OFFSET: u8 = 48;
    /// Added to a base id for a bounded sequence (`T[<=N]`).
    pub const BOUNDED_SEQUENCE_OFFSET: u8 = 96;
    /// Added to a base id for an unbounded sequence (`T[]`).
    pub const UNBOUNDED_SEQUENCE_OFFSET: u8 = 144;
}

/// `type_description_interfaces/msg/FieldType`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldType {
    pub type_id: u8,
    /// Size of an array, bound of a bounded sequence; 0 otherwise.
    pub capacity: u64,
    /// Bound of a bounded string (also of the elements of an array or sequence of them); 0 otherwise.
    pub string_capacity: u64,
    /// Full name (`pkg/msg/Name`) of a nested type; empty otherwise.
    pub nested_type_name: String,
}

/// `type_description_interfaces/msg/Field` (without `default_value`, which the
/// hash leaves out).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub field_type: FieldType,
}

/// `type_description_interfaces/msg/IndividualTypeDescription`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IndividualTypeDescription {
    /// Full name, e.g. `sensor_msgs/msg/Image`.
    pub type_name: String,
    pub fields: Vec<Field>,
}

/// `type_description_interfaces/msg/TypeDescription`: the type and every type it
/// references, directly or not, sorted by name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypeDescription {
    pub type_description: IndividualTypeDescription,
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}

/// Why a definition has no type description.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("type description of {type_name}: line `{line}`: {reason}")]
pub struct DescriptionError {
    pub type_name: String,
    pub line: String,
    pub reason: String,
}

/// The type description of `def` (see the module documentation).
pub fn describe(def: &MessageDefinition) -> Result<TypeDescription, DescriptionError> {
    let mut described: BTreeMap<String, IndividualTypeDescription> = BTreeMap::new();
    let mut pending: Vec<&MessageDefinition> = vec![def];
    while let Some(d) = pending.pop() {
        if described.contains_key(d.type_name) {
            continue;
        }
        let (individual, used) = describe_individual(d)?;
        described.insert(d.type_name.to_string(), individual);
        pending.extend(used);
    }
    let type_description = described
        .remove(def.type_name)
        .ok_or_else(|| DescriptionError {
            type_name: def.type_name.into(),
            line: String::new(),
            reason: "the type itself was not described".into(),
        })?;
    Ok(TypeDescription {
        type_description,
        // BTreeMap order: by name, as `sorted()` of Python strings (code points).
        referenced_type_descriptions: described.into_values().collect(),
    })
}

/// One type's fields, and the definitions of the nested types they use.
fn describe_individual(
    def: &MessageDefinition,
) -> Result<(IndividualTypeDescription, Vec<&'static MessageDefinition>), DescriptionError> {
    let mut fields = Vec::new();
    let mut used = Vec::new();
    for raw in def.text.lines() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |reason: String| DescriptionError {
            type_name: def.type_name.into(),
            line: line.into(),
            reason,
        };
        let (type_token, rest) = line
            .split_once(char::is_whitespace)
            .ok_or_else(|| err("a type without a name".into()))?;
        let rest = rest.trim_start();
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '=' || c == '#')
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_end);
        if after.trim_start().starts_with('=') {
            continue; // a constant
        }
        if name.is_empty() {
            return Err(err("a type without a name".into()));
        }
        let (field_type, nested) = parse_type(type_token, def).map_err(err)?;
        if let Some(n) = nested {
            used.push(n);
        }
        fields.push(Field {
            name: name.into(),
            field_type,
        });
    }
    if fields.is_empty() {
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            field_type: FieldType {
                type_id: field_type::UINT8,
                capacity: 0,
                string_capacity: 0,
                nested_type_name: String::new(),
            },
        });
    }
    Ok((
        IndividualTypeDescription {
            type_name: def.type_name.into(),
            fields,
        },
        used,
    ))
}

/// The field type of a `.msg` type token (`uint8[]`, `string<=8[4]`,
/// `std_msgs/Header`), with the dependency of a nested type.
fn parse_type(
    token: &str,
    def: &MessageDefinition,
) -> Result<(FieldType, Option<&'static MessageDefinition>), String> {
    let (base, offset, capacity) = match token.find('[') {
        None => (token, 0, 0),
        Some(open) => {
            let inner = token[open + 1..]
                .strip_suffix(']')
                .ok_or_else(|| format!("type `{token}`: `[` without a closing `]`"))?;
            let number = |s: &str| {
                s.trim()
                    .parse::<u64>()
                    .map_err(|_| format!("type `{token}`: `{s}` is not a size"))
            };
            let (offset, capacity) = if inner.is_empty() {
                (field_type::UNBOUNDED_SEQUENCE_OFFSET, 0)
            } else if let Some(bound) = inner.strip_prefix("<=") {
                (field_type::BOUNDED_SEQUENCE_OFFSET, number(bound)?)
            } else {
                (field_type::ARRAY_OFFSET, number(inner)?)
            };
            (&token[..open], offset, capacity)
        }
    };
    let mut string_capacity = 0;
    let mut nested = None;
    let mut nested_type_name = String::new();
    let id = match base {
        "bool" => field_type::BOOLEAN,
        "byte" => field_type::BYTE,
        "char" | "uint8" => field_type::UINT8,
        "int8" => field_type::INT8,
        "int16" => field_type::INT16,
        "uint16" => field_type::UINT16,
        "int32" => field_type::INT32,
        "uint32" => field_type::UINT32,
        "int64" => field_type::INT64,
        "uint64" => field_type::UINT64,
        "float32" => field_type::FLOAT,
        "float64" => field_type::DOUBLE,
        "string" => field_type::STRING,
        "wstring" => field_type::WSTRING,
        b if b.starts_with("string<=") || b.starts_with("wstring<=") => {
            let (kind, bound) = b.split_once("<=").unwrap_or((b, ""));
            string_capacity = bound
                .parse::<u64>()
                .map_err(|_| format!("type `{token}`: `{bound}` is not a string bound"))?;
            if kind == "string" {
                field_type::BOUNDED_STRING
            } else {
                field_type::BOUNDED_WSTRING
            }
        }
        b => {
            let dep = resolve(b, def)
                .ok_or_else(|| format!("type `{b}` is none of the definition's dependencies"))?;
            nested_type_name = dep.type_name.to_string();
            nested = Some(dep);
            field_type::NESTED_TYPE
        }
    };
    Ok((
        FieldType {
            type_id: id + offset,
            capacity,
            string_capacity,
            nested_type_name,
        },
        nested,
    ))
}

/// The dependency of `def` a nested type token names: `pkg/Name`, `pkg/msg/Name`,
/// or `Name`, a message of the same package (as rosidl_adapter reads it: no
/// special case for a bare `Header`).
fn resolve(token: &str, def: &MessageDefinition) -> Option<&'static MessageDefinition> {
    let mut deps = def.dependencies.iter().copied();
    let parts: Vec<&str> = token.split('/').collect();
    match parts.as_slice() {
        [name] => {
            deps.find(|d| d.package == def.package && d.interface == "msg" && d.name == *name)
        }
        [pkg, name] => deps.find(|d| d.package == *pkg && d.interface == "msg" && d.name == *name),
        [pkg, iface, name] => {
            deps.find(|d| d.package == *pkg && d.interface == *iface && d.name == *name)
        }
        _ => None,
    }
}
