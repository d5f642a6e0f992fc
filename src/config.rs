//! Typed configuration, one struct per subsystem, loaded from a ROS 2 parameter YAML file
//! (`<node>: ros__parameters: {...}`, nested maps or dotted keys) and validated with errors
//! that name the key, the value and what was expected. Every field states its unit, default
//! and valid range.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A configuration error: which key, what value, what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub key: String,
    pub value: String,
    pub expected: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "config key `{}` = {}: expected {}",
            self.key, self.value, self.expected
        )
    }
}
impl std::error::Error for ConfigError {}

fn err(key: &str, value: impl fmt::Display, expected: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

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
    /// Recording of the node's run to a rosbag2 bag (SPEC §7); see `crate::record::RecordConfig`.
    pub record: crate::record::RecordConfig,
}

/// The tank section (SPEC §3): x along the tank from the left wall, z up from the bottom.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TankConfig {
    /// m, inner length. Default 1.08 (Molin et al. 2012). Range (0, 100].
    pub length: f64,
    /// m, inner height (the roof is a wall). Default 0.9. Range (0, 100].
    pub height: f64,
    /// m, breadth normal to the section; 2-D loads per metre are multiplied by it.
    /// Default 1.0 (loads per metre). Range (0, 100].
    pub breadth: f64,
    /// Periodic in x instead of side walls (validation channel only). Default false.
    pub periodic_x: bool,
}
impl Default for TankConfig {
    fn default() -> Self {
        Self {
            length: 1.08,
            height: 0.9,
            breadth: 1.0,
            periodic_x: false,
        }
    }
}

/// The liquid layers, listed top to bottom (parallel arrays, as ROS parameters allow).
///
/// Default: the Molin three-layer case. Its layer thicknesses are only in a figure we do not
/// have; the defaults are INFERRED: they reproduce the paper's quoted natural frequencies
/// (1.83, 1.986, 3.62 rad/s) with the linear theory of SPEC §6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LayersConfig {
    /// Names, top to bottom. Default [cyclohexane, water, dichloromethane].
    pub names: Vec<String>,
    /// kg/m³, each in (0, 30000], strictly increasing downward. Default [780, 1000, 1300].
    pub density: Vec<f64>,
    /// Pa·s (dynamic; the paper's Table 1 says m²/s but the values are Pa·s), each in
    /// [0, 1e4]. Default [1.014e-3, 1.0e-3, 3.9e-4].
    pub viscosity: Vec<f64>,
    /// m, each > 0; their sum below the tank height. Default [0.333, 0.149, 0.157] (inferred).
    pub thickness: Vec<f64>,
    /// N/m, tension of the interface on top of each layer (the free surface for the first),
    /// each in [0, 10]. Default [0.00247, 0.0727, 0.0278] (the paper's σ per fluid).
    pub surface_tension: Vec<f64>,
}
impl Default for LayersConfig {
    fn default() -> Self {
        Self {
            names: vec!["cyclohexane".into(), "water".into(), "dichloromethane".into()],
            density: vec![780.0, 1000.0, 1300.0],
            viscosity: vec![1.014e-3, 1.0e-3, 3.9e-4],
            thickness: vec![0.333, 0.149, 0.157],
            surface_tension: vec![0.00247, 0.0727, 0.0278],
        }
    }
}

/// Numerical parameters of the MPS method (SPEC §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    /// m, particle spacing l0. Default 0.01. Range [1e-4, 0.1].
    pub dx: f64,
    /// "fixed" (use `dt`) or "cfl" (Courant-limited, capped at `dt`). Default "fixed".
    pub dt_mode: String,
    /// s, time step (the cap in "cfl" mode). Default 0.002. Range (0, 0.05].
    pub dt: f64,
    /// Courant number of "cfl" mode, Δt = courant·dx/max|u|. Default 0.2. Range (0, 1].
    pub courant: f64,
    /// r_e of number density, gradient, divergence, surface test, in dx. Default 2.1. [1.5, 5].
    pub re: f64,
    /// r_e of the Laplacian (viscosity, PPE), in dx. Default 4.0. Range [1.5, 6].
    pub re_lap: f64,
    /// Gaussian colour smoothing radius r_s (Eq. 12), in dx. Default 6.0 (at 4.0 the Gaussian, of
    /// width r_s/√18, barely smooths the lattice: see README). Range [1.5, 10].
    pub rs: f64,
    /// Mixed-source weight γ of Eq. 17. Default 0.01. Range [0, 1].
    pub gamma: f64,
    /// Free-surface number-density lower bound, in n⁰. Default 0.8. Range (0, 1].
    pub surface_n_low: f64,
    /// Number density above which a particle is interior, in n⁰. Default 0.97. Range (0, 1.2].
    pub surface_n_high: f64,
    /// Asymmetry ratio of Eq. 19, |F| > ratio·|F⁰|. Default 0.9. Range (0, 2].
    pub surface_f: f64,
    /// PPE relative residual tolerance. Default 1e-6. Range [1e-14, 1e-1].
    pub ppe_tol: f64,
    /// PPE iteration cap. Default 2000. Range [1, 100000].
    pub ppe_max_iter: usize,
    /// Side of the aggregates of the PPE's deflated CG (coarse space: the particles of one
    /// square cell), in dx. 0 = plain Jacobi-PCG. Default 6. Range 0 or [re_lap, 1000].
    pub ppe_deflation_cell: f64,
    /// Density smoothing at interfaces (Eq. 4). Default true.
    pub density_smoothing: bool,
    /// CCSF interface tension (Eqs. 10–16). Default true.
    pub tension: bool,
    /// Stability aid outside the paper: reflect particles that cross a wall. Default true.
    pub wall_guard: bool,
    /// Stability aid outside the paper: negative PPE pressures set to 0. Default false.
    pub clamp_negative_pressure: bool,
    /// Stability aid outside the paper (collision model): pairs closer than this, in dx, stop
    /// approaching. 0 = off. Default 0.5. Range [0, 1].
    pub collision_distance: f64,
    /// Restitution of the collision model. Default 0.2. Range [0, 1].
    pub collision_restitution: f64,
    /// Stability aid outside the paper: pairs closer than r_DS (in dx; walls: a particle and
    /// its mirror image) are pushed apart by a one-sided spring (see README). 0 = off.
    /// Default 1.0, range [0, 1].
    pub stabilization: f64,
    /// m/s: speed c_s of that spring, ΔP = ρ_ij c_s² (r_DS − r)/dx; 0 = the quadratic
    /// dynamic stabilization of Tsuruta et al. (2013). Default 1.0, range [0, 10].
    pub stabilization_speed: f64,
    /// 1/s: stability aid outside the paper: a free-surface particle's velocity relaxes at this
    /// rate toward its neighbours' (pairwise, momentum-conserving; see README). 0 = off.
    /// Default 5.0, range [0, 500].
    pub surface_relaxation: f64,
    /// PPE in the variable-density form ∇·(ρ⁻¹∇P) (pair coefficient 2/(ρ_i+ρ_j)); false =
    /// Eq. 17 as printed (ρ_i outside the Laplacian). Identical for one phase. Default true.
    pub variable_density_ppe: bool,
    /// Pressure gradient: "corrected" (first-order correction matrix, default) or "pmin"
    /// (Eq. 5 as printed). See README for why the default departs from the paper.
    pub gradient: String,
    /// Outside the paper: the empty part of the Laplacian support (air above a free surface)
    /// enters the PPE, at P = 0, or with `hydrostatic_air` at the hydrostatic extrapolation.
    /// Default true.
    pub virtual_air: bool,
    /// Outside the paper, with `virtual_air`: the empty part of the support carries the
    /// hydrostatic extrapolation P_i + ρ f·r (exact for a fluid at rest), with the P = 0 air's
    /// stiffness kept for the pressure change per step. Default true.
    pub hydrostatic_air: bool,
    /// Outside the paper: wall ghosts mirror only the wall-normal velocity in the divergence
    /// of Eq. 17 (free slip); viscosity keeps the no-slip ghosts of Eq. 20. Default true.
    pub divergence_free_slip: bool,
    /// Outside the paper: the γ (density) part of Eq. 17 is solved separately and only
    /// shifts positions, adding no velocity. Default false (measured effect mixed, README).
    pub split_density_correction: bool,
    /// Stability aid outside the paper (particle shifting): shift = −coef·dx²·∇C per step.
    /// 0 = off. Range [0, 1].
    pub shifting: f64,
    /// Stability aid outside the paper: artificial kinematic viscosity added to every pair in
    /// Eq. 8, m²/s. Default 0, range [0, 0.01].
    pub artificial_viscosity: f64,
    /// Pressure projection: "paper" (default; Eq. 17 with the MPS Laplacian) or "exact" (the
    /// consistent projection A = Kᵀ diag(ρ) K, see README). Unitless choice.
    pub projection: String,
    /// The density term of Eq. 17 acts only where n* > n⁰ (compression). Default true; false =
    /// the paper's signed term (a deficit at a free surface is the truncated support, not
    /// spreading; the signed term made a standing wave expand and diverge at 4.2 s, measured).
    pub density_compression_only: bool,
    /// With projection "exact": in the constraint B = Kᵀ diag(ωρ) each particle's weight is
    /// the part of a full support it has, ω = min(1, λ_min(C)/(n⁰/2)) (C the moment matrix of
    /// the corrected gradient; about ½ at a free surface), which makes B a consistent
    /// divergence at the free surface, but speeds up thin free-surface flows (dam-break front
    /// 33 % ahead at T = 0.84, see README). Default false (ω = 1).
    pub volume_weights: bool,
    /// Volume measure of Eq. 17's density term: "wendland" (default; below the free surface a
    /// Wendland C2 kernel sum of support `re_density`, far less biased by particle disorder
    /// than the MPS weight) or "mps" (the paper's n of Eq. 6 everywhere; sloshing liquid then
    /// expands, 1.5 % in 6 s of the Molin roll, measured). Unitless choice.
    pub density_kernel: String,
    /// Support of the Wendland volume measure, in dx. Default 3.0, range [2, re_lap].
    pub re_density: f64,
}
impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            dx: 0.01,
            dt_mode: "fixed".into(),
            dt: 0.002,
            courant: 0.2,
            re: 2.1,
            re_lap: 4.0,
            rs: 6.0,
            gamma: 0.01,
            surface_n_low: 0.8,
            surface_n_high: 0.97,
            surface_f: 0.9,
            ppe_tol: 1e-6,
            ppe_max_iter: 2000,
            ppe_deflation_cell: 6.0,
            density_smoothing: true,
            tension: true,
            wall_guard: true,
            clamp_negative_pressure: false,
            collision_distance: 0.5,
            collision_restitution: 0.2,
            stabilization: 1.0,
            stabilization_speed: 1.0,
            surface_relaxation: 5.0,
            shifting: 0.0,
            artificial_viscosity: 0.0,
            projection: "paper".into(),
            density_compression_only: true,
            volume_weights: false,
            density_kernel: "wendland".into(),
            re_density: 3.0,
            virtual_air: true,
            hydrostatic_air: true,
            divergence_free_slip: true,
            split_density_correction: false,
            variable_density_ppe: true,
            gradient: "corrected".into(),
        }
    }
}

/// One harmonic component `A sin(ω t + φ)`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HarmonicConfig {
    /// Amplitude: m for sway/heave, degrees for roll. Default 0 (off). Range [0, 10] m / [0, 45]°.
    pub amplitude: f64,
    /// rad/s. Default 0. Range [0, 200].
    pub frequency: f64,
    /// Phase φ, degrees. Default 0.
    pub phase_deg: f64,
}

/// Prescribed tank motion (SPEC §3): any sum of harmonic roll (about a pivot), sway and
/// heave, a constant tilt, or a table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// m/s², magnitude of gravity. Default 9.81. Range [0, 100].
    pub gravity: f64,
    /// Degrees, constant rotation of the tank about +y (static tilt). Default 0. Range [-45, 45].
    pub tilt_deg: f64,
    /// Roll θ about +y through the pivot; amplitude in degrees.
    pub roll: HarmonicConfig,
    /// m, pivot of roll in the tank frame. Default (0.54, 0.0): bottom centre of the
    /// default tank. Any finite value.
    pub pivot_x: f64,
    pub pivot_z: f64,
    /// Sway: world x displacement of the tank, amplitude in m.
    pub sway: HarmonicConfig,
    /// Heave: world z displacement, amplitude in m.
    pub heave: HarmonicConfig,
    /// s, the harmonic motion is faded in over this time (smooth step). Default 0. [0, 1000].
    pub ramp_time: f64,
    /// Path of a CSV motion table with columns t (s), x (m), z (m), theta (rad): the tank
    /// origin's world position and the rotation about +y. Overrides the harmonic terms.
    /// Default "" (none). Relative paths are resolved from the config file's folder.
    pub table: String,
}
impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            gravity: 9.81,
            tilt_deg: 0.0,
            roll: HarmonicConfig::default(),
            pivot_x: 0.54,
            pivot_z: 0.0,
            sway: HarmonicConfig::default(),
            heave: HarmonicConfig::default(),
            ramp_time: 0.0,
            table: String::new(),
        }
    }
}

/// Initial state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialConfig {
    /// Horizontal mode number n of a linear mode shape (SPEC §6) to displace the interfaces
    /// in; 0 = at rest. Default 0. Range [0, 20].
    pub mode: usize,
    /// Branch of that mode: "free_surface", "in_phase", "anti_phase", "internal",
    /// "internal_<j>" or an index. Default "in_phase".
    pub branch: String,
    /// m, largest interface displacement of the mode shape. Default 0. Range [0, 1].
    pub amplitude: f64,
    /// Interfaces start normal to the initial body force (equilibrium of a tilted or
    /// accelerating tank) rather than level. Default true.
    pub equilibrium: bool,
}
impl Default for InitialConfig {
    fn default() -> Self {
        Self {
            mode: 0,
            branch: "in_phase".into(),
            amplitude: 0.0,
            equilibrium: true,
        }
    }
}

/// Wave probes (SPEC §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProbesConfig {
    /// Probe names. Default [left].
    pub names: Vec<String>,
    /// m, probe positions along the tank, each within [0, tank.length]. Default [0.02]
    /// (near the left wall, as in the paper).
    pub x: Vec<f64>,
}
impl Default for ProbesConfig {
    fn default() -> Self {
        Self {
            names: vec!["left".into()],
            x: vec![0.02],
        }
    }
}

/// Offline run control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// s, simulated duration. Default 10. Range (0, 1e6].
    pub duration: f64,
    /// Hz, rate of probe and load output. Default 50. Range (0, 10000].
    pub output_rate: f64,
}
impl Default for RunConfig {
    fn default() -> Self {
        Self {
            duration: 10.0,
            output_rate: 50.0,
        }
    }
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64, lo_open: bool, unit: &str) -> Result<(), ConfigError> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        Err(err(
            key,
            v,
            format!("a number in {}{lo}, {hi}] {unit}", if lo_open { "(" } else { "[" }),
        ))
    }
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
        let de = serde_yaml_ng::Value::deserialize(nested).map_err(|e| err("<root>", "", e.to_string()))?;
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            err(&key, "?", e.into_inner().to_string())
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

    /// Checks every range and every cross-field rule.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let t = &self.tank;
        in_range("tank.length", t.length, 0.0, 100.0, true, "m")?;
        in_range("tank.height", t.height, 0.0, 100.0, true, "m")?;
        in_range("tank.breadth", t.breadth, 0.0, 100.0, true, "m")?;
        let l = &self.layers;
        let n = l.density.len();
        if n == 0 || n > 8 {
            return Err(err("layers.density", format!("{} entries", n), "1 to 8 layers"));
        }
        for (key, len) in [
            ("layers.names", l.names.len()),
            ("layers.viscosity", l.viscosity.len()),
            ("layers.thickness", l.thickness.len()),
            ("layers.surface_tension", l.surface_tension.len()),
        ] {
            if len != n {
                return Err(err(
                    key,
                    format!("{len} entries"),
                    format!("{n} entries, one per layer as in layers.density"),
                ));
            }
        }
        for i in 0..n {
            in_range(
                &format!("layers.density[{i}]"),
                l.density[i],
                0.0,
                30000.0,
                true,
                "kg/m³",
            )?;
            in_range(
                &format!("layers.viscosity[{i}]"),
                l.viscosity[i],
                0.0,
                1e4,
                false,
                "Pa·s",
            )?;
            in_range(&format!("layers.thickness[{i}]"), l.thickness[i], 0.0, 100.0, true, "m")?;
            in_range(
                &format!("layers.surface_tension[{i}]"),
                l.surface_tension[i],
                0.0,
                10.0,
                false,
                "N/m",
            )?;
            if i > 0 && l.density[i] <= l.density[i - 1] {
                return Err(err(
                    &format!("layers.density[{i}]"),
                    l.density[i],
                    format!(
                        "more than the layer above ({}): layers are listed top to bottom, lightest first",
                        l.density[i - 1]
                    ),
                ));
            }
        }
        let depth: f64 = l.thickness.iter().sum();
        if depth >= t.height {
            return Err(err(
                "layers.thickness",
                format!("{depth} m in all"),
                format!("a total below tank.height = {} m", t.height),
            ));
        }
        let s = &self.solver;
        in_range("solver.dx", s.dx, 1e-4, 0.1, false, "m")?;
        if s.dx * 4.0 > depth.min(t.length) {
            return Err(err(
                "solver.dx",
                s.dx,
                format!(
                    "at most a quarter of the liquid depth and tank length ({} m)",
                    depth.min(t.length)
                ),
            ));
        }
        if s.dt_mode != "fixed" && s.dt_mode != "cfl" {
            return Err(err("solver.dt_mode", &s.dt_mode, "\"fixed\" or \"cfl\""));
        }
        in_range("solver.dt", s.dt, 0.0, 0.05, true, "s")?;
        in_range("solver.courant", s.courant, 0.0, 1.0, true, "")?;
        in_range("solver.re", s.re, 1.5, 5.0, false, "dx")?;
        in_range("solver.re_lap", s.re_lap, 1.5, 6.0, false, "dx")?;
        in_range("solver.rs", s.rs, 1.5, 10.0, false, "dx")?;
        in_range("solver.gamma", s.gamma, 0.0, 1.0, false, "")?;
        in_range("solver.surface_n_low", s.surface_n_low, 0.0, 1.0, true, "n0")?;
        in_range("solver.surface_n_high", s.surface_n_high, 0.0, 1.2, true, "n0")?;
        in_range("solver.surface_f", s.surface_f, 0.0, 2.0, true, "|F0|")?;
        in_range("solver.collision_distance", s.collision_distance, 0.0, 1.0, false, "dx")?;
        in_range("solver.stabilization", s.stabilization, 0.0, 1.0, false, "dx")?;
        in_range(
            "solver.stabilization_speed",
            s.stabilization_speed,
            0.0,
            10.0,
            false,
            "m/s",
        )?;
        in_range(
            "solver.surface_relaxation",
            s.surface_relaxation,
            0.0,
            500.0,
            false,
            "1/s",
        )?;
        in_range(
            "solver.collision_restitution",
            s.collision_restitution,
            0.0,
            1.0,
            false,
            "",
        )?;
        if s.projection != "exact" && s.projection != "paper" {
            return Err(err("solver.projection", &s.projection, "\"exact\" or \"paper\""));
        }
        if s.density_kernel != "wendland" && s.density_kernel != "mps" {
            return Err(err(
                "solver.density_kernel",
                &s.density_kernel,
                "\"wendland\" or \"mps\"",
            ));
        }
        in_range("solver.re_density", s.re_density, 2.0, s.re_lap, false, "dx")?;
        if !["corrected", "pmin", "symmetric"].contains(&s.gradient.as_str()) {
            return Err(err(
                "solver.gradient",
                &s.gradient,
                "\"corrected\", \"pmin\" or \"symmetric\"",
            ));
        }
        in_range("solver.shifting", s.shifting, 0.0, 1.0, false, "")?;
        in_range(
            "solver.artificial_viscosity",
            s.artificial_viscosity,
            0.0,
            0.01,
            false,
            "m^2/s",
        )?;
        in_range("solver.ppe_tol", s.ppe_tol, 1e-14, 0.1, false, "")?;
        // cells no smaller than the Laplacian radius: a row then spans at most 3 × 3 of them
        // (the deflated CG's slots per row, see `mps::deflation`)
        let cell = s.ppe_deflation_cell;
        if cell != 0.0 && !(cell.is_finite() && cell >= s.re_lap && cell <= 1000.0) {
            return Err(err(
                "solver.ppe_deflation_cell",
                cell,
                format!("0 (off) or a number in [solver.re_lap = {}, 1000] dx", s.re_lap),
            ));
        }
        if s.ppe_max_iter == 0 || s.ppe_max_iter > 100_000 {
            return Err(err("solver.ppe_max_iter", s.ppe_max_iter, "an integer in [1, 100000]"));
        }
        let m = &self.motion;
        in_range("motion.gravity", m.gravity, 0.0, 100.0, false, "m/s²")?;
        in_range("motion.tilt_deg", m.tilt_deg, -45.0, 45.0, false, "degrees")?;
        for (key, h, amax) in [
            ("motion.roll", &m.roll, 45.0),
            ("motion.sway", &m.sway, 10.0),
            ("motion.heave", &m.heave, 10.0),
        ] {
            in_range(
                &format!("{key}.amplitude"),
                h.amplitude,
                0.0,
                amax,
                false,
                if key == "motion.roll" { "degrees" } else { "m" },
            )?;
            in_range(&format!("{key}.frequency"), h.frequency, 0.0, 200.0, false, "rad/s")?;
            if !h.phase_deg.is_finite() {
                return Err(err(
                    &format!("{key}.phase_deg"),
                    h.phase_deg,
                    "a finite angle in degrees",
                ));
            }
        }
        for (key, v) in [("motion.pivot_x", m.pivot_x), ("motion.pivot_z", m.pivot_z)] {
            if !v.is_finite() {
                return Err(err(key, v, "a finite position in m"));
            }
        }
        in_range("motion.ramp_time", m.ramp_time, 0.0, 1000.0, false, "s")?;
        let i = &self.initial;
        if i.mode > 20 {
            return Err(err("initial.mode", i.mode, "an integer in [0, 20] (0 = at rest)"));
        }
        in_range("initial.amplitude", i.amplitude, 0.0, 1.0, false, "m")?;
        let p = &self.probes;
        if p.names.len() != p.x.len() {
            return Err(err(
                "probes.x",
                format!("{} entries", p.x.len()),
                format!("{} entries, one per name in probes.names", p.names.len()),
            ));
        }
        for (k, x) in p.x.iter().enumerate() {
            in_range(
                &format!("probes.x[{k}]"),
                *x,
                0.0,
                t.length,
                false,
                "m (inside the tank)",
            )?;
        }
        in_range("run.duration", self.run.duration, 0.0, 1e6, true, "s")?;
        in_range("run.output_rate", self.run.output_rate, 0.0, 1e4, true, "Hz")?;
        Ok(())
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
}
