//! The six rcl_interfaces parameter services of a node (`~/list_parameters`,
//! `~/get_parameters`, `~/get_parameter_types`, `~/describe_parameters`,
//! `~/set_parameters`, `~/set_parameters_atomically`), served by us instead of by
//! ros2-client.
//!
//! ros2-client 0.12 builds a parameter's descriptor from its value alone
//! ("(description missing, not implemented)", no range). Ours comes from the
//! node's [`ParamSpec`]: `ros2 param describe` shows the description with its
//! unit, the numeric range as the descriptor's `integer_range` or
//! `floating_point_range`, the choices of a string parameter as its additional
//! constraints, and `read_only: true`, which is what the node does: parameters
//! are read at start, and a set that would change a value is refused with the
//! reason (setting a parameter to the value it has succeeds, as rclcpp does).
//!
//! [`ParamTable`] is the pure part (tests drive it without DDS);
//! [`ParamServices`] puts it on DDS in the request/reply mapping that
//! `RMW_IMPLEMENTATION` names ([`service_mapping`]: rmw_fastrtps_cpp's by default,
//! rmw_cyclonedds_cpp's when that is set), so `ros2 param` reaches the nodes on
//! either RMW; ros2-client's own services are fixed to rmw_fastrtps's.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use ros2_client::parameters::{raw, ParameterValue};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, Node, QosProfile, Server, ServiceTypeName};

use super::params::{spec_values, NodeParams, ParamSpec, Range};
use super::ros::service_mapping;
use super::NodeError;

/// `use_sim_time`, which every rclcpp node has (see [`super::clock`]): listed
/// with the value the node started with; read only (the clock is chosen at start).
pub use super::clock::USE_SIM_TIME;

/// One parameter: its spec and the value the node runs with.
#[derive(Clone, Debug)]
struct Entry {
    spec: ParamSpec,
    value: ParameterValue,
}

/// A node's parameters as the services report them.
#[derive(Clone, Debug)]
pub struct ParamTable {
    entries: Vec<Entry>,
}

/// Why a set is refused (parameters are read when the node starts).
pub fn read_only_reason(name: &str) -> String {
    format!("`{name}` is read when the node starts: set it in the parameter file or with -p {name}:=VALUE and restart the node")
}

fn type_of(v: &ParameterValue) -> u8 {
    raw::ParameterValue::from(v.clone()).ptype
}

impl ParamTable {
    /// The table of `p`'s values, in spec order, then `use_sim_time`.
    pub fn new<P: NodeParams>(p: &P, use_sim_time: bool) -> ParamTable {
        let mut entries: Vec<Entry> = spec_values(p)
            .into_iter()
            .map(|(spec, value)| Entry { spec, value })
            .collect();
        entries.push(Entry {
            spec: ParamSpec {
                name: USE_SIM_TIME,
                description: "stamp with the ROS time of /clock (rosgraph_msgs/Clock) instead of the system clock",
                unit: "1",
                range: Range::Any,
            },
            value: ParameterValue::Boolean(use_sim_time),
        });
        ParamTable { entries }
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
        let mut constraints =
            vec!["read when the node starts (parameter file or -p NAME:=VALUE)".to_string()];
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
            read_only: true,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }

    /// The result of setting one parameter: success only where the value is the
    /// one the node runs with; nothing is ever changed.
    pub fn set_one(&self, p: &raw::Parameter) -> raw::SetParametersResult {
        let asked = ParameterValue::from(p.value.clone());
        match self.find(&p.name) {
            None => raw::SetParametersResult {
                successful: false,
                reason: format!("`{}` is not a parameter of this node", p.name),
            },
            Some(e) if e.value == asked => raw::SetParametersResult {
                successful: true,
                reason: String::new(),
            },
            Some(_) => raw::SetParametersResult {
                successful: false,
                reason: read_only_reason(&p.name),
            },
        }
    }

    /// `set_parameters_atomically`: all or nothing (the first refusal's reason).
    pub fn set_atomically(&self, ps: &[raw::Parameter]) -> raw::SetParametersResult {
        ps.iter()
            .map(|p| self.set_one(p))
            .find(|r| !r.successful)
            .unwrap_or(raw::SetParametersResult {
                successful: true,
                reason: String::new(),
            })
    }
}

/// The six services on DDS, answered by a thread of their own until the node
/// stops (dropping [`ParamServices`] or the shutdown flag).
pub struct ParamServices {
    stop: Arc<AtomicBool>,
}

struct Servers {
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
}

/// QoS of the parameter services: ros2-client's own (reliable, keep last 1).
fn param_service_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 1 })
}

impl ParamServices {
    /// Creates the services of the node `fully_qualified` (`/ns/name`) and starts
    /// answering them. `node_stopping` is the node's SIGINT/SIGTERM flag.
    pub fn start(
        node: &mut Node,
        fully_qualified: &str,
        table: ParamTable,
        node_stopping: Arc<AtomicBool>,
    ) -> Result<ParamServices, NodeError> {
        let qos = param_service_qos();
        macro_rules! server {
            ($base:literal, $ty:literal) => {{
                let name = Name::new(fully_qualified, $base).map_err(|e| {
                    NodeError::other(concat!("service ~/", $base), format!("{e:?}"))
                })?;
                node.create_server(
                    service_mapping(),
                    &name,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| NodeError::other(concat!("service ~/", $base), format!("{e:?}")))?
            }};
        }
        let servers = Servers {
            list: server!("list_parameters", "ListParameters"),
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            describe: server!("describe_parameters", "DescribeParameters"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
        };
        let stop = Arc::new(AtomicBool::new(false));
        let stop_thread = Arc::clone(&stop);
        let who = fully_qualified.to_string();
        std::thread::Builder::new()
            .name("param-services".into())
            .spawn(move || {
                while !stop_thread.load(Ordering::SeqCst) && !node_stopping.load(Ordering::SeqCst) {
                    if !servers.serve_once(&table, &who) {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                }
            })
            .map_err(|e| NodeError::other("parameter services thread", e.to_string()))?;
        Ok(ParamServices { stop })
    }
}

impl Drop for ParamServices {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// Answers every waiting request of `server` with `answer`; whether there was one.
fn answer<Q, P>(server: &Server<Q, P>, who: &str, what: &str, answer: impl Fn(Q) -> P) -> bool
where
    Q: ros2_client::Message + 'static,
    P: ros2_client::Message + 'static,
{
    let mut any = false;
    loop {
        match server.receive_request() {
            Ok(Some((id, req))) => {
                any = true;
                if let Err(e) = server.send_response(id, answer(req)) {
                    eprintln!("[{who}] warning: {what} response: {e:?}");
                }
            }
            Ok(None) => return any,
            Err(e) => {
                // A request that does not decode: say so and go on with the next.
                eprintln!("[{who}] warning: {what} request dropped: {e:?}");
                any = true;
            }
        }
    }
}

impl Servers {
    fn serve_once(&self, t: &ParamTable, who: &str) -> bool {
        let mut any = answer(&self.list, who, "list_parameters", |r| {
            ListParametersResponse { result: t.list(&r) }
        });
        any |= answer(&self.get, who, "get_parameters", |r| {
            GetParametersResponse {
                values: t.get(&r.names),
            }
        });
        any |= answer(&self.types, who, "get_parameter_types", |r| {
            GetParameterTypesResponse {
                values: t.types(&r.names),
            }
        });
        any |= answer(&self.describe, who, "describe_parameters", |r| {
            DescribeParametersResponse {
                values: t.describe(&r.names),
            }
        });
        any |= answer(&self.set, who, "set_parameters", |r| {
            SetParametersResponse {
                results: r.parameter.iter().map(|p| t.set_one(p)).collect(),
            }
        });
        any |= answer(
            &self.set_atomically,
            who,
            "set_parameters_atomically",
            |r| SetParametersAtomicallyResponse {
                result: t.set_atomically(&r.parameter),
            },
        );
        any
    }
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
    fn every_spec_is_listed_once_in_spec_order_then_use_sim_time() {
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
    fn a_set_succeeds_only_for_the_current_value_and_atomically_refuses_all() {
        let t = table();
        let p = |n: &str, v: ParameterValue| raw::Parameter {
            name: n.into(),
            value: v.into(),
        };
        assert!(
            t.set_one(&p("max_pending", ParameterValue::Integer(20)))
                .successful
        );
        let r = t.set_one(&p("max_pending", ParameterValue::Integer(21)));
        assert!(
            !r.successful && r.reason.contains("read when the node starts"),
            "{r:?}"
        );
        assert!(!t.set_one(&p("nope", ParameterValue::Integer(1))).successful);
        let r = t.set_atomically(&[
            p("max_pending", ParameterValue::Integer(20)),
            p("max_pending", ParameterValue::Integer(3)),
        ]);
        assert!(!r.successful);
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
}
