//! Numerical parameters of the method ([`Params`]) and the choices among its models
//! ([`Gradient`], [`Projection`], [`DensityKernel`]). Radii are in units of l0 = dx.
//!
//! `Params` is also the `solver:` section of the configuration (flattened into
//! `config::SolverConfig`): each field is the key `solver.<field>` unless renamed, and the
//! first paragraph of its doc comment (unit, default, valid range) is the ROS parameter's
//! description (`ros::params`). The ranges are checked by `Params::validate` in
//! src/config/solver.rs, so this module needs nothing from the configuration.

use serde::{Deserialize, Serialize};

/// Numerical parameters of the method. Radii are in units of the particle spacing l0 = dx.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// m, particle spacing l0 (of the initial lattice). Default 0.01. Range [1e-4, 0.1], and
    /// at most a quarter of the liquid depth and of the tank length.
    pub dx: f64,
    /// r_e of number density, density smoothing, gradient, divergence and the free-surface
    /// test, in dx. Default 2.1. Range [1.5, 5].
    pub re: f64,
    /// r_e of the Laplacian (viscosity, PPE), in dx. Default 4.0. Range [1.5, 6].
    pub re_lap: f64,
    /// Gaussian colour smoothing radius r_s (Eq. 12), in dx. Default 6.0 (at 4.0 the Gaussian, of
    /// width r_s/√18, barely smooths the lattice: see the CCSF notes in README). Range [1.5, 10].
    pub rs: f64,
    /// Mixed-source weight γ of Eq. 17 (relaxation of the density error), unitless.
    /// Default 0.01. Range [0, 1].
    pub gamma: f64,
    /// Free-surface number-density lower bound, in n⁰. Default 0.8. Range (0, 1].
    pub surface_n_low: f64,
    /// Number density above which a particle is interior, in n⁰. Default 0.97. Range (0, 1.2].
    pub surface_n_high: f64,
    /// Asymmetry ratio of Eq. 19, |F| > ratio·|F⁰|, unitless. Default 0.9. Range (0, 2].
    pub surface_f: f64,
    /// PPE relative residual tolerance, unitless. Default 1e-6. Range [1e-14, 1e-1].
    pub ppe_tol: f64,
    /// PPE iteration cap, iterations. Default 2000. Range [1, 100000].
    pub ppe_max_iter: usize,
    /// Side of the aggregates of the PPE's deflated CG (coarse space: the particles of one
    /// square cell), in dx. 0 = plain Jacobi-PCG. Default 6. Range 0 or [re_lap, 1000] (a
    /// smaller cell could overflow the deflated CG's slots per row).
    ///
    /// See [`super::deflation`].
    #[serde(rename = "ppe_deflation_cell")]
    pub deflation_cell: f64,
    /// Density smoothing at interfaces (Eq. 4), on/off. Default true.
    pub density_smoothing: bool,
    /// CCSF interface tension (Eqs. 10–16), on/off. Default true.
    pub tension: bool,
    /// Stability aid outside the paper: reflect particles that cross a wall, on/off.
    /// Default true.
    pub wall_guard: bool,
    /// Stability aid outside the paper: negative PPE pressures set to 0 before the gradient,
    /// on/off. Default false.
    pub clamp_negative_pressure: bool,
    /// Stability aid outside the paper (collision model): pairs closer than this, in dx, stop
    /// approaching. 0 = off. Default 0.5. Range [0, 1].
    ///
    /// Koshizuka's collision model: particle pairs closer than this distance that still
    /// approach each other lose the normal part of their relative velocity, with restitution
    /// `collision_restitution`.
    pub collision_distance: f64,
    /// Restitution of the collision model, unitless. Default 0.2. Range [0, 1].
    pub collision_restitution: f64,
    /// Stability aid outside the paper: pairs closer than r_DS (in dx; walls: a particle and
    /// its mirror image) are pushed apart by a one-sided spring (see README). 0 = off.
    /// Default 1.0, range [0, 1].
    ///
    /// After the dynamic stabilization of Tsuruta, Khayyer & Gotoh (2013): pairs closer than
    /// r_DS = `stabilization·l0` get a repulsive pair pressure ΔP_ij through the gradient of
    /// Eq. 5, applied after the pressure correction.
    ///
    /// Why: the corrected gradient and the divergence of Eq. 7 do not see a row whose
    /// particles are displaced alternately up and down (a compression of the vertical pairs at
    /// second order in n), so it grows from noise. A one-sided spring on compressed pairs
    /// restores it at first order and leaves the regular lattice untouched.
    pub stabilization: f64,
    /// m/s: speed c_s of that spring, ΔP = ρ_ij c_s² (r_DS − r)/dx; 0 = the quadratic
    /// dynamic stabilization of Tsuruta et al. (2013). Default 1.0, range [0, 10].
    ///
    /// The spring's speed c_s, ΔP_ij = ρ_iρ_j/(ρ_i+ρ_j)·c_s²·(r_DS − r_ij)/l0 (linear in the
    /// compression); 0 = Tsuruta's form ΔP_ij = ρ_iρ_j/(ρ_i+ρ_j)·((r_DS − r_ij)/Δt)², which is
    /// second order and did not stop the growth. Default 1.0: a softer spring let the resonant
    /// Molin roll diverge sooner, a stiffer one costs accuracy (at 1.5 row d's in-phase error
    /// 0.85 → 1.83 %). The measurements are in CHANGELOG.md.
    pub stabilization_speed: f64,
    /// 1/s: stability aid outside the paper: a free-surface particle's velocity relaxes at this
    /// rate toward its neighbours' (pairwise, momentum-conserving; see README). 0 = off.
    /// Default 5.0, range [0, 500].
    ///
    /// Free-surface relaxation: each step, the velocity of a free-surface particle relaxes
    /// toward the W-weighted mean of its neighbours within r_e at this rate (a fraction about
    /// `rate·Δt` per step), as a pairwise, momentum-conserving and dissipative exchange (see
    /// [`super::stability`]).
    ///
    /// Why: a free-surface particle carries P = 0, so nothing in the PPE holds it to the liquid
    /// beneath; pressure noise of the row below moves it unopposed. At a side wall of the
    /// resonant Molin roll the surface row slid over the row below until the run diverged; with
    /// 5 /s it held 25 s (the trace is in CHANGELOG.md).
    pub surface_relaxation: f64,
    /// PPE in the variable-density form ∇·(ρ⁻¹∇P) (pair coefficient 2/(ρ_i+ρ_j)); false =
    /// Eq. 17 as printed (ρ_i outside the Laplacian). Identical for one phase. Default true.
    ///
    /// The variable-density form is ⟨∇·(ρ⁻¹∇P)⟩, instead of Eq. 17's ρ_i⁻¹⟨∇²P⟩ (see README).
    pub variable_density_ppe: bool,
    /// Pressure gradient: "corrected" (first-order correction matrix), "pmin" (Eq. 5 as
    /// printed) or "symmetric" (the negative adjoint of the divergence). Unitless choice.
    /// Default "corrected" (see README for why the default departs from the paper).
    ///
    /// See [`Gradient`].
    pub gradient: Gradient,
    /// Outside the paper: the empty part of the Laplacian support (air above a free surface)
    /// enters the PPE, at P = 0, or with `hydrostatic_air` at the hydrostatic extrapolation.
    /// Default true.
    ///
    /// In the PPE, the part of a particle's Laplacian support that holds no particle
    /// (n⁰ − Σ W) is coupled to P = 0. Without it the truncated Laplacian doubles the pressure
    /// one row below the surface (measured 404 Pa against 196 Pa exact).
    pub virtual_air: bool,
    /// Outside the paper, with `virtual_air`: the empty part of the support carries the
    /// hydrostatic extrapolation P_i + ρ f·r (exact for a fluid at rest), with the P = 0 air's
    /// stiffness kept for the pressure change per step. Default true.
    ///
    /// The missing part of the support carries P_i + ρ_i f·r instead of P = 0, so the PPE row
    /// is exact for a hydrostatic field (with P = 0 air a column at rest got 1.42 ρg·l0 one row
    /// below the surface instead of 1.00). The P = 0 air's diagonal is kept for the pressure
    /// change since the last step (lagged defect correction): without it the near-surface
    /// projection overshoots.
    pub hydrostatic_air: bool,
    /// Outside the paper: wall ghosts mirror only the wall-normal velocity in the divergence
    /// of Eq. 17 (free slip); viscosity keeps the no-slip ghosts of Eq. 20. Default true.
    ///
    /// The ghost velocities in the divergence of u* (Eq. 7) mirror only the wall-normal
    /// component. With no-slip ghosts the tangential flow over a disordered wall row reads as
    /// divergence and the bottom rows of a standing wave broke up.
    pub divergence_free_slip: bool,
    /// Outside the paper: the γ (density) part of Eq. 17 is solved separately and only
    /// shifts positions, adding no velocity. Default false (measured effect mixed, README).
    ///
    /// Eq. 17's two source terms are solved separately: the divergence part corrects velocity
    /// and position, the density part (γ term) only shifts positions, so relaxing density
    /// errors adds no kinetic energy.
    pub split_density_correction: bool,
    /// m/s: a particle faster than this (or a non-finite state) marks the step as diverged.
    /// Default 20 (sloshing never comes near it), range > 0.
    ///
    /// Not a configuration key (skipped by serde, a loaded configuration keeps the default):
    /// it is the solver's divergence guard, not a model parameter; the node has its own
    /// `output.max_particle_speed` for a tighter limit.
    #[serde(skip)]
    pub divergence_speed: f64,
    /// Stability aid outside the paper (particle shifting): shift = −coef·dx²·∇C per step,
    /// unitless coefficient. 0 = off. Default 0. Range [0, 1].
    ///
    /// After each step particles move by `−shifting · l0² ∇C`, ∇C = (d/n⁰) Σ r_ij/r_ij² W
    /// (down the particle-concentration gradient), without the normal component on
    /// free-surface particles.
    pub shifting: f64,
    /// Outside the paper: weight θ of the new velocity in the position update, r = rⁿ + Δt
    /// ((1 − θ) uⁿ + θ uⁿ⁺¹ + shift), unitless. Default 0.5 (the trapezoidal rule; 1 = the
    /// paper, positions move with the corrected velocity). Range [0, 1].
    ///
    /// With θ = 1 the restoring pressure acts as in backward Euler, which damps an oscillation
    /// of frequency ω by ζ ≈ ωΔt/2; θ = ½ halves that (ζ ≈ ωΔt/4); θ = 0 drifts with uⁿ
    /// (symplectic; CHANGELOG.md: it removed that damping, and the Molin anti-phase mode
    /// diverged at 0.77 s). Every θ keeps a liquid at rest in place (the pressure's kick and
    /// the body force's Δt·f cancel in uⁿ⁺¹). Measured effects of ½ against 1 are in README.
    pub position_correction: f64,
    /// Stability aid outside the paper: artificial kinematic viscosity added to every pair in
    /// Eq. 8, m²/s. Default 0, range [0, 0.01].
    ///
    /// The artificial kinematic viscosity ν_a is added to every pair's viscosity in Eq. 8 as
    /// ρ_i ν_a. It damps the odd–even (column-sliding) modes that the 2.1 l0 gradient cannot
    /// see; 0 = the paper.
    pub artificial_viscosity: f64,
    /// Pressure projection: "paper" (Eq. 17 with the MPS Laplacian) or "exact" (the consistent
    /// projection A = Kᵀ diag(ρ) K, see README). Unitless choice. Default "paper".
    ///
    /// The paper's (MPS Laplacian, then the gradient) or the consistent one of
    /// [`super::projection`] (departure from the paper, see there).
    pub projection: Projection,
    /// The density term of Eq. 17 acts only where n* > n⁰ (compression). Default true; false =
    /// the paper's signed term (a deficit at a free surface is the truncated support, not
    /// spreading; the signed term made a standing wave expand and diverge at 4.2 s, measured).
    ///
    /// Eq. 17's density term relaxes compression (n* > n⁰) always, and a deficit only where the
    /// particle's Laplacian support is full (Σ W ≥ 0.97 n⁰; the paper projection) or never (the
    /// exact projection). A deficit at and below a free surface comes from the truncated
    /// support, not from spreading: relaxing it made a standing wave expand (measured).
    #[serde(rename = "density_compression_only")]
    pub compression_only: bool,
    /// With projection "exact": in the constraint B = Kᵀ diag(ωρ) each particle's weight is
    /// the part of a full support it has, ω = min(1, λ_min(C)/(n⁰/2)) (C the moment matrix of
    /// the corrected gradient; about ½ at a free surface), which makes B a consistent
    /// divergence at the free surface, but speeds up thin free-surface flows (dam-break front
    /// 33 % ahead at T = 0.84, see README). Default false (ω = 1).
    ///
    /// A free-surface particle's corrected gradient divides by a moment matrix about half the
    /// interior one, so with ω = 1 its velocity counts about twice in its neighbours'
    /// divergence (one step changed a divergence-free standing-wave field by 32 % at the
    /// surface). Default off: with the weights a thin front of surface particles barely enters
    /// the constraints and runs ahead.
    pub volume_weights: bool,
    /// Volume measure of Eq. 17's density term: "wendland" (below the free surface a Wendland
    /// C2 kernel sum of support `re_density`, far less biased by particle disorder than the MPS
    /// weight) or "mps" (the paper's n of Eq. 6 everywhere; sloshing liquid then expands, 1.5 %
    /// in 6 s of the Molin roll, measured). Unitless choice. Default "wendland".
    ///
    /// See [`DensityKernel`].
    pub density_kernel: DensityKernel,
    /// Support of the Wendland volume measure, in dx. Default 3.0, range [2, re_lap] (the
    /// neighbour list reaches `re_lap`).
    pub re_density: f64,
}

/// Which number density Eq. 17's density-invariance term relaxes toward n⁰ (config names
/// "mps", "wendland").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DensityKernel {
    /// The paper: Eq. 6's n with the MPS weight at r_e.
    Mps,
    /// Outside the paper: below the free surface (no surface particle within `re_density`)
    /// the sum of a Wendland C2 kernel of support `re_density` (ghosts included) against its
    /// lattice value, and there a deficit is relaxed too; near the surface the paper's n as
    /// with `Mps`. Why: the MPS weight is convex, so a disordered arrangement at the right
    /// volume reads as compressed; relaxing it let sloshing liquid expand until its disorder
    /// bias cancelled (the three-layer Molin roll by 1.5 % in 6 s).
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
            position_correction: 0.5,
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

/// Pressure gradient model (see [`Params::gradient`]; config names "pmin", "corrected",
/// "symmetric").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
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

/// Which pressure projection the step uses (config names "paper", "exact").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// Eq. 17 with the MPS Laplacian (r_e of the Laplacian), then the gradient of [`Gradient`].
    Paper,
    /// The consistent projection of [`super::projection`]: A = Kᵀ diag(ρ) K.
    Exact,
}
