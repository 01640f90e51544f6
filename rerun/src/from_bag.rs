//! Logging a recorded bag instead of live topics: the bridge's own step
//! functions ([`RerunBridge`]'s `on_*`), fed from an MCAP bag in file order
//! (the recorder's order: a scan's START before its frames and products), with
//! the bag's log time as the bridge's clock.
//!
//! This is how the demo makes its rerun recording of a scan run at the cameras'
//! rate in `scanner_container`: the container records every message
//! in-process, and the recording is made from that bag afterwards, so it holds
//! everything the bag holds (the live bridge, an outside DDS reader, does not
//! receive full-size flows and clouds from the container: docs/rerun.md).

use linematch_nodes::node::{topics, NodeError};
use msgs::linematch_msgs::{FrameInfo, InspectionVerdict, ScanEvent};
use msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use msgs::shape_msgs::Mesh;
use msgs::tf2_msgs::TFMessage;

use crate::{FlowKind, RerunBridge, NODE};

/// What a bag's topic is to the bridge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Info(usize),
    Tf,
    Event,
    FrameInfo,
    Frame(usize),
    Texture(usize),
    Flow(FlowKind),
    Points,
    Mesh,
    Deviation,
    Verdict,
    TruthFlow,
    TruthMesh,
}

/// The role of topic `name` (absolute, any namespace), with `frames` the
/// bridge's `frames` parameter (`preview` or `raw`); `None`: not logged.
fn role(name: &str, frames: &str) -> Option<Role> {
    let is = |rel: &str| {
        if rel.starts_with('/') {
            name == rel
        } else {
            name == rel || name.ends_with(&format!("/{rel}"))
        }
    };
    let (left_frames, right_frames) = if frames == "raw" {
        (topics::LEFT_IMAGE, topics::RIGHT_IMAGE)
    } else {
        (topics::LEFT_PREVIEW, topics::RIGHT_PREVIEW)
    };
    let table: [(&str, Role); 18] = [
        (topics::LEFT_INFO, Role::Info(0)),
        (topics::RIGHT_INFO, Role::Info(1)),
        (topics::PROJECTOR_INFO, Role::Info(2)),
        (topics::TF_STATIC, Role::Tf),
        (topics::SCAN_EVENTS, Role::Event),
        (topics::FRAME_INFO, Role::FrameInfo),
        (left_frames, Role::Frame(0)),
        (right_frames, Role::Frame(1)),
        (topics::LEFT_TEXTURE, Role::Texture(0)),
        (topics::RIGHT_TEXTURE, Role::Texture(1)),
        (topics::FLOW_ROUGH, Role::Flow(FlowKind::Rough)),
        (topics::FLOW_REFINED, Role::Flow(FlowKind::Refined)),
        (topics::POINTS, Role::Points),
        (topics::MESH, Role::Mesh),
        (topics::DEVIATION, Role::Deviation),
        (topics::VERDICT, Role::Verdict),
        (topics::GT_FLOW, Role::TruthFlow),
        (topics::GT_MESH, Role::TruthMesh),
    ];
    table.iter().find(|(t, _)| is(t)).map(|&(_, r)| r)
}

/// What [`log_bag`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BagLogged {
    /// Messages handed to the bridge.
    pub logged: u64,
    /// Messages of topics the bridge does not log (mesh_marker, the other frame
    /// stream, diagnostics …).
    pub skipped: u64,
    /// Messages that did not decode (counted in the bridge's drops too).
    pub undecodable: u64,
}

/// Logs every message of `bag` the bridge uses, in file order; `progress` is
/// called every 500 messages with (done, total).
pub fn log_bag(
    bag: &bag::Bag,
    b: &mut RerunBridge,
    mut progress: impl FnMut(usize, usize),
) -> Result<BagLogged, NodeError> {
    let mut frames = b.params.frames.clone();
    let mut roles: Vec<Option<Role>> = bag.topics.iter().map(|t| role(&t.name, &frames)).collect();
    let has_frames = |roles: &[Option<Role>]| {
        roles
            .iter()
            .zip(&bag.topics)
            .any(|(r, t)| matches!(r, Some(Role::Frame(_))) && t.count > 0)
    };
    if frames == "preview" && !has_frames(&roles) {
        // A recording without the preview stream (the in-process recorder of
        // scanner_container keeps the raw frames): every frame_decimation-th raw
        // pair instead, the same frames the preview stream would have carried.
        frames = "raw".into();
        roles = bag.topics.iter().map(|t| role(&t.name, &frames)).collect();
        if has_frames(&roles) {
            eprintln!(
                "[{NODE}] {}: no preview frames; logging every {}th raw frame pair",
                bag.path.display(),
                b.params.frame_decimation
            );
        }
    }
    if !roles.contains(&Some(Role::Event)) {
        return Err(NodeError::other(
            NODE,
            format!(
                "{}: no scan_events topic (not a bag of the scanner's topics?)",
                bag.path.display()
            ),
        ));
    }
    let t0 = bag.messages.first().map(|m| m.log_time_ns).unwrap_or(0);
    let mut out = BagLogged::default();
    let total = bag.messages.len();
    for (i, m) in bag.messages.iter().enumerate() {
        if i % 500 == 0 {
            progress(i, total);
        }
        let Some(role) = roles.get(m.topic).copied().flatten() else {
            out.skipped += 1;
            continue;
        };
        let now_s = m.log_time_ns.saturating_sub(t0) as f64 * 1e-9;
        let fed = match role {
            Role::Info(i) => bag.decode::<CameraInfo>(m).map(|x| b.on_camera_info(i, x)),
            Role::Tf => bag.decode::<TFMessage>(m).map(|x| b.on_tf(x)),
            Role::Event => bag
                .decode::<ScanEvent>(m)
                .map(|x| b.on_scan_event(x, now_s)),
            Role::FrameInfo => bag.decode::<FrameInfo>(m).map(|x| b.on_frame_info(x)),
            Role::Frame(side) => bag.decode::<Image>(m).map(|x| b.on_image_raw(side, x)),
            Role::Texture(side) => bag.decode::<Image>(m).map(|x| b.on_texture(side, x)),
            Role::Flow(kind) => bag.decode::<Image>(m).map(|x| b.on_flow(kind, x)),
            Role::Points => bag.decode::<PointCloud2>(m).map(|x| b.on_points(x, now_s)),
            Role::Mesh => bag.decode::<Mesh>(m).map(|x| b.on_mesh(x, now_s)),
            Role::Deviation => bag.decode::<PointCloud2>(m).map(|x| b.on_deviation(x)),
            Role::Verdict => bag.decode::<InspectionVerdict>(m).map(|x| b.on_verdict(x)),
            Role::TruthFlow => bag.decode::<Image>(m).map(|x| b.on_ground_truth_flow(x)),
            Role::TruthMesh => bag
                .decode::<msgs::visualization_msgs::Marker>(m)
                .map(|x| b.on_ground_truth_mesh(x)),
        };
        match fed {
            Ok(()) => out.logged += 1,
            Err(e) => {
                out.undecodable += 1;
                b.drops.drop(NODE, "undecodable bag message", e);
            }
        }
        b.tick(now_s);
    }
    progress(total, total);
    // Scans whose COMPLETE came last: their products are all in the bag.
    let end_s = bag
        .messages
        .last()
        .map(|m| m.log_time_ns.saturating_sub(t0) as f64 * 1e-9)
        .unwrap_or(0.0);
    b.tick(end_s + b.params.complete_timeout_s + 1.0);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_follow_the_frames_parameter_and_any_namespace() {
        assert_eq!(
            role("/scanner/left/image_preview", "preview"),
            Some(Role::Frame(0))
        );
        assert_eq!(role("/scanner/left/image_raw", "preview"), None);
        assert_eq!(role("/cell/m2/left/image_raw", "raw"), Some(Role::Frame(0)));
        assert_eq!(role("/tf_static", "raw"), Some(Role::Tf));
        assert_eq!(role("/scanner/tf_static", "raw"), None);
        assert_eq!(role("/scanner/mesh_marker", "raw"), None);
        assert_eq!(role("/scanner/mesh", "raw"), Some(Role::Mesh));
        assert_eq!(
            role("/scanner/flow/refined", "raw"),
            Some(Role::Flow(FlowKind::Refined))
        );
    }
}
