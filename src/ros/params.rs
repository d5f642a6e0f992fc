//! The node's ROS parameters: the whole [`Config`] (flattened to dotted names such as
//! `solver.dx`) plus the node's own settings ([`NodeParams`]: inputs, mount, frames, output
//! rates). Values are kept as YAML values (what parameter files hold) and converted to ROS
//! parameter values at the service boundary. Descriptions of the `Config` parameters are the
//! doc comments of src/config/*.rs and, for the solver parameters, src/mps/params.rs (units,
//! defaults and ranges), read at build time so they cannot drift from the code.

use crate::config::Config;
use serde::{Deserialize, Serialize};
use serde_yaml_ng::{Mapping, Value};
use std::collections::BTreeMap;

/// Node settings outside the solver configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    pub input: InputParams,
    pub mount: MountParams,
    pub frames: FrameParams,
    pub output: OutputParams,
    pub use_sim_time: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputParams {
    pub source: String,
    pub use_imu: bool,
    pub twist_in_body: bool,
    pub filter_cutoff: f64,
    pub max_linear_acceleration: f64,
    pub max_angular_acceleration: f64,
    pub max_gap: f64,
    pub restart_threshold: f64,
    pub twist_tolerance: f64,
    pub timeout: f64,
}
impl Default for InputParams {
    fn default() -> Self {
        Self {
            source: "pose_twist".into(),
            use_imu: false,
            twist_in_body: true,
            filter_cutoff: 5.0,
            max_linear_acceleration: 50.0,
            max_angular_acceleration: 50.0,
            max_gap: 1.0,
            restart_threshold: 1.0,
            twist_tolerance: 0.02,
            timeout: 1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MountParams {
    pub xyz: Vec<f64>,
    pub rpy: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrameParams {
    pub platform: String,
    pub tank: String,
}
impl Default for FrameParams {
    fn default() -> Self {
        Self {
            platform: "base_link".into(),
            tank: "tank".into(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputParams {
    pub cloud_rate: f64,
    pub diagnostics_rate: f64,
    pub max_particle_speed: f64,
    pub max_lag: f64,
}
impl Default for OutputParams {
    fn default() -> Self {
        Self {
            cloud_rate: 1.0,
            diagnostics_rate: 1.0,
            max_particle_speed: 2.0,
            max_lag: 0.5,
        }
    }
}

impl NodeParams {
    pub fn validate(&self) -> Result<(), String> {
        let i = &self.input;
        if !["pose_twist", "odometry", "prescribed"].contains(&i.source.as_str()) {
            return Err(format!(
                "parameter `input.source` = {}: expected \"pose_twist\", \"odometry\" or \"prescribed\"",
                i.source
            ));
        }
        for (k, v, lo, hi) in [
            ("input.filter_cutoff", i.filter_cutoff, 0.0, 1e4),
            ("input.max_linear_acceleration", i.max_linear_acceleration, 1e-3, 1e4),
            ("input.max_angular_acceleration", i.max_angular_acceleration, 1e-3, 1e4),
            ("input.max_gap", i.max_gap, 1e-3, 1e6),
            ("input.restart_threshold", i.restart_threshold, 0.0, 1e6),
            ("input.twist_tolerance", i.twist_tolerance, 0.0, 10.0),
            ("input.timeout", i.timeout, 1e-3, 1e6),
            ("output.cloud_rate", self.output.cloud_rate, 0.0, 100.0),
            ("output.diagnostics_rate", self.output.diagnostics_rate, 0.01, 100.0),
            ("output.max_particle_speed", self.output.max_particle_speed, 0.0, 1e3),
            ("output.max_lag", self.output.max_lag, 0.0, 3600.0),
        ] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(format!("parameter `{k}` = {v}: expected a number in [{lo}, {hi}]"));
            }
        }
        super::catch_up::validate(self.output.max_lag)?;
        for (k, v) in [("mount.xyz", &self.mount.xyz), ("mount.rpy", &self.mount.rpy)] {
            if !(v.is_empty() || v.len() == 3) || v.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "parameter `{k}` = {v:?}: expected 3 finite numbers (or empty for zero)"
                ));
            }
        }
        Ok(())
    }
    pub fn mount_xyz(&self) -> [f64; 3] {
        arr3(&self.mount.xyz)
    }
    pub fn mount_rpy(&self) -> [f64; 3] {
        arr3(&self.mount.rpy)
    }
}

fn arr3(v: &[f64]) -> [f64; 3] {
    if v.len() == 3 {
        [v[0], v[1], v[2]]
    } else {
        [0.0; 3]
    }
}

/// Descriptions of the node's own parameters (unit; range; live or not).
fn node_description(name: &str) -> &'static str {
    match name {
        "input.source" => "Platform input: \"pose_twist\" (geometry_msgs PoseStamped on platform/pose + TwistStamped on platform/twist), \"odometry\" (nav_msgs/Odometry on platform/odom) or \"prescribed\" (motion.* of this configuration, driven by the wall clock or /clock). Default pose_twist.",
        "input.use_imu" => "Subscribe sensor_msgs/Imu on platform/imu and use its linear acceleration (specific force, platform frame, IMU at the platform origin) instead of differentiated velocities. Default false.",
        "input.twist_in_body" => "TwistStamped is expressed in the platform (body) frame; false = world frame. Default true.",
        "input.filter_cutoff" => "Hz, cutoff of the first-order causal low-pass applied to differentiated (and IMU) accelerations; 0 = no filter. Default 5. Range [0, 1e4]. Live.",
        "input.max_linear_acceleration" => "m/s², tank-origin accelerations beyond this are clamped (WARN). Default 50. Range [1e-3, 1e4]. Live.",
        "input.max_angular_acceleration" => "rad/s², angular accelerations beyond this are clamped (WARN). Default 50. Range [1e-3, 1e4]. Live.",
        "input.max_gap" => "s, a larger gap between pose stamps resets the solver to rest (WARN). Default 1.",
        "input.restart_threshold" => "s, a stamp further back than this is a restart (bag replayed): solver reset to rest; smaller steps back are rejected. Default 1.",
        "input.twist_tolerance" => "s, a twist or IMU sample pairs with a pose when their stamps differ by at most this; otherwise velocities come from differencing poses. Default 0.02.",
        "input.timeout" => "s (wall clock), no input for this long: the solver holds and warns. Default 1. Live.",
        "mount.xyz" => "m, origin of the tank frame (bottom-left corner of the section) in the platform frame [x, y, z]. Default [0, 0, 0].",
        "mount.rpy" => "rad, orientation of the tank frame in the platform frame (fixed-axis roll, pitch, yaw). The section is the tank x-z plane: yaw pi/2 puts it athwartships (driven by platform roll). Default [0, 0, 0].",
        "frames.platform" => "Platform frame id (parent of the tank in /tf_static). Default base_link.",
        "frames.tank" => "Tank frame id of all outputs (x along the tank from the left wall, z up from the bottom). Default tank.",
        "output.cloud_rate" => "Hz, rate of the particle PointCloud2 on particles; 0 = off. Default 1. Range [0, 100]. Live.",
        "output.diagnostics_rate" => "Hz, rate of /diagnostics. Default 1. Range [0.01, 100].",
        "output.max_particle_speed" => "m/s, a particle faster than this counts as solver divergence: the solver is reset to rest before the outputs go wrong (sloshing speeds are cm/s to dm/s); 0 = only the solver's own guard. Default 2. Range [0, 1000]. Live.",
        "output.max_lag" => "s, when the solver is further behind the newest input than this, it skips ahead to it: the liquid state is kept, its time line moves forward, and the skipped interval is reported in /diagnostics (lag_skips); 0 = never skip (the lag may grow). Default 0.5 (the lag at which the solver status warns). Range 0 or [0.05, 3600]. Live.",
        "use_sim_time" => "Use /clock (rosgraph_msgs/Clock) as time: the prescribed motion follows it. Default false.",
        _ => "",
    }
}

/// Parameters that may change while the node runs; everything else defines the case.
pub fn is_live(name: &str) -> bool {
    matches!(
        name,
        "run.output_rate"
            | "probes.x"
            | "probes.names"
            | "input.filter_cutoff"
            | "input.max_linear_acceleration"
            | "input.max_angular_acceleration"
            | "input.timeout"
            | "output.cloud_rate"
            | "output.max_particle_speed"
            | "output.max_lag"
            | "linear.enabled"
            | "linear.modes"
            | "linear.damping"
    )
}

const NODE_KEYS: [&str; 5] = ["input", "mount", "frames", "output", "use_sim_time"];

fn is_node_key(name: &str) -> bool {
    NODE_KEYS.contains(&name.split('.').next().unwrap_or(""))
}

/// Flattens nested mappings to dotted names; sequences and scalars are leaves.
pub fn flatten(v: &Value) -> BTreeMap<String, Value> {
    fn go(prefix: &str, v: &Value, out: &mut BTreeMap<String, Value>) {
        match v {
            Value::Mapping(m) => {
                for (k, val) in m {
                    let key = match k.as_str() {
                        Some(s) => s.to_string(),
                        None => serde_yaml_ng::to_string(k).unwrap_or_default().trim().to_string(),
                    };
                    let name = if prefix.is_empty() {
                        key
                    } else {
                        format!("{prefix}.{key}")
                    };
                    go(&name, val, out);
                }
            }
            _ => {
                out.insert(prefix.to_string(), v.clone());
            }
        }
    }
    let mut out = BTreeMap::new();
    go("", v, &mut out);
    out
}

fn nest(values: &BTreeMap<String, Value>, node: bool) -> Value {
    // dotted keys are unflattened by the config loader; NodeParams needs them nested
    let mut root = Mapping::new();
    for (k, v) in values.iter().filter(|(k, _)| is_node_key(k) == node) {
        let parts: Vec<&str> = k.split('.').collect();
        let mut cur = &mut root;
        for p in &parts[..parts.len() - 1] {
            let e = cur
                .entry(Value::from(*p))
                .or_insert_with(|| Value::Mapping(Mapping::new()));
            cur = e.as_mapping_mut().expect("mapping");
        }
        cur.insert(Value::from(parts[parts.len() - 1]), v.clone());
    }
    Value::Mapping(root)
}

/// Parameter type of a value (the ROS ParameterType code).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PType {
    Bool = 1,
    Integer = 2,
    Double = 3,
    String = 4,
    BoolArray = 6,
    IntegerArray = 7,
    DoubleArray = 8,
    StringArray = 9,
}

fn ptype_of(v: &Value) -> Option<PType> {
    Some(match v {
        Value::Bool(_) => PType::Bool,
        Value::Number(n) if n.is_i64() || n.is_u64() => PType::Integer,
        Value::Number(_) => PType::Double,
        Value::String(_) => PType::String,
        Value::Sequence(s) => match s.first() {
            Some(Value::Bool(_)) => PType::BoolArray,
            Some(Value::Number(n)) if n.is_i64() || n.is_u64() => PType::IntegerArray,
            Some(Value::Number(_)) => PType::DoubleArray,
            Some(Value::String(_)) => PType::StringArray,
            _ => return None,
        },
        _ => return None,
    })
}

/// `v` converted to type `ty` where that loses nothing (integers where doubles are declared).
pub fn coerce(v: &Value, ty: PType) -> Result<Value, String> {
    let as_f = |x: &Value| x.as_f64().map(Value::from);
    let bad = || {
        format!(
            "expected a value of type {ty:?}, got {}",
            serde_yaml_ng::to_string(v).unwrap_or_default().trim()
        )
    };
    match (ty, v) {
        (PType::Double, Value::Number(_)) => as_f(v).ok_or_else(bad),
        (PType::DoubleArray, Value::Sequence(s)) => s
            .iter()
            .map(|x| as_f(x).ok_or_else(bad))
            .collect::<Result<Vec<_>, _>>()
            .map(Value::Sequence),
        (PType::IntegerArray | PType::BoolArray | PType::StringArray, Value::Sequence(s)) if s.is_empty() => {
            Ok(v.clone())
        }
        (PType::DoubleArray, _) => Err(bad()),
        _ if ptype_of(v) == Some(ty) => Ok(v.clone()),
        _ => Err(bad()),
    }
}

/// One declared parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub ty: PType,
    pub description: String,
    pub live: bool,
}

/// Declared parameters and their current values.
#[derive(Clone, Debug)]
pub struct ParamSet {
    pub decls: BTreeMap<String, Decl>,
    pub values: BTreeMap<String, Value>,
}

/// Doc comments of the config structs: (`<prefix>.<field>`, text), the first paragraph of
/// each (the unit, default and range; later paragraphs are notes for the code's readers).
/// A field's key is its `#[serde(rename = "...")]` where it has one; `#[serde(skip)]` fields
/// are no parameters.
fn config_docs() -> BTreeMap<String, String> {
    let src = [
        include_str!("../config/tank.rs"),
        include_str!("../config/layers.rs"),
        include_str!("../config/solver.rs"),
        include_str!("../mps/params.rs"),
        include_str!("../config/motion.rs"),
        include_str!("../config/initial.rs"),
        include_str!("../config/probes.rs"),
        include_str!("../config/run.rs"),
        include_str!("../config/record.rs"),
        include_str!("../config/linear.rs"),
    ]
    .join("\n");
    let prefixes: BTreeMap<&str, Vec<&str>> = [
        ("TankConfig", vec!["tank"]),
        ("LayersConfig", vec!["layers"]),
        ("SolverConfig", vec!["solver"]),
        ("Params", vec!["solver"]),
        ("MotionConfig", vec!["motion"]),
        ("HarmonicConfig", vec!["motion.roll", "motion.sway", "motion.heave"]),
        ("InitialConfig", vec!["initial"]),
        ("ProbesConfig", vec!["probes"]),
        ("RunConfig", vec!["run"]),
        ("RecordConfig", vec!["record"]),
        ("LinearConfig", vec!["linear"]),
    ]
    .into_iter()
    .collect();
    let mut out = BTreeMap::new();
    let mut current: Option<&Vec<&str>> = None;
    let mut doc: Vec<&str> = vec![];
    // the doc's first paragraph is complete (a blank `///` line was seen)
    let mut first_done = false;
    let mut rename: Option<&str> = None;
    let mut skip = false;
    let mut last_doc = String::new();
    for line in src.lines() {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("pub struct ") {
            let name = rest.split(|c: char| !c.is_alphanumeric()).next().unwrap_or("");
            current = prefixes.get(name);
            doc.clear();
            first_done = false;
            continue;
        }
        if line.starts_with('}') {
            current = None;
        }
        if let Some(d) = t.strip_prefix("///") {
            let d = d.trim();
            if d.is_empty() {
                first_done = !doc.is_empty();
            } else if !first_done {
                doc.push(d);
            }
            continue;
        }
        if let Some(attr) = t.strip_prefix("#[serde(") {
            skip |= attr.starts_with("skip") || attr.starts_with("flatten");
            if let Some(r) = attr.strip_prefix("rename = \"") {
                rename = r.split('"').next();
            }
        }
        if let (Some(pfx), Some(rest)) = (current, t.strip_prefix("pub ")) {
            if let Some((field, _)) = rest.split_once(':') {
                // a field without its own doc shares the one above it (pivot_x, pivot_z)
                let text = if doc.is_empty() {
                    last_doc.clone()
                } else {
                    doc.join(" ")
                };
                if !skip {
                    for p in pfx {
                        out.insert(format!("{p}.{}", rename.unwrap_or(field)), text.clone());
                    }
                }
                last_doc = text;
            }
        }
        if !t.starts_with("#[") {
            doc.clear();
            first_done = false;
            rename = None;
            skip = false;
        }
    }
    out
}

impl ParamSet {
    /// Defaults of every parameter, with types and descriptions.
    pub fn declare() -> Self {
        let docs = config_docs();
        let mut values = flatten(&serde_yaml_ng::to_value(Config::default()).expect("config serialises"));
        values.extend(flatten(
            &serde_yaml_ng::to_value(NodeParams::default()).expect("serialises"),
        ));
        let mut decls = BTreeMap::new();
        for (k, v) in &values {
            let ty = ptype_of(v).unwrap_or(match k.as_str() {
                // empty by default: the type is not in the value
                "mount.xyz" | "mount.rpy" | "linear.damping" => PType::DoubleArray,
                _ => PType::StringArray,
            });
            let description = if is_node_key(k) {
                node_description(k).to_string()
            } else {
                docs.get(k).cloned().unwrap_or_default()
            };
            let live = is_live(k);
            let description = if live || description.is_empty() {
                description
            } else {
                format!("{description} Structural: read at start only.")
            };
            decls.insert(k.clone(), Decl { ty, description, live });
        }
        Self { decls, values }
    }

    /// Applies a parameter file's `ros__parameters` (node `node_name`, `/**` or the first one).
    pub fn apply_file(&mut self, path: &std::path::Path, node_name: &str) -> Result<(), String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("--params-file {}: {e}", path.display()))?;
        let root: Value =
            serde_yaml_ng::from_str(&text).map_err(|e| format!("--params-file {}: {e}", path.display()))?;
        let map = root
            .as_mapping()
            .ok_or_else(|| format!("--params-file {}: not a mapping", path.display()))?;
        let pick = |key: &str| map.get(key).and_then(|v| v.get("ros__parameters"));
        let params = pick(node_name)
            .or_else(|| pick(&format!("/{node_name}")))
            .or_else(|| pick("/**"))
            .or_else(|| map.values().find_map(|v| v.get("ros__parameters")))
            .ok_or_else(|| {
                format!(
                    "--params-file {}: no `<node>: ros__parameters:` section",
                    path.display()
                )
            })?;
        for (k, v) in flatten(params) {
            let v = if k == "motion.table" {
                // relative table paths are relative to the parameter file
                match v.as_str() {
                    Some(s) if !s.is_empty() && std::path::Path::new(s).is_relative() => Value::from(
                        path.parent()
                            .unwrap_or(std::path::Path::new("."))
                            .join(s)
                            .to_string_lossy()
                            .into_owned(),
                    ),
                    _ => v,
                }
            } else {
                v
            };
            self.set_initial(&k, &v)
                .map_err(|e| format!("--params-file {}: {e}", path.display()))?;
        }
        Ok(())
    }

    /// Sets a value before the node starts (no live/structural rule).
    pub fn set_initial(&mut self, name: &str, v: &Value) -> Result<(), String> {
        let d = self
            .decls
            .get(name)
            .ok_or_else(|| format!("unknown parameter `{name}`"))?;
        let v = coerce(v, d.ty).map_err(|e| format!("parameter `{name}`: {e}"))?;
        self.values.insert(name.to_string(), v);
        Ok(())
    }

    /// The typed configurations of the current values, validated.
    pub fn resolve(&self) -> Result<(Config, NodeParams), String> {
        resolve(&self.values)
    }

    /// A set request at run time: refused (with the reason) for unknown names, wrong types,
    /// structural parameters and values that fail validation; `Ok` returns the new values.
    pub fn try_set(
        &self,
        changes: &[(String, Value)],
    ) -> Result<(BTreeMap<String, Value>, Config, NodeParams), String> {
        let mut next = self.values.clone();
        for (name, v) in changes {
            let d = self
                .decls
                .get(name)
                .ok_or_else(|| format!("parameter `{name}` is not declared by this node"))?;
            let v = coerce(v, d.ty).map_err(|e| format!("parameter `{name}`: {e}"))?;
            if !d.live && self.values.get(name) != Some(&v) {
                return Err(format!(
                    "parameter `{name}` is structural (it defines the tank, the liquid, the particle lattice or the inputs) and cannot change while the node runs; restart the node with the new value"
                ));
            }
            next.insert(name.clone(), v);
        }
        let (cfg, np) = resolve(&next)?;
        Ok((next, cfg, np))
    }

    /// Every current value as a ROS 2 parameter file for `node_name` (what the node resolved;
    /// the recorder stores it with the run).
    pub fn to_yaml(&self, node_name: &str) -> String {
        let mut all = nest(&self.values, false);
        if let (Value::Mapping(a), Value::Mapping(b)) = (&mut all, nest(&self.values, true)) {
            a.extend(b);
        }
        let mut inner = Mapping::new();
        inner.insert("ros__parameters".into(), all);
        let mut doc = Mapping::new();
        doc.insert(node_name.into(), Value::Mapping(inner));
        serde_yaml_ng::to_string(&Value::Mapping(doc)).unwrap_or_default()
    }

    /// Names listed by `list_parameters` (rclcpp semantics for prefixes and depth).
    pub fn list(&self, prefixes: &[String], depth: u64) -> (Vec<String>, Vec<String>) {
        let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
        let mut names = vec![];
        let mut pfx: Vec<String> = vec![];
        for name in self.decls.keys() {
            let ok = (prefixes.is_empty() && within(name))
                || prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(within)
                });
            if ok {
                names.push(name.clone());
                if let Some((ns, _)) = name.rsplit_once('.') {
                    if !pfx.iter().any(|p| p == ns) {
                        pfx.push(ns.to_string());
                    }
                }
            }
        }
        (names, pfx)
    }
}

fn resolve(values: &BTreeMap<String, Value>) -> Result<(Config, NodeParams), String> {
    let mut doc = Mapping::new();
    let mut inner = Mapping::new();
    inner.insert("ros__parameters".into(), nest(values, false));
    doc.insert("slosh_node".into(), Value::Mapping(inner));
    let text = serde_yaml_ng::to_string(&Value::Mapping(doc)).map_err(|e| e.to_string())?;
    let cfg = Config::from_yaml_str(&text).map_err(|e| e.to_string())?;
    let np: NodeParams = serde_path_to_error::deserialize(nest(values, true))
        .map_err(|e| format!("parameter `{}`: {}", e.path(), e.inner()))?;
    np.validate()?;
    cfg.record.validate().map_err(|e| e.to_string())?;
    Ok((cfg, np))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_declared_typed_and_described() {
        let p = ParamSet::declare();
        assert!(p.decls.len() > 50, "{}", p.decls.len());
        for (k, d) in &p.decls {
            assert!(!d.description.is_empty(), "{k} has no description");
        }
        assert_eq!(p.decls["solver.dx"].ty, PType::Double);
        assert!(p.decls["solver.dx"].description.contains("m, particle spacing") && !p.decls["solver.dx"].live);
        assert!(p.decls["motion.pivot_z"].description.contains("pivot"));
        assert!(p.decls["motion.roll.amplitude"].description.contains("degrees"));
        assert_eq!(p.decls["solver.ppe_max_iter"].ty, PType::Integer);
        // the solver keys take their text from mps::Params: unit, default and range
        for (k, d) in p.decls.iter().filter(|(k, _)| k.starts_with("solver.")) {
            assert!(d.description.contains("Default"), "{k}: {}", d.description);
            assert!(
                !d.description.contains("[`"),
                "{k}: a rustdoc link in {}",
                d.description
            );
            if matches!(d.ty, PType::Double | PType::Integer) {
                assert!(d.description.to_lowercase().contains("range"), "{k}: {}", d.description);
            }
        }
        assert!(p.decls["solver.ppe_deflation_cell"].description.contains("deflated CG"));
        assert!(p.decls["solver.density_compression_only"]
            .description
            .contains("compression"));
        assert!(!p.decls.contains_key("solver.divergence_speed") && !p.decls.contains_key("solver.params"));
        // the first paragraph only: the notes below it are for the code's readers
        assert!(!p.decls["solver.stabilization"].description.contains("Why:"));
        assert_eq!(p.decls["probes.x"].ty, PType::DoubleArray);
        assert_eq!(p.decls["layers.names"].ty, PType::StringArray);
        assert_eq!(p.decls["mount.xyz"].ty, PType::DoubleArray);
        let (c, n) = p.resolve().unwrap();
        assert_eq!(c, Config::default());
        assert_eq!(n, NodeParams::default());
        // the resolved file reads back to the same values
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("r.yaml");
        std::fs::write(&f, p.to_yaml("slosh_node")).unwrap();
        let mut q = ParamSet::declare();
        q.values.clear();
        q.apply_file(&f, "slosh_node").unwrap();
        assert_eq!(q.values, p.values);
    }

    #[test]
    fn live_and_structural_sets() {
        let p = ParamSet::declare();
        let (vals, cfg, _) = p.try_set(&[("run.output_rate".into(), Value::from(20))]).unwrap();
        assert_eq!(cfg.run.output_rate, 20.0);
        assert_eq!(vals["run.output_rate"], Value::from(20.0));
        let e = p.try_set(&[("solver.dx".into(), Value::from(0.02))]).unwrap_err();
        assert!(e.contains("structural"), "{e}");
        // the same value again is not a change
        assert!(p.try_set(&[("solver.dx".into(), Value::from(0.01))]).is_ok());
        let e = p.try_set(&[("probes.x".into(), Value::from(vec![5.0]))]).unwrap_err();
        assert!(e.contains("probes.x[0]"), "{e}");
        let e = p
            .try_set(&[("run.output_rate".into(), Value::from("fast"))])
            .unwrap_err();
        assert!(e.contains("type"), "{e}");
        assert!(p
            .try_set(&[("nope".into(), Value::from(1))])
            .unwrap_err()
            .contains("not declared"));
        let (names, pfx) = p.list(&["motion.roll".into()], 0);
        assert_eq!(
            names,
            vec![
                "motion.roll.amplitude",
                "motion.roll.frequency",
                "motion.roll.phase_deg"
            ]
        );
        assert_eq!(pfx, vec!["motion.roll"]);
    }

    /// Every shipped parameter file loads as the node loads it.
    #[test]
    fn every_shipped_parameter_file_resolves() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
        let mut n = 0;
        for f in std::fs::read_dir(&dir).unwrap() {
            let path = f.unwrap().path();
            if path.extension().is_some_and(|e| e == "yaml") {
                let mut p = ParamSet::declare();
                p.apply_file(&path, "slosh_node").unwrap();
                p.resolve().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                n += 1;
            }
        }
        assert!(n >= 5, "{n} files");
    }

    #[test]
    fn parameter_file_and_overrides() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.yaml");
        std::fs::write(
            &f,
            "/**:\n  ros__parameters:\n    solver: {dx: 0.02}\n    input.source: prescribed\n    mount: {xyz: [1, 0, 0]}\n    motion: {table: t.csv}\n",
        )
        .unwrap();
        let mut p = ParamSet::declare();
        p.apply_file(&f, "slosh_node").unwrap();
        p.set_initial("run.output_rate", &Value::from(10)).unwrap();
        assert_eq!(p.values["mount.xyz"], Value::from(vec![1.0, 0.0, 0.0]));
        assert!(p.values["motion.table"].as_str().unwrap().ends_with("/t.csv"));
        p.values.insert("motion.table".into(), Value::from(""));
        let (c, n) = p.resolve().unwrap();
        assert_eq!((c.solver.dx, c.run.output_rate), (0.02, 10.0));
        assert_eq!(n.input.source, "prescribed");
        assert!(p
            .set_initial("tank.lenght", &Value::from(1.0))
            .unwrap_err()
            .contains("unknown"));
        p.set_initial("input.source", &Value::from("bogus")).unwrap();
        assert!(p.resolve().unwrap_err().contains("input.source"));
    }
}
