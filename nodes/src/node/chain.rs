//! The three downstream nodes (`line_matcher`, `gan_refiner`, `mesh_publisher`) in
//! one process, wired as their topics wire them over DDS, for driving a scan through
//! the step functions without DDS (tests, tools).

use std::time::Instant;

use super::gan_refiner::GanRefiner;
use super::line_matcher::LineMatcher;
use super::mesh_publisher::MeshPublisher;
use super::{topics, Msg, Out};

/// The matcher, the refiner and the mesh publisher, with DDS's routing between them.
pub struct Chain {
    pub matcher: LineMatcher,
    pub refiner: GanRefiner,
    pub mesh: MeshPublisher,
}

impl Chain {
    pub fn new(matcher: LineMatcher, refiner: GanRefiner, mesh: MeshPublisher) -> Chain {
        Chain {
            matcher,
            refiner,
            mesh,
        }
    }

    /// The refiner's and the mesh publisher's input timeouts at `now`
    /// ([`GanRefiner::tick`], [`MeshPublisher::tick`]).
    pub fn tick(&mut self, now: Instant) {
        self.refiner.tick(now);
        self.mesh.tick(now);
    }

    /// Delivers `outs` (what the capture published) to the nodes that subscribe to
    /// their topics, then what those publish, and so on until nothing is left.
    /// Returns everything the three nodes published, breadth first: the order in
    /// which a subscriber to every topic would see it after `outs`. `now` is
    /// when they arrive (the scan ends' input timeouts count from it).
    pub fn feed(&mut self, outs: Vec<Out>, now: Instant) -> Vec<Out> {
        feed_with(outs, |o| self.deliver(o, now))
    }

    /// The after-work of what [`Chain::feed`] published (the mesh publisher's
    /// files and metrics): call it once those products are out.
    pub fn flush(&mut self) {
        self.mesh.finish_pending();
    }

    /// [`Chain::feed`] then [`Chain::flush`], for callers that publish nothing
    /// in between (tests, tools).
    pub fn feed_and_flush(&mut self, outs: Vec<Out>, now: Instant) -> Vec<Out> {
        let published = self.feed(outs, now);
        self.flush();
        published
    }

    /// One message to its subscribers; returns what they publish.
    fn deliver(&mut self, o: Out, now: Instant) -> Vec<Out> {
        let mut to = Targets {
            matcher: Some(&mut self.matcher),
            refiner: Some(&mut self.refiner),
            mesh: Some(&mut self.mesh),
        };
        to.deliver(o, now)
    }
}

/// Delivers `outs` with `deliver` (one message to its subscribers, returning
/// what they publish), then what they publish, and so on until nothing is left;
/// everything published, breadth first ([`Chain::feed`]).
pub fn feed_with(outs: Vec<Out>, mut deliver: impl FnMut(Out) -> Vec<Out>) -> Vec<Out> {
    let mut published = Vec::new();
    let mut queue = outs;
    while !queue.is_empty() {
        let mut next = Vec::new();
        for o in queue {
            next.extend(deliver(o));
        }
        published.extend(next.iter().cloned());
        queue = next;
    }
    published
}

/// The downstream nodes a message can reach: each one that is there and
/// processing (in a managed container, configured and active; `None` drops
/// what it would have received, as an inactive lifecycle node does).
pub struct Targets<'a> {
    pub matcher: Option<&'a mut LineMatcher>,
    pub refiner: Option<&'a mut GanRefiner>,
    pub mesh: Option<&'a mut MeshPublisher>,
}

impl Targets<'_> {
    /// One message to the targets that subscribe to its topic, as DDS routes
    /// it between the separate nodes; returns what they publish.
    pub fn deliver(&mut self, o: Out, now: Instant) -> Vec<Out> {
        let mut next = Vec::new();
        let (matcher, refiner, mesh) = (
            self.matcher.as_deref_mut(),
            self.refiner.as_deref_mut(),
            self.mesh.as_deref_mut(),
        );
        match (o.topic, o.msg) {
            (t, Msg::CameraInfo(ci)) => {
                let which = match t {
                    topics::LEFT_INFO => 0,
                    topics::RIGHT_INFO => 1,
                    topics::PROJECTOR_INFO => 2,
                    _ => return next,
                };
                if let Some(m) = matcher {
                    m.on_camera_info(which, ci.clone());
                }
                if let Some(mesh) = mesh {
                    mesh.on_camera_info(which, ci);
                }
            }
            (_, Msg::Tf(tf)) => {
                if let Some(m) = matcher {
                    m.on_tf(tf.clone());
                }
                if let Some(mesh) = mesh {
                    mesh.on_tf(tf);
                }
            }
            (topics::SCAN_EVENTS, Msg::ScanEvent(ev)) => {
                if let Some(mesh) = mesh {
                    mesh.on_scan_event(ev.clone());
                }
                if let Some(m) = matcher {
                    next.extend(m.on_scan_event(ev));
                }
            }
            (topics::SCAN_ENDS, Msg::ScanEvent(ev)) => {
                if let Some(r) = refiner {
                    r.on_scan_end(&ev, now);
                }
                if let Some(mesh) = mesh {
                    mesh.on_scan_end(&ev, now);
                }
            }
            (_, Msg::FrameInfo(fi)) => {
                if let Some(m) = matcher {
                    next.extend(m.on_frame_info(fi));
                }
            }
            (topics::LEFT_IMAGE, Msg::Image(i)) => {
                if let Some(m) = matcher {
                    next.extend(m.on_image(0, i));
                }
            }
            (topics::RIGHT_IMAGE, Msg::Image(i)) => {
                if let Some(m) = matcher {
                    next.extend(m.on_image(1, i));
                }
            }
            (topics::LEFT_TEXTURE, Msg::Image(i)) => {
                if let Some(mesh) = mesh {
                    mesh.on_left_texture(i.clone());
                }
                if let Some(r) = refiner {
                    next.extend(r.on_texture(0, i));
                }
            }
            (topics::RIGHT_TEXTURE, Msg::Image(i)) => {
                if let Some(r) = refiner {
                    next.extend(r.on_texture(1, i));
                }
            }
            (topics::FLOW_ROUGH, Msg::Image(i)) => {
                if let Some(mesh) = mesh {
                    mesh.on_rough_flow(&i);
                }
                if let Some(r) = refiner {
                    next.extend(r.on_rough(i));
                }
            }
            (topics::FLOW_REFINED, Msg::Image(i)) => {
                if let Some(mesh) = mesh {
                    next.extend(mesh.on_flow(i));
                }
            }
            (topics::GT_FLOW, Msg::Image(i)) => {
                if let Some(mesh) = mesh {
                    mesh.on_ground_truth_flow(i);
                }
            }
            (topics::GT_MESH, Msg::Marker(m)) => {
                if let Some(mesh) = mesh {
                    mesh.on_ground_truth_mesh(m);
                }
            }
            _ => {}
        }
        next
    }
}
