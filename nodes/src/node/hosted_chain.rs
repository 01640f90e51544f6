//! The downstream nodes `scanner_container`'s chain thread hosts (matcher,
//! refiner, mesh publisher, and the inspector when hosted), each managed or
//! not ([`Hosted`]), with DDS's routing between those that are active.

use std::time::Instant;

use msgs::diagnostic_msgs::KeyValue;

use super::chain::{feed_with, Targets};
use super::gan_refiner::{GanRefiner, RefinerParams};
use super::hosted::{Hosted, InProcess};
use super::inspector::{Inspector, InspectorParams};
use super::line_matcher::{LineMatcher, MatcherParams};
use super::mesh_publisher::{MeshParamsNode, MeshPublisher};
use super::{NodeError, Out};

/// The chain's hosted nodes.
pub type HostedMatcher = Hosted<InProcess<LineMatcher, MatcherParams>>;
pub type HostedRefiner = Hosted<InProcess<GanRefiner, RefinerParams>>;
pub type HostedMesh = Hosted<InProcess<MeshPublisher, MeshParamsNode>>;
pub type HostedInspector = Hosted<InProcess<Inspector, InspectorParams>>;

/// The chain thread's nodes: matcher, refiner, mesh publisher and, when the
/// container hosts it, the inspector (each managed or not, [`Hosted`]).
pub struct HostedChain {
    pub matcher: HostedMatcher,
    pub refiner: HostedRefiner,
    pub mesh: HostedMesh,
    pub inspector: Option<HostedInspector>,
}

impl HostedChain {
    /// Answers the hosted nodes' lifecycle requests; whether any came.
    pub fn serve(&mut self) -> bool {
        let mut any = self.matcher.serve();
        any |= self.refiner.serve();
        any |= self.mesh.serve();
        if let Some(i) = &mut self.inspector {
            any |= i.serve();
        }
        any
    }

    /// `batch` (what the capture published) to the active inspector, then
    /// through the active chain nodes ([`HostedChain::route`]); everything they
    /// published.
    pub fn feed(&mut self, batch: Vec<Out>, now: Instant) -> Vec<Out> {
        let mut produced = Vec::new();
        if let Some(insp) = self.inspector.as_mut().and_then(Hosted::active) {
            produced.extend(insp.node.feed(&batch, now));
        }
        produced.extend(self.route(batch, now));
        produced
    }

    /// `outs` through the active matcher, refiner and mesh publisher only, as
    /// [`super::chain::Chain::feed`] routes them (for what the chain published
    /// itself: the inspector gets that once, from the caller); everything they
    /// published.
    pub fn route(&mut self, outs: Vec<Out>, now: Instant) -> Vec<Out> {
        let mut to = Targets {
            matcher: self.matcher.active().map(|m| &mut m.node),
            refiner: self.refiner.active().map(|r| &mut r.node),
            mesh: self.mesh.active().map(|m| &mut m.node),
        };
        feed_with(outs, |o| to.deliver(o, now))
    }

    /// The input timeouts of the refiner, the mesh publisher and the inspector.
    pub fn tick(&mut self, now: Instant) -> Vec<Out> {
        if let Some(r) = self.refiner.active() {
            r.node.tick(now);
        }
        if let Some(m) = self.mesh.active() {
            m.node.tick(now);
        }
        self.inspector
            .as_mut()
            .and_then(Hosted::active)
            .map(|i| i.node.tick(now))
            .unwrap_or_default()
    }

    /// Whether every hosted node is done (its scans, or shut down).
    pub fn all_done(&self) -> bool {
        self.matcher.finished(|m| m.node.finished())
            && self.refiner.finished(|r| r.node.finished())
            && self.mesh.finished(|m| m.node.finished())
            && self
                .inspector
                .as_ref()
                .is_none_or(|i| i.finished(|i| i.node.finished()))
    }

    pub fn diagnostics(&mut self) {
        self.matcher.diagnostics(|m, name| {
            m.node
                .status(name, vec![KeyValue::new("container", "scanner_container")])
        });
        self.refiner.diagnostics(|r, name| {
            let r = &r.node;
            r.drops.status(
                name,
                vec![
                    KeyValue::new("mode", r.mode()),
                    KeyValue::new("flows published", r.scans_done().to_string()),
                    KeyValue::new("scans given up", r.given_up.to_string()),
                ],
            )
        });
        self.mesh.diagnostics(|m, name| {
            let m = &m.node;
            m.drops.status(
                name,
                vec![
                    KeyValue::new("scans published", m.scans_done().to_string()),
                    KeyValue::new("scans given up", m.given_up.to_string()),
                ],
            )
        });
        if let Some(i) = &mut self.inspector {
            i.diagnostics(|i, name| i.node.status(name));
        }
    }

    /// Answers lifecycle requests, refusing every transition (the run is over).
    pub fn refuse_transitions(&mut self) {
        self.matcher.refuse_transitions();
        self.refiner.refuse_transitions();
        self.mesh.refuse_transitions();
        if let Some(i) = &mut self.inspector {
            i.refuse_transitions();
        }
    }

    /// Runs each node's cleanup (the end of the run); the first error.
    pub fn cleanup(&mut self) -> Result<(), NodeError> {
        let mut r = self.matcher.cleanup();
        r = r.and(self.refiner.cleanup());
        r = r.and(self.mesh.cleanup());
        if let Some(i) = &mut self.inspector {
            r = r.and(i.cleanup());
        }
        r
    }
}
