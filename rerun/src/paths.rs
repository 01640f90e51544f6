//! Entity paths of the recording (see `docs/rerun.md`).

pub const WORLD: &str = "world";
pub const LEFT_CAMERA: &str = "world/left_camera";
pub const RIGHT_CAMERA: &str = "world/right_camera";
pub const PROJECTOR: &str = "world/projector";
pub const LEFT_IMAGE: &str = "scanner/left/image_raw";
pub const RIGHT_IMAGE: &str = "scanner/right/image_raw";
pub const LEFT_TEXTURE: &str = "scanner/left/texture";
pub const RIGHT_TEXTURE: &str = "scanner/right/texture";
pub const PROJECTOR_COLUMN: &str = "scanner/frame_info/projector_column";
pub const SCAN_EVENTS: &str = "scanner/scan_events";
pub const POINTS: &str = "scanner/points";
pub const POINTS_SD: &str = "scanner/points/sd";
pub const MESH: &str = "scanner/mesh";
pub const SD_MEAN: &str = "scanner/metrics/sd_mean_mm";
pub const DEVIATION: &str = "scanner/inspection/deviation";
pub const VERDICT: &str = "scanner/inspection/verdict";
/// `scanner/flow/<rough|refined>/<suffix>`.
pub fn flow(kind: &str, suffix: &str) -> String {
    format!("scanner/flow/{kind}/{suffix}")
}
/// `scanner/metrics/<name>/<rough|refined>`.
pub fn metric(name: &str, kind: &str) -> String {
    format!("scanner/metrics/{name}/{kind}")
}
