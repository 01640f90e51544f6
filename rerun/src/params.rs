//! The parameters of `rerun_bridge` (one struct: the YAML file, the ROS parameters and `--help`).

use linematch_nodes::node::params::{NodeParams, ParamSpec, Range};
use serde::{Deserialize, Serialize};

/// The node's name (and the key in its parameter file).
pub const NODE: &str = "rerun_bridge";

/// Parameters of `rerun_bridge`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeParams {
    pub sink: String,
    pub rrd_path: String,
    pub url: String,
    pub frame_decimation: u32,
    pub frames: String,
    pub ground_truth: bool,
    pub epe_max_px: f64,
    pub sd_max_mm: f64,
    pub max_unpaired: u32,
    pub complete_timeout_s: f64,
    pub scans: u32,
    pub linger_s: f64,
    pub bag: String,
}

impl Default for BridgeParams {
    fn default() -> Self {
        BridgeParams {
            sink: "rrd".into(),
            rrd_path: "out/scan.rrd".into(),
            url: "rerun+http://127.0.0.1:9876/proxy".into(),
            frame_decimation: 8,
            frames: "preview".into(),
            ground_truth: true,
            epe_max_px: 0.2,
            sd_max_mm: 0.1,
            max_unpaired: 64,
            complete_timeout_s: 120.0,
            scans: 0,
            linger_s: 1.0,
            bag: String::new(),
        }
    }
}

impl NodeParams for BridgeParams {
    const NODE: &'static str = NODE;
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "sink", description: "where the recording goes: rrd (a file at rrd_path), connect (a running viewer at url), spawn (start the rerun viewer from PATH, then connect)", unit: "-", range: Range::Choice(&["rrd", "connect", "spawn"]) },
            ParamSpec { name: "rrd_path", description: "the .rrd file written with sink rrd (its folder is created; an existing file is replaced)", unit: "path", range: Range::Any },
            ParamSpec { name: "url", description: "viewer gRPC proxy address for sink connect (rerun --serve / the viewer's default)", unit: "-", range: Range::Any },
            ParamSpec { name: "frame_decimation", description: "log every Nth frame pair of a sweep (frame index divisible by N), 0 = none", unit: "1", range: Range::Num(0.0, 100000.0) },
            ParamSpec { name: "frames", description: "which frame topics to subscribe to: preview (left/image_preview, right/image_preview: every preview_decimation-th pair of stereo_capture, best effort, so a viewer never loads the pipeline) or raw (left/image_raw, right/image_raw: every pair, reliable)", unit: "-", range: Range::Choice(&["preview", "raw"]) },
            ParamSpec { name: "ground_truth", description: "when a scan has ground truth (on ground_truth/flow and ground_truth/mesh, or in a folder its START names: B.exr, mesh.ply), log EPE maps of both flows and the surface distance of the points", unit: "bool", range: Range::Any },
            ParamSpec { name: "epe_max_px", description: "end-point error drawn red in the EPE maps (as epe.png of linematch scan)", unit: "px", range: Range::Num(1e-6, 1000.0) },
            ParamSpec { name: "sd_max_mm", description: "surface distance drawn red in the SD map (as sd.png of linematch scan)", unit: "mm", range: Range::Num(1e-6, 1000.0) },
            ParamSpec { name: "max_unpaired", description: "frame images held while waiting for their frame_info", unit: "1", range: Range::Num(3.0, 65536.0) },
            ParamSpec { name: "complete_timeout_s", description: "after a scan's COMPLETE, how long to wait for its points and mesh before counting it done without them", unit: "s", range: Range::Num(0.0, 86400.0) },
            ParamSpec { name: "scans", description: "scans to log before exiting (done = COMPLETE, then points and mesh or the timeout), 0 = run until stopped", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "bag", description: "an MCAP bag of the scanner's topics to log instead of subscribing (offline, no DDS: the bag's messages in file order, its log time as the clock); empty = subscribe live", unit: "path", range: Range::Any },
            ParamSpec { name: "linger_s", description: "time to keep logging after the last scan before the recording is flushed and closed", unit: "s", range: Range::Num(0.0, 3600.0) },
        ];
        S
    }
}
