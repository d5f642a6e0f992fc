//! `tank:` section (SPEC §3).

use super::error::{in_range, ConfigError};
use serde::{Deserialize, Serialize};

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

impl TankConfig {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("tank.length", self.length, 0.0, 100.0, true, "m")?;
        in_range("tank.height", self.height, 0.0, 100.0, true, "m")?;
        in_range("tank.breadth", self.breadth, 0.0, 100.0, true, "m")
    }
}
