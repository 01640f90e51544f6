//! `gan_refiner`: pairs each `flow/rough` with the scan's two textures (same
//! stamp: every per-scan product carries the scan's START stamp), runs the
//! LineMatchGAN model ([`scan::refine::RefineModel`]) and publishes
//! `flow/refined` with the same header. Without a model (`model` empty) it runs
//! the classical refiner `classical` names: by default `none`, a flagged
//! pass-through (the rough flow republished unchanged), or `quadric`, the robust
//! local quadric fit ([`scan::refine::quadric`]: on the rough flow's own pixels, no
//! textures needed, published as soon as the rough flow is in). `/diagnostics`
//! says which (`mode: gan | quadfit | pass-through`).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use image::RgbImage;
use msgs::convert::{flow_to_image, image_to_flow, image_to_rgb};
use msgs::linematch_msgs::ScanEvent;
use msgs::sensor_msgs::Image;
use scan::refine::{QuadricFitParams, RefineModel, Refiner, MAX_VALID_THRESHOLD_LOGIT};
use serde::{Deserialize, Serialize};

use super::input_deadlines::InputDeadlines;
use super::params::{NodeParams, ParamSpec, Range};
use super::{bounded_insert, stamp_key, topics, Drops, Msg, NodeError, Out};

/// Parameters of `gan_refiner`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefinerParams {
    pub model: String,
    pub classical: String,
    pub threads: u32,
    pub complete_holes: bool,
    pub valid_threshold_logit: f64,
    pub max_correction_px: f64,
    pub max_pending: u32,
    pub input_timeout_s: f64,
    pub scans: u32,
    pub linger_s: f64,
}

impl Default for RefinerParams {
    fn default() -> Self {
        RefinerParams {
            model: String::new(),
            classical: "none".into(),
            threads: 2,
            complete_holes: false,
            valid_threshold_logit: 0.0,
            max_correction_px: 0.0,
            max_pending: 4,
            input_timeout_s: 30.0,
            scans: 0,
            linger_s: 1.0,
        }
    }
}

impl NodeParams for RefinerParams {
    const NODE: &'static str = "gan_refiner";
    /// Applied from the next flow ([`GanRefiner::set_params`]).
    const WRITABLE: &'static [&'static str] = &[
        "complete_holes",
        "valid_threshold_logit",
        "max_correction_px",
        "input_timeout_s",
    ];
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "model", description: "LineMatchGAN ONNX model (e.g. models/linematchgan.onnx); empty = the classical refiner `classical` names", unit: "path", range: Range::Any },
            ParamSpec { name: "classical", description: "without a model: none = pass-through (rough flow republished unchanged, flagged in /diagnostics); quadric = the robust local quadric fit of the rough flow on its own pixels (scan::refine::quadric; no textures needed; in README Metrology, at full size, never worse than the rough flow at any position and the lowest worst-case PF, PS and SD of every variant)", unit: "-", range: Range::Choice(&["quadric", "none"]) },
            ParamSpec { name: "threads", description: "ONNX Runtime intra-op threads, 0 = its default", unit: "1", range: Range::Num(0.0, 256.0) },
            ParamSpec { name: "complete_holes", description: "publish the model's completion of pixels the rough flow lacks (off: refined flow only where the rough flow is valid; the shipped model's error over all pixels is 4.5-6x its error where the rough flow is valid at the training scale and 11-17x at full size (n = 20), models/README.md)", unit: "bool", range: Range::Any },
            ParamSpec { name: "valid_threshold_logit", description: "a refined pixel is valid where the model's validity logit exceeds this (0 = probability 0.5, the training's boundary; higher = fewer spurious points, lower coverage; the trade-off on the validation split is in models/README.md)", unit: "logit", range: Range::Num(-(MAX_VALID_THRESHOLD_LOGIT as f64), MAX_VALID_THRESHOLD_LOGIT as f64) },
            ParamSpec { name: "max_correction_px", description: "bound the refinement of each rough pixel to this correction (farther: the rough value; scan::refine::restrict::bounded_to_rough), so a model off its training distribution cannot move a measured point more; 0 = unbounded", unit: "px", range: Range::Num(0.0, 100.0) },
            ParamSpec { name: "max_pending", description: "scans (flows or texture pairs) held while waiting for their partner", unit: "1", range: Range::Num(1.0, 1000.0) },
            ParamSpec { name: "input_timeout_s", description: "after line_matcher announces a scan's end (scan_ends), wait at most this for the scan's rough flow and textures; then the scan is given up: logged, counted toward `scans` and in /diagnostics (`scans given up`), so a lost sample never leaves the node waiting", unit: "s", range: Range::Num(0.1, 3600.0) },
            ParamSpec { name: "scans", description: "flows to publish before exiting, 0 = run until stopped", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "linger_s", description: "time to keep running after the last scan so reliable messages are delivered", unit: "s", range: Range::Num(0.0, 3600.0) },
        ];
        S
    }
}

#[derive(Default)]
struct Textures {
    left: Option<RgbImage>,
    right: Option<RgbImage>,
}

/// The refiner node's logic.
pub struct GanRefiner {
    pub params: RefinerParams,
    refiner: Option<Refiner>,
    textures: BTreeMap<i64, Textures>,
    flows: BTreeMap<i64, Image>,
    pub drops: Drops,
    published: u32,
    /// When to give up the scans whose end `line_matcher` announced.
    deadlines: InputDeadlines,
    /// Scans given up ([`GanRefiner::tick`]).
    pub given_up: u32,
}

const NODE: &str = "gan_refiner";

impl GanRefiner {
    pub fn new(params: RefinerParams) -> Result<GanRefiner, NodeError> {
        let refiner = if params.model.is_empty() {
            match params.classical.as_str() {
                "quadric" => Some(Refiner::QuadricFit(QuadricFitParams::default())),
                "none" => None,
                other => {
                    return Err(NodeError::param(
                        "classical",
                        format!("`{other}` is not a classical refiner (quadric, none)"),
                    ))
                }
            }
        } else {
            let mut m = RefineModel::load(Path::new(&params.model), params.threads as usize)?;
            m.set_valid_threshold_logit(params.valid_threshold_logit as f32)?;
            Some(Refiner::Model(Box::new(m)))
        };
        Ok(GanRefiner {
            params,
            refiner,
            textures: BTreeMap::new(),
            flows: BTreeMap::new(),
            drops: Drops::default(),
            published: 0,
            deadlines: InputDeadlines::default(),
            given_up: 0,
        })
    }

    /// New values of the writable parameters (`complete_holes`,
    /// `valid_threshold_logit`, `max_correction_px`, `input_timeout_s`), used from the next flow on (a flow is one
    /// scan, refined at once); the other fields of `p` are ignored.
    pub fn set_params(&mut self, p: RefinerParams) -> Result<(), NodeError> {
        if let Some(Refiner::Model(m)) = self.refiner.as_mut() {
            m.set_valid_threshold_logit(p.valid_threshold_logit as f32)?;
        }
        self.params.valid_threshold_logit = p.valid_threshold_logit;
        self.params.complete_holes = p.complete_holes;
        self.params.max_correction_px = p.max_correction_px;
        self.params.input_timeout_s = p.input_timeout_s;
        Ok(())
    }

    /// `line_matcher`'s end of a scan (`scan_ends`, under the scan's START
    /// stamp), heard at `now`: unless the scan's flow is out already, the scan is
    /// given up `input_timeout_s` later if its inputs have not come by then.
    pub fn on_scan_end(&mut self, ev: &ScanEvent, now: Instant) {
        self.deadlines.arm(
            stamp_key(&ev.header.stamp),
            ev.scan_id.as_str(),
            now,
            self.params.input_timeout_s,
        );
    }

    /// Gives up the scans whose inputs did not come within `input_timeout_s` of
    /// their end: what came of them is dropped, the scan counts toward `scans`,
    /// and the log and [`GanRefiner::given_up`] say so. Nothing is published for
    /// it (the mesh publisher gives the scan up on its own timeout).
    pub fn tick(&mut self, now: Instant) {
        for (key, id) in self.deadlines.due(now) {
            let had_flow = self.flows.remove(&key).is_some();
            let textures = self.textures.remove(&key);
            // A pass-through and the default quadric fit need no textures.
            let (left, right) = match textures {
                _ if !self.needs_textures() => (true, true),
                Some(t) => (t.left.is_some(), t.right.is_some()),
                None => (false, false),
            };
            let absent: Vec<&str> = [
                (had_flow, "the rough flow"),
                (left, "the left texture"),
                (right, "the right texture"),
            ]
            .iter()
            .filter(|(had, _)| !had)
            .map(|(_, what)| *what)
            .collect();
            let missing = if absent.is_empty() {
                "its refinement (failed, see the drops)".to_string()
            } else {
                absent.join(", ")
            };
            eprintln!(
                "[{NODE}] warning: scan {id} given up, no flow published: {missing} missing {} s after line_matcher's end (input_timeout_s)",
                self.params.input_timeout_s
            );
            self.given_up += 1;
        }
    }

    /// `pass-through` or the refiner kind (`gan`).
    pub fn mode(&self) -> &'static str {
        self.refiner.as_ref().map_or("pass-through", Refiner::kind)
    }

    /// Flows published (refined, or passed on empty).
    pub fn scans_done(&self) -> u32 {
        self.published
    }

    /// Scans ended here: flows published and scans given up.
    pub fn finished(&self) -> bool {
        self.params.scans > 0 && self.published + self.given_up >= self.params.scans
    }

    /// Whether the refiner reads the textures (a model does; the quadric fit with
    /// its default, texture-blind weights and a pass-through do not).
    fn needs_textures(&self) -> bool {
        match &self.refiner {
            Some(Refiner::Model(_)) => true,
            Some(Refiner::QuadricFit(p)) => p.texture_weight > 0.0,
            Some(Refiner::PlaneFit(_)) => true,
            Some(Refiner::NormalizedConvolution { .. }) | None => false,
        }
    }

    /// A texture, left (`side` 0) or right (1).
    pub fn on_texture(&mut self, side: usize, img: Image) -> Vec<Out> {
        if !self.needs_textures() {
            return Vec::new();
        }
        let rgb = match image_to_rgb(&img) {
            Ok(t) => t,
            Err(e) => {
                self.drops.drop(NODE, "malformed texture", e);
                return Vec::new();
            }
        };
        let key = stamp_key(&img.header.stamp);
        let mut t = self.textures.remove(&key).unwrap_or_default();
        if side == 0 {
            t.left = Some(rgb)
        } else {
            t.right = Some(rgb)
        }
        if bounded_insert(&mut self.textures, key, t, self.params.max_pending as usize) > 0 {
            self.drops.drop(
                NODE,
                "unpaired texture",
                "textures of a scan whose flow never came",
            );
        }
        self.try_refine(key)
    }

    pub fn on_rough(&mut self, img: Image) -> Vec<Out> {
        let flow = match image_to_flow(&img) {
            Ok(f) => f,
            Err(e) => {
                self.drops.drop(NODE, "malformed flow", e);
                return Vec::new();
            }
        };
        if !flow
            .data
            .iter()
            .any(|f| f[0].is_finite() && f[1].is_finite())
        {
            // Nothing to refine (a scan `line_matcher` aborted, or one that saw
            // nothing): passed on as it is, so the scan ends downstream too.
            self.drops.drop(
                NODE,
                "empty flow",
                "every pixel is NaN: passed on unrefined",
            );
            self.textures.remove(&stamp_key(&img.header.stamp));
            self.published += 1;
            self.deadlines.done(stamp_key(&img.header.stamp));
            return vec![Out::new(topics::FLOW_REFINED, Msg::Image(img))];
        }
        if self.refiner.is_none() {
            self.published += 1;
            self.deadlines.done(stamp_key(&img.header.stamp));
            return vec![Out::new(topics::FLOW_REFINED, Msg::Image(img))];
        }
        let key = stamp_key(&img.header.stamp);
        if bounded_insert(&mut self.flows, key, img, self.params.max_pending as usize) > 0 {
            self.drops.drop(
                NODE,
                "unpaired flow",
                "a rough flow whose textures never came",
            );
        }
        self.try_refine(key)
    }

    fn try_refine(&mut self, key: i64) -> Vec<Out> {
        let needs_textures = self.needs_textures();
        let ready = self.flows.contains_key(&key)
            && (!needs_textures
                || self
                    .textures
                    .get(&key)
                    .is_some_and(|t| t.left.is_some() && t.right.is_some()));
        if !ready {
            return Vec::new();
        }
        let Some(img) = self.flows.remove(&key) else {
            return Vec::new();
        };
        let textures = self.textures.remove(&key);
        let (l, r) = match textures {
            Some(Textures {
                left: Some(l),
                right: Some(r),
            }) => (l, r),
            // A refiner that reads no texture gets empty ones.
            _ if !needs_textures => (RgbImage::new(0, 0), RgbImage::new(0, 0)),
            _ => return Vec::new(),
        };
        let Some(refiner) = self.refiner.as_mut() else {
            return Vec::new();
        };
        let rough = match image_to_flow(&img) {
            Ok(f) => f,
            Err(e) => {
                self.drops.drop(NODE, "malformed flow", e);
                return Vec::new();
            }
        };
        if needs_textures
            && (l.width() as usize, l.height() as usize) != (rough.width, rough.height)
        {
            self.drops.drop(
                NODE,
                "size mismatch",
                format!(
                    "texture {}x{} but flow {}x{}",
                    l.width(),
                    l.height(),
                    rough.width,
                    rough.height
                ),
            );
            return Vec::new();
        }
        let started = std::time::Instant::now();
        // Off: refined flow only where the rough flow is valid (scan::refine::restrict);
        // a bound > 0 keeps each rough pixel within it of its rough value.
        let rule = scan::refine::restrict::PublishRule {
            complete_holes: self.params.complete_holes,
            max_correction_px: (self.params.max_correction_px > 0.0)
                .then_some(self.params.max_correction_px as f32),
        };
        let restrict = |o: scan::refine::RefinerOutput| o.published(&rough, rule);
        match refiner
            .apply(&rough, &l, &r)
            .and_then(restrict)
            .map_err(|e| e.to_string())
            .and_then(|o| flow_to_image(&o.flow, img.header.clone()).map_err(|e| e.to_string()))
        {
            Ok(out) => {
                eprintln!(
                    "[{NODE}] refined {}x{} in {:.2} s",
                    rough.width,
                    rough.height,
                    started.elapsed().as_secs_f64()
                );
                self.published += 1;
                self.deadlines.done(key);
                vec![Out::new(topics::FLOW_REFINED, Msg::Image(out))]
            }
            Err(e) => {
                self.drops.drop(NODE, "refiner error", e);
                Vec::new()
            }
        }
    }
}
