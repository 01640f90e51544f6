//! `--calibrated-rig EST.yaml` / `--calibrate-first N`, shared by `scan`,
//! `metrology` and `dataset generate`: render with the true rig (`--rig`), then
//! match and triangulate with a calibrated one, so every figure includes
//! calibration error as a real cell's would.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use scan::rig::Rig;

#[derive(Args, Debug, Clone, Default)]
pub struct CalibratedRigArgs {
    /// Match, triangulate and measure with this rig (e.g. from `linematch calibrate solve`)
    /// while the scene is rendered with --rig, the true one: the figures then include
    /// calibration error. Its image size must be the rendered one (calibrate at the same --scale).
    #[arg(long, value_name = "EST.yaml")]
    pub calibrated_rig: Option<PathBuf>,
    /// Calibrate first: render N views of the standard board with --rig (seed --seed),
    /// solve, and match and triangulate with that rig (OUT/calibration/: images, est.yaml,
    /// est.report.json).
    #[arg(long, value_name = "N", conflicts_with = "calibrated_rig")]
    pub calibrate_first: Option<usize>,
    /// The board --calibrate-first renders (YAML, as `linematch calibrate capture --board`);
    /// default: the 9×6 chessboard of 20 mm squares. calib/boards/charuco_9x6_30mm.yaml has
    /// markers, so that partly visible views count too.
    #[arg(long, value_name = "BOARD.yaml", requires = "calibrate_first")]
    pub calibration_board: Option<PathBuf>,
}

/// What [`CalibratedRigArgs::load_given`] read before any rendering.
#[derive(Debug, Clone)]
pub struct GivenCalibration {
    /// `--calibrated-rig`, checked against the true rig's image size.
    pub rig: Option<Rig>,
    /// The board `--calibrate-first` renders.
    pub board: calib::Board,
}

impl CalibratedRigArgs {
    /// Whether matching and triangulation use a rig other than the true one.
    pub fn is_calibrated(&self) -> bool {
        self.calibrated_rig.is_some() || self.calibrate_first.is_some()
    }

    /// `--calibrated-rig`, loaded and checked against the true rig's image size,
    /// and the board of `--calibrate-first`, loaded: before any rendering, so bad
    /// input fails at once. [`Self::resolve`] takes what this read.
    pub fn load_given(&self, truth: &Rig) -> anyhow::Result<GivenCalibration> {
        let board = self.board()?;
        let Some(p) = &self.calibrated_rig else {
            return Ok(GivenCalibration { rig: None, board });
        };
        let est = scan::rig::load_rig(p)
            .with_context(|| format!("loading the calibrated rig {}", p.display()))?;
        if let Some(why) = est.image_size_mismatch(truth) {
            return Err(scan::Error::Invalid {
                what: "--calibrated-rig".into(),
                reason: format!("{} is {why}: calibrate at the same --scale", p.display()),
            }
            .into());
        }
        Ok(GivenCalibration {
            rig: Some(est),
            board,
        })
    }

    /// The rig to match and triangulate with: the given one (from
    /// [`Self::load_given`]), or one calibrated now from `--calibrate-first` views
    /// of the given board rendered with `truth` into `dir` (images, est.yaml,
    /// est.report.json), or `None` (the true rig).
    pub fn resolve(
        &self,
        given: GivenCalibration,
        truth: &Rig,
        seed: u64,
        dir: &Path,
    ) -> anyhow::Result<Option<Rig>> {
        match (given.rig, self.calibrate_first) {
            (Some(est), _) => Ok(Some(est)),
            (None, Some(n)) => calibrate_first(truth, &given.board, n, seed, dir).map(Some),
            (None, None) => Ok(None),
        }
    }

    /// The board of `--calibrate-first`: `--calibration-board`, or the standard
    /// chessboard.
    fn board(&self) -> anyhow::Result<calib::Board> {
        match &self.calibration_board {
            Some(p) => calib::load_board(p)
                .with_context(|| format!("loading the calibration board {}", p.display())),
            None => Ok(calib::Board::standard()),
        }
    }

    /// One sentence for reports: which rig matched and triangulated.
    pub fn note(&self) -> String {
        match (&self.calibrated_rig, self.calibrate_first) {
            (Some(p), _) => format!(
                "Rendered with the true rig, matched and triangulated with the calibrated rig `{}`.",
                p.display()
            ),
            (None, Some(n)) => format!(
                "Rendered with the true rig, matched and triangulated with a rig calibrated from {n} \
                 simulated views of {} (`calibration/est.yaml`).",
                match &self.calibration_board {
                    Some(p) => format!("the board `{}`", p.display()),
                    None => "the standard chessboard".into(),
                }
            ),
            (None, None) => "Perfect rig: rendered, matched and triangulated with the same rig.".into(),
        }
    }
}

/// `--calibrate-first`: capture and solve a calibration with the true rig.
fn calibrate_first(
    rig: &Rig,
    board: &calib::Board,
    views: usize,
    seed: u64,
    dir: &Path,
) -> anyhow::Result<Rig> {
    if views < 3 {
        return Err(scan::Error::Invalid {
            what: "--calibrate-first".into(),
            reason: format!("needs at least 3 views (Zhang's method), got {views}"),
        }
        .into());
    }
    let poses = calib::working_volume_poses(board, views, seed, &calib::PoseRanges::default());
    let params = scan::sim::SimParams {
        supersample: 4,
        ..scan::sim::SimParams::default()
    };
    eprintln!("calibrating first: {views} board views…");
    calib::capture(rig, board, &poses, seed, &params, dir, &mut |_, _| {})
        .context("rendering the calibration views")?;
    let cal = calib::solve(dir, &calib::solve::SolveOptions::default(), &|l| {
        eprintln!("  {l}")
    })
    .context("solving the calibration")?;
    cal.write(&dir.join("est.yaml"))
        .context("writing the calibration")?;
    Ok(cal.rig)
}
