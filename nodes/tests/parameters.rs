//! A node's parameters through the standard rcl_interfaces services, as `ros2
//! param list/get/set` on rmw_fastrtps (ROS 2's default RMW; the same
//! ServiceMapping::Enhanced ros2-client serves them with) would call them: every
//! declared parameter is listed with its value, and a set is refused with the
//! reason (parameters are read at start); `describe` gives each one's description,
//! unit and range from the node's params struct.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/kill_on_drop.rs"]
mod kill_on_drop;
use kill_on_drop::KillOnDrop;

#[path = "common/logs.rs"]
mod logs;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use linematch_nodes::node::line_matcher::MatcherParams;
use linematch_nodes::node::params::NodeParams;
use ros2_client::parameters::raw;
use ros2_client::parameters::ParameterValue;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParametersRequest,
    GetParametersResponse, ListParametersRequest, ListParametersResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::{
    Client, Context, ContextOptions, Message, Name, NodeName, NodeOptions, QosProfile,
    ServiceMapping, ServiceTypeName,
};

fn call<Q: Message + Clone + 'static, P: Message + 'static>(c: &Client<Q, P>, req: Q) -> P {
    // Discovery of the services may still be under way: resend once a second.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        let id = c.send_request(req.clone()).unwrap();
        let sent = Instant::now();
        while sent.elapsed() < Duration::from_secs(1) {
            if let Ok(Some((rid, r))) = c.receive_response() {
                if rid == id {
                    return r;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    panic!("no response in 30 s");
}

#[test]
fn parameters_are_listed_with_their_values_and_a_set_is_refused_with_the_reason() {
    let dom = (120 + std::process::id() % 25) as u16;
    let logs = logs::Logs::new();
    let _node = KillOnDrop(
        Command::new(Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name("line_matcher"))
            .args([
                "-p",
                "method:=spacetime",
                "-p",
                "max_pending:=20",
                "-p",
                "complete_wait_s:=0.25",
            ])
            .env("ROS_DOMAIN_ID", dom.to_string())
            .stderr(logs.to("line_matcher"))
            .spawn()
            .unwrap(),
    );
    let ctx = Context::with_options(ContextOptions::new().domain_id(dom)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/test", "param_client").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let qos = QosProfile::publisher_default();
    let name = |s: &str| Name::new("/scanner/line_matcher", s).unwrap();
    let ty = |s: &str| ServiceTypeName::new("rcl_interfaces", s);
    let list = node
        .create_client::<ListParametersRequest, ListParametersResponse>(
            ServiceMapping::Enhanced,
            &name("list_parameters"),
            &ty("ListParameters"),
            qos.clone(),
            qos.clone(),
        )
        .unwrap();
    let get = node
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &name("get_parameters"),
            &ty("GetParameters"),
            qos.clone(),
            qos.clone(),
        )
        .unwrap();
    let describe = node
        .create_client::<DescribeParametersRequest, DescribeParametersResponse>(
            ServiceMapping::Enhanced,
            &name("describe_parameters"),
            &ty("DescribeParameters"),
            qos.clone(),
            qos.clone(),
        )
        .unwrap();
    let set = node
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &name("set_parameters"),
            &ty("SetParameters"),
            qos.clone(),
            qos,
        )
        .unwrap();

    let names = call(
        &list,
        ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    )
    .result
    .names;
    for s in MatcherParams::specs() {
        assert!(
            names.iter().any(|n| n == s.name),
            "`{}` not listed: {names:?}",
            s.name
        );
    }

    let want = [
        "method",
        "max_pending",
        "complete_wait_s",
        "scans",
        "managed",
    ];
    let values = call(
        &get,
        GetParametersRequest {
            names: want.iter().map(|s| s.to_string()).collect(),
        },
    )
    .values;
    let values: Vec<ParameterValue> = values.into_iter().map(ParameterValue::from).collect();
    assert_eq!(
        values,
        vec![
            ParameterValue::String("spacetime".into()),
            ParameterValue::Integer(20),
            ParameterValue::Double(0.25),
            ParameterValue::Integer(0),
            // Started without --managed.
            ParameterValue::Boolean(false),
        ]
    );

    // `ros2 param describe`: the spec's description and unit, its range, read only.
    let d = call(
        &describe,
        DescribeParametersRequest {
            names: vec!["max_pending".into(), "complete_wait_s".into()],
        },
    )
    .values;
    let spec = |n: &str| *MatcherParams::specs().iter().find(|s| s.name == n).unwrap();
    assert_eq!(d.len(), 2);
    assert_eq!(d[0].name, "max_pending");
    assert!(
        d[0].description
            .starts_with(spec("max_pending").description),
        "{}",
        d[0].description
    );
    assert!(d[0].read_only);
    let linematch_nodes::node::params::Range::Num(lo, hi) = spec("max_pending").range else {
        panic!("numeric range")
    };
    assert_eq!(d[0].integer_range.len(), 1, "{:?}", d[0]);
    assert_eq!(
        (
            d[0].integer_range[0].from_value as f64,
            d[0].integer_range[0].to_value as f64
        ),
        (lo, hi)
    );
    assert!(
        d[1].description.contains("[unit: s]"),
        "{}",
        d[1].description
    );
    assert_eq!(d[1].floating_point_range.len(), 1, "{:?}", d[1]);

    let change = raw::Parameter {
        name: "max_pending".into(),
        value: ParameterValue::Integer(99).into(),
    };
    let r = call(
        &set,
        SetParametersRequest {
            parameter: vec![change],
        },
    )
    .results;
    assert_eq!(r.len(), 1);
    assert!(!r[0].successful);
    assert!(
        r[0].reason.contains("read when the node starts"),
        "{}",
        r[0].reason
    );
    // Nothing changed.
    let v = call(
        &get,
        GetParametersRequest {
            names: vec!["max_pending".into()],
        },
    )
    .values;
    assert_eq!(
        ParameterValue::from(v[0].clone()),
        ParameterValue::Integer(20)
    );
}
