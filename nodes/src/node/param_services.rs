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
//! constraints, and `read_only` as the node has it: the parameters safe to
//! change between scans are settable (checked as at start, taking effect at the
//! next scan, each change announced on `/parameter_events` as
//! rcl_interfaces/msg/ParameterEvent, stamped with the node's clock); a set of
//! any other is refused with the reason (setting a parameter to the value it
//! has succeeds, as rclcpp does).
//!
//! [`ParamTable`] (`param_table.rs`) is the pure part (tests drive it without DDS);
//! [`ParamServices`] puts it on DDS in the request/reply mapping that
//! `RMW_IMPLEMENTATION` names ([`service_mapping`]: rmw_fastrtps_cpp's by default,
//! rmw_cyclonedds_cpp's when that is set), so `ros2 param` reaches the nodes on
//! either RMW; ros2-client's own services are fixed to rmw_fastrtps's.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::{Name, Node, Publisher, QosProfile, Server, ServiceTypeName};

use super::clock::NodeClock;
pub use super::param_table::{not_applied_reason, read_only_reason, ParamTable, USE_SIM_TIME};
use super::dds::service_mapping;
use super::NodeError;

/// The table shared by the services' thread and the node.
pub type SharedTable = Arc<Mutex<ParamTable>>;

/// The table, also after a thread panicked holding it.
pub fn lock(t: &SharedTable) -> MutexGuard<'_, ParamTable> {
    match t.lock() {
        Ok(g) => g,
        Err(p) => p.into_inner(),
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
    events: Publisher<raw::ParameterEvent>,
    clock: NodeClock,
}

/// QoS of the parameter services: ros2-client's own (reliable, keep last 1).
fn param_service_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 1 })
}

impl ParamServices {
    /// Creates the services of the node `fully_qualified` (`/ns/name`) and starts
    /// answering them; changes go out on `events` (`/parameter_events`) stamped
    /// with `clock`. `node_stopping` is the node's SIGINT/SIGTERM flag.
    pub fn start(
        node: &mut Node,
        fully_qualified: &str,
        table: SharedTable,
        events: Publisher<raw::ParameterEvent>,
        clock: NodeClock,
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
            events,
            clock,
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
pub(super) fn answer<Q, P>(
    server: &Server<Q, P>,
    who: &str,
    what: &str,
    mut answer: impl FnMut(Q) -> P,
) -> bool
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
    fn serve_once(&self, table: &SharedTable, who: &str) -> bool {
        let mut any = answer(&self.list, who, "list_parameters", |r| {
            ListParametersResponse {
                result: lock(table).list(&r),
            }
        });
        any |= answer(&self.get, who, "get_parameters", |r| {
            GetParametersResponse {
                values: lock(table).get(&r.names),
            }
        });
        any |= answer(&self.types, who, "get_parameter_types", |r| {
            GetParameterTypesResponse {
                values: lock(table).types(&r.names),
            }
        });
        any |= answer(&self.describe, who, "describe_parameters", |r| {
            DescribeParametersResponse {
                values: lock(table).describe(&r.names),
            }
        });
        let mut changed = Vec::new();
        any |= answer(&self.set, who, "set_parameters", |r| {
            let mut t = lock(table);
            SetParametersResponse {
                results: r
                    .parameter
                    .iter()
                    .map(|p| {
                        let (result, change) = t.set_one(p);
                        changed.extend(change);
                        result
                    })
                    .collect(),
            }
        });
        any |= answer(
            &self.set_atomically,
            who,
            "set_parameters_atomically",
            |r| {
                let (result, change) = lock(table).set_atomically(&r.parameter);
                changed.extend(change);
                SetParametersAtomicallyResponse { result }
            },
        );
        if !changed.is_empty() {
            for p in &changed {
                eprintln!(
                    "[{who}] parameter {} set to {:?} (from the next scan)",
                    p.name,
                    ros2_client::parameters::ParameterValue::from(p.value.clone())
                );
            }
            let event = raw::ParameterEvent {
                stamp: self.clock.now().into(),
                node: who.to_string(),
                new_parameters: vec![],
                changed_parameters: changed,
                deleted_parameters: vec![],
            };
            if let Err(e) = self.events.publish(event) {
                eprintln!("[{who}] warning: /parameter_events: {e:?}");
            }
        }
        any
    }
}
