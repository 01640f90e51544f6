//! Where the recording goes (file, viewer) and the layout it opens with.

use std::path::PathBuf;

use crate::rr::{self, RecordingStream};
use linematch_nodes::node::NodeError;

use crate::{paths, BridgeParams};

pub(crate) fn rerun_err(what: &str, e: impl std::fmt::Display) -> NodeError {
    NodeError::other(what, e.to_string())
}

/// The viewer layout (blueprint) the recording comes with, activated when it is
/// opened: the rig, points and mesh in 3D beside the scan events; the raw frames
/// and textures; the flows and their maps; the time series. (Sent as the default
/// only, the web viewer kept its own heuristic layout.)
pub fn default_blueprint() -> rr::blueprint::Blueprint {
    use rr::blueprint::{
        Blueprint, ContainerLike, Horizontal, Spatial2DView, Spatial3DView, Tabs, TextLogView,
        TimeSeriesView, Vertical,
    };
    let image =
        |name: &str, path: &str| ContainerLike::from(Spatial2DView::new(name).with_origin(path));
    let flows = ["rough", "refined"]
        .iter()
        .flat_map(|k| {
            [("color", "flow"), ("epe", "EPE"), ("magnitude", "|flow|")]
                .map(|(s, label)| image(&format!("{label} {k}"), &paths::flow(k, s)))
        })
        .chain([image("surface distance", paths::POINTS_SD)]);
    let view3d = Spatial3DView::new("rig, points, mesh")
        .with_origin("/")
        .with_contents([
            "+ world/**",
            &format!("+ {}", paths::POINTS),
            &format!("+ {}", paths::MESH),
            &format!("+ {}", paths::DEVIATION),
        ]);
    Blueprint::new(Horizontal::new([
        ContainerLike::from(
            Vertical::new([
                view3d.into(),
                TextLogView::new("scan events")
                    .with_origin(paths::SCAN_EVENTS)
                    .into(),
                TextLogView::new("verdict")
                    .with_origin(paths::VERDICT)
                    .into(),
            ])
            .with_row_shares([3.0, 1.0]),
        ),
        ContainerLike::from(Vertical::new([
            Tabs::new([
                image("left frame", paths::LEFT_IMAGE),
                image("right frame", paths::RIGHT_IMAGE),
            ])
            .into(),
            Tabs::new([
                image("left texture", paths::LEFT_TEXTURE),
                image("right texture", paths::RIGHT_TEXTURE),
            ])
            .into(),
        ])),
        ContainerLike::from(Vertical::new([
            Tabs::new(flows).into(),
            Tabs::new([
                TimeSeriesView::new("metrics")
                    .with_origin("scanner/metrics")
                    .into(),
                TimeSeriesView::new("projector column")
                    .with_origin(paths::PROJECTOR_COLUMN)
                    .into(),
            ])
            .into(),
        ])),
    ]))
}

/// Opens the recording the parameters name (`sink`: rrd, connect, spawn), with
/// [`default_blueprint`] active.
pub fn open_recording(p: &BridgeParams) -> Result<RecordingStream, NodeError> {
    let builder = rr::RecordingStreamBuilder::new("linematch").with_blueprint(default_blueprint());
    match p.sink.as_str() {
        "rrd" => {
            let path = PathBuf::from(&p.rrd_path);
            if p.rrd_path.is_empty() {
                return Err(NodeError::param("rrd_path", "is empty (sink rrd needs a file)"));
            }
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| NodeError::param("rrd_path", format!("cannot create {}: {e}", dir.display())))?;
            }
            builder.save(&path).map_err(|e| NodeError::param("rrd_path", format!("cannot write {}: {e}", path.display())))
        }
        "connect" => builder.connect_grpc_opts(p.url.clone()).map_err(|e| NodeError::param("url", format!("`{}`: {e}", p.url))),
        "spawn" => builder.spawn().map_err(|e| {
            rerun_err(
                "sink spawn",
                format!("cannot start the rerun viewer ({e}); install it with `pip install rerun-sdk==0.36.3` (puts `rerun` on PATH), or use sink rrd and open the file later"),
            )
        }),
        other => Err(NodeError::param("sink", format!("unknown sink `{other}` (rrd, connect, spawn)"))),
    }
}
