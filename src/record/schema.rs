//! Built-in `.msg` schema texts and the rosbag2 "ros2msg" full-text layout: the root type's
//! definition, then each dependency after a line of 80 '=' and `MSG: pkg/msg/Type`, depth first
//! in the order rosbag2's local definition source uses (sorted per level, each type once).
//!
//! The standard definitions under `msg/` here are the field and constant lines of the Kilted
//! interface packages (comments left out); a pytest checks them against the installed ones.

use std::collections::BTreeSet;

/// (ROS type name `pkg/msg/Type`, definition text).
const BUILTIN: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Time",
        include_str!("msg/builtin_interfaces/Time.msg"),
    ),
    ("std_msgs/msg/Header", include_str!("msg/std_msgs/Header.msg")),
    ("geometry_msgs/msg/Point", include_str!("msg/geometry_msgs/Point.msg")),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("msg/geometry_msgs/Quaternion.msg"),
    ),
    ("geometry_msgs/msg/Pose", include_str!("msg/geometry_msgs/Pose.msg")),
    (
        "geometry_msgs/msg/PoseStamped",
        include_str!("msg/geometry_msgs/PoseStamped.msg"),
    ),
    (
        "geometry_msgs/msg/Vector3",
        include_str!("msg/geometry_msgs/Vector3.msg"),
    ),
    ("geometry_msgs/msg/Twist", include_str!("msg/geometry_msgs/Twist.msg")),
    (
        "geometry_msgs/msg/TwistStamped",
        include_str!("msg/geometry_msgs/TwistStamped.msg"),
    ),
    ("geometry_msgs/msg/Wrench", include_str!("msg/geometry_msgs/Wrench.msg")),
    (
        "geometry_msgs/msg/WrenchStamped",
        include_str!("msg/geometry_msgs/WrenchStamped.msg"),
    ),
    (
        "geometry_msgs/msg/Transform",
        include_str!("msg/geometry_msgs/Transform.msg"),
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        include_str!("msg/geometry_msgs/TransformStamped.msg"),
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        include_str!("msg/geometry_msgs/PoseWithCovariance.msg"),
    ),
    (
        "geometry_msgs/msg/TwistWithCovariance",
        include_str!("msg/geometry_msgs/TwistWithCovariance.msg"),
    ),
    ("nav_msgs/msg/Odometry", include_str!("msg/nav_msgs/Odometry.msg")),
    ("sensor_msgs/msg/Imu", include_str!("msg/sensor_msgs/Imu.msg")),
    (
        "sensor_msgs/msg/PointField",
        include_str!("msg/sensor_msgs/PointField.msg"),
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        include_str!("msg/sensor_msgs/PointCloud2.msg"),
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        include_str!("msg/diagnostic_msgs/KeyValue.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        include_str!("msg/diagnostic_msgs/DiagnosticStatus.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        include_str!("msg/diagnostic_msgs/DiagnosticArray.msg"),
    ),
    ("rosgraph_msgs/msg/Clock", include_str!("msg/rosgraph_msgs/Clock.msg")),
    ("tf2_msgs/msg/TFMessage", include_str!("msg/tf2_msgs/TFMessage.msg")),
    ("rcl_interfaces/msg/Log", include_str!("msg/rcl_interfaces/Log.msg")),
    (
        "slosh_msgs/msg/ProbeHeights",
        include_str!("../../msg/msg/ProbeHeights.msg"),
    ),
    (
        "slosh_msgs/msg/InterfaceHeights",
        include_str!("../../msg/msg/InterfaceHeights.msg"),
    ),
];

/// The type names with a built-in definition.
pub fn builtin_types() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(n, _)| *n)
}

/// The definition text of one type (`pkg/msg/Type` or `pkg/Type`).
pub fn definition(type_name: &str) -> Option<&'static str> {
    let full = normalize(type_name, "")?;
    BUILTIN.iter().find(|(n, _)| *n == full).map(|(_, t)| *t)
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

/// `pkg/Type` or `pkg/msg/Type` → `pkg/msg/Type`; a bare `Type` takes the package `context`.
fn normalize(name: &str, context: &str) -> Option<String> {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [t] if !context.is_empty() => Some(format!("{context}/msg/{t}")),
        [p, t] => Some(format!("{p}/msg/{t}")),
        [p, "msg", t] => Some(format!("{p}/msg/{t}")),
        _ => None,
    }
}

/// Non-primitive field types of a definition, as `pkg/msg/Type`, sorted and unique.
fn dependencies(text: &str, package: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = code.split_whitespace().next() else {
            continue;
        };
        // strip array / bound suffixes: `Type[]`, `Type[3]`, `string<=10`
        let base = ty.split(['[', '<']).next().unwrap_or(ty);
        if PRIMITIVES.contains(&base) {
            continue;
        }
        if let Some(n) = normalize(base, package) {
            out.insert(n);
        }
    }
    out
}

/// The rosbag2 "ros2msg" full text of `type_name` with all dependencies appended, or the name
/// of the first type that has no definition (built in or in `extra`).
pub fn full_text(type_name: &str, extra: &[(String, String)]) -> Result<String, String> {
    let root = normalize(type_name, "").ok_or_else(|| type_name.to_string())?;
    let lookup = |n: &str| -> Option<String> {
        extra
            .iter()
            .find(|(k, _)| normalize(k, "").as_deref() == Some(n))
            .map(|(_, t)| t.clone())
            .or_else(|| definition(n).map(str::to_string))
    };
    let mut seen = BTreeSet::new();
    fn walk(
        name: &str,
        lookup: &dyn Fn(&str) -> Option<String>,
        seen: &mut BTreeSet<String>,
        depth: usize,
    ) -> Result<String, String> {
        if depth == 0 {
            return Err(format!("{name} (dependency chain too deep)"));
        }
        let text = lookup(name).ok_or_else(|| name.to_string())?;
        let package = name.split('/').next().unwrap_or("");
        let mut out = text.clone();
        for dep in dependencies(&text, package) {
            if seen.insert(dep.clone()) {
                if !out.ends_with('\n') {
                    out.push('\n');
                }
                out.push_str(&"=".repeat(80));
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                out.push_str(&walk(&dep, lookup, seen, depth - 1)?);
            }
        }
        Ok(out)
    }
    seen.insert(root.clone());
    walk(&root, &lookup, &mut seen, 32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_resolves_with_its_dependencies() {
        for t in builtin_types() {
            let text = full_text(t, &[]).unwrap_or_else(|e| panic!("{t}: no definition for {e}"));
            assert!(!text.is_empty());
        }
    }

    #[test]
    fn pose_stamped_layout() {
        let t = full_text("geometry_msgs/msg/PoseStamped", &[]).unwrap();
        let sep = format!("{}\n", "=".repeat(80));
        let parts: Vec<&str> = t.split(&sep).collect();
        // root, then Pose, Point, Quaternion (depth first from Pose), Header, Time
        let names: Vec<&str> = parts[1..]
            .iter()
            .map(|p| p.lines().next().unwrap().trim_start_matches("MSG: "))
            .collect();
        assert_eq!(
            names,
            [
                "geometry_msgs/msg/Pose",
                "geometry_msgs/msg/Point",
                "geometry_msgs/msg/Quaternion",
                "std_msgs/msg/Header",
                "builtin_interfaces/msg/Time"
            ]
        );
        assert!(parts[0].starts_with("std_msgs/Header header\nPose pose\n"));
    }

    #[test]
    fn package_relative_and_constants() {
        let t = full_text("slosh_msgs/msg/InterfaceHeights", &[]).unwrap();
        assert!(t.contains("MSG: slosh_msgs/msg/ProbeHeights\n"));
        let t = full_text("sensor_msgs/msg/PointCloud2", &[]).unwrap();
        assert!(t.contains("MSG: sensor_msgs/msg/PointField\n"));
        let t = full_text("rcl_interfaces/msg/Log", &[]).unwrap();
        assert_eq!(t.matches("MSG: ").count(), 1, "{t}"); // only Time
        assert_eq!(full_text("foo_msgs/msg/Bar", &[]), Err("foo_msgs/msg/Bar".into()));
        let extra = vec![(
            "foo_msgs/msg/Bar".to_string(),
            "float64 x\nstd_msgs/Header h\n".to_string(),
        )];
        assert!(full_text("foo_msgs/Bar", &extra)
            .unwrap()
            .contains("MSG: std_msgs/msg/Header"));
    }
}
