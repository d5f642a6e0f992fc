//! `solver:` section: the method's parameters ([`Params`], defined once in `mps::params` and
//! flattened here under their own names) plus the time-step control, which is not a solver
//! parameter.

use super::error::{err, in_range, ConfigError};
use crate::mps::Params;
use serde::{Deserialize, Serialize};
use serde_yaml_ng::{Mapping, Value};

/// How the time step is chosen (`solver.dt_mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DtMode {
    /// Δt = `solver.dt` every step.
    Fixed,
    /// Courant-limited, Δt = courant·dx/max|u|, capped at `solver.dt`.
    Cfl,
}

/// Numerical parameters of the MPS method (SPEC §4): every [`Params`] field is the key
/// `solver.<field>` (documented there), next to the time-step keys below. Derefs to
/// [`Params`] so `cfg.solver.dx` reads like its key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    /// The method's parameters, flattened: `solver.dx`, `solver.re`, ... (see [`Params`]).
    #[serde(flatten)]
    pub params: Params,
    /// "fixed" (use `dt`) or "cfl" (Courant-limited, capped at `dt`). Default "fixed".
    pub dt_mode: DtMode,
    /// s, time step (the cap in "cfl" mode). Default 0.002. Range (0, 0.05].
    pub dt: f64,
    /// Courant number of "cfl" mode, Δt = courant·dx/max|u|. Default 0.2. Range (0, 1].
    pub courant: f64,
}
impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            params: Params::default(),
            dt_mode: DtMode::Fixed,
            dt: 0.002,
            courant: 0.2,
        }
    }
}

impl std::ops::Deref for SolverConfig {
    type Target = Params;
    fn deref(&self) -> &Params {
        &self.params
    }
}
impl std::ops::DerefMut for SolverConfig {
    fn deref_mut(&mut self) -> &mut Params {
        &mut self.params
    }
}

impl SolverConfig {
    /// Sets the particle spacing to `dx` (m) and scales `dt` (the fixed step, or the cap of the
    /// CFL step) in proportion, so that dt/dx stays as configured: a cap fit for dx 0.02 is twice
    /// the step at dx 0.01. Used through [`super::Config::from_file_at_dx`].
    pub fn set_dx(&mut self, dx: f64) {
        self.dt *= dx / self.params.dx;
        self.params.dx = dx;
    }

    /// Checks [`Params::validate`], then that a particle spacing fits `room` (m, the smaller of
    /// the liquid depth and the tank length) four times, and the time-step keys.
    pub fn validate(&self, room: f64) -> Result<(), ConfigError> {
        self.params.validate()?;
        if self.dx * 4.0 > room {
            return Err(err(
                "solver.dx",
                self.dx,
                format!("at most a quarter of the liquid depth and tank length ({room} m)"),
            ));
        }
        in_range("solver.dt", self.dt, 0.0, 0.05, true, "s")?;
        in_range("solver.courant", self.courant, 0.0, 1.0, true, "")
    }
}

// Here rather than in mps::params so that mps needs nothing from the configuration.
impl Params {
    /// Checks every range of the method's parameters; errors name the key `solver.<name>`.
    /// (The enums are checked when the file is read: serde knows their names.)
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("solver.dx", self.dx, 1e-4, 0.1, false, "m")?;
        in_range("solver.re", self.re, 1.5, 5.0, false, "dx")?;
        in_range("solver.re_lap", self.re_lap, 1.5, 6.0, false, "dx")?;
        in_range("solver.rs", self.rs, 1.5, 10.0, false, "dx")?;
        in_range("solver.gamma", self.gamma, 0.0, 1.0, false, "")?;
        in_range("solver.surface_n_low", self.surface_n_low, 0.0, 1.0, true, "n0")?;
        in_range("solver.surface_n_high", self.surface_n_high, 0.0, 1.2, true, "n0")?;
        in_range("solver.surface_f", self.surface_f, 0.0, 2.0, true, "|F0|")?;
        in_range(
            "solver.collision_distance",
            self.collision_distance,
            0.0,
            1.0,
            false,
            "dx",
        )?;
        in_range("solver.stabilization", self.stabilization, 0.0, 1.0, false, "dx")?;
        in_range(
            "solver.stabilization_speed",
            self.stabilization_speed,
            0.0,
            10.0,
            false,
            "m/s",
        )?;
        in_range(
            "solver.surface_relaxation",
            self.surface_relaxation,
            0.0,
            500.0,
            false,
            "1/s",
        )?;
        in_range(
            "solver.collision_restitution",
            self.collision_restitution,
            0.0,
            1.0,
            false,
            "",
        )?;
        in_range("solver.re_density", self.re_density, 2.0, self.re_lap, false, "dx")?;
        in_range("solver.shifting", self.shifting, 0.0, 1.0, false, "")?;
        in_range(
            "solver.position_correction",
            self.position_correction,
            0.0,
            1.0,
            false,
            "",
        )?;
        in_range(
            "solver.artificial_viscosity",
            self.artificial_viscosity,
            0.0,
            0.01,
            false,
            "m^2/s",
        )?;
        in_range("solver.ppe_tol", self.ppe_tol, 1e-14, 0.1, false, "")?;
        // cells no smaller than the Laplacian radius: a row then spans at most 3 × 3 of them
        // (the deflated CG's slots per row, see `mps::deflation`)
        let cell = self.deflation_cell;
        if cell != 0.0 && !(cell.is_finite() && cell >= self.re_lap && cell <= 1000.0) {
            return Err(err(
                "solver.ppe_deflation_cell",
                cell,
                format!("0 (off) or a number in [solver.re_lap = {}, 1000] dx", self.re_lap),
            ));
        }
        if self.ppe_max_iter == 0 || self.ppe_max_iter > 100_000 {
            return Err(err(
                "solver.ppe_max_iter",
                self.ppe_max_iter,
                "an integer in [1, 100000]",
            ));
        }
        Ok(())
    }
}

/// The key (below `solver`) and message of a read error inside the flattened [`Params`].
///
/// Why: serde hands a flattened struct the section's leftover entries as buffered content, not
/// through serde_path_to_error's wrapper, so an error there (a bad value, an unknown key) is
/// reported at `solver` alone. Reading the section's entries again, unknown keys first and
/// then the `Params` ones on their own, names the key. `None` when the section is not a map
/// or the error is not in those entries.
pub(super) fn locate_error(section: &Value) -> Option<(String, String)> {
    let map = section.as_mapping()?;
    let keys = |v: Value| -> Vec<String> {
        v.as_mapping()
            .map(|m| m.keys().filter_map(|k| k.as_str().map(str::to_string)).collect())
            .unwrap_or_default()
    };
    let known = keys(serde_yaml_ng::to_value(SolverConfig::default()).ok()?);
    let params = keys(serde_yaml_ng::to_value(Params::default()).ok()?);
    for k in map.keys() {
        let name = k.as_str().map(str::to_string).unwrap_or_else(|| format!("{k:?}"));
        if !known.contains(&name) {
            let list = known.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ");
            return Some((name.clone(), format!("unknown field `{name}`, expected one of {list}")));
        }
    }
    let entries: Mapping = map
        .iter()
        .filter(|(k, _)| k.as_str().is_some_and(|k| params.iter().any(|p| p == k)))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    serde_path_to_error::deserialize::<_, Params>(Value::Mapping(entries))
        .err()
        .map(|e| (e.path().to_string(), e.into_inner().to_string()))
}
