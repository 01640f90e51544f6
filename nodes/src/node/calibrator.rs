//! The `calibrator` node's logic: board views from the cameras' topics
//! (`left/image_raw`, `right/image_raw`, mono8, paired by stamp) → the rig
//! calibration file that `linematch calibrate solve` writes (issue 15), with
//! progress on stderr and `/diagnostics`.
//!
//! As ROS's camera_calibration does, it samples a stream: a pair is taken when
//! both cameras see the board (detected to sub-pixel, sharp enough) and the board
//! has moved by `min_move_px` from every view taken so far (a board held still
//! is one view, not twenty). Taken pairs go to `output_dir` in the layout of
//! `linematch calibrate capture` (`left_NNN.png`, `right_NNN.png`,
//! `capture.yaml`, `board.yaml`), so a run can be solved again offline. After
//! `views` views, or at `timeout_s` with at least `min_views`, it solves and
//! writes `output_file` with its report and corners beside it; at the timeout
//! with fewer views (none, if no camera ever sent) it gives up, saying how many
//! it had. A pair that cannot be
//! used (not mono8, another size than the first, no board) is counted with its
//! reason, never an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use calib::capture::{image_names, write_manifest, Manifest, ProjectorSpec};
use calib::detect::{detect, DetectOptions, Detection};
use calib::Board;
use msgs::convert::image_to_gray;
use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};
use msgs::sensor_msgs::Image;
use scan::rig::{load_rig, Rig};
use serde::{Deserialize, Serialize};

use super::params::{NodeParams, ParamSpec, Range};
use super::{free_dir, stamp_key, Drops, NodeError};

const NODE: &str = "calibrator";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibratorParams {
    pub board: String,
    pub views: u32,
    pub min_views: u32,
    pub min_move_px: f64,
    pub max_blur_px: f64,
    pub min_corners: u32,
    pub rig_file: String,
    pub output_dir: String,
    pub output_file: String,
    pub timeout_s: f64,
    pub linger_s: f64,
}

impl Default for CalibratorParams {
    fn default() -> Self {
        CalibratorParams {
            board: String::new(),
            views: 15,
            min_views: 6,
            min_move_px: 20.0,
            max_blur_px: DetectOptions::default().max_edge_sigma_px,
            min_corners: calib::detect::DEFAULT_MIN_CORNERS as u32,
            rig_file: String::new(),
            output_dir: "calibration".into(),
            output_file: String::new(),
            timeout_s: 600.0,
            linger_s: 0.5,
        }
    }
}

impl NodeParams for CalibratorParams {
    const NODE: &'static str = NODE;
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "board", description: "board YAML (calib/boards/*.yaml: chessboard or charuco, squares, size in mm); empty = the 9×6 chessboard of 20 mm squares", unit: "path", range: Range::Any },
            ParamSpec { name: "views", description: "board views to collect before solving", unit: "1", range: Range::Num(3.0, 1000.0) },
            ParamSpec { name: "min_views", description: "at timeout_s: solve with at least this many views, else give up (exit 1) saying how many there were", unit: "1", range: Range::Num(3.0, 1000.0) },
            ParamSpec { name: "min_move_px", description: "a view is taken only when the board's corners moved by at least this (mean, left image) from every view taken so far", unit: "px", range: Range::Num(0.0, 10000.0) },
            ParamSpec { name: "max_blur_px", description: "views whose board edges are spread more than this (Gaussian σ) are not taken", unit: "px", range: Range::Num(0.1, 100.0) },
            ParamSpec { name: "min_corners", description: "least identified corners for a view of a charuco board (a chessboard view needs them all)", unit: "1", range: Range::Num(4.0, 100000.0) },
            ParamSpec { name: "rig_file", description: "nominal rig YAML for what the board does not calibrate (the lens data, the projector), as the solved file keeps them; empty = the built-in Table 1 rig scaled to the images' width", unit: "path", range: Range::Any },
            ParamSpec { name: "output_dir", description: "folder for the views taken (the layout of linematch calibrate capture, to solve again offline); an existing one is never overwritten: <output_dir>_2, … instead", unit: "path", range: Range::Any },
            ParamSpec { name: "output_file", description: "the calibrated rig YAML to write (its report and corners go beside it); empty = <output_dir>/est.yaml", unit: "path", range: Range::Any },
            ParamSpec { name: "timeout_s", description: "from the node's start: solve after this long with what was taken (at least min_views), else give up, also when no camera ever sent an image", unit: "s", range: Range::Num(1.0, 1e6) },
            ParamSpec { name: "linger_s", description: "time to keep running after the solve (diagnostics)", unit: "s", range: Range::Num(0.0, 3600.0) },
        ];
        S
    }
}

/// What the solve gave, for the log and `/diagnostics`.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    pub rig_file: PathBuf,
    pub views_used: usize,
    pub stereo_rms_px: f64,
    pub baseline_mm: f64,
    pub baseline_std_mm: f64,
}

/// How a calibration ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Solved(Solved),
    /// Gave up or the solve failed, saying why.
    Failed(String),
}

/// The calibrator's state.
pub struct Calibrator {
    pub params: CalibratorParams,
    board: Board,
    /// `rig_file`'s rig, loaded at start (`None`: Table 1 scaled to the images).
    nominal: Option<Rig>,
    detect: DetectOptions,
    /// The folder of the views (created at the first view taken).
    dir: PathBuf,
    /// Images waiting for their other camera's, by stamp: left, right.
    pending: BTreeMap<i64, (Option<Image>, Option<Image>)>,
    /// Each view taken, its left and right detections: the movement test looks
    /// at the left corners, the solve takes both (no second detection).
    taken: Vec<[Detection; 2]>,
    /// Image size of the first image (every other must match).
    size: Option<(u32, u32)>,
    /// The first tick or image: where `timeout_s` counts from.
    started: Option<Instant>,
    /// Why the latest pair was not taken.
    last_skip: Option<String>,
    skipped: u64,
    outcome: Option<Outcome>,
    pub drops: Drops,
}

impl Calibrator {
    pub fn new(params: CalibratorParams) -> Result<Calibrator, NodeError> {
        let board = if params.board.is_empty() {
            Board::standard()
        } else {
            calib::load_board(Path::new(&params.board))
                .map_err(|e| NodeError::param("board", e.to_string()))?
        };
        if params.min_views > params.views {
            return Err(NodeError::param(
                "min_views",
                format!("{} is more than views ({})", params.min_views, params.views),
            ));
        }
        if params.output_dir.is_empty() {
            return Err(NodeError::param(
                "output_dir",
                "a folder for the views is needed",
            ));
        }
        let nominal = (!params.rig_file.is_empty())
            .then(|| load_rig(Path::new(&params.rig_file)))
            .transpose()
            .map_err(|e| NodeError::param("rig_file", e.to_string()))?;
        let dir = free_dir(Path::new(&params.output_dir), NODE);
        Ok(Calibrator {
            nominal,
            detect: DetectOptions {
                max_edge_sigma_px: params.max_blur_px,
                min_corners: params.min_corners as usize,
            },
            params,
            board,
            dir,
            pending: BTreeMap::new(),
            taken: Vec::new(),
            size: None,
            started: None,
            last_skip: None,
            skipped: 0,
            outcome: None,
            drops: Drops::default(),
        })
    }

    /// The folder the views go to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Views taken so far.
    pub fn views_taken(&self) -> usize {
        self.taken.len()
    }

    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    pub fn finished(&self) -> bool {
        self.outcome.is_some()
    }

    pub fn on_left(&mut self, img: Image, now: Instant) {
        self.on_image(img, true, now);
    }

    pub fn on_right(&mut self, img: Image, now: Instant) {
        self.on_image(img, false, now);
    }

    fn on_image(&mut self, img: Image, left: bool, now: Instant) {
        if self.finished() {
            return;
        }
        self.started.get_or_insert(now);
        let key = stamp_key(&img.header.stamp);
        let e = self.pending.entry(key).or_default();
        if left {
            e.0 = Some(img);
        } else {
            e.1 = Some(img);
        }
        // Bounded: a camera whose partner is silent cannot fill the memory.
        while self.pending.len() > 8 {
            self.pending.pop_first();
            self.drops.drop(
                NODE,
                "unpaired image",
                "no image of the other camera with its stamp",
            );
        }
    }

    /// Considers the newest complete pair (older waiting pairs are dropped: the
    /// stream outruns detection, and the newest view is the one to take), then
    /// solves when there are enough views or the time is up. Returns whether a
    /// pair was considered.
    pub fn tick(&mut self, now: Instant) -> bool {
        if self.finished() {
            return false;
        }
        self.started.get_or_insert(now);
        let newest = self
            .pending
            .iter()
            .rev()
            .find(|(_, (l, r))| l.is_some() && r.is_some())
            .map(|(k, _)| *k);
        let mut considered = false;
        if let Some(k) = newest {
            // The newest complete pair, and every older one it supersedes.
            let newer = self.pending.split_off(&(k + 1));
            let mut older = std::mem::replace(&mut self.pending, newer);
            let pair = older.remove(&k);
            for _ in older {
                self.drops.drop(
                    NODE,
                    "superseded by a newer pair",
                    "the stream outran the board detection",
                );
            }
            if let Some((Some(l), Some(r))) = pair {
                considered = true;
                if let Err(why) = self.consider(&l, &r) {
                    self.skipped += 1;
                    self.last_skip = Some(why);
                }
            }
        }
        let enough = self.taken.len() >= self.params.views as usize;
        let late = self.started.is_some_and(|t| {
            now.duration_since(t) >= Duration::from_secs_f64(self.params.timeout_s)
        });
        if enough {
            self.solve();
        } else if late {
            if self.taken.len() >= self.params.min_views as usize {
                eprintln!(
                    "[{NODE}] timeout_s ({} s): solving with the {} views taken (of {})",
                    self.params.timeout_s,
                    self.taken.len(),
                    self.params.views
                );
                self.solve();
            } else {
                self.outcome = Some(Outcome::Failed(format!(
                    "gave up after timeout_s ({} s) with {} of the {} views needed at least \
                     (min_views){}",
                    self.params.timeout_s,
                    self.taken.len(),
                    self.params.min_views,
                    self.last_skip
                        .as_ref()
                        .map(|s| format!("; last pair not taken: {s}"))
                        .unwrap_or_default()
                )));
            }
        }
        considered
    }

    /// Takes the pair as a view, or says why not.
    fn consider(&mut self, l: &Image, r: &Image) -> Result<(), String> {
        let gray = |i: &Image| {
            if i.encoding != "mono8" {
                return Err(format!("encoding {}, not mono8", i.encoding));
            }
            image_to_gray(i).map_err(|e| e.to_string())
        };
        let (gl, gr) = (gray(l)?, gray(r)?);
        let size = (gl.width(), gl.height());
        if (gr.width(), gr.height()) != size {
            return Err(format!(
                "left {}×{} px, right {}×{} px",
                size.0,
                size.1,
                gr.width(),
                gr.height()
            ));
        }
        if let Some(s) = self.size {
            if s != size {
                return Err(format!(
                    "{}×{} px, the first images were {}×{} px",
                    size.0, size.1, s.0, s.1
                ));
            }
        }
        let dl = detect(&gl, &self.board, &self.detect).map_err(|e| format!("left: {e}"))?;
        // Before the right image's detection: a board held still costs one.
        if let Some(moved) = self.least_move_px(&dl) {
            if moved < self.params.min_move_px {
                return Err(format!(
                    "the board moved {moved:.1} px from a view taken (min_move_px {})",
                    self.params.min_move_px
                ));
            }
        }
        let dr = detect(&gr, &self.board, &self.detect).map_err(|e| format!("right: {e}"))?;
        let v = self.taken.len();
        let (ln, rn) = image_names(v);
        std::fs::create_dir_all(&self.dir)
            .and_then(|()| gl.save(self.dir.join(&ln)).map_err(std::io::Error::other))
            .and_then(|()| gr.save(self.dir.join(&rn)).map_err(std::io::Error::other))
            .map_err(|e| format!("writing view {v} to {}: {e}", self.dir.display()))?;
        self.size = Some(size);
        eprintln!(
            "[{NODE}] view {}/{} taken ({} corners left, {} right) → {}",
            self.taken.len() + 1,
            self.params.views,
            dl.corners_px.len(),
            dr.corners_px.len(),
            self.dir.join(&ln).display()
        );
        self.taken.push([dl, dr]);
        Ok(())
    }

    /// The smallest mean displacement of `d`'s corners from a view taken, over
    /// the corners both have (a view sharing none counts as moved far).
    fn least_move_px(&self, d: &Detection) -> Option<f64> {
        self.taken
            .iter()
            .map(|[t, _]| {
                let mut sum = 0.0;
                let mut n = 0usize;
                for (id, p) in d.corner_ids.iter().zip(&d.corners_px) {
                    let at = t.corner_ids.iter().position(|k| k == id);
                    if let Some(q) = at.map(|i| t.corners_px[i]) {
                        sum += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                        n += 1;
                    }
                }
                if n == 0 {
                    f64::INFINITY
                } else {
                    sum / n as f64
                }
            })
            .reduce(f64::min)
    }

    /// Writes the manifest, solves the views and writes the rig file.
    fn solve(&mut self) {
        let outcome = match self.try_solve() {
            Ok(s) => {
                eprintln!(
                    "[{NODE}] calibrated from {} views: stereo RMS {:.4} px, baseline {:.3} ± {:.3} mm; wrote {}",
                    s.views_used,
                    s.stereo_rms_px,
                    s.baseline_mm,
                    s.baseline_std_mm,
                    s.rig_file.display()
                );
                Outcome::Solved(s)
            }
            Err(e) => Outcome::Failed(e),
        };
        self.outcome = Some(outcome);
    }

    fn try_solve(&self) -> Result<Solved, String> {
        let Some((w, h)) = self.size else {
            return Err("no views taken".into());
        };
        let nominal = self.nominal.clone().unwrap_or_else(|| {
            let t = Rig::table1();
            t.scaled(w as f64 / t.left.width_px as f64)
        });
        if (nominal.left.width_px, nominal.left.height_px) != (w, h) {
            return Err(format!(
                "rig_file is for {}×{} px images, the cameras send {w}×{h} px",
                nominal.left.width_px, nominal.left.height_px
            ));
        }
        let manifest = Manifest {
            views: self.taken.len(),
            image_width_px: w,
            image_height_px: h,
            seed: 0,
            sim: scan::sim::SimParams::default(),
            optics: nominal.optics,
            projector: ProjectorSpec::from_camera(&nominal.projector),
        };
        write_manifest(&self.dir, &manifest, &self.board).map_err(|e| e.to_string())?;
        let opts = calib::solve::SolveOptions {
            detect: self.detect,
            ..calib::solve::SolveOptions::default()
        };
        // The views as they were detected when taken: the images written are
        // those, so `calibrate solve` on the folder detects the same.
        let detections = self
            .taken
            .iter()
            .map(|[l, r]| [Ok(l.clone()), Ok(r.clone())])
            .collect();
        let cal = calib::solve::solve_detections(
            &manifest,
            &self.board,
            detections,
            &opts,
            &|line| eprintln!("[{NODE}]   {line}"),
        )
        .map_err(|e| format!("solving {}: {e}", self.dir.display()))?;
        let rig_file = if self.params.output_file.is_empty() {
            self.dir.join("est.yaml")
        } else {
            PathBuf::from(&self.params.output_file)
        };
        cal.write(&rig_file)
            .map_err(|e| format!("writing {}: {e}", rig_file.display()))?;
        let r = &cal.report;
        Ok(Solved {
            rig_file,
            views_used: r.views_used,
            stereo_rms_px: r.rms.stereo_px,
            baseline_mm: r.baseline_mm.value,
            baseline_std_mm: r.baseline_mm.std,
        })
    }

    /// `/diagnostics`: progress while collecting, the result after.
    pub fn status(&self, name: &str) -> DiagnosticStatus {
        let mut values = vec![
            KeyValue::new(
                "views taken",
                format!("{}/{}", self.taken.len(), self.params.views),
            ),
            KeyValue::new("pairs not taken", self.skipped.to_string()),
            KeyValue::new("folder", self.dir.display().to_string()),
        ];
        if let Some(s) = &self.last_skip {
            values.push(KeyValue::new("last pair not taken", s.clone()));
        }
        if let Some(Outcome::Solved(s)) = &self.outcome {
            values.push(KeyValue::new(
                "stereo RMS px",
                format!("{:.4}", s.stereo_rms_px),
            ));
            values.push(KeyValue::new(
                "baseline mm",
                format!("{:.3} ± {:.3}", s.baseline_mm, s.baseline_std_mm),
            ));
        }
        let mut st = self.drops.status(name, values);
        let dropped = (st.level != DiagnosticStatus::OK).then(|| format!("; {}", st.message));
        st.message = match &self.outcome {
            None => format!(
                "collecting board views ({}/{}){}",
                self.taken.len(),
                self.params.views,
                dropped.unwrap_or_default()
            ),
            Some(Outcome::Solved(s)) => format!("calibrated: {}", s.rig_file.display()),
            Some(Outcome::Failed(e)) => {
                st.level = DiagnosticStatus::ERROR;
                e.clone()
            }
        };
        st
    }
}
