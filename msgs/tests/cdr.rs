#![allow(clippy::unwrap_used, clippy::expect_used)]
//! CDR payloads against byte layouts worked out by hand from the CDR rules
//! (OMG CDR / XCDR1 as ROS 2 uses it), and round trips of every type.
//!
//! The rules: a payload is the encapsulation header `00 01 00 00` (CDR little
//! endian, options 0) and then the body; every primitive is aligned to its own
//! size *counted from the start of the body*; a string is a uint32 length that
//! counts the terminating NUL, the bytes and the NUL; a sequence is a uint32
//! element count and the elements; a fixed array is its elements only; bool and
//! uint8 are one byte; structs add no alignment or padding of their own.

mod common;

use msgs::builtin_interfaces::Time;
use msgs::cdr::{from_cdr_body, to_cdr_body, CDR_LE_HEADER};
use msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use msgs::std_srvs::TriggerRequest;
use msgs::{from_cdr_payload, to_cdr_payload, CdrError, RosMessage};

#[test]
fn header_layout_by_hand() {
    let h = Header::new(Time::new(0x0102_0304, 500_000_000), "cam");
    // 500_000_000 = 0x1DCD6500.
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        0x00, 0x01, 0x00, 0x00,             // encapsulation: CDR_LE, options 0
        0x04, 0x03, 0x02, 0x01,             // body 0..4   stamp.sec (int32 LE)
        0x00, 0x65, 0xCD, 0x1D,             // body 4..8   stamp.nanosec (uint32 LE)
        0x04, 0x00, 0x00, 0x00,             // body 8..12  frame_id length 4 = "cam" + NUL
        b'c', b'a', b'm', 0x00,             // body 12..16 the bytes and the NUL
    ];
    assert_eq!(to_cdr_payload(&h).unwrap(), expected);
    assert_eq!(from_cdr_payload::<Header>(&expected).unwrap(), h);
}

#[test]
fn image_layout_by_hand() {
    let img = Image {
        header: Header::new(Time::new(1, 2), "left"),
        height: 2,
        width: 3,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: 3,
        data: vec![10, 11, 12, 13, 14, 15],
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        0x00, 0x01, 0x00, 0x00,                     // encapsulation
        0x01, 0x00, 0x00, 0x00,                     // body 0   header.stamp.sec = 1
        0x02, 0x00, 0x00, 0x00,                     // body 4   header.stamp.nanosec = 2
        0x05, 0x00, 0x00, 0x00,                     // body 8   frame_id length 5
        b'l', b'e', b'f', b't', 0x00,               // body 12  "left" NUL, ends at 17
        0x00, 0x00, 0x00,                           // body 17  padding: uint32 needs offset % 4 == 0
        0x02, 0x00, 0x00, 0x00,                     // body 20  height = 2
        0x03, 0x00, 0x00, 0x00,                     // body 24  width = 3
        0x06, 0x00, 0x00, 0x00,                     // body 28  encoding length 6
        b'm', b'o', b'n', b'o', b'8', 0x00,         // body 32  "mono8" NUL, ends at 38
        0x00,                                       // body 38  is_bigendian (uint8, no alignment)
        0x00,                                       // body 39  padding to 40
        0x03, 0x00, 0x00, 0x00,                     // body 40  step = 3
        0x06, 0x00, 0x00, 0x00,                     // body 44  data: sequence length 6
        10, 11, 12, 13, 14, 15,                     // body 48  data bytes, ends at 54
    ];
    assert_eq!(expected.len(), 4 + 54);
    assert_eq!(to_cdr_payload(&img).unwrap(), expected);
    assert_eq!(from_cdr_payload::<Image>(&expected).unwrap(), img);
}

/// float64 alignment counts from the body, not from the payload: after 22 body
/// bytes the first float64 goes to body offset 24 (payload offset 28), where
/// counting from the payload start would have put it at body offset 28.
#[test]
fn transform_stamped_aligns_doubles_from_the_body_start() {
    let t = TransformStamped {
        header: Header::new(Time::new(0, 0), "a"),
        child_frame_id: "b".into(),
        transform: Transform {
            translation: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    };
    let mut expected = CDR_LE_HEADER.to_vec();
    expected.extend([0; 8]); // body 0..8 stamp
    expected.extend([2, 0, 0, 0, b'a', 0]); // body 8..14 frame_id
    expected.extend([0, 0]); // body 14..16 padding for the uint32 length
    expected.extend([2, 0, 0, 0, b'b', 0]); // body 16..22 child_frame_id
    expected.extend([0, 0]); // body 22..24 padding to 8 for float64
    for v in [1.0f64, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0] {
        expected.extend(v.to_le_bytes()); // body 24..80
    }
    assert_eq!(expected.len(), 4 + 80);
    assert_eq!(to_cdr_payload(&t).unwrap(), expected);
    assert_eq!(from_cdr_payload::<TransformStamped>(&expected).unwrap(), t);
}

#[test]
fn empty_request_is_one_byte() {
    let payload = to_cdr_payload(&TriggerRequest::default()).unwrap();
    assert_eq!(payload, vec![0x00, 0x01, 0x00, 0x00, 0x00]);
}

#[test]
fn big_endian_payloads_decode() {
    #[rustfmt::skip]
    let be: Vec<u8> = vec![
        0x00, 0x00, 0x00, 0x00,             // CDR_BE
        0x01, 0x02, 0x03, 0x04,             // sec
        0x1D, 0xCD, 0x65, 0x00,             // nanosec
        0x00, 0x00, 0x00, 0x04, b'c', b'a', b'm', 0x00,
    ];
    let h: Header = from_cdr_payload(&be).unwrap();
    assert_eq!(h, Header::new(Time::new(0x0102_0304, 500_000_000), "cam"));
}

#[test]
fn bad_payloads_are_errors_not_panics() {
    let good = to_cdr_payload(&common::image()).unwrap();
    assert!(matches!(
        from_cdr_payload::<Image>(&good[..3]),
        Err(CdrError::TooShort { .. })
    ));
    let mut wrong_id = good.clone();
    wrong_id[1] = 0x07;
    let e = from_cdr_payload::<Image>(&wrong_id).unwrap_err();
    assert!(matches!(e, CdrError::Encapsulation { .. }), "{e}");
    assert!(e.to_string().contains("00 07"), "{e}");
    for cut in [4, 10, 30, good.len() - 1] {
        assert!(
            matches!(
                from_cdr_payload::<Image>(&good[..cut]),
                Err(CdrError::Decode { .. })
            ),
            "cut at {cut}"
        );
    }
    let mut padded = good.clone();
    padded.extend([0, 0]);
    assert_eq!(
        from_cdr_payload::<Image>(&padded).unwrap(),
        common::image(),
        "up to 3 bytes of padding are accepted"
    );
    padded.extend([0, 0]);
    assert!(matches!(
        from_cdr_payload::<Image>(&padded),
        Err(CdrError::TrailingBytes { extra: 4, .. })
    ));
    // A Header payload is not an Image.
    let header = to_cdr_payload(&common::header()).unwrap();
    assert!(from_cdr_payload::<Image>(&header).is_err());
}

fn round_trip<M: RosMessage>(msg: M) {
    let payload = to_cdr_payload(&msg).unwrap();
    assert_eq!(&payload[..4], &CDR_LE_HEADER, "{}", M::TYPE_NAME);
    let back: M = from_cdr_payload(&payload).unwrap();
    assert_eq!(back, msg, "{}", M::TYPE_NAME);
    let body = to_cdr_body(&msg).unwrap();
    assert_eq!(&payload[4..], &body[..], "{}", M::TYPE_NAME);
    assert_eq!(from_cdr_body::<M>(&body).unwrap(), msg, "{}", M::TYPE_NAME);
    // Default values round-trip too.
    let d = M::default();
    assert_eq!(
        from_cdr_payload::<M>(&to_cdr_payload(&d).unwrap()).unwrap(),
        d
    );
}

#[test]
fn every_type_round_trips() {
    crate::for_each_sample!(round_trip);
}

/// Byte arrays go through serde_bytes: one length and a block of bytes, the same
/// wire form as a sequence of uint8.
#[test]
fn byte_arrays_are_plain_uint8_sequences() {
    let img = common::image();
    let payload = to_cdr_payload(&img).unwrap();
    let n = img.data.len();
    assert_eq!(&payload[payload.len() - n..], &img.data[..]);
    let len_at = payload.len() - n - 4;
    assert_eq!(
        u32::from_le_bytes([
            payload[len_at],
            payload[len_at + 1],
            payload[len_at + 2],
            payload[len_at + 3]
        ]) as usize,
        n
    );
}

/// The bytes are those ros2-client itself puts on the wire: its publishers write
/// through RustDDS's `CDRSerializerAdapter<M, LittleEndian>` (`output_encoding`
/// CDR_LE, i.e. the header `00 01 00 00`).
#[cfg(feature = "ros2-client")]
#[test]
fn bytes_equal_what_rustdds_writes() {
    use ros2_client::dds::rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
    use ros2_client::dds::rustdds::{
        CDRDeserializerAdapter, CDRSerializerAdapter, RepresentationIdentifier,
    };

    fn check<M: RosMessage>(msg: M) {
        type LE = byteorder::LittleEndian;
        assert_eq!(
            <CDRSerializerAdapter<M, LE> as SerializerAdapter<M>>::output_encoding(),
            RepresentationIdentifier::CDR_LE
        );
        let theirs = <CDRSerializerAdapter<M, LE> as SerializerAdapter<M>>::to_bytes(&msg).unwrap();
        let ours = to_cdr_payload(&msg).unwrap();
        assert_eq!(&ours[4..], &theirs[..], "{}", M::TYPE_NAME);
        let back: M = <CDRDeserializerAdapter<M> as DeserializerAdapter<M>>::from_bytes(
            &ours[4..],
            RepresentationIdentifier::CDR_LE,
        )
        .unwrap();
        assert_eq!(back, msg, "{}", M::TYPE_NAME);
    }
    crate::for_each_sample!(check);
}
