//! Which per-scan products a recording holds: the recorder's way of knowing that
//! a scan is recorded whole, or of saying what it missed.
//!
//! A scan's products (`flow/rough`, `flow/refined`, `points`, `mesh_marker`)
//! carry the scan's START stamp in their header; `shape_msgs/Mesh` has no header,
//! so meshes are counted, one per published scan. A scan ends on `scan_events`
//! with COMPLETE (the capture's, or `line_matcher`'s for a scan it ended early) or
//! with an ABORT stamped with its START stamp (`line_matcher`'s: no products
//! follow); a scan (an id and its START stamp) is counted once. A capture's own ABORT (a canceled goal, stamped
//! when it stopped) ends the scan without counting it, as everywhere in the suite.
//!
//! Per-frame topics ([`FrameTopic`]: the raw images, camera_info and
//! frame_info) are counted too: each message belongs to the scan with the
//! latest START stamp at or before its header stamp, and a scan that ended with
//! a COMPLETE announcing `frame_count` pairs and has fewer of one of them is
//! short of frames ([`Missing::frames`]). A reader that cannot keep up (an
//! outside recorder taking 120 fps frames from the container) loses frames the
//! writers' keep-last histories overwrote; the account says how many.
//!
//! ```
//! use linematch_nodes::node::scan_ledger::{Product, ScanLedger};
//! let mut l = ScanLedger::new(vec![Product::Points]);
//! l.on_start("scan_0000", 5);
//! l.on_complete("scan_0000", 1_000);
//! assert_eq!(l.missing().len(), 1);
//! l.on_product(Product::Points, Some(5));
//! assert!(l.missing().is_empty());
//! assert_eq!(l.scans_ended(), 1);
//! ```

use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// A per-scan product topic the recorder expects for each published scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Product {
    FlowRough,
    FlowRefined,
    Points,
    Mesh,
    MeshMarker,
}

impl Product {
    /// The product a topic name (relative suffix of the suite's topics) carries.
    pub fn of_topic(name: &str) -> Option<Product> {
        use super::topics as t;
        let is = |suffix: &str| name == suffix || name.ends_with(&format!("/{suffix}"));
        if is(t::FLOW_ROUGH) {
            Some(Product::FlowRough)
        } else if is(t::FLOW_REFINED) {
            Some(Product::FlowRefined)
        } else if is(t::POINTS) {
            Some(Product::Points)
        } else if is(t::MESH_MARKER) {
            Some(Product::MeshMarker)
        } else if is(t::MESH) {
            Some(Product::Mesh)
        } else {
            None
        }
    }

    pub fn topic(self) -> &'static str {
        use super::topics as t;
        match self {
            Product::FlowRough => t::FLOW_ROUGH,
            Product::FlowRefined => t::FLOW_REFINED,
            Product::Points => t::POINTS,
            Product::Mesh => t::MESH,
            Product::MeshMarker => t::MESH_MARKER,
        }
    }
}

/// A per-frame topic: one message per frame pair of a scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum FrameTopic {
    LeftImage,
    RightImage,
    LeftInfo,
    RightInfo,
    FrameInfo,
}

impl FrameTopic {
    /// The per-frame topic a topic name (relative suffix of the suite's topics) is.
    pub fn of_topic(name: &str) -> Option<FrameTopic> {
        [
            FrameTopic::LeftImage,
            FrameTopic::RightImage,
            FrameTopic::LeftInfo,
            FrameTopic::RightInfo,
            FrameTopic::FrameInfo,
        ]
        .into_iter()
        .find(|f| {
            let suffix = f.topic();
            name == suffix || name.ends_with(&format!("/{suffix}"))
        })
    }

    pub fn topic(self) -> &'static str {
        use super::topics as t;
        match self {
            FrameTopic::LeftImage => t::LEFT_IMAGE,
            FrameTopic::RightImage => t::RIGHT_IMAGE,
            FrameTopic::LeftInfo => t::LEFT_INFO,
            FrameTopic::RightInfo => t::RIGHT_INFO,
            FrameTopic::FrameInfo => t::FRAME_INFO,
        }
    }
}

/// A per-frame topic of a scan with fewer messages than the scan's pairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FramesShort {
    pub topic: FrameTopic,
    /// Messages recorded.
    pub got: u64,
    /// Frame pairs the scan's COMPLETE announced.
    pub of: u64,
}

/// An ended scan and whether its products must follow.
#[derive(Clone, Debug)]
struct Ended {
    id: String,
    /// START stamp (ns), when the START was seen.
    start_ns: Option<i64>,
    /// When the end was seen (the caller's clock, ns).
    ended_at_ns: u64,
    /// Aborted by the matcher: no products follow.
    aborted: bool,
}

/// A scan whose products, or some of whose frames, did not all arrive.
#[derive(Clone, Debug, PartialEq)]
pub struct Missing {
    pub scan_id: String,
    pub products: Vec<Product>,
    /// Per-frame topics with fewer messages than the scan's frame pairs.
    pub frames: Vec<FramesShort>,
}

impl std::fmt::Display for Missing {
    /// `scan_0000: no points, mesh_marker; left/image_raw 407 of 640`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if !self.products.is_empty() {
            let names: Vec<&str> = self.products.iter().map(|p| p.topic()).collect();
            parts.push(format!("no {}", names.join(", ")));
        }
        parts.extend(
            self.frames
                .iter()
                .map(|s| format!("{} {} of {}", s.topic.topic(), s.got, s.of)),
        );
        write!(f, "{}: {}", self.scan_id, parts.join("; "))
    }
}

/// The per-scan bookkeeping (pure: time is passed in).
#[derive(Debug, Default)]
pub struct ScanLedger {
    expected: Vec<Product>,
    /// START stamp of each started scan id (bounded).
    starts: BTreeMap<String, i64>,
    start_order: VecDeque<String>,
    /// Products seen by START stamp (bounded).
    seen: BTreeMap<i64, BTreeSet<Product>>,
    meshes: u64,
    ended: Vec<Ended>,
    /// The per-frame topics being recorded.
    frame_topics: Vec<FrameTopic>,
    /// START stamps, for attributing a frame to its scan (bounded).
    start_stamps: BTreeSet<i64>,
    /// Per-frame messages by START stamp (bounded).
    frames: BTreeMap<i64, BTreeMap<FrameTopic, u64>>,
    /// Frame pairs announced by the scan's COMPLETE, by START stamp.
    announced: BTreeMap<i64, u64>,
}

const KEEP: usize = 1024;

impl ScanLedger {
    /// `expected`: the product topics being recorded.
    pub fn new(expected: Vec<Product>) -> ScanLedger {
        ScanLedger {
            expected,
            ..ScanLedger::default()
        }
    }

    /// Counts the per-frame topics `topics` too (those being recorded).
    pub fn with_frames(mut self, topics: Vec<FrameTopic>) -> ScanLedger {
        self.frame_topics = topics;
        self
    }

    pub fn on_start(&mut self, id: &str, stamp_ns: i64) {
        if self.starts.insert(id.to_string(), stamp_ns).is_none() {
            self.start_order.push_back(id.to_string());
        }
        self.start_stamps.insert(stamp_ns);
        while self.start_order.len() > KEEP {
            if let Some(old) = self.start_order.pop_front() {
                self.starts.remove(&old);
            }
        }
        while self.start_stamps.len() > KEEP {
            self.start_stamps.pop_first();
        }
    }

    /// A per-frame message; `stamp_ns` its header stamp. Counted for the scan
    /// with the latest START stamp at or before it (none: not counted).
    pub fn on_frame(&mut self, topic: FrameTopic, stamp_ns: Option<i64>) {
        let Some(start) = stamp_ns.and_then(|s| self.start_stamps.range(..=s).next_back()) else {
            return;
        };
        *self
            .frames
            .entry(*start)
            .or_default()
            .entry(topic)
            .or_default() += 1;
        while self.frames.len() > KEEP {
            self.frames.pop_first();
        }
    }

    /// A COMPLETE of scan `id` announcing `frame_count` pairs (the capture's:
    /// every pair it published; the largest count heard is kept).
    pub fn on_frames_announced(&mut self, id: &str, frame_count: u32) {
        if let Some(start) = self.starts.get(id) {
            let n = self.announced.entry(*start).or_default();
            *n = (*n).max(u64::from(frame_count));
        }
        while self.announced.len() > KEEP {
            self.announced.pop_first();
        }
    }

    /// Whether the scan `id` of its latest START has ended (an id used again by
    /// a restarted capture is a new scan: a new START stamp).
    fn already_ended(&self, id: &str) -> bool {
        let start = self.starts.get(id).copied();
        self.ended.iter().any(|e| e.id == id && e.start_ns == start)
    }

    pub fn on_complete(&mut self, id: &str, now_ns: u64) {
        if !self.already_ended(id) {
            self.ended.push(Ended {
                id: id.to_string(),
                start_ns: self.starts.get(id).copied(),
                ended_at_ns: now_ns,
                aborted: false,
            });
        }
    }

    /// An ABORT: ends (and counts) the scan only when stamped with its START stamp.
    pub fn on_abort(&mut self, id: &str, stamp_ns: i64, now_ns: u64) {
        if self.starts.get(id) == Some(&stamp_ns) && !self.already_ended(id) {
            self.ended.push(Ended {
                id: id.to_string(),
                start_ns: Some(stamp_ns),
                ended_at_ns: now_ns,
                aborted: true,
            });
        }
    }

    /// A product message; `stamp_ns` its header stamp (None for `Mesh`).
    pub fn on_product(&mut self, product: Product, stamp_ns: Option<i64>) {
        match (product, stamp_ns) {
            (Product::Mesh, _) => self.meshes += 1,
            (p, Some(s)) => {
                self.seen.entry(s).or_default().insert(p);
                while self.seen.len() > KEEP {
                    self.seen.pop_first();
                }
            }
            (_, None) => {}
        }
    }

    /// Scans ended (each id once).
    pub fn scans_ended(&self) -> u32 {
        self.ended.len() as u32
    }

    /// Scans ended by the matcher's ABORT.
    pub fn scans_aborted(&self) -> u32 {
        self.ended.iter().filter(|e| e.aborted).count() as u32
    }

    /// The ended scans still lacking a product, or short of frames.
    pub fn missing(&self) -> Vec<Missing> {
        let mut out = Vec::new();
        let mut published = 0u64;
        for e in &self.ended {
            if e.aborted {
                continue;
            }
            published += 1;
            let seen = e.start_ns.and_then(|s| self.seen.get(&s));
            let products: Vec<Product> = self
                .expected
                .iter()
                .copied()
                .filter(|p| match p {
                    Product::Mesh => self.meshes < published,
                    p => !seen.is_some_and(|s| s.contains(p)),
                })
                .collect();
            let frames = self.frames_short(e.start_ns);
            if !products.is_empty() || !frames.is_empty() {
                out.push(Missing {
                    scan_id: e.id.clone(),
                    products,
                    frames,
                });
            }
        }
        out
    }

    /// The per-frame topics of the scan started at `start_ns` with fewer
    /// messages than its COMPLETE announced pairs (none when no count was heard).
    fn frames_short(&self, start_ns: Option<i64>) -> Vec<FramesShort> {
        let Some(start) = start_ns else {
            return Vec::new();
        };
        let of = self.announced.get(&start).copied().unwrap_or(0);
        if of == 0 {
            return Vec::new();
        }
        let counts = self.frames.get(&start);
        self.frame_topics
            .iter()
            .map(|&topic| FramesShort {
                topic,
                got: counts.and_then(|c| c.get(&topic)).copied().unwrap_or(0),
                of,
            })
            .filter(|s| s.got < s.of)
            .collect()
    }

    /// The ended scans' ids, in the order they ended.
    pub fn ended_ids(&self) -> Vec<String> {
        self.ended.iter().map(|e| e.id.clone()).collect()
    }

    /// When the last scan ended (the caller's clock, ns).
    pub fn last_end_ns(&self) -> Option<u64> {
        self.ended.iter().map(|e| e.ended_at_ns).max()
    }
}

/// The header stamp (ns) at the start of a CDR payload (encapsulation header,
/// then `builtin_interfaces/Time`: int32 sec, uint32 nanosec) of a message whose
/// first field is a `std_msgs/Header`. Little- and big-endian CDR.
///
/// ```
/// use linematch_nodes::node::scan_ledger::header_stamp_ns;
/// let mut cdr = vec![0, 1, 0, 0];
/// cdr.extend(2i32.to_le_bytes());
/// cdr.extend(5u32.to_le_bytes());
/// assert_eq!(header_stamp_ns(&cdr), Some(2_000_000_005));
/// ```
pub fn header_stamp_ns(cdr: &[u8]) -> Option<i64> {
    let b = cdr.get(0..12)?;
    let le = match b[1] {
        1 | 3 => true,
        0 | 2 => false,
        _ => return None,
    };
    let word = |i: usize| -> [u8; 4] { [b[i], b[i + 1], b[i + 2], b[i + 3]] };
    let (sec, nsec) = if le {
        (i32::from_le_bytes(word(4)), u32::from_le_bytes(word(8)))
    } else {
        (i32::from_be_bytes(word(4)), u32::from_be_bytes(word(8)))
    };
    Some(i64::from(sec) * 1_000_000_000 + i64::from(nsec))
}
