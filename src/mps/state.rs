//! The solver's state: the liquids and interfaces, the tank motion of one instant, the
//! particles (struct of arrays), what a step reports, the lattice constants, and the work
//! arrays a step reuses.

use super::neighbours::{CellGrid, NeighbourList};
use super::ppe::{SolveStats, SparseSym};
use super::projection;
use super::walls::GhostLink;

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
    /// Wall time of each stage of this step.
    pub times: StageTimes,
}

/// Wall time (s) spent in each stage of a step ([`super::Solver::step`]). Reading the clock
/// changes nothing in the numerics: the outputs stay bit-identical.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// ghosts, cell list and neighbour lists, at rⁿ and at r* (with the ghost velocities)
    pub search: f64,
    /// stage 1: density smoothing, viscosity, body force, interface tension, u* and r*
    pub predict: f64,
    /// number density, free surface, divergence and the PPE rows (or K of the exact projection)
    pub assemble: f64,
    /// the linear solves of the PPE
    pub solve: f64,
    /// the pressure gradient and the correction of velocity and position
    pub correct: f64,
    /// surface relaxation, pair spring, shifting, collisions, wall guard
    pub stabilise: f64,
}

impl StageTimes {
    /// Sum of all stages (s).
    pub fn total(&self) -> f64 {
        self.search + self.predict + self.assemble + self.solve + self.correct + self.stabilise
    }

    /// Adds another step's times.
    pub fn add(&mut self, o: &StageTimes) {
        self.search += o.search;
        self.predict += o.predict;
        self.assemble += o.assemble;
        self.solve += o.solve;
        self.correct += o.correct;
        self.stabilise += o.stabilise;
    }
}

/// A stopwatch for [`StageTimes`]: each `lap` returns the seconds since the last.
pub(super) struct Clock(std::time::Instant);

impl Clock {
    pub(super) fn start() -> Self {
        Self(std::time::Instant::now())
    }
    pub(super) fn lap(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let d = now.duration_since(self.0).as_secs_f64();
        self.0 = now;
        d
    }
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

/// Work arrays over all points (fluid particles first, then ghosts).
#[derive(Default)]
pub(super) struct Work {
    pub(super) ax: Vec<f64>,
    pub(super) az: Vec<f64>,
    pub(super) au: Vec<f64>,
    pub(super) aw: Vec<f64>,
    pub(super) aphase: Vec<u8>,
    pub(super) links: Vec<GhostLink>,
    pub(super) grid: CellGrid,
    pub(super) nl: NeighbourList,
    /// `nl` restricted to r_e: the loops whose kernels vanish beyond r_e (number density,
    /// divergence, gradient, density smoothing, surface test, shifting, spring, collisions)
    pub(super) nls: NeighbourList,
    /// per cell of `grid`: phases present and last step's free surface (see `tension_force`)
    pub(super) near_masks: Vec<u64>,
    /// per-row scratch of the parallel PPE assembly
    pub(super) scratch: Vec<(u32, f64)>,
    /// per fluid particle
    pub(super) rho: Vec<f64>,
    pub(super) fx: Vec<f64>,
    pub(super) fz: Vec<f64>,
    pub(super) acc: Vec<[f64; 2]>,
    pub(super) nd: Vec<f64>,
    pub(super) surface: Vec<bool>,
    pub(super) div: Vec<f64>,
    pub(super) mat: SparseSym,
    pub(super) kick: projection::Kick,
    pub(super) rhs: Vec<f64>,
    /// density-invariance part of the PPE source (Eq. 17's γ term)
    pub(super) rhs_d: Vec<f64>,
    pub(super) pnew: Vec<f64>,
    /// warm starts of the two pressure parts
    pub(super) pdiv_prev: Vec<f64>,
    pub(super) pdens_prev: Vec<f64>,
    pub(super) ustar: Vec<f64>,
    pub(super) wstar: Vec<f64>,
}
