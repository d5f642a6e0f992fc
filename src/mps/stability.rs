//! The stability aids outside the paper, applied after the pressure correction, each a named
//! option of [`super::Params`] whose effect the validation suite measures: the free-surface
//! relaxation, the pair spring (dynamic stabilisation), particle shifting, the collision
//! model, and the wall guard.

use super::kernel::weight;
use super::{par, walls, Solver, StepStats, DIM};

impl Solver {
    /// Runs the enabled stability aids in their order (relaxation, spring, shifting,
    /// collisions, wall guard) on the corrected state, counting collisions and clamped
    /// particles in `stats`.
    pub(super) fn stabilise(&mut self, dt: f64, stats: &mut StepStats) {
        let prm = &self.params;
        if prm.surface_relaxation > 0.0 {
            self.relax_surface(dt);
        }
        if self.params.stabilization > 0.0 {
            self.stabilize(dt);
        }
        if self.params.shifting > 0.0 {
            self.shift();
        }
        if self.params.collision_distance > 0.0 {
            stats.collisions = self.collide();
        }
        let p = &mut self.particles;
        stats.clamped = walls::guard(
            &self.geom,
            0.1 * self.params.dx,
            &mut p.x,
            &mut p.z,
            &mut p.u,
            &mut p.w,
            self.params.wall_guard,
        );
    }

    /// Particle shifting (see [`super::Params::shifting`]), from the r* neighbour list with the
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

    /// Dynamic stabilization (see [`super::Params::stabilization`]) from the final positions, over the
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

    /// Free-surface relaxation ([`super::Params::surface_relaxation`]), on the final velocities, with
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mps::{Geometry, Params, Particles, Phase};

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
