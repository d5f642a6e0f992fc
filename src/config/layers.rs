//! `layers:` section: the liquid layers, top to bottom.

use super::error::{err, in_range, ConfigError};
use super::tank::TankConfig;
use serde::{Deserialize, Serialize};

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

impl LayersConfig {
    /// m, the liquid depth at rest (sum of the thicknesses).
    pub fn depth(&self) -> f64 {
        self.thickness.iter().sum()
    }

    /// Checks every range, the array lengths, the density order and that the liquid fits
    /// in `tank`.
    pub fn validate(&self, tank: &TankConfig) -> Result<(), ConfigError> {
        let n = self.density.len();
        if n == 0 || n > 8 {
            return Err(err("layers.density", format!("{} entries", n), "1 to 8 layers"));
        }
        for (key, len) in [
            ("layers.names", self.names.len()),
            ("layers.viscosity", self.viscosity.len()),
            ("layers.thickness", self.thickness.len()),
            ("layers.surface_tension", self.surface_tension.len()),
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
                self.density[i],
                0.0,
                30000.0,
                true,
                "kg/m³",
            )?;
            in_range(
                &format!("layers.viscosity[{i}]"),
                self.viscosity[i],
                0.0,
                1e4,
                false,
                "Pa·s",
            )?;
            in_range(
                &format!("layers.thickness[{i}]"),
                self.thickness[i],
                0.0,
                100.0,
                true,
                "m",
            )?;
            in_range(
                &format!("layers.surface_tension[{i}]"),
                self.surface_tension[i],
                0.0,
                10.0,
                false,
                "N/m",
            )?;
            if i > 0 && self.density[i] <= self.density[i - 1] {
                return Err(err(
                    &format!("layers.density[{i}]"),
                    self.density[i],
                    format!(
                        "more than the layer above ({}): layers are listed top to bottom, lightest first",
                        self.density[i - 1]
                    ),
                ));
            }
        }
        let depth = self.depth();
        if depth >= tank.height {
            return Err(err(
                "layers.thickness",
                format!("{depth} m in all"),
                format!("a total below tank.height = {} m", tank.height),
            ));
        }
        Ok(())
    }
}
