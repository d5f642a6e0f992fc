//! `motion:` section: the prescribed tank motion (SPEC §3).

use super::error::{err, in_range, ConfigError};
use serde::{Deserialize, Serialize};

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

impl MotionConfig {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("motion.gravity", self.gravity, 0.0, 100.0, false, "m/s²")?;
        in_range("motion.tilt_deg", self.tilt_deg, -45.0, 45.0, false, "degrees")?;
        for (key, h, amax) in [
            ("motion.roll", &self.roll, 45.0),
            ("motion.sway", &self.sway, 10.0),
            ("motion.heave", &self.heave, 10.0),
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
        for (key, v) in [("motion.pivot_x", self.pivot_x), ("motion.pivot_z", self.pivot_z)] {
            if !v.is_finite() {
                return Err(err(key, v, "a finite position in m"));
            }
        }
        in_range("motion.ramp_time", self.ramp_time, 0.0, 1000.0, false, "s")
    }
}
