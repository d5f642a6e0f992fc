//! Builds a solver, its motion and its probes from a validated configuration.

use crate::config::Config;
use crate::modes::{self, LayerSpec};
use crate::motion::{self, Motion};
use crate::mps::{Geometry, Interface, Params, Particles, Phase, Solver};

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

/// MPS parameters from the solver configuration.
pub fn params(cfg: &Config) -> Params {
    let s = &cfg.solver;
    Params {
        dx: s.dx,
        re: s.re,
        re_lap: s.re_lap,
        rs: s.rs,
        gamma: s.gamma,
        surface_n_low: s.surface_n_low,
        surface_n_high: s.surface_n_high,
        surface_f: s.surface_f,
        ppe_tol: s.ppe_tol,
        ppe_max_iter: s.ppe_max_iter,
        density_smoothing: s.density_smoothing,
        tension: s.tension,
        wall_guard: s.wall_guard,
        clamp_negative_pressure: s.clamp_negative_pressure,
        collision_distance: s.collision_distance,
        collision_restitution: s.collision_restitution,
        shifting: s.shifting,
        artificial_viscosity: s.artificial_viscosity,
        compression_only: s.density_compression_only,
        projection: if s.projection == "paper" {
            crate::mps::Projection::Paper
        } else {
            crate::mps::Projection::Exact
        },
        variable_density_ppe: s.variable_density_ppe,
        divergence_speed: 20.0,
        virtual_air: s.virtual_air,
        split_density_correction: s.split_density_correction,
        gradient: match s.gradient.as_str() {
            "pmin" => crate::mps::Gradient::Pmin,
            "symmetric" => crate::mps::Gradient::Symmetric,
            _ => crate::mps::Gradient::Corrected,
        },
    }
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
        let mut interface_names = vec!["free_surface".to_string()];
        for i in 1..n {
            interface_names.push(format!("{}/{}", l.names[i - 1], l.names[i]));
        }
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
        // The rest lattice is cut at the rest levels; a displaced or tilted state stretches
        // each column layer by layer (piecewise linearly between the levels) instead of
        // cutting the lattice at the displaced levels. A cut leaves steps of one dx, which
        // relax at ~√(g dx) (0.3 m/s at dx = 0.01 m) and drown a 1 cm standing wave in noise.
        for jz in 0..nz {
            let z = (jz as f64 + 0.5) * dx;
            for ix in 0..nx {
                let x = (ix as f64 + 0.5) * dx;
                // the layer whose upper rest level is the lowest one above z
                let Some(i) = (0..n).rev().find(|&i| z < rest_levels[i]) else {
                    continue;
                };
                let (r_top, r_bot) = (rest_levels[i], if i + 1 < n { rest_levels[i + 1] } else { 0.0 });
                let (t, b) = (level_at(i, x), if i + 1 < n { level_at(i + 1, x) } else { 0.0 });
                let zm = b + (z - r_bot) * (t - b) / (r_top - r_bot);
                p.push(x, zm, i as u8);
            }
        }
        let geom = Geometry {
            length: len,
            height: cfg.tank.height,
            periodic_x: cfg.tank.periodic_x,
        };
        let solver = Solver::new(geom, phases, interfaces, params(cfg), p);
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
        if s.dt_mode == "cfl" {
            self.solver.cfl_dt(s.courant, s.dt)
        } else {
            s.dt
        }
    }
}
