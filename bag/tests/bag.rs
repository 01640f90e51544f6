//! Bags: write → read round trips, split files, damaged files (truncated at every
//! size, a recorder that never closed its file, flipped bytes), recovery, bad input.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use bag::{recover, Bag, BagError, BagInfo, BagWriter, Compression, QosDesc, WriteOptions};
use msgs::builtin_interfaces::Time;
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use msgs::RosMessage;

fn image(k: u32, w: u32, h: u32) -> Image {
    // A frame-like pattern: a bright column on black, different per k.
    let mut data = vec![0u8; (w * h) as usize];
    for y in 0..h {
        data[(y * w + (k * 7) % w) as usize] = 200;
    }
    Image {
        header: Header::new(
            Time {
                sec: 100 + k as i32,
                nanosec: k,
            },
            "left",
        ),
        height: h,
        width: w,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: w,
        data,
    }
}

/// Writes `n` images on /img and a header per image on /hdr; returns the payloads
/// in write order.
fn write_bag(path: &Path, opts: WriteOptions, n: u32) -> Vec<Vec<u8>> {
    let mut w = BagWriter::create(path, opts).unwrap();
    let img = w
        .add_topic("/img", Image::TYPE_NAME, &QosDesc::reliable(64))
        .unwrap();
    let hdr = w
        .add_topic("/hdr", Header::TYPE_NAME, &QosDesc::latched(1))
        .unwrap();
    let mut payloads = Vec::new();
    for k in 0..n {
        let p = msgs::to_cdr_payload(&image(k, 64, 48)).unwrap();
        w.write(
            img,
            1_000_000_000 + k as u64 * 10_000_000,
            1_000 + k as u64,
            &p,
        )
        .unwrap();
        payloads.push(p);
        let p = msgs::to_cdr_payload(&Header::new(
            Time {
                sec: k as i32,
                nanosec: 0,
            },
            format!("f{k}"),
        ))
        .unwrap();
        w.write(hdr, 1_000_000_000 + k as u64 * 10_000_000 + 1, 0, &p)
            .unwrap();
        payloads.push(p);
    }
    w.finish().unwrap();
    payloads
}

#[test]
fn round_trip_in_the_rosbag2_profile_with_every_compression() {
    let dir = tempfile::tempdir().unwrap();
    for c in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let path = dir.path().join(format!("{c:?}.mcap"));
        let payloads = write_bag(
            &path,
            WriteOptions {
                compression: c,
                chunk_size_bytes: 8 << 10,
                ..WriteOptions::default()
            },
            20,
        );
        let bag = Bag::open(&path).unwrap();
        assert_eq!(bag.profile, "ros2");
        assert!(bag.damage.is_none(), "{c:?}: {:?}", bag.damage);
        assert_eq!(bag.messages.len(), 40);
        let got: Vec<_> = bag.messages.iter().map(|m| m.data.clone()).collect();
        assert_eq!(
            got, payloads,
            "{c:?}: payloads come back byte for byte, in order"
        );
        let t = bag.topic("/img").unwrap();
        assert_eq!(t.type_name, "sensor_msgs/msg/Image");
        assert_eq!(t.schema_encoding, "ros2msg");
        assert_eq!(t.message_encoding, "cdr");
        assert_eq!(t.schema_text, msgs::ros2msg_schema(Image::DEFINITION));
        assert_eq!(t.qos, vec![QosDesc::reliable(64)]);
        assert_eq!(bag.topic("/hdr").unwrap().qos, vec![QosDesc::latched(1)]);
        assert!(t.unusable.is_none());
        assert_eq!(
            bag.decode::<Image>(&bag.messages[6]).unwrap(),
            image(3, 64, 48)
        );
        // Decoding as the wrong type is an error naming both types.
        let e = bag
            .decode::<Header>(&bag.messages[0])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sensor_msgs/msg/Image") && e.contains("std_msgs/msg/Header"),
            "{e}"
        );
        let bytes = std::fs::read(&path).unwrap();
        let info = BagInfo::of(&bag, &bytes);
        assert!(info.complete);
        assert_eq!(info.messages, 40);
        assert_eq!(
            info.topics.iter().map(|t| t.count).collect::<Vec<_>>(),
            vec![20, 20]
        );
        // 20 images 10 ms apart: 190 ms from the first to the last (plus the 1 ns of the last header).
        assert!(
            (info.duration_s - 0.190_000_001).abs() < 1e-12,
            "{}",
            info.duration_s
        );
        let expected = if c == Compression::None {
            "none"
        } else if c == Compression::Lz4 {
            "lz4"
        } else {
            "zstd"
        };
        assert_eq!(info.compression, vec![expected.to_string()]);
        let text = info.to_string();
        assert!(
            text.contains(
                "Topic: /img | Type: sensor_msgs/msg/Image | Count: 20 | Serialization Format: cdr"
            ),
            "{text}"
        );
    }
}

#[test]
fn split_by_size_and_by_duration_keeps_every_message_once() {
    let dir = tempfile::tempdir().unwrap();
    // Each image payload is 64*48 + ~50 bytes; split after ~5 of them.
    let by_size = WriteOptions {
        split_size_bytes: 5 * 3100,
        ..WriteOptions::default()
    };
    let payloads = write_bag(&dir.path().join("s.mcap"), by_size, 20);
    let by_time = WriteOptions {
        split_duration_ns: 50_000_000,
        ..WriteOptions::default()
    };
    write_bag(&dir.path().join("t.mcap"), by_time, 20);
    for stem in ["s", "t"] {
        let mut files: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(&format!("{stem}_"))
            })
            .collect();
        files.sort_by_key(|p| {
            p.file_stem()
                .unwrap()
                .to_string_lossy()
                .rsplit('_')
                .next()
                .unwrap()
                .parse::<u32>()
                .unwrap()
        });
        assert!(files.len() >= 3, "{stem}: {files:?}");
        let mut all = Vec::new();
        for f in &files {
            let b = Bag::open(f).unwrap();
            assert!(b.damage.is_none());
            // Every file carries both topics, so each is readable on its own.
            assert_eq!(b.topics.len(), 2);
            all.extend(b.messages.into_iter().map(|m| m.data));
        }
        assert_eq!(all, payloads, "{stem}");
    }
}

/// The regression a recorder killed with SIGKILL would hit: its file has no
/// summary, no footer and a chunk in progress. Every message of a chunk finished
/// before the end must be readable, and recovery must give a valid, closed bag.
#[test]
fn an_unclosed_file_keeps_every_finished_chunk_and_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut w = BagWriter::create(
        &path,
        WriteOptions {
            chunk_size_bytes: 1 << 20,
            ..WriteOptions::default()
        },
    )
    .unwrap();
    let img = w
        .add_topic("/img", Image::TYPE_NAME, &QosDesc::reliable(64))
        .unwrap();
    for k in 0..10 {
        w.write(
            img,
            1 + k as u64,
            1,
            &msgs::to_cdr_payload(&image(k, 64, 48)).unwrap(),
        )
        .unwrap();
    }
    w.flush().unwrap(); // a finished chunk of 10 messages, on disk
    for k in 10..13 {
        w.write(
            img,
            1 + k as u64,
            1,
            &msgs::to_cdr_payload(&image(k, 64, 48)).unwrap(),
        )
        .unwrap();
    }
    // No finish, no Drop: what SIGKILL leaves.
    std::mem::forget(w);
    let bag = Bag::open(&path).unwrap();
    assert!(
        bag.messages.len() >= 10,
        "the finished chunk is readable: {}",
        bag.messages.len()
    );
    assert!(bag.damage.is_some());
    for (k, m) in bag.messages.iter().enumerate() {
        assert_eq!(bag.decode::<Image>(m).unwrap(), image(k as u32, 64, 48));
    }
    let info = BagInfo::read(&path).unwrap();
    assert!(!info.complete);
    assert!(info.to_string().contains("bag recover"));
    let out = dir.path().join("recovered.mcap");
    let r = recover(&path, &out, Compression::Zstd, false).unwrap();
    assert_eq!(r.messages, bag.messages.len() as u64);
    let rec = Bag::open(&out).unwrap();
    assert!(rec.damage.is_none());
    assert!(BagInfo::read(&out).unwrap().complete);
    assert_eq!(rec.messages, bag.messages);
    assert_eq!(rec.topics[0].schema_text, bag.topics[0].schema_text);
    assert_eq!(rec.topics[0].metadata, bag.topics[0].metadata);
    // Recovery never overwrites.
    assert!(recover(&path, &out, Compression::Zstd, false).is_err());
}

#[test]
fn a_file_truncated_at_any_length_reads_a_prefix_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.mcap");
    // Small chunks: many chunk boundaries to cut through.
    let payloads = write_bag(
        &path,
        WriteOptions {
            chunk_size_bytes: 4 << 10,
            ..WriteOptions::default()
        },
        12,
    );
    let bytes = std::fs::read(&path).unwrap();
    let mut last = 0;
    for len in (0..=bytes.len()).step_by(37).chain([bytes.len()]) {
        let cut = &bytes[..len];
        match Bag::from_bytes(Path::new("cut.mcap"), cut) {
            Err(BagError::NotMcap { .. }) => assert!(
                len < 8,
                "only a file shorter than the magic is not MCAP ({len})"
            ),
            Err(e) => panic!("{len}: {e}"),
            Ok(b) => {
                let got: Vec<_> = b.messages.iter().map(|m| m.data.clone()).collect();
                assert_eq!(
                    got[..],
                    payloads[..got.len()],
                    "{len}: a prefix of what was written"
                );
                assert!(got.len() >= last, "more bytes never read fewer messages");
                last = got.len();
            }
        }
    }
    assert_eq!(last, payloads.len());
}

#[test]
fn corrupt_and_empty_inputs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let e = Bag::open(&empty).unwrap_err().to_string();
    assert!(e.contains("empty.mcap") && e.contains("empty"), "{e}");
    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, b"this is not a bag at all, just text").unwrap();
    let e = Bag::open(&text).unwrap_err().to_string();
    assert!(e.contains("MCAP magic"), "{e}");
    let missing = Bag::open(&dir.path().join("nope.mcap"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("nope.mcap"), "{missing}");
    // A bag with topics but no messages.
    let none = dir.path().join("none.mcap");
    let mut w = BagWriter::create(&none, WriteOptions::default()).unwrap();
    w.add_topic("/img", Image::TYPE_NAME, &QosDesc::reliable(4))
        .unwrap();
    w.finish().unwrap();
    assert!(Bag::open(&none).unwrap().messages.is_empty());
    assert!(matches!(
        Bag::open_nonempty(&none),
        Err(BagError::Empty { .. })
    ));
    assert!(recover(&none, &dir.path().join("r.mcap"), Compression::None, false).is_err());
    // Flipped bytes inside compressed chunks: an error or damage, never a panic.
    let path = dir.path().join("ok.mcap");
    write_bag(
        &path,
        WriteOptions {
            chunk_size_bytes: 4 << 10,
            ..WriteOptions::default()
        },
        12,
    );
    let bytes = std::fs::read(&path).unwrap();
    for at in (40..bytes.len()).step_by(101) {
        let mut b = bytes.clone();
        b[at] ^= 0x5a;
        let _ = Bag::from_bytes(Path::new("flipped.mcap"), &b).map(|bag| {
            for m in &bag.messages {
                let _ = bag.decode::<Image>(m);
            }
        });
    }
    // Unknown types are refused when writing.
    let mut w = BagWriter::create(&dir.path().join("u.mcap"), WriteOptions::default()).unwrap();
    assert!(matches!(
        w.add_topic("/x", "my_msgs/msg/Thing", &QosDesc::reliable(1)),
        Err(BagError::UnknownType(_))
    ));
    // An existing recording is never overwritten.
    let e = BagWriter::create(&path, WriteOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("refusing to overwrite"), "{e}");
}

/// A bag from another writer whose schema for a known type disagrees with ours
/// (a field missing), and one with a type we do not know: both read, their topics
/// are marked unusable with the reason, decoding them is an error.
#[test]
fn foreign_schemas_that_disagree_or_are_unknown_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("foreign.mcap");
    {
        let f = std::fs::File::create(&path).unwrap();
        let mut w = mcap::WriteOptions::new().profile("ros2").create(f).unwrap();
        let ours = msgs::ros2msg_schema(Header::DEFINITION);
        let theirs = ours.replace("string frame_id\n", "");
        let s1 = w
            .add_schema("std_msgs/msg/Header", "ros2msg", theirs.as_bytes())
            .unwrap();
        let c1 = w
            .add_channel(s1, "/bad_header", "cdr", &Default::default())
            .unwrap();
        let s2 = w
            .add_schema("my_msgs/msg/Thing", "ros2msg", b"int32 x\n")
            .unwrap();
        let c2 = w
            .add_channel(s2, "/thing", "cdr", &Default::default())
            .unwrap();
        // A comment-and-spacing variant of our own schema is the same schema.
        let spaced = ours.replace("string frame_id", "string   frame_id  # the frame");
        let s3 = w
            .add_schema("std_msgs/msg/Header", "ros2msg", spaced.as_bytes())
            .unwrap();
        let c3 = w
            .add_channel(s3, "/ok_header", "cdr", &Default::default())
            .unwrap();
        let h = msgs::to_cdr_payload(&Header::new(Time { sec: 1, nanosec: 0 }, "f")).unwrap();
        for (i, c) in [c1, c2, c3].into_iter().enumerate() {
            let hd = mcap::records::MessageHeader {
                channel_id: c,
                sequence: 0,
                log_time: i as u64,
                publish_time: 0,
            };
            w.write_to_known_channel(&hd, &h).unwrap();
        }
        w.finish().unwrap();
    }
    let bag = Bag::open(&path).unwrap();
    let bad = bag.topic("/bad_header").unwrap().unusable.clone().unwrap();
    assert!(
        bad.contains("disagrees") && bad.contains("frame_id"),
        "{bad}"
    );
    assert!(bag
        .topic("/thing")
        .unwrap()
        .unusable
        .clone()
        .unwrap()
        .contains("unknown message type `my_msgs/msg/Thing`"));
    assert!(bag.topic("/ok_header").unwrap().unusable.is_none());
    assert!(bag.decode::<Header>(&bag.messages[0]).is_err());
    assert_eq!(
        bag.decode::<Header>(&bag.messages[2]).unwrap().frame_id,
        "f"
    );
}

/// A full disk: every write fails (`/dev/full`). The error names the file and says
/// what is kept; nothing panics.
#[test]
fn a_full_disk_is_a_clear_error() {
    let p = Path::new("/dev/full");
    if !p.exists() {
        eprintln!("no /dev/full here: skipped");
        return;
    }
    let result = (|| -> Result<(), BagError> {
        let mut w = BagWriter::create(
            p,
            WriteOptions {
                overwrite: true,
                chunk_size_bytes: 1024,
                ..WriteOptions::default()
            },
        )?;
        let t = w.add_topic("/img", Image::TYPE_NAME, &QosDesc::reliable(4))?;
        for k in 0..50u32 {
            w.write(
                t,
                k as u64,
                k as u64,
                &msgs::to_cdr_payload(&image(k, 64, 48)).unwrap(),
            )?;
        }
        w.finish()?;
        Ok(())
    })();
    let e = result.expect_err("writing to /dev/full must fail");
    eprintln!("{e}");
    let s = e.to_string();
    assert!(s.contains("/dev/full"), "{s}");
}

/// rosbags writes schemas from its own type store: field types qualified with their
/// package (`geometry_msgs/Vector3` inside geometry_msgs) and no default values.
/// Those are the same definitions as ours; a changed field type is not.
#[test]
fn schemas_as_rosbags_writes_them_agree_with_ours() {
    use bag::read::schema_difference;
    use msgs::tf2_msgs::TFMessage;
    let ours = msgs::ros2msg_schema(TFMessage::DEFINITION);
    let theirs = ours
        .replace(
            "\nVector3 translation",
            "\ngeometry_msgs/Vector3 translation",
        )
        .replace(
            "\nQuaternion rotation",
            "\ngeometry_msgs/msg/Quaternion rotation",
        )
        .replace("float64 w 1", "float64 w");
    assert_ne!(ours, theirs, "the variant must differ textually");
    assert_eq!(
        schema_difference(&theirs, &ours, TFMessage::TYPE_NAME),
        None
    );
    let changed = ours.replace("float64 w 1", "float32 w");
    assert!(schema_difference(&changed, &ours, TFMessage::TYPE_NAME)
        .unwrap()
        .contains("float32 w"));
}
