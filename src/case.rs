//! Builds a solver, its motion and its probes from a validated configuration.

use crate::config::{Config, DtMode};
use crate::modes::{self, LayerSpec};
use crate::motion::{self, Motion};
use crate::mps::{Geometry, Interface, Particles, Phase, Solver};

/// A ready-to-run case.
pub struct Case {
    pub cfg: Config,
    pub solver: Solver,
    pub motion: Box<dyn Motion>,
    /// m, rest level of each interface (free surface first, then downward).
    pub rest_levels: Vec<f64>,
    /// Interface names, free surface first ("free_surface", "upper/lower", ...).
    pub interface_names: Vec<String>,
}

/// Linear-theory layers of the configuration.
pub fn layer_specs(cfg: &Config) -> Vec<LayerSpec> {
    let l = &cfg.layers;
    (0..l.density.len())
        .map(|i| LayerSpec {
            density: l.density[i],
            thickness: l.thickness[i],
            sigma_top: l.surface_tension[i],
        })
        .collect()
}

/// Interface names, free surface first: "free_surface", then "upper/lower" layer names.
pub fn interface_names(cfg: &Config) -> Vec<String> {
    let l = &cfg.layers;
    let mut names = vec!["free_surface".to_string()];
    for i in 1..l.names.len() {
        names.push(format!("{}/{}", l.names[i - 1], l.names[i]));
    }
    names
}

/// The modal model's inputs from the configuration (the `linear:` section, the layers, the
/// probes and the tank's breadth).
pub fn modal_spec(cfg: &Config) -> modes::forced::ModalSpec {
    modes::forced::ModalSpec {
        layers: layer_specs(cfg),
        viscosity: cfg.layers.viscosity.clone(),
        length: cfg.tank.length,
        gravity: cfg.motion.gravity,
        breadth: cfg.tank.breadth,
        probes: cfg.probes.x.clone(),
        modes_per_branch: cfg.linear.modes,
        damping: cfg.linear.damping.clone(),
    }
}

impl Case {
    pub fn new(cfg: &Config) -> Result<Self, String> {
        cfg.validate().map_err(|e| e.to_string())?;
        let motion = motion::from_config(&cfg.motion)?;
        let l = &cfg.layers;
        let n = l.density.len();
        let phases: Vec<Phase> = (0..n)
            .map(|i| Phase {
                density: l.density[i],
                viscosity: l.viscosity[i],
            })
            .collect();
        let interfaces: Vec<Interface> = (0..n)
            .map(|i| Interface {
                upper: if i == 0 { None } else { Some((i - 1) as u8) },
                lower: i as u8,
                sigma: l.surface_tension[i],
            })
            .collect();
        // rest levels: free surface at the total depth, then each interface downward
        let mut rest_levels = Vec::with_capacity(n);
        let mut level: f64 = l.thickness.iter().sum();
        for i in 0..n {
            rest_levels.push(level);
            level -= l.thickness[i];
        }
        let interface_names = interface_names(cfg);
        // initial displacement: a linear mode shape, amplitude = largest interface excursion
        let len = cfg.tank.length;
        let mode = if cfg.initial.mode > 0 && cfg.initial.amplitude > 0.0 {
            let ms = modes::natural_modes(&layer_specs(cfg), len, cfg.motion.gravity, cfg.initial.mode)
                .map_err(|e| e.to_string())?;
            Some(modes::find_branch(&ms, &cfg.initial.branch).cloned().ok_or_else(|| {
                format!(
                    "config key `initial.branch` = {}: expected one of {:?} or an index",
                    cfg.initial.branch,
                    ms.iter().map(|m| m.label.clone()).collect::<Vec<_>>()
                )
            })?)
        } else {
            None
        };
        // equilibrium slope of the interfaces under the initial uniform body force
        let k0 = motion.kinematics(0.0);
        let f0 = [k0.g[0] - k0.a_o[0], k0.g[1] - k0.a_o[1]];
        let slope = if cfg.initial.equilibrium && f0[1] < 0.0 {
            -f0[0] / f0[1]
        } else {
            0.0
        };
        let level_at = |i: usize, x: f64| {
            let mut z = rest_levels[i] + slope * (x - 0.5 * len);
            if let Some(m) = &mode {
                z += cfg.initial.amplitude * modes::shape_at(m, i, x);
            }
            z
        };
        let dx = cfg.solver.dx;
        let mut p = Particles::default();
        let nx = (len / dx).round() as usize;
        let nz = (cfg.tank.height / dx).round() as usize;
        // The rest lattice is cut at the rest levels, then a displaced or tilted state maps
        // each layer onto its displaced levels by an exactly area-preserving column map:
        // a column at x moves to X(x) with ∫₀^X t = h x (t the displaced, h the rest
        // thickness of the layer) and is stretched by t(X)/h, so the Jacobian is 1 and the
        // particle number density stays n⁰ to second order in the strain. (Stretching the
        // columns in place changed the local density by ±5 % for a 1 cm standing wave, and the
        // relaxation of those density errors swamped the wave; cutting the lattice at the
        // displaced levels leaves one-dx steps that relax at ~√(g dx).)
        let displaced = mode.is_some() || slope != 0.0;
        // A pure tilt maps the whole liquid column at once (bottom to free surface) and takes
        // each particle's phase from the tilted levels at its mapped position. Mapping layer by
        // layer keeps every layer parallel but must stretch the bottom layer (flat bottom,
        // tilted top) by t/h: for a 4° tilt of the Molin tank that distorted the heavy layer's
        // lattice by ±24 % at the walls, a transient it did not survive (diverged at 1.3 s,
        // measured). The whole column strains by ±6 % there; the interfaces cross the mapped
        // rows in steps of one row. (Cutting an unmapped lattice at the tilted levels left
        // one-dx steps in the free surface that jetted: diverged at 0.9 s, measured.)
        let whole = mode.is_none() && slope != 0.0;
        // the bands mapped as one: the whole liquid column for a pure tilt, else each layer;
        // band k spans the rest levels [bot_rest(k), rest_levels[k]) and is mapped onto
        // [bot(k, x), level_at(k, x))
        let bands = if whole { 1 } else { n };
        let below = |k: usize| !whole && k + 1 < n;
        let bot_rest = |k: usize| if below(k) { rest_levels[k + 1] } else { 0.0 };
        let bot = |k: usize, x: f64| if below(k) { level_at(k + 1, x) } else { 0.0 };
        let maps: Vec<ColumnMap> = (0..bands)
            .map(|k| {
                ColumnMap::new(len, &|x| level_at(k, x) - bot(k, x)).ok_or_else(|| {
                    if whole {
                        format!(
                            "config key `motion.tilt_deg` = {}: expected an initial tilt that leaves liquid over \
                             the whole tank length",
                            cfg.motion.tilt_deg
                        )
                    } else {
                        format!(
                            "config key `initial.amplitude` = {}: expected a displacement that leaves layer `{}` \
                             a positive thickness everywhere",
                            cfg.initial.amplitude, l.names[k]
                        )
                    }
                })
            })
            .collect::<Result<_, _>>()?;
        for jz in 0..nz {
            let z = (jz as f64 + 0.5) * dx;
            for ix in 0..nx {
                let x = (ix as f64 + 0.5) * dx;
                // the band whose upper rest level is the lowest one above z
                let Some(k) = (0..bands).rev().find(|&k| z < rest_levels[k]) else {
                    continue;
                };
                let h = rest_levels[k] - bot_rest(k);
                let xm = if displaced { maps[k].map(x) } else { x };
                let b = bot(k, xm);
                let t = level_at(k, xm) - b;
                let zm = b + (z - bot_rest(k)) * t / h;
                // a band is one layer, or (whole column) the layer of the tilted levels at zm
                let phase = if whole {
                    (0..n).rev().find(|&i| zm < level_at(i, xm)).unwrap_or(0)
                } else {
                    k
                };
                p.push(xm, zm, phase as u8);
            }
        }
        let geom = Geometry {
            length: len,
            height: cfg.tank.height,
            periodic_x: cfg.tank.periodic_x,
        };
        let solver = Solver::new(geom, phases, interfaces, cfg.solver.params.clone(), p);
        Ok(Self {
            cfg: cfg.clone(),
            solver,
            motion,
            rest_levels,
            interface_names,
        })
    }

    /// Time step for the next step (fixed, or CFL-limited with `solver.dt` as the cap).
    pub fn next_dt(&self) -> f64 {
        let s = &self.cfg.solver;
        match s.dt_mode {
            DtMode::Cfl => self.solver.cfl_dt(s.courant, s.dt),
            DtMode::Fixed => s.dt,
        }
    }

    /// The next step toward the output time `next_out` ([`step_toward`] of [`Self::next_dt`]).
    pub fn dt_toward(&self, next_out: f64) -> f64 {
        step_toward(self.solver.t, next_out, self.next_dt())
    }
}

/// Relative tolerance (of a step) within which a time counts as reached.
const TIME_TOL: f64 = 1e-6;

/// The step from `t` toward the output time `next_out` with steps of at most `full`: full steps
/// while two or more are left, then one step onto `next_out`, or two equal ones where one would
/// overshoot it; so no step is below half of `full` unless the time left to the output is.
///
/// Why: a step clipped with `min(full, next_out − t)` lands one rounding short of `next_out`
/// (an ulp of t per step: 2.3e-13 s at t ≈ 1000 s). The shortfall carried from one output
/// interval to the next and grew until, 44 s after a start at t ≥ 1024 s, the remainder
/// passed the old absolute tolerance (1e-9 s) and was taken as a step of 1.0e-9 s. The PPE's
/// density source is γ/Δt² (Eq. 17), so that step diverged the solver: 36 of the 45 resets of
/// the 60-min soak (2026-12-18), every 44 s from t = 1068 s on. A small remainder of a CFL step
/// gave a step of a fraction of Δt the same way.
pub fn step_toward(t: f64, next_out: f64, full: f64) -> f64 {
    let left = next_out - t;
    if left <= TIME_TOL * full {
        return full; // reached already (see [`reached`]): not a step toward it
    }
    if left >= (2.0 - TIME_TOL) * full {
        full
    } else if left <= (1.0 + TIME_TOL) * full {
        left
    } else {
        0.5 * left
    }
}

/// Whether `t` has reached the output time `next_out` (within [`TIME_TOL`] of the step `full`).
pub fn reached(t: f64, next_out: f64, full: f64) -> bool {
    t >= next_out - TIME_TOL * full
}

/// The horizontal part of the area-preserving column map of one layer: X(x) with
/// ∫₀^X t(ξ) dξ = (x/L) ∫₀^L t (= h x for a displacement that keeps the layer's area).
struct ColumnMap {
    /// m, the cumulative area ∫₀^X t at the samples X = k L / M, scaled to end at 1.
    cum: Vec<f64>,
    length: f64,
}

impl ColumnMap {
    const SAMPLES: usize = 4096;

    /// `None` when the displaced thickness is not positive somewhere.
    fn new(length: f64, thickness: &dyn Fn(f64) -> f64) -> Option<Self> {
        let m = Self::SAMPLES;
        let dxs = length / m as f64;
        let mut cum = Vec::with_capacity(m + 1);
        cum.push(0.0);
        let mut prev = thickness(0.0);
        if prev.is_nan() || prev <= 0.0 {
            return None;
        }
        for k in 1..=m {
            let t = thickness(k as f64 * dxs);
            if t.is_nan() || t <= 0.0 {
                return None;
            }
            let last = *cum.last().unwrap();
            cum.push(last + 0.5 * (prev + t) * dxs);
            prev = t;
        }
        let total = cum[m];
        for c in &mut cum {
            *c /= total;
        }
        Some(Self { cum, length })
    }

    /// X for a rest abscissa x ∈ [0, L] (linear interpolation of the inverse table).
    fn map(&self, x: f64) -> f64 {
        let target = (x / self.length).clamp(0.0, 1.0);
        let k = self.cum.partition_point(|&c| c < target).clamp(1, self.cum.len() - 1);
        let (c0, c1) = (self.cum[k - 1], self.cum[k]);
        let f = if c1 > c0 { (target - c0) / (c1 - c0) } else { 0.0 };
        (k as f64 - 1.0 + f) * self.length / Self::SAMPLES as f64
    }
}

#[cfg(test)]
mod tests {
    /// Outputs every 0.02 s with steps of 0.004 s from start times that the node reaches after
    /// a reset (the soak's were at whole seconds from 1068 s on): no step is shorter than the
    /// rule allows, every output time is landed on within 1e-9 s, and no
    /// output is skipped, over 2 × 10⁵ steps (800 s). The clipped rule this replaces took a
    /// step of 1.0e-9 s after 44.0 s from each of these starts (replayed in Python).
    #[test]
    fn steps_toward_outputs_never_take_a_sliver() {
        for (t0, full, period) in [
            (0.0, 0.004, 0.02),
            (1068.0, 0.004, 0.02),
            (2000.0, 0.004, 0.02),
            (1068.0, 0.0039, 0.02),
        ] {
            let (mut t, mut next_out, mut outputs) = (t0, t0 + period, 0u64);
            let (mut min_dt, mut worst_miss) = (f64::INFINITY, 0.0f64);
            for _ in 0..200_000 {
                let dt = super::step_toward(t, next_out, full);
                min_dt = min_dt.min(dt);
                t += dt;
                if super::reached(t, next_out, full) {
                    worst_miss = worst_miss.max((t - next_out).abs());
                    outputs += 1;
                    next_out += period;
                }
            }
            // 0.004 s steps land on the 0.02 s grid; a 0.0039 s cap ends each interval with two
            // steps of 0.0022 s
            let want = if full == 0.004 {
                full
            } else {
                0.5 * (period - 4.0 * full)
            };
            assert!(min_dt > 0.999 * want, "t0 {t0}, full {full}: smallest step {min_dt}");
            assert!(worst_miss < 1e-9, "t0 {t0}: an output time missed by {worst_miss} s");
            let expect = ((t - t0) / period).round() as u64;
            assert!(
                outputs.abs_diff(expect) <= 1,
                "t0 {t0}: {outputs} outputs for {expect} intervals"
            );
        }
    }

    use super::ColumnMap;

    /// The column map preserves area: the displaced area left of X(x) equals the rest area
    /// h x, for a standing-wave-like thickness (analytic integral), to the table's accuracy.
    #[test]
    fn column_map_preserves_area() {
        let (len, h, a) = (0.6, 0.2, 0.01);
        let k = std::f64::consts::PI / len;
        let t = |x: f64| h + a * (k * x).cos();
        let area = |x: f64| h * x + a * (k * x).sin() / k;
        let m = ColumnMap::new(len, &t).unwrap();
        let mut prev = -1.0;
        for i in 0..=60 {
            let x = len * i as f64 / 60.0;
            let xm = m.map(x);
            assert!(xm > prev && (0.0..=len).contains(&xm), "monotone and inside: {xm}");
            prev = xm;
            let err = (area(xm) - h * x).abs();
            assert!(err < 1e-7 * h * len, "area left of X({x}) off by {err} m²");
        }
        assert!(
            ColumnMap::new(len, &|x| 0.01 - 0.02 * (k * x).cos()).is_none(),
            "non-positive thickness"
        );
    }
}
