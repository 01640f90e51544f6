//! [`BagInfo`]: what `linematch bag info` prints.

use std::fmt;

use serde::Serialize;

use crate::Bag;

/// One topic's line of the summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopicInfo {
    pub topic: String,
    pub type_name: String,
    pub count: u64,
    pub serialization_format: String,
    /// The channel's `topic_type_hash` (RIHS01, REP 2011), when the bag has one
    /// (ours always; rosbag2 since Jazzy).
    pub type_hash: Option<String>,
    /// Why its messages cannot be decoded with linematch-msgs, if so.
    pub unusable: Option<String>,
}

/// A bag's summary: files, size, time span, messages per topic, damage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BagInfo {
    pub path: String,
    pub size_bytes: u64,
    pub profile: String,
    pub library: String,
    pub messages: u64,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub duration_s: f64,
    /// Chunks and their compression, from the file's summary section (absent when
    /// the file was not closed).
    pub chunks: Option<u64>,
    pub compression: Vec<String>,
    /// `true` when the file ends with a summary and footer (it was closed).
    pub complete: bool,
    pub damage: Option<String>,
    pub topics: Vec<TopicInfo>,
}

impl BagInfo {
    /// Summarises `bag`; `bytes` (the file) adds its summary section when present.
    pub fn of(bag: &Bag, bytes: &[u8]) -> BagInfo {
        let summary = mcap::read::Summary::read(bytes).ok().flatten();
        let (chunks, compression) = match &summary {
            Some(s) => {
                let mut c: Vec<String> = s
                    .chunk_indexes
                    .iter()
                    .map(|c| {
                        if c.compression.is_empty() {
                            "none".to_string()
                        } else {
                            c.compression.clone()
                        }
                    })
                    .collect();
                c.sort();
                c.dedup();
                (Some(s.chunk_indexes.len() as u64), c)
            }
            None => (None, Vec::new()),
        };
        let range = bag.time_range_ns();
        BagInfo {
            path: bag.path.display().to_string(),
            size_bytes: bag.size_bytes,
            profile: bag.profile.clone(),
            library: bag.library.clone(),
            messages: bag.messages.len() as u64,
            start_ns: range.map(|r| r.0),
            end_ns: range.map(|r| r.1),
            duration_s: range.map_or(0.0, |(a, b)| (b - a) as f64 * 1e-9),
            chunks,
            compression,
            complete: summary.is_some() && bag.damage.is_none(),
            damage: bag.damage.clone(),
            topics: bag
                .topics
                .iter()
                .map(|t| TopicInfo {
                    topic: t.name.clone(),
                    type_name: t.type_name.clone(),
                    count: t.count,
                    serialization_format: t.message_encoding.clone(),
                    type_hash: t
                        .metadata
                        .get(crate::TYPE_HASH_KEY)
                        .filter(|h| !h.is_empty())
                        .cloned(),
                    unusable: t.unusable.clone(),
                })
                .collect(),
        }
    }

    /// Reads the file at `path` and summarises it.
    pub fn read(path: &std::path::Path) -> Result<BagInfo, crate::BagError> {
        let bytes = std::fs::read(path).map_err(|e| crate::BagError::io(path, e))?;
        let bag = Bag::from_bytes(path, &bytes)?;
        Ok(BagInfo::of(&bag, &bytes))
    }
}

fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1024.0 * 1024.0 * 1024.0 {
        format!("{:.2} GiB", b / (1024.0 * 1024.0 * 1024.0))
    } else if b >= 1024.0 * 1024.0 {
        format!("{:.2} MiB", b / (1024.0 * 1024.0))
    } else if b >= 1024.0 {
        format!("{:.1} KiB", b / 1024.0)
    } else {
        format!("{bytes} B")
    }
}

impl fmt::Display for BagInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "Files:             {}", self.path)?;
        writeln!(f, "Bag size:          {}", human(self.size_bytes))?;
        writeln!(
            f,
            "Storage id:        mcap (profile `{}`, library `{}`)",
            self.profile, self.library
        )?;
        writeln!(f, "Duration:          {:.3}s", self.duration_s)?;
        if let (Some(a), Some(b)) = (self.start_ns, self.end_ns) {
            writeln!(
                f,
                "Start:             {}.{:09} s",
                a / 1_000_000_000,
                a % 1_000_000_000
            )?;
            writeln!(
                f,
                "End:               {}.{:09} s",
                b / 1_000_000_000,
                b % 1_000_000_000
            )?;
        }
        writeln!(f, "Messages:          {}", self.messages)?;
        match self.chunks {
            Some(c) => writeln!(
                f,
                "Chunks:            {c} ({})",
                self.compression.join(", ")
            )?,
            None => writeln!(
                f,
                "Chunks:            unknown (no summary section: the file was not closed)"
            )?,
        }
        if let Some(d) = &self.damage {
            writeln!(
                f,
                "Damage:            {d}; `linematch bag recover` rewrites what is readable"
            )?;
        }
        for (i, t) in self.topics.iter().enumerate() {
            let head = if i == 0 {
                "Topic information: "
            } else {
                "                   "
            };
            write!(
                f,
                "{head}Topic: {} | Type: {} | Count: {} | Serialization Format: {}",
                t.topic, t.type_name, t.count, t.serialization_format
            )?;
            if let Some(h) = &t.type_hash {
                write!(f, " | Type hash: {h}")?;
            }
            if let Some(u) = &t.unusable {
                write!(f, " | not decodable: {u}")?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}
