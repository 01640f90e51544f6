//! A scan's ground truth between the capture and the nodes that measure
//! (`mesh_publisher`; the rerun bridge): on topics (`ground_truth/flow`,
//! `ground_truth/mesh`, stamped with the scan's START stamp, reliable), or the
//! old way, a folder named in the START `ScanEvent.message`, which only works
//! where every node sees the same file system.
//!
//! The capture side ([`GroundTruthMode`], [`sim_messages`], [`folder_messages`])
//! makes the messages; the receiving side ([`GroundTruthBook`]) keeps them by
//! START stamp, bounded, until the scan's flow comes; [`for_scan`] takes the
//! topics' first and a named folder otherwise, and [`GroundTruth::load`]
//! gives what the metrics need from either.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use msgs::convert::{flow_to_image, image_to_flow};
use msgs::ground_truth::{marker_to_mesh, reference_mesh_to_marker};
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use msgs::visualization_msgs::Marker;
use scan::io::{read_flow_exr, FlowImage};
use scan::scene::{load_mesh, Mesh, Tracer};
use scan::sim::Scan;

use super::{bounded_insert, stamp_key, topics, Msg, NodeError, Out};

/// How `stereo_capture` hands a scan's ground truth on (parameter `ground_truth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroundTruthMode {
    /// On `ground_truth/flow` and `ground_truth/mesh` (any host).
    Topics,
    /// A folder named in the START event's message (a shared file system).
    Folder,
    /// Not at all.
    None,
}

impl GroundTruthMode {
    pub const CHOICES: &'static [&'static str] = &["topics", "folder", "none"];

    pub fn parse(s: &str) -> Result<GroundTruthMode, NodeError> {
        match s {
            "topics" => Ok(GroundTruthMode::Topics),
            "folder" => Ok(GroundTruthMode::Folder),
            "none" => Ok(GroundTruthMode::None),
            other => Err(NodeError::param(
                "ground_truth",
                format!("unknown mode `{other}` (topics, folder, none)"),
            )),
        }
    }
}

/// The two ground-truth messages: the true flow (`32FC2`) and the reference
/// surface (TRIANGLE_LIST), both under `header` (the scan's START stamp, the
/// left optical frame: the flow's pixel grid and the mesh's frame).
pub fn messages(flow: &FlowImage, mesh: &Mesh, header: Header) -> Result<Vec<Out>, NodeError> {
    Ok(vec![
        Out::new(
            topics::GT_FLOW,
            Msg::Image(flow_to_image(flow, header.clone())?),
        ),
        Out::new(
            topics::GT_MESH,
            Msg::Marker(reference_mesh_to_marker(mesh, header)),
        ),
    ])
}

/// A simulated scan's ground truth as messages: the flow B and the mesh in the
/// left camera's frame, as the sample folder's `B.exr` and `mesh.ply` hold them.
pub fn sim_messages(scan: &Scan, header: Header) -> Result<Vec<Out>, NodeError> {
    let gt = &scan.ground_truth;
    let flow = FlowImage {
        width: gt.width,
        height: gt.height,
        data: gt.flow_px.clone(),
    };
    messages(&flow, &scan.mesh_left, header)
}

/// A sample folder's ground truth (`B.exr`, `mesh.ply`) as messages; nothing
/// when the folder lacks either.
pub fn folder_messages(dir: &Path, header: Header) -> Result<Vec<Out>, NodeError> {
    if !has_folder_truth(dir) {
        return Ok(Vec::new());
    }
    let flow = read_flow_exr(&dir.join("B.exr"))?;
    let mesh = load_mesh(&dir.join("mesh.ply"), 1.0)?;
    messages(&flow, &mesh, header)
}

/// Whether `dir` holds a sample's ground truth (`B.exr` and `mesh.ply`).
pub fn has_folder_truth(dir: &Path) -> bool {
    dir.join("B.exr").is_file() && dir.join("mesh.ply").is_file()
}

/// Where one scan's ground truth is.
#[derive(Clone, Debug)]
pub enum GroundTruth {
    /// A sample folder named by the START event.
    Folder(PathBuf),
    /// Received on the ground-truth topics.
    Topics { flow: FlowImage, mesh: Mesh },
}

impl GroundTruth {
    /// The true flow and the reference surface to measure against.
    pub fn load(self) -> scan::Result<(FlowImage, Tracer)> {
        match self {
            GroundTruth::Folder(dir) => Ok((
                read_flow_exr(&dir.join("B.exr"))?,
                Tracer::new(&load_mesh(&dir.join("mesh.ply"), 1.0)?)?,
            )),
            GroundTruth::Topics { flow, mesh } => Ok((flow, Tracer::new(&mesh)?)),
        }
    }

    /// Where it came from, for logs and reports.
    pub fn source(&self) -> String {
        match self {
            GroundTruth::Folder(d) => format!("folder {}", d.display()),
            GroundTruth::Topics { .. } => "topics".to_string(),
        }
    }
}

/// Scans' ground truth received on the topics, by START stamp, bounded to
/// [`GroundTruthBook::CAP`] scans (the oldest go first).
#[derive(Debug, Default)]
pub struct GroundTruthBook {
    scans: BTreeMap<i64, (Option<FlowImage>, Option<Mesh>)>,
}

impl GroundTruthBook {
    /// Scans held at most (a full-size flow is 11 MB).
    pub const CAP: usize = 4;

    /// A `ground_truth/flow` message.
    pub fn on_flow(&mut self, img: &Image) -> Result<(), msgs::ConvertError> {
        let flow = image_to_flow(img)?;
        self.entry(stamp_key(&img.header.stamp)).0 = Some(flow);
        Ok(())
    }

    /// A `ground_truth/mesh` message.
    pub fn on_mesh(&mut self, m: &Marker) -> Result<(), msgs::ConvertError> {
        let mesh = marker_to_mesh(m)?;
        self.entry(stamp_key(&m.header.stamp)).1 = Some(mesh);
        Ok(())
    }

    fn entry(&mut self, key: i64) -> &mut (Option<FlowImage>, Option<Mesh>) {
        if !self.scans.contains_key(&key) {
            bounded_insert(&mut self.scans, key, (None, None), Self::CAP);
        }
        self.scans.entry(key).or_default()
    }

    /// The scan's ground truth when both parts came (removed either way).
    pub fn take(&mut self, key: i64) -> Option<GroundTruth> {
        match self.scans.remove(&key)? {
            (Some(flow), Some(mesh)) => Some(GroundTruth::Topics { flow, mesh }),
            _ => None,
        }
    }

    /// Forgets a scan (it ended without a mesh).
    pub fn remove(&mut self, key: i64) {
        self.scans.remove(&key);
    }

    /// Scans held.
    pub fn len(&self) -> usize {
        self.scans.len()
    }

    pub fn is_empty(&self) -> bool {
        self.scans.is_empty()
    }
}

/// The ground truth of the scan keyed `key` (its START stamp): what came on the
/// topics under its stamp, else the folder its START `message` names when that
/// holds `B.exr` and `mesh.ply`.
pub fn for_scan(book: &mut GroundTruthBook, key: i64, message: &str) -> Option<GroundTruth> {
    if let Some(gt) = book.take(key) {
        return Some(gt);
    }
    let dir = Path::new(message);
    (!message.is_empty() && has_folder_truth(dir)).then(|| GroundTruth::Folder(dir.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::builtin_interfaces::Time;
    use nalgebra::Point3;

    fn mesh() -> Mesh {
        Mesh {
            vertices_m: vec![
                Point3::new(0.0, 0.0, 0.7),
                Point3::new(0.1, 0.0, 0.7),
                Point3::new(0.0, 0.1, 0.7),
            ],
            triangles: vec![[0, 1, 2]],
            uvs: None,
        }
    }

    fn flow() -> FlowImage {
        FlowImage {
            width: 2,
            height: 1,
            data: vec![[1.5, 0.0], [f32::NAN, f32::NAN]],
        }
    }

    fn header(ns: i64) -> Header {
        Header::new(Time::from_nanos(ns), "scanner_left_optical")
    }

    fn feed(book: &mut GroundTruthBook, outs: &[Out]) {
        for o in outs {
            match (&o.topic, &o.msg) {
                (&topics::GT_FLOW, Msg::Image(i)) => book.on_flow(i).unwrap(),
                (&topics::GT_MESH, Msg::Marker(m)) => book.on_mesh(m).unwrap(),
                _ => panic!("unexpected {}", o.topic),
            }
        }
    }

    #[test]
    fn ground_truth_on_topics_is_kept_by_start_stamp_until_taken() {
        let mut book = GroundTruthBook::default();
        feed(&mut book, &messages(&flow(), &mesh(), header(10)).unwrap());
        feed(&mut book, &messages(&flow(), &mesh(), header(20)).unwrap());
        assert_eq!(book.len(), 2);
        let Some(GroundTruth::Topics { flow: f, mesh: m }) = book.take(10) else {
            panic!("no ground truth for stamp 10");
        };
        assert_eq!((f.width, f.data[0]), (2, [1.5, 0.0]));
        assert!(f.data[1][0].is_nan());
        assert_eq!((m.vertices_m.len(), m.triangles.len()), (3, 1));
        assert!(book.take(10).is_none(), "taken once");
        assert_eq!(book.len(), 1);
    }

    #[test]
    fn half_a_ground_truth_is_none_and_the_book_stays_bounded() {
        let mut book = GroundTruthBook::default();
        let outs = messages(&flow(), &mesh(), header(5)).unwrap();
        feed(&mut book, &outs[..1]);
        assert!(book.take(5).is_none(), "no mesh came");
        for k in 0..10 {
            feed(&mut book, &messages(&flow(), &mesh(), header(100 + k)).unwrap());
        }
        assert_eq!(book.len(), GroundTruthBook::CAP);
        assert!(book.take(100).is_none(), "the oldest went first");
        assert!(book.take(109).is_some());
    }

    #[test]
    fn the_topics_come_first_and_a_folder_with_truth_is_the_fallback() {
        let mut book = GroundTruthBook::default();
        let dir = tempfile::tempdir().unwrap();
        let named = dir.path().display().to_string();
        assert!(for_scan(&mut book, 7, &named).is_none(), "an empty folder");
        std::fs::write(dir.path().join("B.exr"), b"").unwrap();
        std::fs::write(dir.path().join("mesh.ply"), b"").unwrap();
        assert!(matches!(for_scan(&mut book, 7, &named), Some(GroundTruth::Folder(_))));
        feed(&mut book, &messages(&flow(), &mesh(), header(7)).unwrap());
        assert!(matches!(
            for_scan(&mut book, 7, &named),
            Some(GroundTruth::Topics { .. })
        ));
        assert!(for_scan(&mut book, 8, "").is_none());
    }

    #[test]
    fn the_mode_parses_its_three_choices() {
        assert_eq!(GroundTruthMode::parse("topics").unwrap(), GroundTruthMode::Topics);
        assert_eq!(GroundTruthMode::parse("folder").unwrap(), GroundTruthMode::Folder);
        assert_eq!(GroundTruthMode::parse("none").unwrap(), GroundTruthMode::None);
        assert!(GroundTruthMode::parse("file").is_err());
    }
}
