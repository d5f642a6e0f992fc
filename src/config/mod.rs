//! Typed configuration, one struct per subsystem, loaded from a ROS 2 parameter YAML file
//! (`<node>: ros__parameters: {...}`, nested maps or dotted keys) and validated with errors
//! that name the key, the value and what was expected. Every field states its unit, default
//! and valid range. One file per section, each with its own `validate`; [`Config::validate`]
//! calls them in file order and passes the cross-section facts (tank size, liquid depth).

mod error;
mod initial;
mod layers;
mod linear;
mod motion;
mod probes;
mod record;
mod run;
mod solver;
mod tank;

pub use error::ConfigError;
pub use initial::InitialConfig;
pub use layers::LayersConfig;
pub use linear::LinearConfig;
pub use motion::{HarmonicConfig, MotionConfig};
pub use probes::ProbesConfig;
pub use record::RecordConfig;
pub use run::RunConfig;
pub use solver::{DtMode, SolverConfig};
pub use tank::TankConfig;

use error::err;
use serde::{Deserialize, Serialize};

/// The whole configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub tank: TankConfig,
    pub layers: LayersConfig,
    pub solver: SolverConfig,
    pub motion: MotionConfig,
    pub initial: InitialConfig,
    pub probes: ProbesConfig,
    pub run: RunConfig,
    /// Recording of the node's run to a rosbag2 bag (SPEC §7).
    pub record: RecordConfig,
    /// The linear modal model beside the MPS (SPEC §6).
    pub linear: LinearConfig,
}

impl Config {
    /// Parses ROS 2 parameter YAML and validates it.
    pub fn from_yaml_str(text: &str) -> Result<Self, ConfigError> {
        let root: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(text).map_err(|e| err("<file>", "unparsable YAML", format!("valid YAML ({e})")))?;
        let params = find_params(&root).ok_or_else(|| {
            err(
                "<root>",
                "no `ros__parameters`",
                "a ROS 2 parameter file `<node>: ros__parameters: {...}`",
            )
        })?;
        let nested = unflatten(params);
        let cfg: Config = serde_path_to_error::deserialize(nested.clone()).map_err(|e| {
            let mut key = e.path().to_string();
            let mut expected = e.into_inner().to_string();
            // the flattened solver parameters lose the path below `solver` (see locate_error)
            if key == "solver" {
                if let Some((field, msg)) = nested.get("solver").and_then(solver::locate_error) {
                    key = format!("solver.{field}");
                    expected = msg;
                }
            }
            // serde says "unknown variant `x`, expected `a` or `b`": the value is shown already
            if let Some((_, choices)) = expected
                .strip_prefix("unknown variant ")
                .and_then(|r| r.split_once(", expected "))
            {
                expected = choices.to_string();
            }
            let value = scalar_at(&nested, &key).unwrap_or_else(|| "?".into());
            err(&key, value, expected)
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and validates a parameter file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("<file>", path.display(), format!("a readable file ({e})")))?;
        let mut cfg = Self::from_yaml_str(&text)?;
        if !cfg.motion.table.is_empty() {
            let p = std::path::Path::new(&cfg.motion.table);
            if p.is_relative() {
                if let Some(dir) = path.parent() {
                    cfg.motion.table = dir.join(p).to_string_lossy().into_owned();
                }
            }
        }
        Ok(cfg)
    }

    /// [`Self::from_file`] at another particle spacing: with `Some(dx)`, `solver.dx` is set to it
    /// and dt scaled in proportion ([`SolverConfig::set_dx`]), then validated again.
    pub fn from_file_at_dx(path: &std::path::Path, dx: Option<f64>) -> Result<Self, ConfigError> {
        let mut cfg = Self::from_file(path)?;
        if let Some(dx) = dx {
            cfg.solver.set_dx(dx);
            cfg.validate()?;
        }
        Ok(cfg)
    }

    /// The configuration as ROS 2 parameter YAML (what the node resolved).
    pub fn to_yaml(&self) -> String {
        let mut m = serde_yaml_ng::Mapping::new();
        let mut inner = serde_yaml_ng::Mapping::new();
        inner.insert(
            "ros__parameters".into(),
            serde_yaml_ng::to_value(self).expect("config serialises"),
        );
        m.insert("slosh_node".into(), serde_yaml_ng::Value::Mapping(inner));
        serde_yaml_ng::to_string(&m).expect("config serialises")
    }

    /// Checks every range and every cross-field rule (the `record` section is checked where a
    /// recording starts, `RecordConfig::validate`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.tank.validate()?;
        self.layers.validate(&self.tank)?;
        self.solver.validate(self.layers.depth().min(self.tank.length))?;
        self.motion.validate()?;
        self.initial.validate()?;
        self.probes.validate(&self.tank)?;
        self.run.validate()?;
        self.linear.validate(self.layers.density.len())
    }
}

/// The scalar at a dotted key path (`solver.density_kernel`), as written, for error messages.
fn scalar_at(root: &serde_yaml_ng::Value, path: &str) -> Option<String> {
    use serde_yaml_ng::Value;
    let v = path.split('.').try_fold(root, |v, part| v.get(part))?;
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

/// Finds the `ros__parameters` map of the first node in the file (or of `/**`).
fn find_params(root: &serde_yaml_ng::Value) -> Option<&serde_yaml_ng::Value> {
    let map = root.as_mapping()?;
    for (_, v) in map {
        if let Some(p) = v.as_mapping().and_then(|m| m.get("ros__parameters")) {
            return Some(p);
        }
    }
    None
}

/// Turns dotted keys (`tank.length: 1.0`, the flat ROS form) into nested maps.
fn unflatten(v: &serde_yaml_ng::Value) -> serde_yaml_ng::Value {
    use serde_yaml_ng::{Mapping, Value};
    let Some(map) = v.as_mapping() else { return v.clone() };
    let mut out = Mapping::new();
    for (k, val) in map {
        let val = unflatten(val);
        let key = k.as_str().map(str::to_string);
        match key {
            Some(key) if key.contains('.') => {
                let mut parts = key.split('.').collect::<Vec<_>>();
                let last = parts.pop().unwrap_or_default();
                let mut cur = &mut out;
                for part in parts {
                    let entry = cur
                        .entry(Value::from(part))
                        .or_insert_with(|| Value::Mapping(Mapping::new()));
                    if !entry.is_mapping() {
                        *entry = Value::Mapping(Mapping::new());
                    }
                    cur = entry.as_mapping_mut().expect("just made a mapping");
                }
                cur.insert(Value::from(last), val);
            }
            _ => {
                let prev = out.get_mut(k).and_then(|p| p.as_mapping_mut().cloned());
                match (prev, val) {
                    (Some(mut pm), Value::Mapping(vm)) => {
                        for (a, b) in vm {
                            pm.insert(a, b);
                        }
                        out.insert(k.clone(), Value::Mapping(pm));
                    }
                    (_, val) => {
                        out.insert(k.clone(), val);
                    }
                }
            }
        }
    }
    Value::Mapping(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip() {
        let c = Config::default();
        c.validate().unwrap();
        let back = Config::from_yaml_str(&c.to_yaml()).unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn nested_and_dotted_keys() {
        let y = "slosh_node:\n  ros__parameters:\n    tank:\n      length: 2.0\n    solver.dx: 0.02\n    run: {duration: 3.0}\n";
        let c = Config::from_yaml_str(y).unwrap();
        assert_eq!(c.tank.length, 2.0);
        assert_eq!(c.solver.dx, 0.02);
        assert_eq!(c.run.duration, 3.0);
    }

    #[test]
    fn errors_name_key_value_and_expectation() {
        let y = "slosh_node:\n  ros__parameters:\n    solver: {dx: -0.01}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert_eq!(e.key, "solver.dx");
        assert!(
            e.to_string().contains("-0.01") && e.expected.contains("[0.0001, 0.1]"),
            "{e}"
        );
        let y = "slosh_node:\n  ros__parameters:\n    tank: {lenght: 1.0}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert!(e.to_string().contains("lenght"), "{e}");
        let y = "slosh_node:\n  ros__parameters:\n    layers: {density: [1000.0, 900.0], names: [a, b], viscosity: [0.001, 0.001], thickness: [0.1, 0.1], surface_tension: [0.0, 0.0]}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert_eq!(e.key, "layers.density[1]");
        let y = "slosh_node:\n  ros__parameters:\n    tank: {length: abc}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert_eq!(e.key, "tank.length");
        let y = "slosh_node:\n  ros__parameters:\n    solver: {density_kernel: gauss}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert_eq!(e.key, "solver.density_kernel");
        assert!(
            e.to_string().contains("gauss") && e.expected.contains("wendland"),
            "{e}"
        );
        let y = "slosh_node:\n  ros__parameters:\n    solver: {re_density: 5.0}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert_eq!(e.key, "solver.re_density");
        // deflation cells smaller than the Laplacian radius (4 dx by default) are refused; 0 is off
        let y = "slosh_node:\n  ros__parameters:\n    solver: {ppe_deflation_cell: 3.0}\n";
        let e = Config::from_yaml_str(y).unwrap_err();
        assert_eq!(e.key, "solver.ppe_deflation_cell");
        assert!(e.value == "3" && e.expected.contains("re_lap = 4"), "{e}");
        let y = "slosh_node:\n  ros__parameters:\n    solver: {ppe_deflation_cell: 0.0}\n";
        assert!(Config::from_yaml_str(y).is_ok());
    }

    fn load_err(solver: &str) -> ConfigError {
        Config::from_yaml_str(&format!("slosh_node:\n  ros__parameters:\n    solver: {solver}\n")).unwrap_err()
    }

    /// serde_path_to_error stops at `solver` inside the flattened `Params`; the loader still
    /// names the key, for bad values, unknown keys and the section's own keys alike.
    #[test]
    fn flattened_solver_errors_name_the_key() {
        let e = load_err("{dx: abc}");
        assert_eq!((e.key.as_str(), e.value.as_str()), ("solver.dx", "abc"), "{e}");
        assert!(e.expected.contains("f64"), "{e}");
        let e = load_err("{gradient: pmax}");
        assert_eq!(
            e.to_string(),
            "config key `solver.gradient` = pmax: expected one of `pmin`, `corrected`, `symmetric`"
        );
        assert!(
            e.expected.contains("corrected") && e.expected.contains("symmetric"),
            "{e}"
        );
        let e = load_err("{projection: exakt, dx: 0.02}");
        assert_eq!(
            (e.key.as_str(), e.value.as_str()),
            ("solver.projection", "exakt"),
            "{e}"
        );
        let e = load_err("{tensoin: false}");
        assert_eq!(e.key, "solver.tensoin");
        assert!(
            e.expected.contains("unknown field `tensoin`") && e.expected.contains("`dt_mode`"),
            "{e}"
        );
        // the code's names are not keys: the config keeps its own
        for k in ["deflation_cell", "compression_only", "params", "divergence_speed"] {
            let e = load_err(&format!("{{{k}: 1.0}}"));
            assert_eq!(e.key, format!("solver.{k}"), "{e}");
        }
        let e = load_err("{dt_mode: adaptive}");
        assert_eq!(e.key, "solver.dt_mode");
        assert!(e.to_string().contains("adaptive") && e.expected.contains("cfl"), "{e}");
        let e = load_err("{dt: 0.1}");
        assert_eq!(e.key, "solver.dt");
        let e = load_err("{dx: 0.5}");
        assert!(e.key == "solver.dx" && e.expected.contains("[0.0001, 0.1]"), "{e}");
        let e = load_err("{position_correction: 1.5}");
        assert!(
            e.key == "solver.position_correction" && e.expected.contains("[0, 1]"),
            "{e}"
        );
        let e = Config::from_yaml_str("slosh_node:\n  ros__parameters:\n    solver.gamma: x\n").unwrap_err();
        assert_eq!(e.key, "solver.gamma", "{e}");
        let e = Config::from_yaml_str("slosh_node:\n  ros__parameters:\n    solver: 3\n").unwrap_err();
        assert_eq!(e.key, "solver", "{e}");
    }

    /// The solver keys read into `Params` under today's names and choice strings.
    #[test]
    fn solver_keys_fill_params() {
        use crate::mps::{DensityKernel, Gradient, Projection};
        let y = "slosh_node:\n  ros__parameters:\n    solver: {ppe_deflation_cell: 0.0, \
                 density_compression_only: false, gradient: symmetric, projection: exact, \
                 density_kernel: mps, dt_mode: cfl, courant: 0.3, dx: 0.02}\n";
        let c = Config::from_yaml_str(y).unwrap();
        let p = &c.solver.params;
        assert_eq!((p.deflation_cell, p.compression_only, p.dx), (0.0, false, 0.02));
        assert_eq!(
            (p.gradient, p.projection, p.density_kernel),
            (Gradient::Symmetric, Projection::Exact, DensityKernel::Mps)
        );
        assert_eq!((c.solver.dt_mode, c.solver.courant), (DtMode::Cfl, 0.3));
        // not a key: the solver's divergence guard keeps its default
        assert_eq!(p.divergence_speed, crate::mps::Params::default().divergence_speed);
        assert_eq!(p.divergence_speed, 20.0);
        let text = c.to_yaml();
        for k in [
            "ppe_deflation_cell: 0.0",
            "density_compression_only: false",
            "gradient: symmetric",
            "dt_mode: cfl",
        ] {
            assert!(text.contains(k), "{k} in\n{text}");
        }
        assert!(!text.contains("divergence_speed") && !text.contains("params"), "{text}");
        assert_eq!(Config::from_yaml_str(&text).unwrap(), c);
    }

    /// (node_*.yaml files also hold the node's own keys: `ros::params` loads those.)
    #[test]
    fn every_shipped_config_loads() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
        let mut n = 0;
        for f in std::fs::read_dir(&dir).unwrap() {
            let path = f.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.ends_with(".yaml") && !name.starts_with("node_") {
                Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                n += 1;
            }
        }
        assert!(n >= 4, "{n} files");
    }
}
