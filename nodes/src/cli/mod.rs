//! Argument definitions and dispatch.

mod bag;
mod bench;
mod bench_detection;
mod bench_inspect;
mod bench_products;
mod bench_record;
mod bench_suite;
mod bench_transport;
mod bench_uncertainty;
mod calibrate;
mod calibrated_rig;
mod common;
mod dataset;
mod eval;
mod hand_eye;
mod inspect;
mod launch;
mod matchcmd;
mod metrology;
mod metrology_dir;
mod refine;
mod request;
mod scan;
mod sim;
mod spc;

use clap::{Parser, Subcommand};

/// LineMatch: stereo structured-light scanning (simulator, matching, refinement, meshing).
#[derive(Parser, Debug)]
#[command(name = "linematch", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render one simulated scan (textures, ground truth, optional frames) into a sample folder.
    Sim(sim::SimArgs),
    /// Simulate, match, reconstruct and measure one object (writes a report and pictures).
    Scan(scan::ScanArgs),
    /// Match frame sequences stored in a sample folder (frames/*.png) into rough flow and meshes.
    Match(matchcmd::MatchArgs),
    /// Refine a sample folder's rough flow with a LineMatchGAN model (ONNX).
    Refine(refine::RefineArgs),
    /// Evaluate rough, classically filtered and refined flow of a dataset split (the paper's Table 2).
    Eval(eval::EvalArgs),
    /// VDI/VDE 2634-2 on virtual artefacts (sphere PF/PS, ball bar SD, plane F), rough and refined; or --scan-dir.
    Metrology(metrology::MetrologyArgs),
    /// Inspect a scan against the part's CAD: align, deviations, defects, coverage, verdict (pass/fail/uncertain).
    Inspect(inspect::InspectArgs),
    /// Statistical process control over the results database: per feature n, mean, sigma, Cp/Cpk, yield, I-MR chart PNG.
    Spc(spc::SpcArgs),
    /// Start the ROS 2 nodes of a launch file (config/launch/demo.yaml) as processes.
    Launch(launch::LaunchArgs),
    /// Record the suite's topics into an MCAP bag (runs the bag_recorder node; FILE = its output).
    Record(bag::NodeRunArgs),
    /// Play an MCAP bag onto its topics (runs the bag_player node; FILE = the bag).
    Play(bag::NodeRunArgs),
    /// Start a scan on a running stereo_capture (start: trigger): the ~/scan action or ~/capture.
    Request {
        #[command(subcommand)]
        command: request::RequestCommand,
    },
    /// MCAP bag tools: info, recover.
    Bag {
        #[command(subcommand)]
        command: bag::BagCommand,
    },
    /// Dataset tools.
    Dataset {
        #[command(subcommand)]
        command: dataset::DatasetCommand,
    },
    /// Print the default rig calibration (the paper's Table 1) as YAML.
    Rig(common::RigArgs),
    /// Rig calibration from board images: capture (render views), solve (detect, bundle-adjust).
    Calibrate {
        #[command(subcommand)]
        command: calibrate::CalibrateCommand,
    },
    /// Benchmarks that print figures (never timed assertions).
    Bench {
        #[command(subcommand)]
        command: bench::BenchCommand,
    },
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Sim(a) => sim::run(a),
        Command::Scan(a) => scan::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Spc(a) => spc::run(a),
        Command::Metrology(a) => metrology::run(a),
        Command::Match(a) => matchcmd::run(a),
        Command::Refine(a) => refine::run(a),
        Command::Launch(a) => launch::run(a),
        Command::Record(a) => bag::run_node("bag_recorder", "output", a),
        Command::Play(a) => bag::run_node("bag_player", "bag", a),
        Command::Request { command } => request::run(command),
        Command::Bag { command } => bag::run(command),
        Command::Dataset { command } => dataset::run(command),
        Command::Rig(a) => common::print_rig(a),
        Command::Calibrate { command } => calibrate::run(command),
        Command::Bench { command } => bench::run(command),
    }
}
