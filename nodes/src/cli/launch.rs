//! `linematch launch FILE`: the node launcher (`linematch_nodes::launch`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Args;

#[derive(Args, Debug)]
pub struct LaunchArgs {
    /// Launch file (`launch: - node: {pkg, exec, name, namespace, param, remap}`;
    /// `- lifecycle_node: {…, autostart: true}` for a managed node).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Parameter override for one node, NODE.NAME:=VALUE (e.g.
    /// `stereo_capture.scale:=0.25`), after the launch file's; repeatable.
    #[arg(short = 'p', long = "param", value_name = "NODE.NAME:=VALUE")]
    pub param: Vec<String>,
    /// Also start `rerun_bridge` (docs/rerun.md; build it with `cargo build --release
    /// -p linematch-rerun`): SINK `rrd` (the default: `<mesh_publisher output_dir, else
    /// out>/scan.rrd`), `connect` (a running viewer) or `spawn` (start the viewer).
    #[arg(long, value_name = "SINK", num_args = 0..=1, require_equals = true, default_missing_value = "rrd", value_parser = ["rrd", "connect", "spawn"])]
    pub rerun: Option<String>,
    /// Also start `bag_recorder`, recording everything the suite publishes to FILE
    /// (default `<mesh_publisher output_dir, else out>/scan.mcap`, replaced).
    #[arg(long, value_name = "FILE", num_args = 0..=1, require_equals = true, default_missing_value = "")]
    pub record: Option<String>,
    /// Longest wait, in all, for a `lifecycle_node` with `autostart: true` to
    /// answer on its lifecycle services and reach active (configure, then
    /// activate); past it the launch stops every node, saying what it gave up on.
    #[arg(long, value_name = "SECONDS", default_value_t = linematch_nodes::launch::autostart::DEFAULT_TIMEOUT_S)]
    pub autostart_timeout: f64,
}

pub fn run(a: LaunchArgs) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))?;
    let options = linematch_nodes::launch::LaunchOptions {
        rerun: a.rerun,
        record: a.record,
        autostart_timeout_s: Some(a.autostart_timeout),
        ..Default::default()
    };
    let code = linematch_nodes::launch::run_with(&a.file, &a.param, &options, stop)?;
    if code != 0 {
        std::process::exit(code);
    }
    Ok(())
}
