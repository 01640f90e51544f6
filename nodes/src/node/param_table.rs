//! A node's parameters as the rcl_interfaces parameter services report and
//! set them (the pure part; [`super::param_services`] puts it on DDS).
//!
//! Each parameter is read only or writable, as its node's
//! [`NodeParams::WRITABLE`] says: the writable ones are those safe to change
//! between scans (a rate, a method, a threshold, an output folder), and only
//! while the node applies changes ([`ParamTable::accept_updates`]: the node
//! executables do, the container's in-process nodes do not). A set of a
//! writable parameter is checked as a value loaded at start is (type, range,
//! choice; rclcpp's rule that the type may not change), then changes the
//! table's value and its [`ParamTable::generation`], from which the node takes
//! the new values at the next scan ([`ParamTable::params`]); the services
//! announce each change on `/parameter_events`. A set of a read-only parameter
//! is refused with the reason, unless it sets the value it has (rclcpp
//! succeeds then too).

use ros2_client::parameters::{raw, ParameterValue};
use ros2_client::rcl_interfaces::{ListParametersRequest, ListParametersResult};
use serde_json::Value;

use super::params::{check_range, NodeParams, ParamSpec, Range};
use super::NodeError;

/// `use_sim_time`, which every rclcpp node has (see [`super::clock`]): listed
/// with the value the node started with; read only (the clock is chosen at start).
pub use super::params::USE_SIM_TIME;
/// `managed`, listed after `use_sim_time` (read only: a node is managed or not
/// from its start, [`super::node_args::MANAGED_PARAM`]).
pub use super::node_args::MANAGED_PARAM as MANAGED;

/// One parameter: its spec, the value the node runs with, whether it may change.
#[derive(Clone, Debug)]
struct Entry {
    spec: ParamSpec,
    value: ParameterValue,
    writable: bool,
}

/// A node's parameters as the services report and set them.
#[derive(Clone, Debug)]
pub struct ParamTable {
    entries: Vec<Entry>,
    /// Whether the node applies changes of its writable parameters.
    accepting: bool,
    generation: u64,
}

/// Why a set of a read-only parameter is refused.
pub fn read_only_reason(name: &str) -> String {
    format!("`{name}` is read when the node starts: set it in the parameter file or with -p {name}:=VALUE and restart the node")
}

/// Why a set of a writable parameter is refused where the node does not apply
/// changes (an in-process node of scanner_container).
pub fn not_applied_reason(name: &str) -> String {
    format!("`{name}` can change between scans where its node runs as its own executable; this one reads it when it starts: set it in the parameter file or with -p {name}:=VALUE and restart")
}

fn type_of(v: &ParameterValue) -> u8 {
    raw::ParameterValue::from(v.clone()).ptype
}

fn type_name(v: &ParameterValue) -> &'static str {
    match v {
        ParameterValue::NotSet => "not set",
        ParameterValue::Boolean(_) => "bool",
        ParameterValue::Integer(_) => "integer",
        ParameterValue::Double(_) => "double",
        ParameterValue::String(_) => "string",
        _ => "array",
    }
}

/// A parameter value as JSON (what the params structs deserialise from).
fn to_json(v: &ParameterValue) -> Option<Value> {
    Some(match v {
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::from(*i),
        ParameterValue::Double(d) => serde_json::Number::from_f64(*d).map(Value::Number)?,
        ParameterValue::String(s) => Value::String(s.clone()),
        _ => return None,
    })
}

fn ok() -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: true,
        reason: String::new(),
    }
}

fn refused(reason: String) -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: false,
        reason,
    }
}

impl ParamTable {
    /// The table of `p`'s values, in spec order, then `use_sim_time` and
    /// `managed` (false: [`ParamTable::set_started_managed`]); changes
    /// refused until [`ParamTable::accept_updates`].
    pub fn new<P: NodeParams>(p: &P, use_sim_time: bool) -> ParamTable {
        let mut entries: Vec<Entry> = spec_values(p)
            .into_iter()
            .map(|(spec, value)| Entry {
                writable: P::WRITABLE.contains(&spec.name),
                spec,
                value,
            })
            .collect();
        entries.push(Entry {
            spec: ParamSpec {
                name: USE_SIM_TIME,
                description: "stamp with the ROS time of /clock (rosgraph_msgs/Clock) instead of the system clock",
                unit: "1",
                range: Range::Any,
            },
            value: ParameterValue::Boolean(use_sim_time),
            writable: false,
        });
        entries.push(Entry {
            spec: ParamSpec {
                name: MANAGED,
                description: "started as a managed (lifecycle) node: --managed, -p managed:=true or a parameter file; set at start only",
                unit: "1",
                range: Range::Any,
            },
            value: ParameterValue::Boolean(false),
            writable: false,
        });
        ParamTable {
            entries,
            accepting: false,
            generation: 0,
        }
    }

    /// Records that the node was started managed (the `managed` parameter reads
    /// true; it is false until then, as for every unmanaged node).
    pub fn set_started_managed(&mut self, managed: bool) {
        if let Some(e) = self.entries.iter_mut().find(|e| e.spec.name == MANAGED) {
            e.value = ParameterValue::Boolean(managed);
        }
    }

    /// The node applies changes of its writable parameters from now on.
    pub fn accept_updates(&mut self) {
        self.accepting = true;
    }

    /// Counts the changes made (0 at start).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    fn find(&self, name: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.spec.name == name)
    }

    /// The names of the parameters (rcl semantics: no prefixes = all; a prefix
    /// `a` matches `a` and `a.…`; `depth` 0 = any depth, else at most `depth`
    /// dot-separated parts below the prefix).
    pub fn list(&self, req: &ListParametersRequest) -> ListParametersResult {
        let depth_ok = |rest: &str| req.depth == 0 || rest.split('.').count() as u64 <= req.depth;
        let names: Vec<String> = self
            .entries
            .iter()
            .map(|e| e.spec.name)
            .filter(|n| {
                if req.prefixes.is_empty() {
                    return depth_ok(n);
                }
                req.prefixes.iter().any(|p| {
                    n == p
                        || n.strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(depth_ok)
                })
            })
            .map(str::to_string)
            .collect();
        let mut prefixes: Vec<String> = names
            .iter()
            .filter_map(|n| n.rsplit_once('.').map(|(a, _)| a.to_string()))
            .collect();
        prefixes.sort();
        prefixes.dedup();
        ListParametersResult { names, prefixes }
    }

    /// The values of `names` (NOT_SET for an unknown name, as rclcpp).
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names
            .iter()
            .map(|n| {
                self.find(n)
                    .map_or(ParameterValue::NotSet, |e| e.value.clone())
                    .into()
            })
            .collect()
    }

    /// The types of `names` (`rcl_interfaces/ParameterType`, 0 for unknown).
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| {
                self.find(n)
                    .map_or(raw::ParameterType::NOT_SET, |e| type_of(&e.value))
            })
            .collect()
    }

    /// The descriptors of `names`: description with unit, range, read only.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names.iter().map(|n| self.descriptor(n)).collect()
    }

    fn descriptor(&self, name: &str) -> raw::ParameterDescriptor {
        let Some(e) = self.find(name) else {
            return raw::ParameterDescriptor {
                name: name.to_string(),
                r#type: raw::ParameterType::NOT_SET,
                description: "unknown parameter".to_string(),
                additional_constraints: String::new(),
                read_only: true,
                dynamic_typing: false,
                floating_point_range: vec![],
                integer_range: vec![],
            };
        };
        let ty = type_of(&e.value);
        let (mut floating_point_range, mut integer_range) = (vec![], vec![]);
        let writable = e.writable && self.accepting;
        let mut constraints = vec![if writable {
            "settable at run time (ros2 param set); takes effect at the next scan".to_string()
        } else {
            "read when the node starts (parameter file or -p NAME:=VALUE)".to_string()
        }];
        match e.spec.range {
            Range::Num(lo, hi) if ty == raw::ParameterType::INTEGER => {
                // rcl: step 0 = any integer in [from, to].
                integer_range.push(raw::IntegerRange {
                    from_value: lo.ceil() as i64,
                    to_value: hi.floor() as i64,
                    step: 0,
                });
            }
            Range::Num(lo, hi) => floating_point_range.push(raw::FloatingPointRange {
                from_value: lo,
                to_value: hi,
                step: 0.0,
            }),
            Range::Choice(c) => constraints.push(format!("one of: {}", c.join(", "))),
            Range::Any => {}
        }
        let unit = match e.spec.unit {
            "1" | "-" | "" => String::new(),
            u => format!(" [unit: {u}]"),
        };
        raw::ParameterDescriptor {
            name: name.to_string(),
            r#type: ty,
            description: format!("{}{unit}", e.spec.description),
            additional_constraints: constraints.join("; "),
            read_only: !writable,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }

    /// Whether `name` may be set now, and to `value`: `Ok(changed)` or the
    /// reason it may not.
    fn check(&self, name: &str, value: &ParameterValue) -> Result<bool, String> {
        let Some(e) = self.find(name) else {
            return Err(format!("`{name}` is not a parameter of this node"));
        };
        if e.value == *value {
            return Ok(false);
        }
        if !e.writable {
            return Err(read_only_reason(name));
        }
        if !self.accepting {
            return Err(not_applied_reason(name));
        }
        if type_of(&e.value) != type_of(value) {
            return Err(format!(
                "`{name}` is of type {}, setting it to {} is not allowed{}",
                type_name(&e.value),
                type_name(value),
                if matches!(
                    (&e.value, value),
                    (ParameterValue::Double(_), ParameterValue::Integer(_))
                ) {
                    " (write the number with a decimal point, e.g. 30.0)"
                } else {
                    ""
                }
            ));
        }
        let json = to_json(value).ok_or_else(|| format!("`{name}`: unsupported value"))?;
        check_range(&e.spec, &json).map_err(|err| match err {
            NodeError::Param { reason, .. } => format!("`{name}`: {reason}"),
            other => other.to_string(),
        })?;
        Ok(true)
    }

    fn apply(&mut self, name: &str, value: ParameterValue) {
        if let Some(e) = self.entries.iter_mut().find(|e| e.spec.name == name) {
            e.value = value;
            self.generation += 1;
        }
    }

    /// Sets one parameter: the result, and the parameter when its value changed
    /// (for `/parameter_events`).
    pub fn set_one(
        &mut self,
        p: &raw::Parameter,
    ) -> (raw::SetParametersResult, Option<raw::Parameter>) {
        let asked = ParameterValue::from(p.value.clone());
        match self.check(&p.name, &asked) {
            Err(reason) => (refused(reason), None),
            Ok(false) => (ok(), None),
            Ok(true) => {
                self.apply(&p.name, asked);
                (ok(), Some(p.clone()))
            }
        }
    }

    /// `set_parameters_atomically`: all or nothing (the first refusal's reason);
    /// the parameters whose value changed.
    pub fn set_atomically(
        &mut self,
        ps: &[raw::Parameter],
    ) -> (raw::SetParametersResult, Vec<raw::Parameter>) {
        let mut changed = Vec::new();
        for p in ps {
            match self.check(&p.name, &ParameterValue::from(p.value.clone())) {
                Err(reason) => return (refused(reason), Vec::new()),
                Ok(true) => changed.push(p.clone()),
                Ok(false) => {}
            }
        }
        for p in &changed {
            self.apply(&p.name, ParameterValue::from(p.value.clone()));
        }
        (ok(), changed)
    }

    /// The node's parameters with the values of the table (the changes made at
    /// run time in), as its struct.
    pub fn params<P: NodeParams>(&self) -> Result<P, NodeError> {
        let mut obj = match serde_json::to_value(P::default()) {
            Ok(Value::Object(m)) => m,
            _ => return Err(NodeError::other("parameters", "not a struct")),
        };
        for e in &self.entries {
            if let (Some(slot), Some(v)) = (obj.get_mut(e.spec.name), to_json(&e.value)) {
                *slot = v;
            }
        }
        serde_json::from_value(Value::Object(obj))
            .map_err(|e| NodeError::param("parameters", e.to_string()))
    }
}

/// Each spec of a loaded struct with its value as a ROS 2 parameter value, in
/// spec order (what the parameter services serve).
fn spec_values<P: NodeParams>(p: &P) -> Vec<(ParamSpec, ros2_client::ParameterValue)> {
    use ros2_client::ParameterValue as PV;
    let Ok(Value::Object(obj)) = serde_json::to_value(p) else {
        return Vec::new();
    };
    P::specs()
        .iter()
        .filter_map(|s| {
            let v = obj.get(s.name)?;
            let pv = match v {
                Value::Bool(b) => PV::Boolean(*b),
                Value::Number(n) if n.is_i64() || n.is_u64() => {
                    PV::Integer(n.as_i64().unwrap_or(i64::MAX))
                }
                Value::Number(n) => PV::Double(n.as_f64().unwrap_or(f64::NAN)),
                Value::String(t) => PV::String(t.clone()),
                _ => PV::NotSet,
            };
            Some((*s, pv))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::node::line_matcher::MatcherParams;

    fn table() -> ParamTable {
        let p = MatcherParams {
            max_pending: 20,
            ..Default::default()
        };
        ParamTable::new(&p, false)
    }

    #[test]
    fn every_spec_is_listed_once_in_spec_order_then_use_sim_time_and_managed() {
        let names = table()
            .list(&ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            })
            .names;
        let mut want: Vec<String> = MatcherParams::specs()
            .iter()
            .map(|s| s.name.to_string())
            .collect();
        want.push(USE_SIM_TIME.into());
        want.push(MANAGED.into());
        assert_eq!(names, want);
        let one = table()
            .list(&ListParametersRequest {
                prefixes: vec!["max_pending".into()],
                depth: 0,
            })
            .names;
        assert_eq!(one, ["max_pending"]);
        // A prefix matches whole dot-separated parts only.
        let none = table()
            .list(&ListParametersRequest {
                prefixes: vec!["max_pend".into()],
                depth: 0,
            })
            .names;
        assert!(none.is_empty(), "{none:?}");
    }

    #[test]
    fn managed_reads_false_until_the_node_is_started_managed_and_is_read_only() {
        let mut t = table();
        let get = |t: &ParamTable| ParameterValue::from(t.get(&[MANAGED.into()])[0].clone());
        assert!(matches!(get(&t), ParameterValue::Boolean(false)));
        t.set_started_managed(true);
        assert!(matches!(get(&t), ParameterValue::Boolean(true)));
        t.accept_updates();
        let (r, change) = t.set_one(&raw::Parameter {
            name: MANAGED.into(),
            value: ParameterValue::Boolean(false).into(),
        });
        assert!(!r.successful && change.is_none(), "{r:?}");
        assert!(matches!(get(&t), ParameterValue::Boolean(true)));
    }

    #[test]
    fn describe_carries_the_spec_description_unit_and_range() {
        let t = table();
        let spec = MatcherParams::specs()
            .iter()
            .find(|s| s.name == "max_pending")
            .unwrap();
        let d = &t.describe(&["max_pending".into()])[0];
        assert_eq!(d.r#type, raw::ParameterType::INTEGER);
        assert!(
            d.description.starts_with(spec.description),
            "{}",
            d.description
        );
        assert!(d.read_only);
        let Range::Num(lo, hi) = spec.range else {
            panic!("max_pending has a numeric range")
        };
        assert_eq!(d.integer_range.len(), 1);
        assert_eq!(
            (d.integer_range[0].from_value, d.integer_range[0].to_value),
            (lo.ceil() as i64, hi.floor() as i64)
        );
        assert!(d.floating_point_range.is_empty());
        // A double parameter gets a floating-point range and its unit.
        let s = MatcherParams::specs()
            .iter()
            .find(|s| s.name == "complete_wait_s")
            .unwrap();
        let d = &t.describe(&["complete_wait_s".into()])[0];
        assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
        assert!(
            d.description.ends_with(&format!("[unit: {}]", s.unit)),
            "{}",
            d.description
        );
        assert_eq!(d.floating_point_range.len(), 1);
        // A choice is spelled out in the constraints.
        let d = &t.describe(&["method".into()])[0];
        assert!(
            d.additional_constraints.contains("spacetime"),
            "{}",
            d.additional_constraints
        );
        // Unknown: NOT_SET.
        assert_eq!(
            t.describe(&["nope".into()])[0].r#type,
            raw::ParameterType::NOT_SET
        );
    }

    #[test]
    fn a_read_only_set_succeeds_only_for_the_current_value_and_atomically_refuses_all() {
        let mut t = table();
        t.accept_updates();
        let p = |n: &str, v: ParameterValue| raw::Parameter {
            name: n.into(),
            value: v.into(),
        };
        assert!(
            t.set_one(&p("max_pending", ParameterValue::Integer(20)))
                .0
                .successful
        );
        let (r, change) = t.set_one(&p("max_pending", ParameterValue::Integer(21)));
        assert!(change.is_none());
        assert!(
            !r.successful && r.reason.contains("read when the node starts"),
            "{r:?}"
        );
        assert!(
            !t.set_one(&p("nope", ParameterValue::Integer(1)))
                .0
                .successful
        );
        let (r, _) = t.set_atomically(&[
            p("max_pending", ParameterValue::Integer(20)),
            p("max_pending", ParameterValue::Integer(3)),
        ]);
        assert!(!r.successful);
        assert_eq!(t.generation(), 0);
        // Nothing changed.
        assert_eq!(
            ParameterValue::from(t.get(&["max_pending".into()])[0].clone()),
            ParameterValue::Integer(20)
        );
        assert_eq!(
            t.types(&["nope".into(), USE_SIM_TIME.into()]),
            [raw::ParameterType::NOT_SET, raw::ParameterType::BOOL]
        );
    }

    #[test]
    fn a_writable_parameter_changes_when_valid_and_the_node_gets_the_new_values() {
        let mut t = table();
        let p = |n: &str, v: ParameterValue| raw::Parameter {
            name: n.into(),
            value: v.into(),
        };
        // MatcherParams' default method is paper.
        let spacetime = || p("method", ParameterValue::String("spacetime".into()));
        // Before the node applies changes: read only, a set refused saying why.
        assert!(t.describe(&["method".into()])[0].read_only);
        let (r, c) = t.set_one(&spacetime());
        assert!(!r.successful && c.is_none(), "{r:?}");
        assert!(r.reason.contains("own executable"), "{}", r.reason);
        t.accept_updates();
        let d = &t.describe(&["method".into(), "max_pending".into()]);
        assert!(!d[0].read_only && d[1].read_only, "{d:?}");
        assert!(d[0].additional_constraints.contains("settable at run time"));
        let (r, c) = t.set_one(&spacetime());
        assert!(r.successful, "{r:?}");
        assert_eq!(c.map(|c| c.name), Some("method".to_string()));
        assert_eq!(t.generation(), 1);
        // The same value again: success, no change, no event.
        let (r, c) = t.set_one(&spacetime());
        assert!(r.successful && c.is_none());
        assert_eq!(t.generation(), 1);
        // A value outside the choices, out of range, or of another type: refused.
        let (r, _) = t.set_one(&p("method", ParameterValue::String("magic".into())));
        assert!(!r.successful && r.reason.contains("magic"), "{}", r.reason);
        let (r, _) = t.set_one(&p("min_coverage", ParameterValue::Double(7.0)));
        assert!(
            !r.successful && r.reason.contains("outside"),
            "{}",
            r.reason
        );
        let (r, _) = t.set_one(&p("complete_wait_s", ParameterValue::Integer(2)));
        assert!(
            !r.successful && r.reason.contains("decimal point"),
            "{}",
            r.reason
        );
        assert_eq!(t.generation(), 1);
        // Atomically: one refusal refuses all.
        let (r, c) = t.set_atomically(&[
            p("complete_wait_s", ParameterValue::Double(2.0)),
            p("max_pending", ParameterValue::Integer(3)),
        ]);
        assert!(!r.successful && c.is_empty());
        let (r, c) = t.set_atomically(&[
            p("complete_wait_s", ParameterValue::Double(2.0)),
            p("min_coverage", ParameterValue::Double(0.75)),
        ]);
        assert!(r.successful && c.len() == 2, "{r:?}");
        let m: MatcherParams = t.params().unwrap();
        assert_eq!(
            (
                m.method.as_str(),
                m.complete_wait_s,
                m.min_coverage,
                m.max_pending
            ),
            ("spacetime", 2.0, 0.75, 20)
        );
    }
}
