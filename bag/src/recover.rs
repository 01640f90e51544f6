//! [`recover()`]: rewrite what a truncated or damaged bag holds into a valid one.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::{Bag, BagError, Compression, PROFILE};

/// What a recovery wrote.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecoverReport {
    pub input: PathBuf,
    pub output: PathBuf,
    pub messages: u64,
    pub topics: usize,
    /// Why the input's reading stopped early (`None`: the input was intact).
    pub damage: Option<String>,
}

/// Reads `input` as far as it is readable and writes its schemas, channels (with
/// their metadata) and messages, unchanged, into `output` (a new, closed file).
/// An input without one readable message is an error; so is an existing `output`
/// unless `overwrite`.
pub fn recover(
    input: &Path,
    output: &Path,
    compression: Compression,
    overwrite: bool,
) -> Result<RecoverReport, BagError> {
    if input == output {
        return Err(BagError::Invalid(
            "recover writes a new file: give an output path other than the input".into(),
        ));
    }
    let bag = Bag::open_nonempty(input)?;
    let file = {
        let mut oo = std::fs::OpenOptions::new();
        oo.write(true).read(true);
        if overwrite {
            oo.create(true).truncate(true);
        } else {
            oo.create_new(true);
        }
        oo.open(output).map_err(|e| BagError::io(output, e))?
    };
    let werr = |e: mcap::McapError| BagError::Write {
        path: output.into(),
        reason: e.to_string(),
    };
    let profile = if bag.profile.is_empty() {
        PROFILE.to_string()
    } else {
        bag.profile.clone()
    };
    let mut w = mcap::WriteOptions::new()
        .profile(profile)
        .library(concat!(
            "linematch-bag ",
            env!("CARGO_PKG_VERSION"),
            " (recovered)"
        ))
        .compression(match compression {
            Compression::None => None,
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
        })
        .create(file)
        .map_err(werr)?;
    let mut ids: HashMap<usize, u16> = HashMap::new();
    for (i, t) in bag.topics.iter().enumerate() {
        let schema = if t.type_name.is_empty() {
            0
        } else {
            w.add_schema(&t.type_name, &t.schema_encoding, t.schema_text.as_bytes())
                .map_err(werr)?
        };
        ids.insert(
            i,
            w.add_channel(schema, &t.name, &t.message_encoding, &t.metadata)
                .map_err(werr)?,
        );
    }
    for m in &bag.messages {
        let channel_id = ids[&m.topic];
        let h = mcap::records::MessageHeader {
            channel_id,
            sequence: m.sequence,
            log_time: m.log_time_ns,
            publish_time: m.publish_time_ns,
        };
        w.write_to_known_channel(&h, &m.data).map_err(werr)?;
    }
    w.finish().map_err(werr)?;
    Ok(RecoverReport {
        input: input.into(),
        output: output.into(),
        messages: bag.messages.len() as u64,
        topics: bag.topics.len(),
        damage: bag.damage,
    })
}
