//! ROS 2 message types used by the node, as plain serde structs whose fields are in `.msg`
//! order (CDR is positional, so the order is the wire format). No middleware dependency: the
//! node marks them as messages in `ros::`, the recorder can serialise them with any CDR
//! encoder. Fixed arrays longer than 32 (covariances) use [`Cov36`], since serde's array
//! impls stop at 32.

use serde::{Deserialize, Serialize};

/// A message with its ROS type name ("pkg/msg/Type").
pub trait RosType {
    const TYPE_NAME: &'static str;
    /// (package, type) for DDS type names.
    fn package_and_type() -> (&'static str, &'static str) {
        let mut it = Self::TYPE_NAME.split('/');
        let pkg = it.next().unwrap_or("");
        let ty = it.nth(1).unwrap_or("");
        (pkg, ty)
    }
}

macro_rules! ros_type {
    ($t:ty, $name:expr) => {
        impl RosType for $t {
            const TYPE_NAME: &'static str = $name;
        }
    };
}

/// builtin_interfaces/msg/Time
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}
impl Time {
    /// Seconds as f64 (sub-ns rounding at the 1e9 s scale does not matter for stamps).
    pub fn to_sec(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
    pub fn from_sec(t: f64) -> Self {
        let ns = (t * 1e9).round() as i64;
        Self::from_nanos(ns)
    }
    pub fn from_nanos(ns: i64) -> Self {
        Self {
            sec: ns.div_euclid(1_000_000_000) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }
    pub fn to_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}
ros_type!(Time, "builtin_interfaces/msg/Time");

/// std_msgs/msg/Header
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}
ros_type!(Header, "std_msgs/msg/Header");

/// geometry_msgs/msg/Point
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_type!(Point, "geometry_msgs/msg/Point");

/// geometry_msgs/msg/Vector3
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_type!(Vector3, "geometry_msgs/msg/Vector3");
impl Vector3 {
    pub fn arr(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
    pub fn from_arr(a: [f64; 3]) -> Self {
        Self {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
}

/// geometry_msgs/msg/Quaternion (the .msg default is the identity, w = 1)
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}
ros_type!(Quaternion, "geometry_msgs/msg/Quaternion");

/// geometry_msgs/msg/Pose
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}
ros_type!(Pose, "geometry_msgs/msg/Pose");

/// geometry_msgs/msg/Twist
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}
ros_type!(Twist, "geometry_msgs/msg/Twist");

/// geometry_msgs/msg/Wrench
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}
ros_type!(Wrench, "geometry_msgs/msg/Wrench");

/// geometry_msgs/msg/Transform
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}
ros_type!(Transform, "geometry_msgs/msg/Transform");

/// geometry_msgs/msg/PoseStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}
ros_type!(PoseStamped, "geometry_msgs/msg/PoseStamped");

/// geometry_msgs/msg/TwistStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    pub header: Header,
    pub twist: Twist,
}
ros_type!(TwistStamped, "geometry_msgs/msg/TwistStamped");

/// geometry_msgs/msg/WrenchStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
ros_type!(WrenchStamped, "geometry_msgs/msg/WrenchStamped");

/// geometry_msgs/msg/TransformStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
ros_type!(TransformStamped, "geometry_msgs/msg/TransformStamped");

/// float64[36], a 6×6 row-major covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cov36(pub [f64; 36]);
impl Default for Cov36 {
    fn default() -> Self {
        Self([0.0; 36])
    }
}
impl Serialize for Cov36 {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        // a tuple, not a sequence: fixed arrays carry no length on the wire
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}
impl<'de> Deserialize<'de> for Cov36 {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Cov36;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Cov36, A::Error> {
                let mut out = [0.0; 36];
                for (k, o) in out.iter_mut().enumerate() {
                    *o = a
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(k, &self))?;
                }
                Ok(Cov36(out))
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// geometry_msgs/msg/PoseWithCovariance
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Cov36,
}
ros_type!(PoseWithCovariance, "geometry_msgs/msg/PoseWithCovariance");

/// geometry_msgs/msg/TwistWithCovariance
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Cov36,
}
ros_type!(TwistWithCovariance, "geometry_msgs/msg/TwistWithCovariance");

/// nav_msgs/msg/Odometry: pose in header.frame_id, twist in child_frame_id (the body).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}
ros_type!(Odometry, "nav_msgs/msg/Odometry");

/// sensor_msgs/msg/Imu: linear_acceleration is specific force (a − g) in the body frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}
ros_type!(Imu, "sensor_msgs/msg/Imu");

/// sensor_msgs/msg/PointField
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}
ros_type!(PointField, "sensor_msgs/msg/PointField");
impl PointField {
    pub const FLOAT32: u8 = 7;
}

/// sensor_msgs/msg/PointCloud2
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    pub data: Vec<u8>,
    pub is_dense: bool,
}
ros_type!(PointCloud2, "sensor_msgs/msg/PointCloud2");

/// diagnostic_msgs/msg/KeyValue
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}
ros_type!(KeyValue, "diagnostic_msgs/msg/KeyValue");

/// diagnostic_msgs/msg/DiagnosticStatus
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
ros_type!(DiagnosticStatus, "diagnostic_msgs/msg/DiagnosticStatus");
impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// diagnostic_msgs/msg/DiagnosticArray
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_type!(DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray");

/// rosgraph_msgs/msg/Clock
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_type!(Clock, "rosgraph_msgs/msg/Clock");

/// tf2_msgs/msg/TFMessage
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}
ros_type!(TFMessage, "tf2_msgs/msg/TFMessage");

/// slosh_msgs/msg/ProbeHeights (msg/msg/ProbeHeights.msg)
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProbeHeights {
    pub name: String,
    pub x: f64,
    pub interfaces: Vec<String>,
    pub elevation: Vec<f64>,
    pub found: Vec<bool>,
    pub rest_level: Vec<f64>,
}
ros_type!(ProbeHeights, "slosh_msgs/msg/ProbeHeights");

/// slosh_msgs/msg/InterfaceHeights (msg/msg/InterfaceHeights.msg)
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InterfaceHeights {
    pub header: Header,
    pub probes: Vec<ProbeHeights>,
}
ros_type!(InterfaceHeights, "slosh_msgs/msg/InterfaceHeights");

/// The (name, .msg type) list of the slosh_msgs structs, in field order, checked against the
/// .msg files by a test.
pub fn slosh_msgs_fields(type_name: &str) -> Option<Vec<(&'static str, &'static str)>> {
    match type_name {
        "ProbeHeights" => Some(vec![
            ("name", "string"),
            ("x", "float64"),
            ("interfaces", "string[]"),
            ("elevation", "float64[]"),
            ("found", "bool[]"),
            ("rest_level", "float64[]"),
        ]),
        "InterfaceHeights" => Some(vec![("header", "std_msgs/Header"), ("probes", "ProbeHeights[]")]),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Field names of a struct, read back from its serde serialisation (serde_json keeps
    /// the declaration order), so the list below is checked against the struct itself too.
    fn serde_field_names<T: Serialize>(v: &T) -> Vec<String> {
        let s = serde_json::to_string(v).unwrap();
        let m: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&s).unwrap();
        let _ = &m;
        // serde_json::Map is sorted unless preserve_order; recover the order from the text
        let mut names = vec![];
        let mut depth = 0;
        let bytes = s.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            match bytes[i] {
                b'{' | b'[' => depth += 1,
                b'}' | b']' => depth -= 1,
                b'"' => {
                    let j = i + 1 + s[i + 1..].find('"').unwrap();
                    if depth == 1 && bytes.get(j + 1) == Some(&b':') {
                        names.push(s[i + 1..j].to_string());
                    }
                    i = j;
                }
                _ => {}
            }
            i += 1;
        }
        names
    }

    /// Parses a .msg file into (name, type) pairs, skipping comments and constants.
    fn parse_msg(text: &str) -> Vec<(String, String)> {
        text.lines()
            .filter_map(|l| {
                let l = l.split('#').next().unwrap().trim();
                if l.is_empty() || l.contains('=') {
                    return None;
                }
                let mut it = l.split_whitespace();
                let ty = it.next()?.to_string();
                let name = it.next()?.to_string();
                Some((name, ty))
            })
            .collect()
    }

    #[test]
    fn slosh_msgs_match_the_msg_files() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("msg/msg");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            let parsed = parse_msg(&std::fs::read_to_string(&path).unwrap());
            let want = slosh_msgs_fields(&stem).unwrap_or_else(|| panic!("no Rust struct for {stem}.msg"));
            let want: Vec<(String, String)> = want.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
            assert_eq!(parsed, want, "{stem}.msg");
            let names: Vec<String> = want.iter().map(|w| w.0.clone()).collect();
            let got = match stem.as_str() {
                "ProbeHeights" => serde_field_names(&ProbeHeights::default()),
                "InterfaceHeights" => serde_field_names(&InterfaceHeights::default()),
                _ => unreachable!(),
            };
            assert_eq!(got, names, "{stem} struct field order");
            n += 1;
        }
        assert_eq!(n, 2);
    }

    /// Time's split of negative seconds and the DDS type names (the CDR bytes of every
    /// message the node publishes are in `msgs_cdr_tests.rs`).
    #[test]
    fn time_and_type_names() {
        let t = Time::from_sec(-1.25);
        assert_eq!((t.sec, t.nanosec), (-2, 750_000_000));
        assert!((t.to_sec() + 1.25).abs() < 1e-12);
        assert_eq!(PoseStamped::package_and_type(), ("geometry_msgs", "PoseStamped"));
    }
}

#[cfg(test)]
#[path = "msgs_cdr_tests.rs"]
mod cdr_tests;
