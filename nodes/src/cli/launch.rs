//! `linematch launch FILE`: the node launcher (`linematch_nodes::launch`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Args;

#[derive(Args, Debug)]
pub struct LaunchArgs {
    /// Launch file (`launch: - node: {pkg, exec, name, namespace, param, remap}`).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Parameter override for one node, NODE.NAME:=VALUE (e.g.
    /// `stereo_capture.scale:=0.25`), after the launch file's; repeatable.
    #[arg(short = 'p', long = "param", value_name = "NODE.NAME:=VALUE")]
    pub param: Vec<String>,
}

pub fn run(a: LaunchArgs) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))?;
    let code = linematch_nodes::launch::run(&a.file, &a.param, stop)?;
    if code != 0 {
        std::process::exit(code);
    }
    Ok(())
}
