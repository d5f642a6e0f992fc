//! The CDR bytes of the messages the node publishes (and of the fixed-array inputs), against
//! layouts written out by hand from the rules of XCDR1 / plain CDR as ROS 2 uses it:
//!
//! - a 4-byte encapsulation header `00 01 00 00` (CDR, little-endian, no options);
//! - every primitive of size s starts at an offset, counted from the end of that header, that
//!   is a multiple of s (so an f64 after a 7-byte string gets 1 byte of padding, not 5: the
//!   body starts at byte 4 of the buffer);
//! - a string is its u32 length including the NUL, the bytes, the NUL; a sequence is its u32
//!   element count, then the elements; a fixed array (`float64[36]`) has no count.
//!
//! Each expected layout below spells every field and every padding byte count by hand
//! (`pad(n)`), with the body offset of the field after it (`at(k)`); nothing is computed from
//! the structs. The same bytes are checked against the recorder's encoder (`record::cdr`) and,
//! with the `ros` feature, against the serializer the node's DDS publishers use (RustDDS's
//! `CDRSerializerAdapter`, little-endian, the default of ros2-client's `Publisher`).
//!
//! When these layouts were written they were also compared with rclpy's `serialize_message`
//! (Fast-CDR) for the same values: equal in length and in every byte outside the padding,
//! which Fast-CDR leaves uninitialised (so that comparison is not a test here). TFMessage was
//! not compared: no tf2_msgs wheel exists on PyPI.

use super::*;

/// Expected bytes, field by field.
struct Layout(Vec<u8>);

impl Layout {
    /// The encapsulation header: representation CDR_LE (00 01), options 00 00.
    fn new() -> Self {
        Self(vec![0x00, 0x01, 0x00, 0x00])
    }
    /// Asserts that the next field starts at body offset `k` (documents the layout).
    fn at(self, k: usize) -> Self {
        assert_eq!(
            self.0.len() - 4,
            k,
            "hand-written layout: next field expected at body offset {k}"
        );
        self
    }
    fn pad(mut self, n: usize) -> Self {
        self.0.extend(std::iter::repeat_n(0u8, n));
        self
    }
    fn raw(mut self, b: &[u8]) -> Self {
        self.0.extend_from_slice(b);
        self
    }
    fn u8(self, v: u8) -> Self {
        self.raw(&[v])
    }
    fn u32(self, v: u32) -> Self {
        self.raw(&v.to_le_bytes())
    }
    fn i32(self, v: i32) -> Self {
        self.raw(&v.to_le_bytes())
    }
    fn f64(self, v: f64) -> Self {
        self.raw(&v.to_le_bytes())
    }
    fn f64s(self, v: &[f64]) -> Self {
        v.iter().fold(self, |l, &x| l.f64(x))
    }
    /// u32 length with the NUL, the bytes, the NUL (no padding: the caller writes it).
    fn string(self, s: &str) -> Self {
        self.u32(s.len() as u32 + 1).raw(s.as_bytes()).u8(0)
    }
}

/// The bytes both encoders produce for `m`, after checking that they agree.
fn encoded<T: serde::Serialize>(m: &T) -> Vec<u8> {
    let rec = crate::record::cdr(m);
    #[cfg(feature = "ros")]
    {
        use rustdds::no_key::SerializerAdapter;
        type Dds<T> = rustdds::CDRSerializerAdapter<T, byteorder::LittleEndian>;
        let id = <Dds<T> as SerializerAdapter<T>>::output_encoding().to_bytes();
        let body = <Dds<T> as SerializerAdapter<T>>::to_bytes(m).expect("DDS serializer");
        assert_eq!(id, [0x00, 0x01], "DDS representation identifier: CDR_LE");
        assert_eq!(&rec[..4], &[0x00, 0x01, 0x00, 0x00]);
        assert_eq!(&rec[4..], &body[..], "recorder and DDS publisher bytes differ");
    }
    rec
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame_id.into(),
    }
}

#[test]
fn f64_is_little_endian_ieee754() {
    // 1.5 = 0x3FF8_0000_0000_0000, least significant byte first
    let l = Layout::new().f64(1.5);
    assert_eq!(l.0, [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0xF8, 0x3F]);
}

#[test]
fn wrench_stamped() {
    let m = WrenchStamped {
        header: header(3, 5, "tank"),
        wrench: Wrench {
            force: Vector3::from_arr([1.5, 0.0, -2.0]),
            torque: Vector3::from_arr([0.0, 0.25, 0.0]),
        },
    };
    let want = Layout::new()
        .at(0)
        .i32(3)
        .u32(5)
        .at(8)
        .string("tank") // 4 + 5 bytes: ends at 17
        .pad(7) // force.x aligned to 8
        .at(24)
        .f64s(&[1.5, 0.0, -2.0, 0.0, 0.25, 0.0])
        .at(72);
    assert_eq!(encoded(&m), want.0);
}

#[test]
fn interface_heights() {
    let m = InterfaceHeights {
        header: header(1, 2, "tank"),
        probes: vec![ProbeHeights {
            name: "ab".into(),
            x: 0.1,
            interfaces: vec!["s".into()],
            elevation: vec![0.2],
            found: vec![true],
            rest_level: vec![0.3],
        }],
    };
    let want = Layout::new()
        .i32(1)
        .u32(2)
        .string("tank")
        .at(17)
        .pad(3)
        .u32(1) // probes: one element
        .at(24)
        .string("ab")
        .at(31)
        .pad(1) // x: float64
        .at(32)
        .f64(0.1)
        .u32(1) // interfaces: one string
        .string("s")
        .at(50)
        .pad(2)
        .u32(1) // elevation: one float64, already at 56
        .at(56)
        .f64(0.2)
        .u32(1) // found: one bool
        .u8(1)
        .at(69)
        .pad(3)
        .u32(1) // rest_level: one float64
        .at(76)
        .pad(4)
        .f64(0.3)
        .at(88);
    assert_eq!(encoded(&m), want.0);
}

#[test]
fn point_cloud2() {
    let m = PointCloud2 {
        header: header(0, 0, ""),
        height: 1,
        width: 2,
        fields: vec![PointField {
            name: "x".into(),
            offset: 0,
            datatype: PointField::FLOAT32,
            count: 1,
        }],
        is_bigendian: false,
        point_step: 4,
        row_step: 8,
        data: vec![1, 2, 3, 4, 5, 6, 7, 8],
        is_dense: true,
    };
    let want = Layout::new()
        .i32(0)
        .u32(0)
        .string("") // length 1, one NUL: ends at 13
        .pad(3)
        .at(16)
        .u32(1) // height
        .u32(2) // width
        .u32(1) // fields: one PointField
        .string("x")
        .at(34)
        .pad(2)
        .u32(0) // offset
        .u8(7) // datatype FLOAT32
        .at(41)
        .pad(3)
        .u32(1) // count
        .u8(0) // is_bigendian
        .at(49)
        .pad(3)
        .u32(4) // point_step
        .u32(8) // row_step
        .u32(8) // data: 8 bytes, no alignment for u8
        .raw(&[1, 2, 3, 4, 5, 6, 7, 8])
        .u8(1) // is_dense
        .at(73);
    assert_eq!(encoded(&m), want.0);
}

#[test]
fn diagnostic_array() {
    let m = DiagnosticArray {
        header: header(0, 0, ""),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "n".into(),
            message: "".into(),
            hardware_id: "h".into(),
            values: vec![KeyValue {
                key: "k".into(),
                value: "v".into(),
            }],
        }],
    };
    let want = Layout::new()
        .i32(0)
        .u32(0)
        .string("")
        .pad(3)
        .at(16)
        .u32(1) // status: one DiagnosticStatus
        .u8(1) // level WARN (a byte)
        .at(21)
        .pad(3)
        .string("n")
        .at(30)
        .pad(2)
        .string("")
        .at(37)
        .pad(3)
        .string("h")
        .pad(2)
        .at(48)
        .u32(1) // values: one KeyValue
        .string("k")
        .pad(2)
        .string("v")
        .at(66);
    assert_eq!(encoded(&m), want.0);
}

#[test]
fn tf_message() {
    let m = TFMessage {
        transforms: vec![TransformStamped {
            header: header(7, 0, "platform"),
            child_frame_id: "tank".into(),
            transform: Transform {
                translation: Vector3::from_arr([0.5, -0.25, 1.0]),
                rotation: Quaternion::default(),
            },
        }],
    };
    let want = Layout::new()
        .u32(1) // transforms: one TransformStamped
        .i32(7)
        .u32(0)
        .at(12)
        .string("platform")
        .at(25)
        .pad(3)
        .string("tank")
        .at(37)
        .pad(3)
        .at(40)
        .f64s(&[0.5, -0.25, 1.0, 0.0, 0.0, 0.0, 1.0])
        .at(96);
    assert_eq!(encoded(&m), want.0);
}

#[test]
fn clock() {
    let m = Clock {
        clock: Time {
            sec: -1,
            nanosec: 999_999_999,
        },
    };
    let want = Layout::new().raw(&[0xFF; 4]).raw(&[0xFF, 0xC9, 0x9A, 0x3B]).at(8);
    assert_eq!(encoded(&m), want.0);
}

/// Inputs with fixed arrays: `float64[36]` and `float64[9]` carry no element count.
#[test]
fn odometry_and_imu_fixed_arrays_have_no_count() {
    let mut m = Odometry {
        header: header(0, 0, "odom"),
        child_frame_id: "base_link".into(),
        ..Default::default()
    };
    m.pose.covariance.0[0] = 2.0;
    m.twist.covariance.0[35] = 3.0;
    let mut pose_cov = [0.0; 36];
    pose_cov[0] = 2.0;
    let mut twist_cov = [0.0; 36];
    twist_cov[35] = 3.0;
    let want = Layout::new()
        .i32(0)
        .u32(0)
        .string("odom")
        .at(17)
        .pad(3)
        .string("base_link")
        .at(34)
        .pad(6)
        .at(40)
        .f64s(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]) // pose: position, orientation (identity)
        .at(96)
        .f64s(&pose_cov)
        .at(384)
        .f64s(&[0.0; 6]) // twist
        .f64s(&twist_cov)
        .at(720);
    let b = encoded(&m);
    assert_eq!(b, want.0);
    let back: Odometry = cdr_encoding::from_bytes::<Odometry, byteorder::LittleEndian>(&b[4..])
        .unwrap()
        .0;
    assert_eq!(back, m);

    let mut imu = Imu {
        header: header(0, 0, ""),
        linear_acceleration: Vector3::from_arr([0.5, 0.0, 9.81]),
        ..Default::default()
    };
    imu.orientation_covariance[0] = -1.0;
    let mut ocov = [0.0; 9];
    ocov[0] = -1.0;
    let want = Layout::new()
        .i32(0)
        .u32(0)
        .string("")
        .pad(3)
        .at(16)
        .f64s(&[0.0, 0.0, 0.0, 1.0])
        .f64s(&ocov)
        .at(120)
        .f64s(&[0.0; 3])
        .f64s(&[0.0; 9])
        .at(216)
        .f64s(&[0.5, 0.0, 9.81])
        .f64s(&[0.0; 9])
        .at(312);
    let b = encoded(&imu);
    assert_eq!(b, want.0);
    let back: Imu = cdr_encoding::from_bytes::<Imu, byteorder::LittleEndian>(&b[4..])
        .unwrap()
        .0;
    assert_eq!(back, imu);
}
