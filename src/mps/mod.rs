//! The multiphase MPS solver of Wen & Wan (the paper), pure numerics: no ROS, no files, no
//! global state; deterministic (the same input gives bit-identical output, whatever the
//! number of threads).
//!
//! One set of equations for all phases with per-particle density and viscosity (Eqs. 1–2,
//! read as `ρ Du/Dt = −∇P + ∇·(μ∇u) + ρ f + F_s`), density smoothing at interfaces (Eq. 4),
//! harmonic-mean inter-particle viscosity (Eq. 8), CCSF interface tension (Eqs. 10–16), the
//! mixed-source PPE (Eq. 17), asymmetry free-surface detection (Eqs. 18–19) and mirrored
//! ghost walls (Eq. 20). [`Solver::step`] is a list of stage calls, one file a stage:
//!
//! | stage | file |
//! |---|---|
//! | ghosts and neighbour lists | this file (`rebuild`, `gather_velocity`), [`walls`], [`neighbours`] |
//! | 1. prediction at rⁿ | [`predict`] (tension in [`tension`]) |
//! | 2. pressure at r* | [`ppe`] (solvers: [`ppe`], [`deflation`]); the exact option [`projection`] |
//! | 3. gradient and correction | [`gradient`] |
//! | stability aids | [`stability`] |
//!
//! Parameters are in [`params`], the state and what a step reports in [`state`].

pub mod deflation;
pub mod gradient;
pub mod kernel;
pub mod neighbours;
mod par;
pub mod params;
pub mod ppe;
pub mod predict;
pub mod projection;
pub mod stability;
pub mod state;
pub mod surface;
pub mod tension;
pub mod walls;

pub use deflation::DeflatedCg;
pub use params::{DensityKernel, Gradient, Params, Projection};
pub use ppe::{JacobiCg, LinearSolver, Operator, SolveStats, SparseSym};
pub use state::{Constants, Interface, Kinematics, Particles, Phase, StageTimes, StepStats};
pub use surface::{Asymmetry, SurfaceDetector};
pub use walls::Geometry;

use state::{Clock, Work};

/// Space dimension d of the operators.
const DIM: f64 = 2.0;

/// The solver: particles, parameters and reusable work buffers.
pub struct Solver {
    pub geom: Geometry,
    pub phases: Vec<Phase>,
    pub interfaces: Vec<Interface>,
    pub params: Params,
    pub particles: Particles,
    /// s, simulation time
    pub t: f64,
    pub consts: Constants,
    linear: Box<dyn LinearSolver>,
    last_dt: f64,
    detector: Box<dyn SurfaceDetector>,
    w: Work,
}

impl Solver {
    pub fn new(
        geom: Geometry,
        phases: Vec<Phase>,
        interfaces: Vec<Interface>,
        params: Params,
        particles: Particles,
    ) -> Self {
        // the tension sums both interfaces of a phase in one pass (layered liquids: the one on
        // top of its layer and the one below), so a third would have nowhere to go
        for ph in 0..phases.len() as u8 {
            let n = interfaces
                .iter()
                .filter(|f| f.sigma != 0.0 && (f.lower == ph || f.upper == Some(ph)))
                .count();
            assert!(
                n <= 2,
                "phase {ph} borders {n} interfaces with tension; at most 2 are supported"
            );
        }
        let l0 = params.dx;
        let (n0, _) = kernel::lattice_constants(l0, params.re * l0);
        let (n0_lap, lambda_lap) = kernel::lattice_constants(l0, params.re_lap * l0);
        let f0 = kernel::surface_asymmetry(l0, params.re * l0);
        let re_w = params.re_density * l0;
        let consts = Constants {
            n0,
            n0_lap,
            lambda_lap,
            f0,
            n0_w: kernel::lattice_sum(l0, re_w, |r| kernel::wendland(r, re_w)),
            re_w,
            re: params.re * l0,
            re_lap: params.re_lap * l0,
            rs: params.rs * l0,
        };
        let detector = Box::new(Asymmetry {
            n0,
            f0,
            n_low: params.surface_n_low,
            n_high: params.surface_n_high,
            f_ratio: params.surface_f,
        });
        Self {
            geom,
            phases,
            interfaces,
            params,
            particles,
            t: 0.0,
            consts,
            linear: Box::new(DeflatedCg::default()),
            last_dt: 0.0,
            detector,
            w: Work::default(),
        }
    }

    /// Replaces the PPE solver.
    pub fn set_linear_solver(&mut self, s: Box<dyn LinearSolver>) {
        self.linear = s;
    }

    /// Replaces the free-surface detector.
    pub fn set_surface_detector(&mut self, d: Box<dyn SurfaceDetector>) {
        self.detector = d;
    }

    /// Mass per metre of breadth of particle i (kg/m): ρ l0².
    #[inline]
    pub fn mass(&self, i: usize) -> f64 {
        self.phases[self.particles.phase[i] as usize].density * self.params.dx * self.params.dx
    }

    /// Largest particle speed (m/s).
    pub fn max_speed(&self) -> f64 {
        let p = &self.particles;
        par::max(p.len(), |i| (p.u[i] * p.u[i] + p.w[i] * p.w[i]).sqrt())
    }

    /// CFL time step `min(dt_max, courant · l0 / max|u|)`.
    pub fn cfl_dt(&self, courant: f64, dt_max: f64) -> f64 {
        let v = self.max_speed();
        if v > 0.0 {
            (courant * self.params.dx / v).min(dt_max)
        } else {
            dt_max
        }
    }

    /// Linear momentum per metre of breadth Σ m v (kg·m/s/m) and angular momentum about the
    /// tank origin Σ m (z u − x w) (about +y).
    pub fn momentum(&self) -> [f64; 3] {
        let p = &self.particles;
        let m = |i: usize| self.mass(i);
        [
            par::sum(p.len(), |i| m(i) * p.u[i]),
            par::sum(p.len(), |i| m(i) * p.w[i]),
            par::sum(p.len(), |i| m(i) * (p.z[i] * p.u[i] - p.x[i] * p.w[i])),
        ]
    }

    /// Free-surface flags of the last step (one per particle).
    pub fn surface_flags(&self) -> &[bool] {
        &self.w.surface
    }

    /// Smoothed density (Eq. 4) of the last step, one per particle.
    pub fn smoothed_density(&self) -> &[f64] {
        &self.w.rho
    }

    /// Copies fluid positions into the all-points arrays, adds ghosts and rebuilds the
    /// neighbour list.
    fn rebuild(&mut self, x: &[f64], z: &[f64]) {
        let w = &mut self.w;
        let nf = x.len();
        w.ax.clear();
        w.ax.extend_from_slice(x);
        w.az.clear();
        w.az.extend_from_slice(z);
        // the neighbour list reaches the operators' radii; the colour smoothing (r_s, often
        // wider) visits the cell grid directly, so the ghosts reach the larger of the two
        let rlist = self.consts.re.max(self.consts.re_lap);
        let rmax = rlist.max(self.consts.rs);
        walls::make_ghosts(&self.geom, rmax, &mut w.ax, &mut w.az, &mut w.links);
        w.aphase.clear();
        w.aphase.extend_from_slice(&self.particles.phase);
        for l in &w.links {
            w.aphase.push(self.particles.phase[l.src as usize]);
        }
        let g = &self.geom;
        let bounds = [-rmax, g.length + rmax, -rmax, g.height + rmax];
        let re = self.consts.re;
        neighbours::build_pair(&mut w.grid, &mut w.nl, &mut w.nls, &w.ax, &w.az, nf, rlist, re, bounds);
    }

    /// Fills ghost velocities from the fluid velocities (Eq. 20: −u for mirrors). With
    /// `body_dt` = Δt (stage 2) the body-force increment Δt f of u* is carried by the ghost
    /// unmirrored, `u_g = −(u* − Δt f) + Δt f`: the wall's reaction to the body force comes
    /// from the ghosts' hydrostatic pressure offset in the PPE instead.
    fn gather_velocity(&mut self, u: &[f64], v: &[f64], body_dt: f64) {
        let w = &mut self.w;
        w.au.clear();
        w.au.extend_from_slice(u);
        w.aw.clear();
        w.aw.extend_from_slice(v);
        for l in &w.links {
            let s = l.src as usize;
            let (bu, bw) = if l.vel_sign < 0.0 && body_dt != 0.0 {
                (body_dt * w.fx[s], body_dt * w.fz[s])
            } else {
                (0.0, 0.0)
            };
            if body_dt != 0.0 && l.vel_sign < 0.0 && self.params.divergence_free_slip {
                // free slip for the divergence (see `Params::divergence_free_slip`): only the
                // wall-normal components are mirrored
                let [su, sw] = l.free_slip_signs();
                w.au.push(su * (u[s] - bu) + bu);
                w.aw.push(sw * (v[s] - bw) + bw);
                continue;
            }
            w.au.push(l.vel_sign * (u[s] - bu) + bu);
            w.aw.push(l.vel_sign * (v[s] - bw) + bw);
        }
    }

    /// Advances the state by `dt` under the tank motion `kin` (evaluated at the step start).
    ///
    /// 1. At rⁿ: ghosts and neighbours; smoothed density (Eq. 4); explicit accelerations:
    ///    viscosity (Eq. 8, harmonic mean), body force (SPEC §3), interface tension
    ///    (Eqs. 10–16). `u* = uⁿ + Δt a`, `r* = rⁿ + Δt u*`.
    /// 2. At r*: ghosts and neighbours; number density n* (Eq. 6); free surface
    ///    (Eqs. 18–19); divergence of u* (Eq. 7); the PPE (Eq. 17) with P = 0 on the free
    ///    surface, solved by deflated CG ([`deflation`]) warm-started from Pⁿ.
    /// 3. Pressure gradient (Eq. 5, in the form of `Params::gradient`: the first-order
    ///    corrected one by default) and the correction `u = u* − (Δt/ρ_i)∇P`,
    ///    `r = rⁿ + Δt ((1 − θ) uⁿ + θ u)` (θ = `Params::position_correction`; the paper's
    ///    `r = r* + Δt (u − u*)` is θ = 1, the default θ = ½ the trapezoidal rule).
    /// 4. The enabled stability aids ([`stability`]).
    ///
    /// The wall time of each stage is in the returned [`StepStats::times`].
    pub fn step(&mut self, kin: &Kinematics, dt: f64) -> StepStats {
        par::in_pool(|| self.step_in_pool(kin, dt))
    }

    fn step_in_pool(&mut self, kin: &Kinematics, dt: f64) -> StepStats {
        let mut stats = StepStats {
            dt,
            ..Default::default()
        };
        self.last_dt = dt;
        let mut clock = Clock::start();

        // 1. explicit prediction at rⁿ
        let p = &self.particles;
        let (x0, z0, u0, w0) = (p.x.clone(), p.z.clone(), p.u.clone(), p.w.clone());
        self.rebuild(&x0, &z0);
        self.gather_velocity(&u0, &w0, 0.0);
        stats.times.search += clock.lap();
        let star = self.predict(kin, dt, &mut stats);
        stats.times.predict += clock.lap();

        // 2. pressure at r* (the divergence of u*, and so the ghost velocities, only enters
        // the paper's PPE; the exact projection takes B u* from the fluid velocities)
        self.rebuild(&star.x, &star.z);
        let paper = self.params.projection == Projection::Paper;
        if paper {
            self.gather_velocity(&star.u, &star.w, dt);
        }
        stats.times.search += clock.lap();
        stats.surface_particles = self.surface_and_divergence(paper);
        let (kick, shift) = if paper {
            let (pdiv, pdens) = self.solve_pressure(dt, &mut stats, &mut clock);
            // 3. pressure gradient
            self.paper_kick(pdiv, pdens, dt)
        } else {
            self.exact_projection(&star.u, &star.w, dt, &mut stats, &mut clock)
        };
        // 3. correction
        self.correct(star, &kick, &shift, dt);
        stats.times.correct += clock.lap();

        // 4. stability aids
        self.stabilise(dt, &mut stats);
        stats.times.stabilise += clock.lap();

        self.t += dt;
        let v = self.max_speed();
        // a NaN speed counts as diverged
        stats.diverged = v.is_nan() || v > self.params.divergence_speed || !stats.ppe.residual.is_finite();
        stats
    }
}
