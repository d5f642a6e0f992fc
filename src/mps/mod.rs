//! The multiphase MPS solver of Wen & Wan (the paper), pure numerics: no ROS, no files, no
//! global state; deterministic (the same input gives bit-identical output, whatever the
//! number of threads).
//!
//! One set of equations for all phases with per-particle density and viscosity (Eqs. 1–2,
//! read as `ρ Du/Dt = −∇P + ∇·(μ∇u) + ρ f + F_s`), density smoothing at interfaces (Eq. 4),
//! harmonic-mean inter-particle viscosity (Eq. 8), CCSF interface tension (Eqs. 10–16), the
//! mixed-source PPE (Eq. 17), asymmetry free-surface detection (Eqs. 18–19) and mirrored
//! ghost walls (Eq. 20). See [`Solver::step`] for the order of operations.

pub mod deflation;
pub mod kernel;
pub mod neighbours;
mod par;
pub mod ppe;
pub mod projection;
pub mod surface;
pub mod tension;
pub mod walls;

pub use deflation::DeflatedCg;
pub use ppe::{JacobiCg, LinearSolver, Operator, SolveStats, SparseSym};
pub use surface::{Asymmetry, SurfaceDetector};
pub use walls::Geometry;

use kernel::{gauss, weight};
use neighbours::{CellGrid, NeighbourList};
use walls::GhostLink;

/// Space dimension d of the operators.
const DIM: f64 = 2.0;

/// One liquid.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// kg/m³
    pub density: f64,
    /// Pa·s (dynamic)
    pub viscosity: f64,
}

/// An interface that carries tension: between `upper` (None = the gas above the free
/// surface) and `lower`.
#[derive(Clone, Debug, PartialEq)]
pub struct Interface {
    pub upper: Option<u8>,
    pub lower: u8,
    /// N/m
    pub sigma: f64,
}

/// Numerical parameters of the method. Radii are in units of the particle spacing l0 = dx.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// m, initial particle spacing l0.
    pub dx: f64,
    /// r_e for number density, density smoothing, gradient, divergence and the free-surface
    /// test, in units of dx (default 2.1).
    pub re: f64,
    /// r_e of the Laplacian (viscosity, PPE), in units of dx (default 4.0).
    pub re_lap: f64,
    /// Smoothing radius r_s of the Gaussian colour (Eq. 12), in units of dx (default 6.0; see
    /// the CCSF notes in README).
    pub rs: f64,
    /// Mixed-source relaxation γ of Eq. 17 (default 0.01).
    pub gamma: f64,
    /// Free-surface number-density bounds and asymmetry ratio (defaults 0.8, 0.97, 0.9).
    pub surface_n_low: f64,
    pub surface_n_high: f64,
    pub surface_f: f64,
    /// Relative residual tolerance of the PPE solve (default 1e-6).
    pub ppe_tol: f64,
    /// Iteration cap of the PPE solve (default 2000).
    pub ppe_max_iter: usize,
    /// Aggregate side of the deflated CG ([`deflation`]), in dx; 0 = plain Jacobi-PCG
    /// (default 6; the configuration keeps it at least `re_lap`).
    pub deflation_cell: f64,
    /// Density smoothing (Eq. 4) at interfaces (default on).
    pub density_smoothing: bool,
    /// CCSF interface tension (default on).
    pub tension: bool,
    /// Stability aid outside the paper: reflect particles that cross a wall (default on).
    pub wall_guard: bool,
    /// Stability aid outside the paper: set negative PPE pressures to zero before the
    /// gradient (default off).
    pub clamp_negative_pressure: bool,
    /// Stability aid outside the paper (Koshizuka's collision model): particle pairs closer
    /// than this distance (in units of dx) that still approach each other lose the normal
    /// part of their relative velocity, with restitution `collision_restitution`. 0 = off.
    /// Default 0.5.
    pub collision_distance: f64,
    /// Restitution coefficient of the collision model, in [0, 1]. Default 0.2.
    pub collision_restitution: f64,
    /// Stability aid outside the paper (after the dynamic stabilization of Tsuruta, Khayyer &
    /// Gotoh 2013): pairs closer than r_DS = `stabilization·l0` (walls: a particle and its
    /// mirror image) get a repulsive pair pressure ΔP_ij through the gradient of Eq. 5,
    /// applied after the pressure correction. 0 = off. Default 1.0.
    ///
    /// Why: the corrected gradient and the divergence of Eq. 7 do not see a row whose
    /// particles are displaced alternately up and down (a compression of the vertical pairs at
    /// second order in n); it grew from noise in the three layers at rest until they diverged
    /// at 4.8 s (7 s without tension, measured). A one-sided spring on compressed pairs
    /// restores it at first order and leaves the regular lattice untouched.
    pub stabilization: f64,
    /// m/s: the spring's speed c_s, ΔP_ij = ρ_iρ_j/(ρ_i+ρ_j)·c_s²·(r_DS − r_ij)/l0 (linear in the
    /// compression); 0 = Tsuruta's form ΔP_ij = ρ_iρ_j/(ρ_i+ρ_j)·((r_DS − r_ij)/Δt)², which is
    /// second order and did not stop the growth (measured). Default 1.0: with 0.5 the resonant
    /// Molin roll diverged at 8.6–11.2 s (three Δt), with 1.0 at 14.6–17.6 s, with 1.5 at 22.9 s
    /// or not within 25 s; 1.5 costs accuracy (row d's in-phase error 0.85 → 1.83 %, and at
    /// dx 0.04 the roll's heavy interface amplitude fell below the free surface's; measured).
    pub stabilization_speed: f64,
    /// 1/s: stability aid outside the paper (free-surface relaxation): each step, the velocity
    /// of a free-surface particle relaxes toward the W-weighted mean of its neighbours within
    /// r_e at this rate (a fraction about `rate·Δt` per step), as a pairwise,
    /// momentum-conserving and dissipative exchange (see [`Solver::relax_surface`]). 0 = off.
    /// Default 5.
    ///
    /// Why: a free-surface particle carries P = 0, so nothing in the PPE holds it to the liquid
    /// beneath; pressure noise of the row below moves it unopposed. At the left wall of the
    /// resonant Molin roll (Δt 0.0019 s), noise of 0.5 Pa (0.3 % of ρ g l0) gave the corner
    /// surface particle a net 0.022 m/s² away from the wall at 0.6 s while the row below moved
    /// toward it; the surface row slid 0.3 l0 over the row below within 0.4 s, the corner's
    /// fastest particle ran at 0.08 m/s (0.017 at the undisturbed right wall) and the run diverged
    /// at 9.0 s. With 5 /s the corner ran at 0.022 m/s and the run held 25 s (measured).
    pub surface_relaxation: f64,
    /// PPE in the variable-density form ⟨∇·(ρ⁻¹∇P)⟩ with the pair coefficient 2/(ρ_i+ρ_j),
    /// instead of Eq. 17's ρ_i⁻¹⟨∇²P⟩ (identical for one phase; see README). Default on.
    pub variable_density_ppe: bool,
    /// Pressure gradient model: first-order corrected (Eq. 5 with the correction matrix,
    /// default) or the paper's P_min form (Eq. 5 as printed).
    pub gradient: Gradient,
    /// Outside the paper: in the PPE, the part of a particle's Laplacian support that holds
    /// no particle (n⁰ − Σ W, the air above a free surface) is coupled to P = 0. Without it
    /// the truncated Laplacian doubles the pressure one row below the surface (measured
    /// 404 Pa against 196 Pa exact). Default on.
    pub virtual_air: bool,
    /// Outside the paper, with `virtual_air`: the missing part of the support carries the
    /// hydrostatic extrapolation P_i + ρ_i f·r instead of P = 0, so the PPE row is exact for a
    /// hydrostatic field (with P = 0 air a column at rest got 1.42 ρg·l0 one row below the
    /// surface instead of 1.00 and its surface row lifted off, measured). The P = 0 air's
    /// diagonal is kept for the pressure change since the last step (lagged defect
    /// correction): without it the near-surface projection overshoots and a standing wave
    /// diverged within 0.7 s (measured). Default on.
    pub hydrostatic_air: bool,
    /// Outside the paper: the ghost velocities in the divergence of u* (Eq. 7) mirror only the
    /// wall-normal component (free slip); viscosity keeps the no-slip ghosts of Eq. 20. With
    /// no-slip ghosts the tangential flow over a disordered wall row reads as divergence and
    /// the bottom rows of a standing wave broke up after 4.5 s (measured). Default on.
    pub divergence_free_slip: bool,
    /// Outside the paper: solve Eq. 17's two source terms separately; the divergence part
    /// corrects velocity and position, the density part (γ term) only shifts positions, so
    /// relaxing density errors adds no kinetic energy. Default off: the measured effect is
    /// mixed (see README).
    pub split_density_correction: bool,
    /// m/s: a particle faster than this (or a non-finite state) marks the step as diverged
    /// (default 20; sloshing never comes near it).
    pub divergence_speed: f64,
    /// Stability aid outside the paper (particle shifting): after each step particles move
    /// by `−shifting · l0² ∇C`, ∇C = (d/n⁰) Σ r_ij/r_ij² W (down the particle-concentration
    /// gradient), without the normal component on free-surface particles. 0 = off.
    pub shifting: f64,
    /// Stability aid outside the paper: an artificial kinematic viscosity ν_a (m²/s) added
    /// to every pair's viscosity in Eq. 8 as ρ_i ν_a. It damps the odd–even (column-sliding)
    /// modes that the 2.1 l0 gradient cannot see; 0 = the paper.
    pub artificial_viscosity: f64,
    /// Pressure projection: the paper's (MPS Laplacian, then the gradient) or the consistent
    /// one of [`projection`] (departure from the paper, see there).
    pub projection: Projection,
    /// Eq. 17's density term relaxes compression (n* > n⁰) always, and a deficit only where the
    /// particle's Laplacian support is full (Σ W ≥ 0.97 n⁰; the paper projection) or never (the
    /// exact projection). A deficit at and below a free surface comes from the truncated
    /// support, not from spreading: relaxing it made a standing wave expand (measured).
    pub compression_only: bool,
    /// With the exact projection: weight each particle in the constraint B = Kᵀ diag(ωρ) by
    /// the part of a full support it has, ω = min(1, λ_min(C_j)/(n⁰/2)). A free-surface
    /// particle's corrected gradient divides by a moment matrix about half the interior one, so
    /// with ω = 1 its velocity counts about twice in its neighbours' divergence: one step then
    /// changed a divergence-free standing-wave field by 32 % at the surface (measured; 1.6 %
    /// with the weights). Default off: a thin front of surface particles then barely enters
    /// the constraints and runs ahead (dam break 33 % ahead of Martin & Moyce at T = 0.84).
    pub volume_weights: bool,
    /// Volume measure of Eq. 17's density-invariance term (see [`DensityKernel`]). Default
    /// Wendland.
    pub density_kernel: DensityKernel,
    /// Support of the Wendland volume measure, in units of dx (default 3.0, range
    /// [2, `re_lap`]: the neighbour list reaches `re_lap`).
    pub re_density: f64,
}

/// Which number density Eq. 17's density-invariance term relaxes toward n⁰.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DensityKernel {
    /// The paper: Eq. 6's n with the MPS weight at r_e.
    Mps,
    /// Outside the paper: below the free surface (no surface particle within `re_density`)
    /// the sum of a Wendland C2 kernel of support `re_density` (ghosts included) against its
    /// lattice value, and there a deficit is relaxed too; near the surface the paper's n as
    /// with `Mps`. Why: the MPS weight is convex, so a disordered arrangement at the right
    /// volume reads as compressed; relaxing it let sloshing liquid expand until its disorder
    /// bias cancelled. The three-layer Molin roll had expanded 1.5 % by 6 s while the MPS n
    /// read 0.999 n⁰ and the Wendland sum 0.984 (particle count 0.985 of the lattice's),
    /// measured; with this measure the layers' centroids moved < 0.6 mm in 8 s (11.5 mm by 7 s
    /// with `Mps`).
    Wendland,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            dx: 0.01,
            re: 2.1,
            re_lap: 4.0,
            rs: 6.0,
            gamma: 0.01,
            surface_n_low: 0.8,
            surface_n_high: 0.97,
            surface_f: 0.9,
            ppe_tol: 1e-6,
            ppe_max_iter: 2000,
            deflation_cell: 6.0,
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
            projection: Projection::Paper,
            compression_only: true,
            volume_weights: false,
            density_kernel: DensityKernel::Wendland,
            re_density: 3.0,
            variable_density_ppe: true,
            gradient: Gradient::Corrected,
            divergence_speed: 20.0,
            virtual_air: true,
            hydrostatic_air: true,
            divergence_free_slip: true,
            split_density_correction: false,
        }
    }
}

/// Pressure gradient model (see [`Params::gradient`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gradient {
    /// Eq. 5 as printed: `(d/n⁰) Σ (P_j − P_i,min) r_ij/r_ij² W`.
    Pmin,
    /// Eq. 5's consistent difference `(P_j − P_i)` with the first-order correction matrix
    /// `C_i = [Σ r_ij⊗r_ij/r_ij² W]⁻¹` (exact for linear fields on any particle arrangement).
    Corrected,
    /// `(d/n⁰) Σ (P_j + P_i) r_ij/r_ij² W`: the negative adjoint of the divergence (Eq. 7), so
    /// the pressure does no net work against it.
    Symmetric,
}

/// Which pressure projection the step uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// Eq. 17 with the MPS Laplacian (r_e of the Laplacian), then the gradient of [`Gradient`].
    Paper,
    /// The consistent projection of [`projection`]: A = Kᵀ diag(ρ) K.
    Exact,
}

/// Rigid-body motion of the tank, all in the tank frame, at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kinematics {
    /// m/s², gravity expressed in the tank frame (Rᵀg), in-plane (x, z) components.
    pub g: [f64; 2],
    /// m/s², acceleration of the tank origin, in the tank frame.
    pub a_o: [f64; 2],
    /// rad/s, angular velocity about the section normal +y.
    pub omega: f64,
    /// rad/s², angular acceleration about +y.
    pub alpha: f64,
}

impl Kinematics {
    /// Body force per unit mass on a particle at r = (x, z) with relative velocity (u, w):
    /// `f = Rᵀg − a_O − α×r − 2ω×v − ω×(ω×r)` with ω = ω ŷ (SPEC §3), reduced to the plane.
    #[inline(always)]
    pub fn force(&self, x: f64, z: f64, u: f64, w: f64) -> [f64; 2] {
        let (om, al) = (self.omega, self.alpha);
        [
            self.g[0] - self.a_o[0] - al * z - 2.0 * om * w + om * om * x,
            self.g[1] - self.a_o[1] + al * x + 2.0 * om * u + om * om * z,
        ]
    }
}

/// Particle state, struct of arrays.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// m, tank frame
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    /// m/s, relative to the tank
    pub u: Vec<f64>,
    pub w: Vec<f64>,
    /// Pa
    pub p: Vec<f64>,
    /// index into the solver's phases
    pub phase: Vec<u8>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    pub fn push(&mut self, x: f64, z: f64, phase: u8) {
        self.x.push(x);
        self.z.push(z);
        self.u.push(0.0);
        self.w.push(0.0);
        self.p.push(0.0);
        self.phase.push(phase);
    }
    /// Keeps only the particles whose position (x, z) satisfies `keep`, in their order (a dam
    /// break's column is cut from a full layer this way).
    pub fn retain_where(&mut self, keep: impl Fn(f64, f64) -> bool) {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(self.x[i], self.z[i])).collect();
        for v in [&mut self.x, &mut self.z, &mut self.u, &mut self.w, &mut self.p] {
            *v = idx.iter().map(|&i| v[i]).collect();
        }
        self.phase = idx.iter().map(|&i| self.phase[i]).collect();
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// s
    pub dt: f64,
    pub ppe: SolveStats,
    pub surface_particles: usize,
    /// particles reflected by the wall guard this step
    pub clamped: usize,
    /// particle pairs whose approach the collision model stopped this step
    pub collisions: usize,
    /// the state became non-finite or a particle exceeded `Params::divergence_speed`
    pub diverged: bool,
    /// Body-force impulse over the step per metre of breadth: ∫Σ m f dt (N·s/m) for x and z,
    /// and its moment about the tank origin, ∫Σ m (z f_x − x f_z) dt (N·m·s/m).
    pub impulse: [f64; 3],
}

/// Kernel constants of the initial lattice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constants {
    /// n⁰ for r_e (Eq. 6)
    pub n0: f64,
    /// n⁰ and λ (Eq. 9) for the Laplacian radius
    pub n0_lap: f64,
    pub lambda_lap: f64,
    /// |F⁰| (Eq. 19)
    pub f0: f64,
    /// lattice value of the Wendland volume measure and its support (m)
    pub n0_w: f64,
    pub re_w: f64,
    /// radii in m
    pub re: f64,
    pub re_lap: f64,
    pub rs: f64,
}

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

/// Work arrays over all points (fluid particles first, then ghosts).
#[derive(Default)]
struct Work {
    ax: Vec<f64>,
    az: Vec<f64>,
    au: Vec<f64>,
    aw: Vec<f64>,
    aphase: Vec<u8>,
    links: Vec<GhostLink>,
    grid: CellGrid,
    nl: NeighbourList,
    /// `nl` restricted to r_e: the loops whose kernels vanish beyond r_e (number density,
    /// divergence, gradient, density smoothing, surface test, shifting, spring, collisions)
    nls: NeighbourList,
    /// per cell of `grid`: phases present and last step's free surface (see `tension_force`)
    near_masks: Vec<u64>,
    /// per-row scratch of the parallel PPE assembly
    scratch: Vec<(u32, f64)>,
    /// per fluid particle
    rho: Vec<f64>,
    fx: Vec<f64>,
    fz: Vec<f64>,
    acc: Vec<[f64; 2]>,
    nd: Vec<f64>,
    surface: Vec<bool>,
    div: Vec<f64>,
    mat: SparseSym,
    kick: projection::Kick,
    rhs: Vec<f64>,
    /// density-invariance part of the PPE source (Eq. 17's γ term)
    rhs_d: Vec<f64>,
    pnew: Vec<f64>,
    /// warm starts of the two pressure parts
    pdiv_prev: Vec<f64>,
    pdens_prev: Vec<f64>,
    ustar: Vec<f64>,
    wstar: Vec<f64>,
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
        neighbours::build(&mut w.grid, &mut w.nl, &w.ax, &w.az, nf, rlist, bounds);
        neighbours::restrict(&w.nl, &w.ax, &w.az, self.consts.re, &mut w.nls);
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

    /// Pressures of all points (fluid then ghosts) from the fluid pressures `p`; with
    /// `offset` the ghosts get the hydrostatic correction ρ f·(r_g − r_i).
    fn point_pressures(&self, p: &[f64], offset: bool) -> Vec<f64> {
        let w = &self.w;
        let mut ap = Vec::with_capacity(p.len() + w.links.len());
        ap.extend_from_slice(p);
        for l in &w.links {
            let s = l.src as usize;
            let c = if offset {
                w.rho[s] * (w.fx[s] * l.dr[0] + w.fz[s] * l.dr[1])
            } else {
                0.0
            };
            ap.push(p[s] + c);
        }
        ap
    }

    /// Velocity change `−Δt ρ⁻¹∇P` of every fluid particle for point pressures `ap`.
    fn pressure_kick(&self, ap: &[f64], dt: f64) -> Vec<[f64; 2]> {
        let w = &self.w;
        let c = self.consts;
        let prm = &self.params;
        let nf = self.particles.len();
        let (ax, az, nl, rho) = (&w.ax, &w.az, &w.nls, &w.rho);
        // density of every point (ghosts take their source's) for the pairwise 1/ρ
        let mut arho: Vec<f64> = rho.clone();
        arho.extend(w.links.iter().map(|l| rho[l.src as usize]));
        let arho = &arho;
        let pair = prm.variable_density_ppe;
        let mut out = vec![[0.0; 2]; nf];
        par::fill(&mut out, |i| {
            let g = match prm.gradient {
                Gradient::Corrected => corrected_gradient(i, ax, az, ap, arho, pair, nl, c.re),
                Gradient::Symmetric => Some(plain_gradient(i, ax, az, ap, arho, pair, nl, c.re, c.n0, -ap[i])),
                _ => None,
            };
            // with `pair` the 1/ρ is inside the sum, else divide by ρ_i here
            let g = g.unwrap_or_else(|| pmin_gradient(i, ax, az, ap, arho, pair, nl, c.re, c.n0));
            [-dt * g[0], -dt * g[1]]
        });
        out
    }

    /// Advances the state by `dt` under the tank motion `kin` (evaluated at the step start).
    ///
    /// 1. At rⁿ: ghosts and neighbours; smoothed density (Eq. 4); explicit accelerations:
    ///    viscosity (Eq. 8, harmonic mean), body force (SPEC §3), interface tension
    ///    (Eqs. 10–16). `u* = uⁿ + Δt a`, `r* = rⁿ + Δt u*`.
    /// 2. At r*: ghosts and neighbours; number density n* (Eq. 6); free surface
    ///    (Eqs. 18–19); divergence of u* (Eq. 7); the PPE (Eq. 17) with P = 0 on the free
    ///    surface, solved by deflated CG ([`deflation`]) warm-started from Pⁿ.
    /// 3. Pressure gradient (Eq. 5, with P_min) and the correction
    ///    `u = u* − (Δt/ρ_i)∇P`, `r = r* + Δt (u − u*)`.
    pub fn step(&mut self, kin: &Kinematics, dt: f64) -> StepStats {
        par::in_pool(|| self.step_in_pool(kin, dt))
    }

    fn step_in_pool(&mut self, kin: &Kinematics, dt: f64) -> StepStats {
        let nf = self.particles.len();
        let c = self.consts;
        let prm = self.params.clone();
        let l0 = prm.dx;
        let mut stats = StepStats {
            dt,
            ..Default::default()
        };
        self.last_dt = dt;

        // ---- stage 1: explicit forces at rⁿ ----
        let (x0, z0) = (self.particles.x.clone(), self.particles.z.clone());
        self.rebuild(&x0, &z0);
        let (u0, w0) = (self.particles.u.clone(), self.particles.w.clone());
        self.gather_velocity(&u0, &w0, 0.0);
        let w = &mut self.w;
        w.rho.resize(nf, 0.0);
        w.fx.resize(nf, 0.0);
        w.fz.resize(nf, 0.0);
        w.acc.resize(nf, [0.0; 2]);
        let phases = &self.phases;
        {
            let (ax, az, aph, nl) = (&w.ax, &w.az, &w.aphase, &w.nls);
            let w0v = weight(0.0, c.re);
            par::fill(&mut w.rho, |i| {
                let own = phases[aph[i] as usize].density;
                // only at an interface: a particle whose neighbours all share its phase keeps
                // its own density (the common case, tested without any kernel evaluation)
                if !prm.density_smoothing || nl.of(i).iter().all(|&j| aph[j as usize] == aph[i]) {
                    return own;
                }
                let (mut num, mut den) = (own * w0v, w0v);
                for &j in nl.of(i) {
                    let j = j as usize;
                    let r = ((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt();
                    let wij = weight(r, c.re);
                    if wij > 0.0 {
                        let rj = phases[aph[j] as usize].density;
                        num += rj * wij;
                        den += wij;
                    }
                }
                num / den
            });
        }
        for i in 0..nf {
            let f = kin.force(x0[i], z0[i], u0[i], w0[i]);
            w.fx[i] = f[0];
            w.fz[i] = f[1];
        }
        {
            let m0 = l0 * l0;
            let (fx, fz) = (&w.fx, &w.fz);
            let mass = |i: usize| phases[self.particles.phase[i] as usize].density * m0;
            stats.impulse = [
                dt * par::sum(nf, |i| mass(i) * fx[i]),
                dt * par::sum(nf, |i| mass(i) * fz[i]),
                dt * par::sum(nf, |i| mass(i) * (z0[i] * fx[i] - x0[i] * fz[i])),
            ];
        }
        {
            let (ax, az, au, aw, aph, nl, rho, fx, fz) =
                (&w.ax, &w.az, &w.au, &w.aw, &w.aphase, &w.nl, &w.rho, &w.fx, &w.fz);
            let grid = &w.grid;
            let coef = 2.0 * DIM / (c.lambda_lap * c.n0_lap);
            let interfaces = &self.interfaces;
            let nu_a = prm.artificial_viscosity;
            let tension_on = prm.tension && interfaces.iter().any(|f| f.sigma != 0.0);
            if tension_on {
                // what is near each cell for the tension's cheap tests: the phases, and the
                // free-surface particles of the last pressure stage (all cells at a start)
                let prev = &w.surface;
                let known = prev.len() == nf;
                let links = &w.links;
                w.grid.cell_masks(
                    |j| {
                        let s = walls::source(links, nf, j);
                        let fs = if !known || prev[s] { SURFACE_BIT } else { 0 };
                        phase_bit(aph[j]) | fs
                    },
                    &mut w.near_masks,
                );
            }
            let near_masks = &w.near_masks;
            par::fill(&mut w.acc, |i| {
                let pi = aph[i];
                let mui = phases[pi as usize].viscosity;
                let (mut vx, mut vz) = (0.0, 0.0);
                for &j in nl.of(i) {
                    let j = j as usize;
                    let r = ((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt();
                    let wij = weight(r, c.re_lap);
                    if wij > 0.0 {
                        let muj = phases[aph[j] as usize].viscosity;
                        let mij = if mui + muj > 0.0 {
                            2.0 * mui * muj / (mui + muj)
                        } else {
                            0.0
                        };
                        let mij = mij + nu_a * rho[i];
                        vx += mij * (au[j] - au[i]) * wij;
                        vz += mij * (aw[j] - aw[i]) * wij;
                    }
                }
                let mut a = [coef * vx / rho[i] + fx[i], coef * vz / rho[i] + fz[i]];
                if tension_on {
                    let s = tension_force(i, ax, az, aph, grid, near_masks, interfaces, c.rs, l0);
                    a[0] += s[0] / rho[i];
                    a[1] += s[1] / rho[i];
                }
                a
            });
        }
        let mut ustar = std::mem::take(&mut w.ustar);
        let mut wstar = std::mem::take(&mut w.wstar);
        ustar.resize(nf, 0.0);
        wstar.resize(nf, 0.0);
        let mut xs = x0.clone();
        let mut zs = z0.clone();
        for i in 0..nf {
            ustar[i] = u0[i] + dt * w.acc[i][0];
            wstar[i] = w0[i] + dt * w.acc[i][1];
            xs[i] += dt * ustar[i];
            zs[i] += dt * wstar[i];
        }

        // ---- stage 2: pressure at r* ----
        self.rebuild(&xs, &zs);
        // the divergence of u* (and so the ghost velocities) only enters the paper's PPE; the
        // exact projection takes B u* from the fluid velocities
        let need_div = prm.projection == Projection::Paper;
        if need_div {
            self.gather_velocity(&ustar, &wstar, dt);
        }
        let w = &mut self.w;
        w.nd.resize(nf, 0.0);
        w.surface.resize(nf, false);
        w.div.resize(nf, 0.0);
        {
            let (ax, az, au, aw, nl) = (&w.ax, &w.az, &w.au, &w.aw, &w.nls);
            let det = &*self.detector;
            let mut tmp: Vec<(f64, bool, f64)> = vec![(0.0, false, 0.0); nf];
            par::fill(&mut tmp, |i| {
                let (mut n, mut fx, mut fz, mut dv) = (0.0, 0.0, 0.0, 0.0);
                for &j in nl.of(i) {
                    let j = j as usize;
                    let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
                    let r2 = dx * dx + dz * dz;
                    let r = r2.sqrt();
                    let wij = weight(r, c.re);
                    if wij > 0.0 && r2 > 1e-24 {
                        n += wij;
                        fx += dx / r * wij;
                        fz += dz / r * wij;
                        if need_div {
                            dv += ((au[j] - au[i]) * dx + (aw[j] - aw[i]) * dz) / r2 * wij;
                        }
                    }
                }
                let fabs = if n > 0.0 {
                    DIM / n * (fx * fx + fz * fz).sqrt()
                } else {
                    0.0
                };
                (n, det.is_surface(n, fabs), DIM / c.n0 * dv)
            });
            for (i, (n, s, d)) in tmp.into_iter().enumerate() {
                w.nd[i] = n;
                w.surface[i] = s;
                w.div[i] = d;
            }
        }
        stats.surface_particles = w.surface.iter().filter(|&&s| s).count();
        let (kick, shift) = if prm.projection == Projection::Exact {
            self.exact_projection(&ustar, &wstar, dt, &mut stats)
        } else {
            // The P = 0 stiffness of `hydrostatic_air` is lagged on the previous pressure; at a
            // start (or a reset) there is none, so the defect correction is iterated to
            // convergence within the step instead of leaving a kick at the free surface.
            let passes = if prm.virtual_air && prm.hydrostatic_air && self.w.pdiv_prev.len() != nf {
                START_PASSES
            } else {
                1
            };
            let w = &mut self.w;
            let (mut pdiv, mut pdens): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
            for pass in 0..passes {
                // assemble Σ_j W (P_i − P_j) = −(λn⁰/2d)·RHS_i (+ ghost hydrostatic constants)
                {
                    let scale = c.lambda_lap * c.n0_lap / (2.0 * DIM);
                    let air = prm.virtual_air;
                    let hydro_air = prm.hydrostatic_air;
                    let pprev = &self.particles.p;
                    let split = prm.split_density_correction;
                    let wendland = prm.density_kernel == DensityKernel::Wendland;
                    let (ax, az, nl, links, surf, rho, fx, fz, nd, div) = (
                        &w.ax, &w.az, &w.nl, &w.links, &w.surface, &w.rho, &w.fx, &w.fz, &w.nd, &w.div,
                    );
                    // rows are assembled in parallel into per-row scratch slices (a row has at
                    // most as many entries as neighbours), then compacted in row order
                    w.scratch.clear();
                    w.scratch.resize(nl.idx.len(), (0, 0.0));
                    let mut slices = neighbours::split_rows(&mut w.scratch, &nl.start);
                    // per row: (diagonal, right-hand side, its density part, entries used)
                    let mut rows: Vec<(f64, f64, f64, usize)> = vec![(1.0, 0.0, 0.0, 0); nf];
                    par::for_each2(&mut slices, &mut rows, |i, row, out| {
                        if surf[i] {
                            *out = (1.0, 0.0, 0.0, 0);
                            return;
                        }
                        let mut k = 0;
                        // Eq. 17 divided by ρ_i; with the variable-density form the Laplacian carries
                        // the pair coefficient 2/(ρ_i+ρ_j) (= 1/ρ for one phase, so Eq. 17 exactly)
                        // Eq. 17 divided by ρ_i: divergence part here, density part below
                        let mut b = -scale * (1.0 - prm.gamma) / dt * div[i];
                        let mut d = 0.0;
                        let mut nlap = 0.0;
                        let (mut srx, mut srz) = (0.0, 0.0);
                        let (mut nw, mut near_surface) = (0.0, false);
                        for &j in nl.of(i) {
                            let j = j as usize;
                            let r = ((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt();
                            if wendland && r < c.re_w {
                                nw += kernel::wendland(r, c.re_w);
                                let m = walls::source(links, nf, j);
                                near_surface |= surf[m];
                            }
                            let wij = weight(r, c.re_lap);
                            if wij <= 0.0 {
                                continue;
                            }
                            nlap += wij;
                            srx += (ax[j] - ax[i]) * wij;
                            srz += (az[j] - az[i]) * wij;
                            let rj = rho[walls::source(links, nf, j)];
                            let wij = wij
                                * if prm.variable_density_ppe {
                                    2.0 / (rho[i] + rj)
                                } else {
                                    1.0 / rho[i]
                                };
                            d += wij;
                            // A ghost's pressure is its source's plus the hydrostatic offset ρ f·dr
                            // (the same as in the gradient). The body-force part of u* is not
                            // mirrored in the ghost velocities (see `gather_velocity`), so the wall
                            // condition is not counted twice (measured 2.1× hydrostatic when it was).
                            let (m, cst) = if j < nf {
                                (j, 0.0)
                            } else {
                                let l = &links[j - nf];
                                let s = l.src as usize;
                                (s, rho[s] * (fx[s] * l.dr[0] + fz[s] * l.dr[1]))
                            };
                            b += wij * cst;
                            if m == i {
                                d -= wij; // own ghost: P_i cancels, only the constant remains
                            } else if !surf[m] {
                                row[k] = (m as u32, -wij);
                                k += 1;
                            }
                        }
                        // density-invariance part of Eq. 17 (number density of r_e, or the
                        // Wendland volume measure away from the free surface: `DensityKernel`)
                        let deep = wendland && !near_surface;
                        let e = if deep {
                            (nw - c.n0_w) / c.n0_w
                        } else {
                            (nd[i] - c.n0) / c.n0
                        };
                        // a deficit is relaxed only with a full Laplacian support: near a free
                        // surface it is the truncated support, not spreading (see `compression_only`)
                        let e = if prm.compression_only && nlap < FULL_SUPPORT * c.n0_lap && !deep {
                            e.max(0.0)
                        } else {
                            e
                        };
                        let bd = scale * prm.gamma / (dt * dt) * e;
                        if air && hydro_air {
                            // the missing part of the support carries the hydrostatic extrapolation
                            // P_i + ρ_i f·r_ij, with Σ_missing r W = −Σ_present r W: the row is then
                            // exact for a hydrostatic field on any arrangement. The P = 0 air's
                            // stiffness is kept for the change of pressure since the last step
                            // (defect correction lagged by one step; see `Params::hydrostatic_air`).
                            b -= fx[i] * srx + fz[i] * srz;
                            let wm = (c.n0_lap - nlap).max(0.0) / rho[i];
                            d += wm;
                            b += wm * pprev[i];
                        } else if air {
                            // neighbours missing from the Laplacian's support (the air above a free
                            // surface) count as points at P = 0, so the surface condition acts where
                            // the liquid ends rather than only at the surface particles
                            d += (c.n0_lap - nlap).max(0.0) / rho[i];
                        }
                        *out = if d <= 0.0 {
                            // no coupling at all: treat as free surface (isolated particle)
                            (1.0, 0.0, 0.0, 0)
                        } else {
                            (d, if split { b } else { b + bd }, bd, k)
                        };
                    });
                    let mat = &mut w.mat;
                    mat.diag.clear();
                    mat.start.clear();
                    mat.col.clear();
                    mat.val.clear();
                    mat.start.push(0);
                    w.rhs.clear();
                    w.rhs_d.clear();
                    for (i, &(d, r, rd, k)) in rows.iter().enumerate() {
                        mat.diag.push(d);
                        w.rhs.push(r);
                        w.rhs_d.push(rd);
                        for &(cidx, v) in &slices[i][..k] {
                            mat.col.push(cidx);
                            mat.val.push(v);
                        }
                        mat.start.push(mat.col.len());
                    }
                    aggregates(
                        &w.ax[..nf],
                        &w.az[..nf],
                        &w.surface,
                        &rows,
                        prm.deflation_cell * l0,
                        &mut mat.agg,
                    );
                }
                let finite = |v: f64| if v.is_finite() { v } else { 0.0 }; // a failed solve must not poison the state
                w.pnew.clear();
                w.pnew.extend_from_slice(&w.pdiv_prev);
                w.pnew.resize(nf, 0.0);
                for i in 0..nf {
                    if w.surface[i] {
                        w.pnew[i] = 0.0;
                    }
                }
                stats.ppe = self
                    .linear
                    .solve(&w.mat, &w.rhs, &mut w.pnew, prm.ppe_tol, prm.ppe_max_iter);
                pdiv = w.pnew.iter().map(|&v| finite(v)).collect();
                pdens = if prm.split_density_correction {
                    let mut pd = w.pdens_prev.clone();
                    pd.resize(nf, 0.0);
                    for i in 0..nf {
                        if w.surface[i] {
                            pd[i] = 0.0;
                        }
                    }
                    let st = self
                        .linear
                        .solve(&w.mat, &w.rhs_d, &mut pd, prm.ppe_tol, prm.ppe_max_iter);
                    stats.ppe.iterations += st.iterations;
                    stats.ppe.residual = stats.ppe.residual.max(st.residual);
                    stats.ppe.converged &= st.converged;
                    pd.iter().map(|&v| finite(v)).collect()
                } else {
                    vec![0.0; nf]
                };
                for i in 0..nf {
                    let mut p = pdiv[i] + pdens[i];
                    if prm.clamp_negative_pressure && p < 0.0 {
                        p = 0.0;
                    }
                    self.particles.p[i] = p;
                }
                if pass + 1 < passes {
                    w.pdiv_prev.clone_from(&pdiv);
                }
            }

            // ---- stage 3: pressure gradient and correction ----
            // the divergence part of P corrects velocity and position; with the split the
            // density part only shifts positions (no kinetic energy from density relaxation)
            let (kick, shift) = if prm.split_density_correction {
                let ap = self.point_pressures(&pdiv, true);
                let apd = self.point_pressures(&pdens, false);
                (self.pressure_kick(&ap, dt), self.pressure_kick(&apd, dt))
            } else {
                let ap = self.point_pressures(&self.particles.p, true);
                (self.pressure_kick(&ap, dt), vec![[0.0; 2]; nf])
            };
            let w = &mut self.w;
            w.pdiv_prev = pdiv;
            w.pdens_prev = pdens;
            (kick, shift)
        };
        let w = &mut self.w;
        let p = &mut self.particles;
        for i in 0..nf {
            let (du, dw) = (kick[i][0], kick[i][1]);
            p.u[i] = ustar[i] + du;
            p.w[i] = wstar[i] + dw;
            p.x[i] = xs[i] + dt * (du + shift[i][0]);
            p.z[i] = zs[i] + dt * (dw + shift[i][1]);
        }
        w.ustar = ustar;
        w.wstar = wstar;
        if prm.surface_relaxation > 0.0 {
            self.relax_surface(dt);
        }
        if prm.stabilization > 0.0 {
            self.stabilize(dt);
        }
        if prm.shifting > 0.0 {
            self.shift();
        }
        if prm.collision_distance > 0.0 {
            stats.collisions = self.collide();
        }
        let (w, p) = (&mut self.w, &mut self.particles);
        let _ = w;
        stats.clamped = walls::guard(
            &self.geom,
            0.1 * l0,
            &mut p.x,
            &mut p.z,
            &mut p.u,
            &mut p.w,
            prm.wall_guard,
        );
        self.t += dt;
        let v = self.max_speed();
        stats.diverged = !(v <= prm.divergence_speed) || !stats.ppe.residual.is_finite();
        stats
    }
}

impl Solver {
    /// Stage 2–3 with the consistent projection (see [`projection`]): builds K at r*, solves
    /// `A P = [(1−γ) B u* + γ (n* − n⁰)/(n⁰ Δt)]/Δt − B k₀` (B u ≈ −∇·u) and returns the velocity kicks
    /// `−Δt (K P + k₀)`. Stores P in the particles and the warm start.
    fn exact_projection(
        &mut self,
        ustar: &[f64],
        wstar: &[f64],
        dt: f64,
        stats: &mut StepStats,
    ) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let nf = self.particles.len();
        let c = self.consts;
        let prm = &self.params;
        let w = &mut self.w;
        let offset: Vec<f64> = w
            .links
            .iter()
            .map(|l| {
                let s = l.src as usize;
                w.rho[s] * (w.fx[s] * l.dr[0] + w.fz[s] * l.dr[1])
            })
            .collect();
        let inputs = projection::KickInputs {
            nf,
            ax: &w.ax,
            az: &w.az,
            nl: &w.nl,
            links: &w.links,
            rho: &w.rho,
            offset: &offset,
            pair: prm.variable_density_ppe,
            re: c.re,
            n0: c.n0,
        };
        w.kick.build(&inputs);
        let k = &w.kick;
        // kinetic-energy weights: the particles' masses per volume (phase densities; smoothed ρ
        // only shapes K) times the volume weight ω of `Params::volume_weights`, so the kick is
        // orthogonal in that weighted kinetic energy and cannot add to it
        let mass_rho: Vec<f64> = self
            .particles
            .phase
            .iter()
            .enumerate()
            .map(|(j, &ph)| {
                let omega = if prm.volume_weights {
                    (k.lmin[j] / (0.5 * c.n0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                self.phases[ph as usize].density * omega
            })
            .collect();
        let rho = &mass_rho;
        let mut fixed = w.surface.clone();
        let vstar: Vec<[f64; 2]> = (0..nf).map(|i| [ustar[i], wstar[i]]).collect();
        let mut bu = vec![0.0; nf];
        k.apply_t(rho, &vstar, &mut bu);
        let mut bk0 = vec![0.0; nf];
        k.apply_t(rho, &k.k0, &mut bk0);
        {
            let op = projection::ProjectionOp { k, rho, fixed: &fixed };
            let d = op.diagonal();
            for i in 0..nf {
                fixed[i] |= d[i] <= 0.0; // no coupling at all: an isolated particle
            }
        }
        let g = prm.gamma;
        let split = prm.split_density_correction;
        // the density term relaxes compression only: a deficit at and below a free surface
        // is the truncated support, not spreading, and relaxing it (the paper's signed term)
        // drove a growing surface mode; in the interior the signed term stopped the
        // body-force-driven channel flow (row e) (both measured)
        let dens = |i: usize| {
            let e = (w.nd[i] - c.n0) / c.n0;
            g * (if prm.compression_only { e.max(0.0) } else { e }) / dt
        };
        let rhs: Vec<f64> = (0..nf)
            .map(|i| {
                if fixed[i] {
                    0.0
                } else {
                    let d = if split { 0.0 } else { dens(i) };
                    ((1.0 - g) * bu[i] + d) / dt - bk0[i]
                }
            })
            .collect();
        let mut pnew = w.pdiv_prev.clone();
        pnew.resize(nf, 0.0);
        for i in 0..nf {
            if fixed[i] {
                pnew[i] = 0.0;
            }
        }
        let op = projection::ProjectionOp { k, rho, fixed: &fixed };
        stats.ppe = self.linear.solve(&op, &rhs, &mut pnew, prm.ppe_tol, prm.ppe_max_iter);
        for v in pnew.iter_mut() {
            if !v.is_finite() {
                *v = 0.0; // a failed solve must not poison the state
            }
        }
        let mut gp = vec![[0.0; 2]; nf];
        k.apply(&pnew, &mut gp);
        let kick: Vec<[f64; 2]> = (0..nf)
            .map(|j| [-dt * (gp[j][0] + k.k0[j][0]), -dt * (gp[j][1] + k.k0[j][1])])
            .collect();
        // split: the density term moves positions only, r += −Δt² K P_d with A P_d = γ e/Δt²
        // (the same change of the particle spacing, without kinetic energy)
        let mut shift = vec![[0.0; 2]; nf];
        if split && g > 0.0 {
            let rhs_d: Vec<f64> = (0..nf).map(|i| if fixed[i] { 0.0 } else { dens(i) / dt }).collect();
            let mut pd = w.pdens_prev.clone();
            pd.resize(nf, 0.0);
            for i in 0..nf {
                if fixed[i] {
                    pd[i] = 0.0;
                }
            }
            let st = self.linear.solve(&op, &rhs_d, &mut pd, prm.ppe_tol, prm.ppe_max_iter);
            stats.ppe.iterations += st.iterations;
            stats.ppe.residual = stats.ppe.residual.max(st.residual);
            stats.ppe.converged &= st.converged;
            for v in pd.iter_mut() {
                if !v.is_finite() {
                    *v = 0.0;
                }
            }
            k.apply(&pd, &mut gp);
            for j in 0..nf {
                shift[j] = [-dt * gp[j][0], -dt * gp[j][1]];
            }
            w.pdens_prev = pd;
        }
        for i in 0..nf {
            self.particles.p[i] = if prm.clamp_negative_pressure {
                pnew[i].max(0.0)
            } else {
                pnew[i]
            };
        }
        w.pdiv_prev = pnew;
        (kick, shift)
    }

    /// Particle shifting (see [`Params::shifting`]), from the r* neighbour list with the
    /// final positions; surface particles keep their normal position.
    fn shift(&mut self) {
        let nf = self.particles.len();
        let l0 = self.params.dx;
        let c = self.consts;
        let beta = self.params.shifting;
        let (ax, az, nl, surf) = (&self.w.ax, &self.w.az, &self.w.nls, &self.w.surface);
        let mut d: Vec<[f64; 2]> = vec![[0.0; 2]; nf];
        par::fill(&mut d, |i| {
            let (mut gx, mut gz) = (0.0, 0.0);
            for &j in nl.of(i) {
                let j = j as usize;
                let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
                let r2 = dx * dx + dz * dz;
                let wij = weight(r2.sqrt(), c.re);
                if wij > 0.0 && r2 > 1e-24 {
                    gx += dx / r2 * wij;
                    gz += dz / r2 * wij;
                }
            }
            let k = -beta * l0 * l0 * DIM / c.n0;
            let (mut sx, mut sz) = (k * gx, k * gz);
            if surf[i] {
                // keep only the tangential part: the normal is along the asymmetry vector
                let g = (gx * gx + gz * gz).sqrt();
                if g > 0.0 {
                    let (nx, nz) = (gx / g, gz / g);
                    let sn = sx * nx + sz * nz;
                    sx -= sn * nx;
                    sz -= sn * nz;
                }
            }
            // never more than a fifth of a spacing per step
            let m = (sx * sx + sz * sz).sqrt();
            if m > 0.2 * l0 {
                sx *= 0.2 * l0 / m;
                sz *= 0.2 * l0 / m;
            }
            [sx, sz]
        });
        let p = &mut self.particles;
        for i in 0..nf {
            p.x[i] += d[i][0];
            p.z[i] += d[i][1];
        }
    }

    /// Dynamic stabilization (see [`Params::stabilization`]) from the final positions, over the
    /// r* neighbour list (fluid partners) and each particle's mirror images in the walls;
    /// Jacobi-style and pairwise antisymmetric, so momentum between fluid particles is kept.
    fn stabilize(&mut self, dt: f64) {
        let nf = self.particles.len();
        let l0 = self.params.dx;
        let c = self.consts;
        let rds = self.params.stabilization * l0;
        let spring = self.params.stabilization_speed;
        let g = &self.geom;
        let p = &self.particles;
        let phases = &self.phases;
        let nl = &self.w.nls;
        let mut dv: Vec<[f64; 2]> = vec![[0.0; 2]; nf];
        let coef = DIM / c.n0;
        par::fill(&mut dv, |i| {
            let ri = phases[p.phase[i] as usize].density;
            let (xi, zi) = (p.x[i], p.z[i]);
            let (mut gx, mut gz) = (0.0, 0.0);
            let mut pair = |dx: f64, dz: f64, rj: f64| {
                let r2 = dx * dx + dz * dz;
                if r2 >= rds * rds || r2 <= 1e-24 {
                    return;
                }
                let r = r2.sqrt();
                let du = (rds - r) / dt;
                let dp = if spring > 0.0 {
                    ri * rj / (ri + rj) * spring * spring * (rds - r) / l0
                } else {
                    ri * rj / (ri + rj) * du * du
                };
                let f = dp / r2 * weight(r, c.re);
                gx += f * dx;
                gz += f * dz;
            };
            for &j in nl.of(i) {
                let j = j as usize;
                if j < nf {
                    pair(p.x[j] - xi, p.z[j] - zi, phases[p.phase[j] as usize].density);
                }
            }
            if !g.periodic_x {
                pair(-2.0 * xi, 0.0, ri);
                pair(2.0 * (g.length - xi), 0.0, ri);
            }
            pair(0.0, -2.0 * zi, ri);
            pair(0.0, 2.0 * (g.height - zi), ri);
            [-dt * coef * gx / ri, -dt * coef * gz / ri]
        });
        let p = &mut self.particles;
        for i in 0..nf {
            p.u[i] += dv[i][0];
            p.w[i] += dv[i][1];
            p.x[i] += dt * dv[i][0];
            p.z[i] += dt * dv[i][1];
        }
    }

    /// Free-surface relaxation ([`Params::surface_relaxation`]), on the final velocities, with
    /// the neighbours and free-surface flags of r*. With ε = min(1, rate·Δt) and, for a surface
    /// particle i, a_i = ε m_i / Σ_j W_ij (over all points within r_e, ghosts included; a_i = 0
    /// elsewhere), every pair exchanges momentum `c_ij (u_j − u_i)`, c_ij = W_ij (a_i + a_j):
    /// symmetric in i and j, so momentum is conserved between fluid particles (a periodic image
    /// stands for its source). A surface particle whose neighbours are all interior moves a
    /// fraction ε of the way to their mean velocity (in a flat surface row about 1.5 ε), and the
    /// interior neighbours take the reaction. The changes are scaled down, if needed, so that
    /// no particle's Σ_j c_ij/m_i exceeds ½: then kinetic energy only decreases, for any rate·Δt.
    /// A wall ghost carries the free-slip image of its source (wall-normal component reversed),
    /// so the wall damps a surface particle's approach but not its sliding along it; the wall
    /// takes the ghost's share. Positions follow by Δt times the change.
    fn relax_surface(&mut self, dt: f64) {
        let nf = self.particles.len();
        let eps = (self.params.surface_relaxation * dt).min(1.0);
        let re = self.consts.re;
        let (w, p, phases) = (&self.w, &self.particles, &self.phases);
        let (ax, az, nl, links, surf) = (&w.ax, &w.az, &w.nls, &w.links, &w.surface);
        let mass = |i: usize| phases[p.phase[i] as usize].density;
        // velocity of point j: a fluid particle's own, or the free-slip image of a ghost's source
        let vel = |j: usize| -> [f64; 2] {
            if j < nf {
                return [p.u[j], p.w[j]];
            }
            let l = &links[j - nf];
            let (s, [su, sw]) = (l.src as usize, l.free_slip_signs());
            [su * p.u[s], sw * p.w[s]]
        };
        let kernel = |i: usize, j: usize| weight(((ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2)).sqrt(), re);
        let mut a = vec![0.0; nf];
        par::fill(&mut a, |i| {
            if !surf[i] {
                return 0.0;
            }
            let s: f64 = nl.of(i).iter().map(|&j| kernel(i, j as usize)).sum();
            if s > 0.0 {
                eps * mass(i) / s
            } else {
                0.0
            }
        });
        let a = &a;
        // a periodic image is its source particle (it takes part with the source's share); a
        // wall mirror is the wall (none)
        let share = |j: usize| {
            if j >= nf && links[j - nf].vel_sign < 0.0 {
                0.0
            } else {
                a[walls::source(links, nf, j)]
            }
        };
        // per particle: the velocity change and the sum of its exchange coefficients over m_i
        let mut dv = vec![[0.0; 3]; nf];
        par::fill(&mut dv, |i| {
            let (ui, mut d) = (vel(i), [0.0, 0.0, 0.0]);
            for &j in nl.of(i) {
                let j = j as usize;
                let aij = a[i] + share(j);
                if aij == 0.0 {
                    continue;
                }
                let c = kernel(i, j) * aij;
                let uj = vel(j);
                d[0] += c * (uj[0] - ui[0]);
                d[1] += c * (uj[1] - ui[1]);
                d[2] += c;
            }
            let m = mass(i);
            [d[0] / m, d[1] / m, d[2] / m]
        });
        // The exchange is Δv = −M⁻¹L v with L the symmetric weighted graph Laplacian; its
        // eigenvalues are at most 2·max_i Σ_j c_ij/m_i (Gershgorin), so with that sum ≤ ½ no
        // relative velocity overshoots and kinetic energy cannot grow. At the default rate
        // (ε ≈ 0.01) the sum is about 0.015 and this never acts; a large rate·Δt is scaled down.
        let cmax = dv.iter().fold(0.0f64, |m, d| m.max(d[2]));
        let scale = if cmax > 0.5 { 0.5 / cmax } else { 1.0 };
        let p = &mut self.particles;
        for i in 0..nf {
            let (du, dw) = (scale * dv[i][0], scale * dv[i][1]);
            p.u[i] += du;
            p.w[i] += dw;
            p.x[i] += dt * du;
            p.z[i] += dt * dw;
        }
    }

    /// Collision model (a stability aid outside the paper): for each pair closer than
    /// `collision_distance·l0` that is still approaching, the normal relative velocity is
    /// reversed with restitution e, sharing the impulse by the reduced mass (momentum is
    /// conserved). Uses the neighbour list of r* and the final positions; Jacobi-style (all
    /// pairs from the same velocities), so the result does not depend on the loop order.
    fn collide(&mut self) -> usize {
        let nf = self.particles.len();
        let l0 = self.params.dx;
        let rc = self.params.collision_distance * l0;
        let e = self.params.collision_restitution;
        let p = &self.particles;
        let phases = &self.phases;
        let nl = &self.w.nls;
        let mut dv: Vec<[f64; 3]> = vec![[0.0; 3]; nf];
        par::fill(&mut dv, |i| {
            let mi = phases[p.phase[i] as usize].density;
            let (mut du, mut dw, mut hits) = (0.0, 0.0, 0.0);
            for &j in nl.of(i) {
                let j = j as usize;
                // fluid partners only: walls are handled by the ghost pressure and the guard
                if j >= nf {
                    continue;
                }
                let (xj, zj, uj, wj, mj) = (p.x[j], p.z[j], p.u[j], p.w[j], phases[p.phase[j] as usize].density);
                let (dx, dz) = (xj - p.x[i], zj - p.z[i]);
                let r2 = dx * dx + dz * dz;
                if r2 >= rc * rc || r2 == 0.0 {
                    continue;
                }
                let r = r2.sqrt();
                let (ex, ez) = (dx / r, dz / r);
                let vn = (uj - p.u[i]) * ex + (wj - p.w[i]) * ez;
                if vn < 0.0 {
                    let k = (1.0 + e) * mj / (mi + mj) * vn;
                    du += k * ex;
                    dw += k * ez;
                    hits += 1.0;
                }
            }
            [du, dw, hits]
        });
        let mut pairs = 0.0;
        let p = &mut self.particles;
        for i in 0..nf {
            p.u[i] += dv[i][0];
            p.w[i] += dv[i][1];
            p.x[i] += self.last_dt * dv[i][0];
            p.z[i] += self.last_dt * dv[i][1];
            pairs += dv[i][2];
        }
        (pairs / 2.0) as usize
    }
}

/// Passes of the lagged defect correction of `Params::hydrostatic_air` in the first step.
const START_PASSES: usize = 4;

/// Fraction of n⁰ (Laplacian radius) above which a particle's support counts as full.
const FULL_SUPPORT: f64 = 0.97;

/// The 1/ρ of a pair: 2/(ρ_i+ρ_j) in the variable-density form (consistent with the PPE's
/// Laplacian), else 1/ρ_i (the paper's −∇P/ρ_i).
#[inline(always)]
fn inv_rho(arho: &[f64], i: usize, j: usize, pair: bool) -> f64 {
    if pair {
        2.0 / (arho[i] + arho[j])
    } else {
        1.0 / arho[i]
    }
}

/// Eq. 5 as printed: `(d/n⁰) Σ (P_j − P_i,min) r_ij/r_ij² W`, P_min over the neighbours
/// within r_e and the particle itself.
#[allow(clippy::too_many_arguments)]
fn pmin_gradient(
    i: usize,
    ax: &[f64],
    az: &[f64],
    ap: &[f64],
    arho: &[f64],
    pair: bool,
    nl: &NeighbourList,
    re: f64,
    n0: f64,
) -> [f64; 2] {
    let mut pmin = ap[i];
    for &j in nl.of(i) {
        let j = j as usize;
        if (ax[j] - ax[i]).powi(2) + (az[j] - az[i]).powi(2) < re * re {
            pmin = pmin.min(ap[j]);
        }
    }
    plain_gradient(i, ax, az, ap, arho, pair, nl, re, n0, pmin)
}

/// `(d/n⁰) Σ (P_j − p_ref) r_ij/r_ij² W` (times the pair 1/ρ): Eq. 5 with p_ref = P_i,min,
/// and the symmetric form of [`Gradient::Symmetric`] with p_ref = −P_i.
#[allow(clippy::too_many_arguments)]
fn plain_gradient(
    i: usize,
    ax: &[f64],
    az: &[f64],
    ap: &[f64],
    arho: &[f64],
    pair: bool,
    nl: &NeighbourList,
    re: f64,
    n0: f64,
    p_ref: f64,
) -> [f64; 2] {
    let (mut gx, mut gz) = (0.0, 0.0);
    for &j in nl.of(i) {
        let j = j as usize;
        let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
        let r2 = dx * dx + dz * dz;
        let wij = weight(r2.sqrt(), re);
        if wij > 0.0 && r2 > 1e-24 {
            let f = (ap[j] - p_ref) / r2 * wij * inv_rho(arho, i, j, pair);
            gx += f * dx;
            gz += f * dz;
        }
    }
    [DIM / n0 * gx, DIM / n0 * gz]
}

/// First-order corrected gradient `C_i⁻¹ Σ (P_j − P_i) r_ij/r_ij² W`,
/// `C_i = Σ r_ij⊗r_ij/r_ij² W` (the d/n⁰ factors cancel). Exact for linear fields on any
/// arrangement, so the hydrostatic balance does not depend on particle disorder. `None` when
/// the neighbourhood is degenerate (C_i near singular).
#[allow(clippy::too_many_arguments)]
fn corrected_gradient(
    i: usize,
    ax: &[f64],
    az: &[f64],
    ap: &[f64],
    arho: &[f64],
    pair: bool,
    nl: &NeighbourList,
    re: f64,
) -> Option<[f64; 2]> {
    let (mut axx, mut axz, mut azz, mut bx, mut bz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &j in nl.of(i) {
        let j = j as usize;
        let (dx, dz) = (ax[j] - ax[i], az[j] - az[i]);
        let r2 = dx * dx + dz * dz;
        let wij = weight(r2.sqrt(), re);
        if wij > 0.0 && r2 > 1e-24 {
            let q = wij / r2;
            axx += dx * dx * q;
            axz += dx * dz * q;
            azz += dz * dz * q;
            let f = (ap[j] - ap[i]) * q * inv_rho(arho, i, j, pair);
            bx += f * dx;
            bz += f * dz;
        }
    }
    let det = axx * azz - axz * axz;
    if det > 1e-6 * (axx + azz).powi(2) {
        Some([(azz * bx - axz * bz) / det, (axx * bz - axz * bx) / det])
    } else {
        None
    }
}

/// The deflated CG's aggregates (see [`deflation`]): the coupled particles binned in square
/// cells of side `cell` (m), numbered in cell order (z-major, so E = Zᵀ A Z is banded);
/// free-surface and uncoupled rows belong to none. `cell` = 0: no aggregates.
fn aggregates(x: &[f64], z: &[f64], surf: &[bool], rows: &[(f64, f64, f64, usize)], cell: f64, agg: &mut Vec<u32>) {
    agg.clear();
    if cell <= 0.0 || x.is_empty() {
        return;
    }
    let coupled = |i: usize| !surf[i] && rows[i].3 > 0;
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let (x0, z0) = (lo(x), lo(z));
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // clamped in f64 first, so a stray (huge or non-finite) coordinate cannot overflow
    let cells = |v: f64| (v / cell).clamp(0.0, 65535.0) as usize;
    let ncx = cells(hi - x0) + 1;
    let key = |i: usize| cells(z[i] - z0) * ncx + cells(x[i] - x0).min(ncx - 1);
    let own: Vec<Option<usize>> = (0..x.len()).map(|i| coupled(i).then(|| key(i))).collect();
    let mut keys: Vec<usize> = own.iter().flatten().copied().collect();
    keys.sort_unstable();
    keys.dedup();
    agg.extend(own.iter().map(|k| match k {
        Some(k) => keys.binary_search(k).expect("key listed") as u32,
        None => deflation::NO_AGGREGATE,
    }));
}

/// Bit of [`Work::near_masks`] for the free surface.
const SURFACE_BIT: u64 = 1 << 63;
/// Margin (in l0) of the tension's "near" tests: the free surface is the last step's.
const NEAR_MARGIN: f64 = 2.0;
/// Bit of phase `p` in [`Work::near_masks`] (phases from 62 on share one bit: a superset).
fn phase_bit(p: u8) -> u64 {
    1 << (p as u32).min(62)
}

/// CCSF force per unit volume on fluid particle `i` (Eqs. 10–16), summed over the
/// interfaces its phase belongs to (at most two: the one on top of its layer and the one
/// below). One pass over the points within r_s (found in `grid`, whose ghosts reach r_s) feeds
/// the Gaussian sums of both; a particle with no partner phase near (cell masks `near_masks`)
/// and no free-surface particle near last step costs no exponential at all.
#[allow(clippy::too_many_arguments)]
fn tension_force(
    i: usize,
    ax: &[f64],
    az: &[f64],
    aph: &[u8],
    grid: &CellGrid,
    near_masks: &[u64],
    interfaces: &[Interface],
    rs: f64,
    l0: f64,
) -> [f64; 2] {
    let pi = aph[i];
    // (σ, partner phase; None = the gas above the free surface) of the interfaces of phase pi;
    // at most two (checked in `Solver::new`)
    let mut mine: [(f64, Option<u8>); 2] = [(0.0, None); 2];
    let mut n_mine = 0;
    for itf in interfaces {
        if itf.sigma == 0.0 {
            continue;
        }
        let other = match itf.upper {
            None if itf.lower == pi => None,
            Some(up) if up == pi => Some(itf.lower),
            Some(up) if itf.lower == pi => Some(up),
            _ => continue,
        };
        mine[n_mine] = (itf.sigma, other);
        n_mine += 1;
    }
    let mine = &mine[..n_mine];
    if mine.is_empty() {
        return [0.0; 2];
    }
    let near = grid.mask_near(near_masks, ax[i], az[i], rs + NEAR_MARGIN * l0);
    // The free-surface term only where a free-surface particle (of the last step) is near: an
    // approximation, since deeper down the void fraction is normally below the 0.02 cut-off
    // below, but a local deficit of about 2 % of n⁰ could pass it (outputs were bit-identical
    // with and without the skip on peer_sway 2 s and the Molin roll 1 s). The partner phases are
    // exact: a phase the cell mask does not show near has no point within r_s.
    let has_free_surface = near & SURFACE_BIT != 0 && mine.iter().any(|m| m.1.is_none());
    let maybe: [bool; 2] =
        std::array::from_fn(|k| mine.get(k).and_then(|m| m.1).is_some_and(|q| near & phase_bit(q) != 0));
    if !has_free_surface && !maybe.iter().any(|&t| t) {
        return [0.0; 2];
    }
    let mut touches = [false; 2];
    let a = 18.0 / (rs * rs);
    let g0 = gauss(0.0, rs);
    // Gaussian sums: per interface the colour's numerator and denominator (the own phase and
    // the partner), and over all points for the free surface's void fraction
    let mut num = [tension::Moments::default(); 2];
    let mut den = [tension::Moments::default(); 2];
    let mut all = tension::Moments::default();
    for d in den.iter_mut() {
        d.add(g0, 0.0, 0.0, a);
    }
    all.add(g0, 0.0, 0.0, a);
    grid.visit(ax, az, ax[i], az[i], rs, i, |j, r2| {
        let g = gauss(r2, rs);
        if g == 0.0 {
            return;
        }
        let (xi, ze) = (ax[i] - ax[j], az[i] - az[j]);
        if has_free_surface {
            all.add(g, xi, ze, a);
        }
        for (k, m) in mine.iter().enumerate() {
            match m.1 {
                Some(q) if maybe[k] && aph[j] == q => {
                    touches[k] = true;
                    num[k].add(g, xi, ze, a);
                    den[k].add(g, xi, ze, a);
                }
                Some(_) if maybe[k] && aph[j] == pi => den[k].add(g, xi, ze, a),
                _ => {}
            }
        }
    });
    let mut out = [0.0; 2];
    for (k, &(sigma, other)) in mine.iter().enumerate() {
        let d = match other {
            // void fraction f = 1 − l0² Σ G: derivatives are −l0² times those of Σ G
            None if !has_free_surface => continue,
            None => {
                let s = l0 * l0;
                let d = [
                    1.0 - s * all.s,
                    -s * all.sx,
                    -s * all.sz,
                    -s * all.sxx,
                    -s * all.sxz,
                    -s * all.szz,
                ];
                if d[0] < 0.02 {
                    continue; // full support: not at the free surface
                }
                d
            }
            Some(_) if touches[k] => tension::quotient(&num[k], &den[k]),
            Some(_) => continue,
        };
        if let Some(kap) = tension::curvature(&d, 0.2 / rs) {
            let kap = kap.clamp(-1.0 / l0, 1.0 / l0); // curvature beyond 1/l0 is not resolved
            out[0] += sigma * kap * d[1];
            out[1] += sigma * kap * d[2];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_particles(x: [f64; 2], z: [f64; 2]) -> Solver {
        let l0 = 0.01;
        let params = Params {
            dx: l0,
            ..Default::default()
        };
        let mut p = Particles::default();
        p.push(x[0], z[0], 0);
        p.push(x[1], z[1], 0);
        let geom = Geometry {
            length: 0.2,
            height: 0.2,
            periodic_x: false,
        };
        let phase = Phase {
            density: 1000.0,
            viscosity: 1e-3,
        };
        let mut s = Solver::new(geom, vec![phase], vec![], params, p);
        let (x, z) = (s.particles.x.clone(), s.particles.z.clone());
        s.rebuild(&x, &z);
        s
    }

    /// The pair spring of `Params::stabilization`: a pair at 0.6 l0 gets equal and opposite
    /// kicks of the size the pair pressure ΔP = ρ/2·c_s²·(l0 − r)/l0 gives through Eq. 5
    /// (to 1e-12), a pair at 1.1 l0 none, and a particle 0.3 l0 from a wall is pushed off it.
    #[test]
    fn stabilization_pushes_close_pairs_apart() {
        let (l0, dt) = (0.01, 0.002);
        let mut s = two_particles([0.1, 0.1 + 0.6 * l0], [0.1, 0.1]);
        s.stabilize(dt);
        let p = &s.particles;
        let (r, rho, cs) = (0.6 * l0, 1000.0, s.params.stabilization_speed);
        let dp = 0.5 * rho * cs * cs * (l0 - r) / l0;
        let expect = dt * DIM / s.consts.n0 * dp / r * weight(r, s.consts.re) / rho;
        assert!((p.u[0] + expect).abs() < 1e-12 * expect && (p.u[1] - expect).abs() < 1e-12 * expect);
        assert!(p.w[0].abs() < 1e-15 && p.w[1].abs() < 1e-15);
        assert!(p.x[1] - p.x[0] > r, "the pair moves apart");

        let mut s = two_particles([0.1, 0.1 + 1.1 * l0], [0.1, 0.1]);
        s.stabilize(dt);
        assert_eq!(s.particles.u, vec![0.0, 0.0]);

        let mut s = two_particles([0.3 * l0, 0.1], [0.1, 0.1]);
        s.stabilize(dt);
        assert!(
            s.particles.u[0] > 0.0 && s.particles.w[0].abs() < 1e-15,
            "pushed off the wall"
        );
    }

    /// Free-surface relaxation (`Params::surface_relaxation`): a surface particle and an
    /// interior one l0 apart exchange ε(u₁ − u₀), ε = rate·Δt (momentum conserved, kinetic
    /// energy lost); a lone surface particle 0.5 l0 from a wall, approaching it, is slowed by
    /// 2ε of its normal speed (its ghost carries the reversed normal velocity) and keeps its
    /// tangential speed (free slip); two lone surface particles at rate·Δt = 1 are held by the
    /// cap on Σ c/m and meet instead of overshooting.
    #[test]
    fn surface_relaxation_exchanges_momentum_and_damps_wall_approach() {
        let (l0, dt) = (0.01, 0.002);
        let mut s = two_particles([0.1, 0.1 + l0], [0.1, 0.1]);
        let eps = s.params.surface_relaxation * dt;
        assert!(eps > 0.0, "on by default");
        s.w.surface = vec![true, false];
        s.particles.u = vec![1.0, 0.0];
        s.relax_surface(dt);
        let p = &s.particles;
        assert!(
            (p.u[0] - (1.0 - eps)).abs() < 1e-12 && (p.u[1] - eps).abs() < 1e-12,
            "{:?}",
            p.u
        );
        assert!((p.u[0] + p.u[1] - 1.0).abs() < 1e-15, "momentum");
        assert!(p.u[0] * p.u[0] + p.u[1] * p.u[1] < 1.0, "energy");

        let mut s = two_particles([0.5 * l0, 0.15], [0.1, 0.1]);
        s.w.surface = vec![true, false];
        s.particles.u = vec![-1.0, 0.0];
        s.particles.w = vec![0.3, 0.0];
        s.relax_surface(dt);
        let p = &s.particles;
        assert!((p.u[0] - (-1.0 + 2.0 * eps)).abs() < 1e-12, "normal {}", p.u[0]);
        assert!((p.w[0] - 0.3).abs() < 1e-15, "tangential {}", p.w[0]);
        assert_eq!(p.u[1], 0.0, "the far particle is untouched");

        // two lone surface particles with rate·Δt = 1: uncapped, their relative velocity would
        // become −3 times itself (kinetic energy ×9); the cap (Σ c/m ≤ ½) makes them meet
        let mut s = two_particles([0.1, 0.1 + l0], [0.1, 0.1]);
        s.params.surface_relaxation = 1.0 / dt;
        s.w.surface = vec![true, true];
        s.particles.u = vec![1.0, 0.0];
        s.relax_surface(dt);
        let p = &s.particles;
        assert!(
            (p.u[0] - 0.5).abs() < 1e-12 && (p.u[1] - 0.5).abs() < 1e-12,
            "{:?}",
            p.u
        );
    }
}
