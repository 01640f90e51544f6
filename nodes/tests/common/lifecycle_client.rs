//! A `ros2 lifecycle get / set` stand-in for the tests of managed nodes: the
//! lifecycle clients of one node in rmw_fastrtps's request/reply mapping
//! (ros2-client), and the node processes the tests start.

#![allow(clippy::unwrap_used, clippy::expect_used, dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use msgs::lifecycle_msgs::{
    ChangeState, ChangeStateRequest, ChangeStateResponse, GetState, GetStateRequest,
    GetStateResponse, Transition,
};
use msgs::RosService;
use ros2_client::{
    Client, Context, ContextOptions, Message, Name, NodeName, NodeOptions, QosProfile,
    ServiceMapping,
};

/// A child process killed when dropped.
pub struct KillOnDrop(pub Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        self.0.kill().ok();
        self.0.wait().ok();
    }
}

/// An executable beside `linematch`.
pub fn bin(name: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name(name)
}

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Starts node `exe ARGS` on `dom`, its stderr inherited.
pub fn start(exe: &str, args: &[&str], dom: u16) -> KillOnDrop {
    KillOnDrop(
        Command::new(bin(exe))
            .args(args)
            .current_dir(root())
            .env("ROS_DOMAIN_ID", dom.to_string())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    )
}

/// Waits up to `secs` for `child` to exit.
pub fn exit_within(child: &mut Child, secs: u64) -> Option<ExitStatus> {
    let end = Instant::now() + Duration::from_secs(secs);
    while Instant::now() < end {
        if let Some(st) = child.try_wait().unwrap() {
            return Some(st);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

/// Waits up to `secs` for `cond`.
pub fn wait_for(secs: u64, mut cond: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + Duration::from_secs(secs);
    while Instant::now() < end {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// The lifecycle clients of one node.
pub struct LcClient {
    change: Client<ChangeStateRequest, ChangeStateResponse>,
    get: Client<GetStateRequest, GetStateResponse>,
    /// `ros2 param get` of the same node.
    params: Client<
        ros2_client::rcl_interfaces::GetParametersRequest,
        ros2_client::rcl_interfaces::GetParametersResponse,
    >,
    pub node: ros2_client::Node,
    pub ctx: Context,
}

/// Sends `req` (again every second while nothing came: discovery may still be
/// under way) until a response to one of the requests comes.
pub fn call<Q: Message + Clone + 'static, P: Message + 'static>(c: &Client<Q, P>, req: Q) -> P {
    let t0 = Instant::now();
    let mut ids = Vec::new();
    while t0.elapsed() < Duration::from_secs(60) {
        ids.push(c.send_request(req.clone()).unwrap());
        let sent = Instant::now();
        while sent.elapsed() < Duration::from_secs(1) {
            if let Ok(Some((rid, r))) = c.receive_response() {
                if ids.contains(&rid) {
                    return r;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    panic!("no response in 60 s");
}

impl LcClient {
    pub fn new(dom: u16, node_fq: &str) -> LcClient {
        let ctx = Context::with_options(ContextOptions::new().domain_id(dom)).unwrap();
        let mut node = ctx
            .new_node(
                NodeName::new("/test", "lifecycle_test_client").unwrap(),
                NodeOptions::new(),
            )
            .unwrap();
        let qos = QosProfile::publisher_default();
        let name = |s: &str| Name::new(node_fq, s).unwrap();
        let change = node
            .create_client(
                ServiceMapping::Enhanced,
                &name("change_state"),
                &ChangeState::service_type_name(),
                qos.clone(),
                qos.clone(),
            )
            .unwrap();
        let get = node
            .create_client(
                ServiceMapping::Enhanced,
                &name("get_state"),
                &GetState::service_type_name(),
                qos.clone(),
                qos.clone(),
            )
            .unwrap();
        let params = node
            .create_client(
                ServiceMapping::Enhanced,
                &name("get_parameters"),
                &ros2_client::ServiceTypeName::new("rcl_interfaces", "GetParameters"),
                qos.clone(),
                qos,
            )
            .unwrap();
        LcClient {
            change,
            get,
            params,
            node,
            ctx,
        }
    }

    /// `ros2 param get NODE NAME` of a bool parameter; `None` when the node
    /// does not have it (or it is not a bool).
    pub fn param_bool(&self, name: &str) -> Option<bool> {
        let v = call(
            &self.params,
            ros2_client::rcl_interfaces::GetParametersRequest {
                names: vec![name.into()],
            },
        )
        .values;
        match v
            .into_iter()
            .next()
            .map(ros2_client::parameters::ParameterValue::from)
        {
            Some(ros2_client::parameters::ParameterValue::Boolean(b)) => Some(b),
            _ => None,
        }
    }

    /// The node's state label (`ros2 lifecycle get`).
    pub fn state(&self) -> String {
        call(&self.get, GetStateRequest::default())
            .current_state
            .label
    }

    /// Runs a transition by label (`ros2 lifecycle set`): its `success`. Sent
    /// once; sent again only when, 3 s on, nothing came and the state has not
    /// moved (the request was lost to discovery); the first response to any of
    /// them is the answer.
    pub fn set(&self, label: &str) -> bool {
        let before = self.state();
        let req = ChangeStateRequest {
            transition: Transition {
                id: 0,
                label: label.into(),
            },
        };
        let t0 = Instant::now();
        let mut ids = vec![self.change.send_request(req.clone()).unwrap()];
        while t0.elapsed() < Duration::from_secs(60) {
            let sent = Instant::now();
            while sent.elapsed() < Duration::from_secs(3) {
                if let Ok(Some((rid, r))) = self.change.receive_response() {
                    if ids.contains(&rid) {
                        return r.success;
                    }
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            if self.state() == before {
                ids.push(self.change.send_request(req.clone()).unwrap());
            }
        }
        panic!("no response to change_state {label} in 60 s");
    }

    /// configure, then activate, each successful.
    pub fn bring_up(&self) {
        assert_eq!(self.state(), "unconfigured");
        assert!(self.set("configure"), "configure");
        assert_eq!(self.state(), "inactive");
        assert!(self.set("activate"), "activate");
        assert_eq!(self.state(), "active");
    }

    /// deactivate, cleanup, shutdown, each successful; then the node exits 0.
    pub fn bring_down(&self, child: &mut Child) {
        assert!(self.set("deactivate"), "deactivate");
        assert_eq!(self.state(), "inactive");
        assert!(self.set("cleanup"), "cleanup");
        assert_eq!(self.state(), "unconfigured");
        assert!(self.set("shutdown"), "shutdown");
        let st = exit_within(child, 20).expect("the node exits after its shutdown");
        assert!(st.success(), "exit status {st:?}");
    }
}
