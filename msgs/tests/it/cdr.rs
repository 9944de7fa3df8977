//! CDR encoding properties that need no external data.

use byteorder::BigEndian;
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::{IdentificationSample, ImuBatch, LosError, LosStatistics, PsdFrame};
use eots_msgs::geometry_msgs::{Quaternion, Vector3};
use eots_msgs::px4_msgs::VehicleAngularVelocity;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use eots_msgs::{CdrError, RosMessage, decode_cdr, encode_cdr, imu_ros2msg_schema};

fn sample_imu() -> Imu {
    Imu {
        header: Header {
            stamp: Time {
                sec: 1_403_715_273,
                nanosec: 262_142_976,
            },
            frame_id: "imu0".to_string(),
        },
        orientation: Quaternion {
            x: 0.1,
            y: -0.2,
            z: 0.3,
            w: 0.9,
        },
        orientation_covariance: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        angular_velocity: Vector3 {
            x: -0.099_134_701_513_277_9,
            y: 0.14730578886832138,
            z: 0.02722713633111154,
        },
        angular_velocity_covariance: [0.5; 9],
        linear_acceleration: Vector3 {
            x: 8.147_691_708_333_333,
            y: -0.375_921_583_333_333_3,
            z: -2.402_629_25,
        },
        linear_acceleration_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
}

#[test]
fn imu_round_trips_through_cdr() {
    let imu = sample_imu();
    let bytes = encode_cdr(&imu);
    let back: Imu = decode_cdr(&bytes).expect("decodes");
    assert_eq!(back, imu);
    assert_eq!(encode_cdr(&back), bytes);
}

#[test]
fn imu_layout_aligns_doubles_after_the_encapsulation_header() {
    let bytes = encode_cdr(&sample_imu());
    assert_eq!(bytes[..4], [0x00, 0x01, 0x00, 0x00]);
    // body: sec(4) nanosec(4) len(4) "imu0\0"(5) = 17, padded to 24 for the first double;
    // then 4 + 9 + 3 + 9 + 3 + 9 = 37 doubles.
    assert_eq!(bytes.len(), 4 + 24 + 37 * 8);
    assert_eq!(bytes[4..8], 1_403_715_273_i32.to_le_bytes());
    assert_eq!(bytes[12..16], 5_u32.to_le_bytes());
    assert_eq!(&bytes[16..21], b"imu0\0");
    assert_eq!(
        bytes[21..28],
        [0; 7],
        "padding to an 8-byte boundary of the body"
    );
    assert_eq!(bytes[28..36], 0.1_f64.to_le_bytes());
}

#[test]
fn big_endian_payloads_decode_to_the_same_message() {
    let imu = sample_imu();
    let mut bytes = vec![0x00, 0x00, 0x00, 0x00];
    bytes.extend(cdr_encoding::to_vec::<Imu, BigEndian>(&imu).expect("encodes"));
    let back: Imu = decode_cdr(&bytes).expect("decodes big endian");
    assert_eq!(back, imu);
}

#[test]
fn every_truncation_is_an_error_not_a_panic() {
    let bytes = encode_cdr(&sample_imu());
    for len in 0..bytes.len() {
        let result = std::panic::catch_unwind(|| decode_cdr::<Imu>(&bytes[..len]));
        let result = result.unwrap_or_else(|_| panic!("decode panicked at length {len}"));
        assert!(result.is_err(), "a {len}-byte prefix decoded");
    }
    assert!(matches!(
        decode_cdr::<Imu>(&bytes[..3]),
        Err(CdrError::TooShort { len: 3 })
    ));
}

#[test]
fn garbage_never_panics() {
    // A fixed xorshift stream: reproducible, no dev-dependency.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for round in 0..2000 {
        let len = (next() % 400) as usize;
        let mut bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
        if round % 2 == 0 && bytes.len() >= 4 {
            bytes[..4].copy_from_slice(&[0, 1, 0, 0]);
        }
        let outcome = std::panic::catch_unwind(|| decode_cdr::<Imu>(&bytes).is_ok());
        assert!(outcome.is_ok(), "panicked on {bytes:02x?}");
    }
}

#[test]
fn flipped_string_length_is_an_error() {
    let mut bytes = encode_cdr(&sample_imu());
    bytes[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(decode_cdr::<Imu>(&bytes), Err(CdrError::Cdr(_))));
}

#[test]
fn unknown_encapsulation_is_refused() {
    let mut bytes = encode_cdr(&sample_imu());
    bytes[1] = 0x07; // XCDR2 little endian
    let err = decode_cdr::<Imu>(&bytes).unwrap_err();
    assert!(matches!(
        err,
        CdrError::UnknownEncapsulation { id: [0x00, 0x07] }
    ));
    assert!(err.to_string().contains("00 07"), "{err}");
}

#[test]
fn up_to_three_padding_bytes_are_accepted_more_are_not() {
    let mut bytes = encode_cdr(&sample_imu());
    bytes.extend([0, 0, 0]);
    assert!(decode_cdr::<Imu>(&bytes).is_ok());
    bytes.push(0);
    assert!(matches!(
        decode_cdr::<Imu>(&bytes),
        Err(CdrError::TrailingBytes { unused: 4 })
    ));
}

#[test]
fn a_shorter_message_type_is_not_mistaken_for_an_imu() {
    let header = Header {
        stamp: Time { sec: 1, nanosec: 2 },
        frame_id: "base_link".into(),
    };
    assert!(decode_cdr::<Imu>(&encode_cdr(&header)).is_err());
    // ...and an Imu is not a Header (too many bytes left over).
    assert!(decode_cdr::<Header>(&encode_cdr(&sample_imu())).is_err());
}

#[test]
fn time_nanosecond_conversion_is_exact_and_floors() {
    for t_ns in [
        0_i64,
        1,
        999_999_999,
        1_000_000_000,
        1_403_715_273_262_142_976,
        -1,
        -1_000_000_001,
        i64::from(i32::MAX) * 1_000_000_000 + 999_999_999,
        i64::from(i32::MIN) * 1_000_000_000,
    ] {
        let time = Time::from_nanos(t_ns).expect("in range");
        assert!(time.nanosec < 1_000_000_000);
        assert_eq!(time.to_nanos(), t_ns);
    }
    assert_eq!(
        Time::from_nanos(-1),
        Ok(Time {
            sec: -1,
            nanosec: 999_999_999
        })
    );
    assert!(Time::from_nanos(i64::from(i32::MAX) * 1_000_000_000 + 1_000_000_000).is_err());
    assert!(Time::from_nanos(i64::MIN).is_err());
    assert!(Time::default().is_zero());
}

#[test]
fn imu_schema_is_rosbag2s_depth_first_sorted_concatenation() {
    let sep =
        "\n================================================================================\n";
    let expected = [
        Imu::MSG_DEFINITION.to_string(),
        format!(
            "{sep}MSG: geometry_msgs/Quaternion\n{}",
            Quaternion::MSG_DEFINITION
        ),
        format!(
            "{sep}MSG: geometry_msgs/Vector3\n{}",
            Vector3::MSG_DEFINITION
        ),
        format!("{sep}MSG: std_msgs/Header\n{}", Header::MSG_DEFINITION),
        format!(
            "{sep}MSG: builtin_interfaces/Time\n{}",
            Time::MSG_DEFINITION
        ),
    ]
    .concat();
    assert_eq!(imu_ros2msg_schema(), expected);
    assert!(Imu::MSG_DEFINITION.starts_with("# This is a message to hold data from an IMU"));
}

#[test]
fn every_type_has_a_complete_schema() {
    fn check<T: RosMessage>() {
        let schema = T::ros2msg_schema();
        assert!(schema.starts_with(T::MSG_DEFINITION), "{}", T::TYPE_NAME);
        assert!(T::TYPE_HASH.starts_with("RIHS01_") && T::TYPE_HASH.len() == 7 + 64);
    }
    check::<Time>();
    check::<Header>();
    check::<Vector3>();
    check::<Quaternion>();
    check::<eots_msgs::geometry_msgs::Vector3Stamped>();
    check::<Imu>();
    check::<Float64MultiArray>();
    check::<MultiArrayLayout>();
    check::<MultiArrayDimension>();
    check::<JointState>();
    check::<Clock>();
    check::<VehicleAngularVelocity>();
    check::<IdentificationSample>();
    check::<ImuBatch>();
    check::<LosError>();
    check::<LosStatistics>();
    check::<PsdFrame>();
    assert_eq!(Time::ros2msg_schema(), Time::MSG_DEFINITION);
}

#[test]
fn angular_rate_only_marks_orientation_and_acceleration_unknown() {
    let imu = Imu::angular_rate_only(Header::default(), [1.0, 2.0, 3.0]);
    assert_eq!(imu.orientation_covariance[0], -1.0);
    assert_eq!(imu.linear_acceleration_covariance[0], -1.0);
    assert_eq!(imu.angular_velocity_covariance, [0.0; 9]);
    assert_eq!(
        (
            imu.angular_velocity.x,
            imu.angular_velocity.y,
            imu.angular_velocity.z
        ),
        (1.0, 2.0, 3.0)
    );
    assert_eq!(imu.orientation.w, 1.0);
}

/// The stamp-and-rate reader agrees with the full decoder on every well-formed Imu (frame ids of
/// every length across the alignment, padding, negative seconds) and gives up, leaving the
/// error to the full decoder, on every buffer the full decoder refuses: each cut, extra
/// bytes, a frame id without its NUL or not UTF-8, big-endian CDR.
#[test]
fn stamp_and_rate_read_in_place_as_the_full_decoder_reads_them() {
    let mut checked = 0;
    for frame in ["", "a", "imu0", "base_link", "gimbal_payload_x", "ünïcödé"] {
        for sec in [0, 1_403_715_273, -5] {
            let mut imu = sample_imu();
            imu.header.frame_id = frame.to_string();
            imu.header.stamp.sec = sec;
            let bytes = encode_cdr(&imu);
            let full: Imu = decode_cdr(&bytes).unwrap();
            let v = full.angular_velocity;
            assert_eq!(
                Imu::stamp_and_rate_from_cdr(&bytes),
                Some((full.header.stamp, [v.x, v.y, v.z])),
                "{frame:?} {sec}"
            );
            // Every cut and every extra length: in place only where the decoder agrees.
            for end in 0..bytes.len() + 8 {
                let mut b = bytes.clone();
                b.resize(end, 0);
                let fast = Imu::stamp_and_rate_from_cdr(&b);
                match decode_cdr::<Imu>(&b) {
                    Ok(ok) => {
                        let v = ok.angular_velocity;
                        assert!(
                            fast.is_none() || fast == Some((ok.header.stamp, [v.x, v.y, v.z])),
                            "{frame:?} {end}"
                        );
                    }
                    Err(_) => assert_eq!(fast, None, "{frame:?} cut at {end}"),
                }
                checked += 1;
            }
        }
    }
    // A frame id without its NUL, or not UTF-8: the decoder's business.
    let bytes = encode_cdr(&sample_imu());
    let mut no_nul = bytes.clone();
    no_nul[4 + 12 + 4] = b'x';
    let mut bad_utf8 = bytes.clone();
    bad_utf8[4 + 12] = 0xff;
    let mut big_endian = vec![0x00, 0x00, 0x00, 0x00];
    big_endian.extend(cdr_encoding::to_vec::<Imu, BigEndian>(&sample_imu()).expect("encodes"));
    assert!(decode_cdr::<Imu>(&big_endian).is_ok());
    for b in [no_nul, bad_utf8, big_endian] {
        assert_eq!(Imu::stamp_and_rate_from_cdr(&b), None);
    }
    assert!(checked > 1000);
}
