//! Properties every message type must have: its Rust fields are its `.msg` fields, it survives a
//! CDR round trip, and its complete schema is known.

use std::collections::HashSet;

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::{IdentificationSample, ImuBatch, LosError, LosStatistics, PsdFrame};
use eots_msgs::geometry_msgs::{Quaternion, Vector3, Vector3Stamped};
use eots_msgs::px4_msgs::VehicleAngularVelocity;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use eots_msgs::{RosMessage, decode_cdr, definition, encode_cdr};

/// Runs `$check::<T>()` for every message type of the crate.
macro_rules! for_every_type {
    ($check:ident) => {
        $check::<Time>();
        $check::<Header>();
        $check::<Float64MultiArray>();
        $check::<MultiArrayLayout>();
        $check::<MultiArrayDimension>();
        $check::<Vector3>();
        $check::<Quaternion>();
        $check::<Vector3Stamped>();
        $check::<Imu>();
        $check::<JointState>();
        $check::<Clock>();
        $check::<VehicleAngularVelocity>();
        $check::<IdentificationSample>();
        $check::<ImuBatch>();
        $check::<LosError>();
        $check::<LosStatistics>();
        $check::<PsdFrame>();
    };
}

/// A value with every field set and every sequence non-empty, so that serde shows each
/// element type and a round trip exercises every field.
trait Sample: RosMessage + PartialEq + std::fmt::Debug {
    fn sample() -> Self;
}

fn header() -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        frame_id: "gimbal_payload".into(),
    }
}

impl Sample for Time {
    fn sample() -> Self {
        header().stamp
    }
}

impl Sample for Header {
    fn sample() -> Self {
        header()
    }
}

impl Sample for MultiArrayDimension {
    fn sample() -> Self {
        MultiArrayDimension {
            label: "joint".into(),
            size: 2,
            stride: 2,
        }
    }
}

impl Sample for MultiArrayLayout {
    fn sample() -> Self {
        MultiArrayLayout {
            dim: vec![MultiArrayDimension::sample()],
            data_offset: 1,
        }
    }
}

impl Sample for Float64MultiArray {
    fn sample() -> Self {
        Float64MultiArray {
            layout: MultiArrayLayout::sample(),
            data: vec![0.25, -1.5, 3.0],
        }
    }
}

impl Sample for Vector3 {
    fn sample() -> Self {
        Vector3 {
            x: 0.1,
            y: -0.2,
            z: 0.3,
        }
    }
}

impl Sample for Quaternion {
    fn sample() -> Self {
        Quaternion {
            x: 0.1,
            y: -0.2,
            z: 0.3,
            w: 0.927,
        }
    }
}

impl Sample for Vector3Stamped {
    fn sample() -> Self {
        Vector3Stamped {
            header: header(),
            vector: Vector3::sample(),
        }
    }
}

impl Sample for Imu {
    fn sample() -> Self {
        let mut imu = Imu::angular_rate_only(header(), [0.01, -0.02, 0.3]);
        imu.orientation = Quaternion::sample();
        imu.linear_acceleration = Vector3::sample();
        imu
    }
}

impl Sample for ImuBatch {
    fn sample() -> Self {
        let mut first = Imu::attitude_and_rate(header(), [0.0, 0.6, 0.0, 0.8], [0.01, -0.02, 0.3]);
        first.header.stamp.nanosec = 100;
        let mut second = first.clone();
        second.header.stamp.nanosec += 100_000;
        second.angular_velocity.z = -0.4;
        let mut batch = ImuBatch::default();
        assert!(batch.push(&first) && batch.push(&second));
        batch
    }
}

impl Sample for JointState {
    fn sample() -> Self {
        JointState {
            header: header(),
            name: vec!["pan_joint".into(), "tilt_joint".into()],
            position: vec![0.1, -0.2],
            velocity: vec![0.01, 0.02],
            effort: vec![0.5, -0.25],
        }
    }
}

impl Sample for Clock {
    fn sample() -> Self {
        Clock {
            clock: header().stamp,
        }
    }
}

impl Sample for VehicleAngularVelocity {
    fn sample() -> Self {
        VehicleAngularVelocity {
            timestamp: 123_456_789,
            timestamp_sample: 123_456_000,
            xyz: [0.01, -0.02, 0.3],
            xyz_derivative: [1.5, -2.5, 0.125],
        }
    }
}

impl Sample for IdentificationSample {
    fn sample() -> Self {
        IdentificationSample {
            header: header(),
            axis: "tilt".into(),
            phase: "hold".into(),
            index: 2,
            settling: true,
            target_rad_s: -0.5,
            torque_nm: 0.0031,
            rate_rad_s: -0.497,
            angle_rad: 0.125,
        }
    }
}

impl Sample for LosError {
    fn sample() -> Self {
        LosError {
            header: header(),
            pan_rad: 1.5e-5,
            tilt_rad: -2.25e-5,
        }
    }
}

impl Sample for LosStatistics {
    fn sample() -> Self {
        LosStatistics {
            header: header(),
            axis: "tilt".into(),
            window_s: 10.0,
            sample_count: 10_000,
            los_rms_rad: 2.0e-5,
            los_peak_rad: 7.0e-5,
            los_mean_rad: -1.0e-6,
            los_rms_since_start_rad: 2.5e-5,
            gap_count: 1,
            rejected_count: 3,
        }
    }
}

impl Sample for PsdFrame {
    fn sample() -> Self {
        PsdFrame {
            header: header(),
            axis: "pan".into(),
            sample_rate_hz: 1000.0,
            frequency_resolution_hz: 250.0,
            segment_length: 4,
            segments_averaged: 7,
            frequency_hz: vec![0.0, 250.0, 500.0],
            psd_rad2_per_hz: vec![1e-12, 4e-12, 2e-13],
        }
    }
}

/// A serde `Serializer` that, instead of encoding, records the `.msg` spelling of a value's
/// type (`float64`, `string`, `float32[3]`, `Header[]`, ...) and, for a struct, the name and
/// type of each field in the order serde writes them, which is the order CDR writes them.
mod shape {
    use std::fmt;

    use serde::Serialize;
    use serde::ser::{self, Impossible};

    #[derive(Debug)]
    pub struct Unsupported(String);

    impl fmt::Display for Unsupported {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(&self.0)
        }
    }

    impl std::error::Error for Unsupported {}

    impl ser::Error for Unsupported {
        fn custom<T: fmt::Display>(msg: T) -> Self {
            Unsupported(msg.to_string())
        }
    }

    /// The `.msg` type of a value; for a struct, also its `(field name, .msg type)` list.
    pub struct Shape {
        pub ty: String,
        pub fields: Vec<(String, String)>,
    }

    type Result<T> = std::result::Result<T, Unsupported>;

    fn leaf(ty: &str) -> Result<Shape> {
        Ok(Shape {
            ty: ty.to_string(),
            fields: Vec::new(),
        })
    }

    fn unsupported(what: &str) -> Unsupported {
        Unsupported(format!("{what} has no .msg equivalent here"))
    }

    pub struct Recorder;

    impl ser::Serializer for Recorder {
        type Ok = Shape;
        type Error = Unsupported;
        type SerializeSeq = Elements;
        type SerializeTuple = Elements;
        type SerializeTupleStruct = Impossible<Shape, Unsupported>;
        type SerializeTupleVariant = Impossible<Shape, Unsupported>;
        type SerializeMap = Impossible<Shape, Unsupported>;
        type SerializeStruct = Fields;
        type SerializeStructVariant = Impossible<Shape, Unsupported>;

        fn serialize_bool(self, _: bool) -> Result<Shape> {
            leaf("bool")
        }
        fn serialize_i8(self, _: i8) -> Result<Shape> {
            leaf("int8")
        }
        fn serialize_i16(self, _: i16) -> Result<Shape> {
            leaf("int16")
        }
        fn serialize_i32(self, _: i32) -> Result<Shape> {
            leaf("int32")
        }
        fn serialize_i64(self, _: i64) -> Result<Shape> {
            leaf("int64")
        }
        fn serialize_u8(self, _: u8) -> Result<Shape> {
            leaf("uint8")
        }
        fn serialize_u16(self, _: u16) -> Result<Shape> {
            leaf("uint16")
        }
        fn serialize_u32(self, _: u32) -> Result<Shape> {
            leaf("uint32")
        }
        fn serialize_u64(self, _: u64) -> Result<Shape> {
            leaf("uint64")
        }
        fn serialize_f32(self, _: f32) -> Result<Shape> {
            leaf("float32")
        }
        fn serialize_f64(self, _: f64) -> Result<Shape> {
            leaf("float64")
        }
        fn serialize_str(self, _: &str) -> Result<Shape> {
            leaf("string")
        }
        fn serialize_char(self, _: char) -> Result<Shape> {
            Err(unsupported("char"))
        }
        fn serialize_bytes(self, _: &[u8]) -> Result<Shape> {
            Err(unsupported("bytes"))
        }
        fn serialize_none(self) -> Result<Shape> {
            Err(unsupported("Option"))
        }
        fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Shape> {
            Err(unsupported("Option"))
        }
        fn serialize_unit(self) -> Result<Shape> {
            Err(unsupported("()"))
        }
        fn serialize_unit_struct(self, name: &'static str) -> Result<Shape> {
            Err(unsupported(name))
        }
        fn serialize_unit_variant(self, name: &'static str, _: u32, _: &str) -> Result<Shape> {
            Err(unsupported(name))
        }
        fn serialize_newtype_struct<T: ?Sized + Serialize>(
            self,
            name: &'static str,
            _: &T,
        ) -> Result<Shape> {
            Err(unsupported(name))
        }
        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            name: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Shape> {
            Err(unsupported(name))
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<Elements> {
            Ok(Elements {
                fixed_len: None,
                element: None,
            })
        }
        fn serialize_tuple(self, len: usize) -> Result<Elements> {
            // serde writes `[T; N]` as a tuple: a fixed-size `.msg` array.
            Ok(Elements {
                fixed_len: Some(len),
                element: None,
            })
        }
        fn serialize_tuple_struct(
            self,
            name: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleStruct> {
            Err(unsupported(name))
        }
        fn serialize_tuple_variant(
            self,
            name: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant> {
            Err(unsupported(name))
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap> {
            Err(unsupported("map"))
        }
        fn serialize_struct(self, name: &'static str, _: usize) -> Result<Fields> {
            Ok(Fields {
                name,
                fields: Vec::new(),
            })
        }
        fn serialize_struct_variant(
            self,
            name: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant> {
            Err(unsupported(name))
        }
    }

    pub struct Elements {
        fixed_len: Option<usize>,
        element: Option<String>,
    }

    impl Elements {
        fn push<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<()> {
            let ty = value.serialize(Recorder)?.ty;
            match &self.element {
                Some(seen) if *seen != ty => Err(Unsupported(format!("mixed {seen} and {ty}"))),
                _ => {
                    self.element = Some(ty);
                    Ok(())
                }
            }
        }

        fn finish(self) -> Result<Shape> {
            let element = self.element.ok_or_else(|| {
                Unsupported("an empty sequence shows no element type: fill the sample".into())
            })?;
            match self.fixed_len {
                Some(n) => leaf(&format!("{element}[{n}]")),
                None => leaf(&format!("{element}[]")),
            }
        }
    }

    impl ser::SerializeSeq for Elements {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<()> {
            self.push(value)
        }
        fn end(self) -> Result<Shape> {
            self.finish()
        }
    }

    impl ser::SerializeTuple for Elements {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<()> {
            self.push(value)
        }
        fn end(self) -> Result<Shape> {
            self.finish()
        }
    }

    pub struct Fields {
        name: &'static str,
        fields: Vec<(String, String)>,
    }

    impl ser::SerializeStruct for Fields {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_field<T: ?Sized + Serialize>(
            &mut self,
            key: &'static str,
            value: &T,
        ) -> Result<()> {
            let ty = value.serialize(Recorder)?.ty;
            self.fields.push((key.to_string(), ty));
            Ok(())
        }
        fn end(self) -> Result<Shape> {
            Ok(Shape {
                ty: self.name.to_string(),
                fields: self.fields,
            })
        }
    }
}

/// `(name, type)` of each field line of a `.msg` text, in order: comments, blank lines and
/// constants (`TYPE NAME=VALUE`) skipped, default values ignored, and a nested type's package
/// dropped (`std_msgs/Header` → `Header`, the name its Rust struct has).
fn msg_fields(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter_map(|line| {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                return None;
            }
            let (ty, rest) = line
                .split_once(char::is_whitespace)
                .unwrap_or_else(|| panic!("field line without a name: {line:?}"));
            if rest.contains('=') {
                return None;
            }
            let name = rest.split_whitespace().next().expect("a field name");
            let ty = ty.rsplit('/').next().expect("a type");
            Some((name.to_string(), ty.to_string()))
        })
        .collect()
}

#[test]
fn msg_field_lines_are_read_like_rosidl_reads_them() {
    let text = "# a comment\n\nuint32 MESSAGE_VERSION = 0\nint8 A=1\nstd_msgs/Header header\n\
                float32[3] xyz\t\t  # rad/s\nfloat64 w 1.0 # default\nMultiArrayDimension[] dim\n";
    let fields = msg_fields(text);
    let expected = [
        ("header", "Header"),
        ("xyz", "float32[3]"),
        ("w", "float64"),
        ("dim", "MultiArrayDimension[]"),
    ];
    assert_eq!(
        fields,
        expected.map(|(n, t)| (n.to_string(), t.to_string()))
    );
}

#[test]
fn the_recorder_tells_fixed_arrays_from_sequences_and_sees_field_order() {
    #[derive(serde::Serialize)]
    struct Px4Like {
        xyz: Vec<f32>,
        timestamp: u64,
        header: Header,
    }
    let value = Px4Like {
        xyz: vec![1.0; 3],
        timestamp: 0,
        header: Header::default(),
    };
    let shape = serde::Serialize::serialize(&value, shape::Recorder).expect("serializes");
    let expected = [
        ("xyz", "float32[]"),
        ("timestamp", "uint64"),
        ("header", "Header"),
    ];
    assert_eq!(shape.ty, "Px4Like");
    assert_eq!(
        shape.fields,
        expected.map(|(n, t)| (n.to_string(), t.to_string()))
    );
    assert_ne!(
        shape.fields,
        msg_fields("uint64 timestamp\nfloat32[3] xyz\nstd_msgs/Header header\n")
    );
    let fixed = serde::Serialize::serialize(&[0.0_f32; 3], shape::Recorder).expect("serializes");
    assert_eq!(fixed.ty, "float32[3]");
}

#[test]
fn rust_fields_are_the_msg_fields_in_order() {
    fn check<T: Sample>() {
        let shape = T::sample()
            .serialize(shape::Recorder)
            .unwrap_or_else(|e| panic!("{}: {e}", T::TYPE_NAME));
        let type_name = T::TYPE_NAME.rsplit('/').next().expect("a type name");
        assert_eq!(shape.ty, type_name, "{} struct name", T::TYPE_NAME);
        let msg = msg_fields(T::MSG_DEFINITION);
        assert!(!msg.is_empty(), "{} has no fields", T::TYPE_NAME);
        assert_eq!(shape.fields, msg, "{}: Rust fields vs .msg", T::TYPE_NAME);
    }
    for_every_type!(check);
}

#[test]
fn every_type_round_trips_through_cdr_and_every_prefix_is_refused() {
    fn check<T: Sample>() {
        let value = T::sample();
        let bytes = encode_cdr(&value);
        let back: T = decode_cdr(&bytes).unwrap_or_else(|e| panic!("{}: {e}", T::TYPE_NAME));
        assert_eq!(back, value, "{}", T::TYPE_NAME);
        assert_eq!(encode_cdr(&back), bytes, "{}", T::TYPE_NAME);
        for len in 0..bytes.len() {
            assert!(
                decode_cdr::<T>(&bytes[..len]).is_err(),
                "{}: a {len}-byte prefix of {} decoded",
                T::TYPE_NAME,
                bytes.len()
            );
        }
    }
    for_every_type!(check);
}

#[test]
fn every_type_has_a_schema_that_starts_with_its_own_definition() {
    fn check<T: Sample>() {
        let schema = T::ros2msg_schema();
        assert!(schema.starts_with(T::MSG_DEFINITION), "{}", T::TYPE_NAME);
        // The table the schema is built from holds the very text the type carries.
        assert_eq!(
            definition::msg_definition(T::TYPE_NAME),
            Some(T::MSG_DEFINITION),
            "{}",
            T::TYPE_NAME
        );
        // Every nested field type has its section.
        let package = T::TYPE_NAME.split('/').next().expect("a package");
        for line in T::MSG_DEFINITION.lines() {
            let ty = line
                .split('#')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .next();
            let Some(ty) = ty.map(|t| t.split('[').next().unwrap_or(t)) else {
                continue;
            };
            if ty.chars().next().is_some_and(char::is_uppercase) || ty.contains('/') {
                let full = if ty.contains('/') {
                    ty.to_string()
                } else {
                    format!("{package}/{ty}")
                };
                let section = format!("{}MSG: {full}\n", definition::DELIMITER);
                assert!(schema.contains(&section), "{} lacks {full}", T::TYPE_NAME);
            }
        }
        assert!(
            T::TYPE_HASH.starts_with("RIHS01_")
                && T::TYPE_HASH.len() == 7 + 64
                && T::TYPE_HASH[7..]
                    .chars()
                    .all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c)),
            "{}: {}",
            T::TYPE_NAME,
            T::TYPE_HASH
        );
    }
    for_every_type!(check);
}

#[test]
fn type_names_and_hashes_are_unique() {
    let mut names = HashSet::new();
    let mut hashes = HashSet::new();
    let mut count = 0;
    macro_rules! record {
        ($($ty:ty),*) => {$(
            count += 1;
            assert!(names.insert(<$ty>::TYPE_NAME), "{} twice", <$ty>::TYPE_NAME);
            assert!(hashes.insert(<$ty>::TYPE_HASH), "hash of {} twice", <$ty>::TYPE_NAME);
        )*};
    }
    record!(
        Time,
        Header,
        Float64MultiArray,
        MultiArrayLayout,
        MultiArrayDimension,
        Vector3,
        Quaternion,
        Vector3Stamped,
        Imu,
        JointState,
        Clock,
        VehicleAngularVelocity,
        IdentificationSample,
        ImuBatch,
        LosError,
        LosStatistics,
        PsdFrame
    );
    assert_eq!(count, 17);
}

#[test]
fn multi_array_schema_nests_layout_then_dimension() {
    let sep = format!("\n{}", definition::DELIMITER);
    let expected = [
        Float64MultiArray::MSG_DEFINITION.to_string(),
        format!(
            "{sep}MSG: std_msgs/MultiArrayLayout\n{}",
            MultiArrayLayout::MSG_DEFINITION
        ),
        format!(
            "{sep}MSG: std_msgs/MultiArrayDimension\n{}",
            MultiArrayDimension::MSG_DEFINITION
        ),
    ]
    .concat();
    assert_eq!(Float64MultiArray::ros2msg_schema(), expected);
}

#[test]
fn eots_msgs_schemas_are_the_package_files_with_header_and_time() {
    let sep = format!("\n{}", definition::DELIMITER);
    let tail = format!(
        "{sep}MSG: std_msgs/Header\n{}{sep}MSG: builtin_interfaces/Time\n{}",
        Header::MSG_DEFINITION,
        Time::MSG_DEFINITION
    );
    for (text, schema, file) in [
        (
            IdentificationSample::MSG_DEFINITION,
            IdentificationSample::ros2msg_schema(),
            "IdentificationSample",
        ),
        (
            LosError::MSG_DEFINITION,
            LosError::ros2msg_schema(),
            "LosError",
        ),
        (
            LosStatistics::MSG_DEFINITION,
            LosStatistics::ros2msg_schema(),
            "LosStatistics",
        ),
        (
            PsdFrame::MSG_DEFINITION,
            PsdFrame::ros2msg_schema(),
            "PsdFrame",
        ),
    ] {
        let path = format!("{}/msg/{file}.msg", env!("CARGO_MANIFEST_DIR"));
        let on_disk = std::fs::read_to_string(&path).expect("read the package's .msg file");
        assert_eq!(text, on_disk, "{path}");
        assert_eq!(schema, format!("{text}{tail}"), "{file}");
    }
    // A schema with no nested type is the bare text.
    assert_eq!(
        VehicleAngularVelocity::ros2msg_schema(),
        VehicleAngularVelocity::MSG_DEFINITION
    );
}

#[test]
fn float64_multi_array_from_data_has_an_empty_layout() {
    let command = Float64MultiArray::from_data(vec![0.5, -0.25]);
    assert_eq!(command.data, [0.5, -0.25]);
    assert_eq!(command.layout, MultiArrayLayout::default());
    assert!(command.layout.dim.is_empty() && command.layout.data_offset == 0);
}

/// `type_hash` (what endpoints announce in discovery) knows every type, by its name.
#[test]
fn every_type_hash_is_found_by_its_name() {
    fn check<T: RosMessage>() {
        assert_eq!(
            eots_msgs::type_hash(T::TYPE_NAME),
            Some(T::TYPE_HASH),
            "{}",
            T::TYPE_NAME
        );
    }
    for_every_type!(check);
    assert_eq!(eots_msgs::type_hash("std_msgs/msg/String"), None);
}
