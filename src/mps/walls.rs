//! Wall boundary (paper Eq. 20): mirrored ghost particles, and periodic images for the
//! periodic-x test channel.
//!
//! Every fluid particle within the neighbour radius of a wall gets a ghost mirrored across
//! that wall (near a corner also one mirrored across both walls). A ghost carries
//! - velocity `2 u_w − u_i` in both normal and tangential direction (no slip, no
//!   penetration); in the tank frame u_w = 0, so `−u_i`;
//! - pressure `P_i + ρ_i f·(r_g − r_i)`, the mirrored particle's pressure with the
//!   hydrostatic (body-force) correction, so that ∂P/∂n = ρ f·n holds at the wall.
//!
//! A mirror is an isometry that is its own inverse, so the distance from particle a to the
//! ghost of b equals that from b to the ghost of a: the PPE stays symmetric and can be solved
//! by conjugate gradients.

/// The rectangular tank section in its own frame: x ∈ [0, length], z ∈ [0, height].
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// m, inner length along x.
    pub length: f64,
    /// m, inner height (the roof is a wall too).
    pub height: f64,
    /// Periodic in x instead of side walls (used by the channel-flow validation case).
    pub periodic_x: bool,
}

/// How a ghost relates to its source fluid particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GhostLink {
    /// Index of the source fluid particle.
    pub src: u32,
    /// Velocity sign: −1 for a mirrored ghost (no slip), +1 for a pure periodic image.
    pub vel_sign: f64,
    /// Displacement of the mirror part (r_g − r_image), used for the hydrostatic correction.
    pub dr: [f64; 2],
}

/// The fluid particle point j stands for: itself (j < nf) or a ghost's source.
#[inline(always)]
pub fn source(links: &[GhostLink], nf: usize, j: usize) -> usize {
    if j < nf {
        j
    } else {
        links[j - nf].src as usize
    }
}

impl GhostLink {
    /// Per component, the sign a free-slip image gives its source's velocity: −1 for the
    /// wall-normal component of each wall the mirror crosses, +1 otherwise (a periodic image
    /// keeps both).
    pub fn free_slip_signs(&self) -> [f64; 2] {
        if self.vel_sign > 0.0 {
            return [1.0, 1.0];
        }
        [
            if self.dr[0] != 0.0 { -1.0 } else { 1.0 },
            if self.dr[1] != 0.0 { -1.0 } else { 1.0 },
        ]
    }
}

/// Appends the ghosts of fluid particles `0..nf` to `x`, `z` (which hold exactly the nf fluid
/// positions on entry) and records their links in `links`.
pub fn make_ghosts(geom: &Geometry, radius: f64, x: &mut Vec<f64>, z: &mut Vec<f64>, links: &mut Vec<GhostLink>) {
    let nf = x.len();
    links.clear();
    // periodic images first (translated copies), then mirrors of fluid particles and images
    if geom.periodic_x {
        for i in 0..nf {
            if x[i] < radius {
                push(x, z, links, x[i] + geom.length, z[i], i, 1.0, [0.0, 0.0]);
            }
            if x[i] > geom.length - radius {
                push(x, z, links, x[i] - geom.length, z[i], i, 1.0, [0.0, 0.0]);
            }
        }
    }
    let nbase = x.len();
    for b in 0..nbase {
        let (bx, bz) = (x[b], z[b]);
        let src = if b < nf { b } else { links[b - nf].src as usize };
        // signed distances to walls; a wall is mirrored when the base point is within reach
        let near_bottom = bz < radius;
        let near_top = bz > geom.height - radius;
        let near_left = !geom.periodic_x && bx < radius;
        let near_right = !geom.periodic_x && bx > geom.length - radius;
        let mx = if near_left {
            Some(-bx)
        } else if near_right {
            Some(2.0 * geom.length - bx)
        } else {
            None
        };
        let mz = if near_bottom {
            Some(-bz)
        } else if near_top {
            Some(2.0 * geom.height - bz)
        } else {
            None
        };
        if let Some(gx) = mx {
            push(x, z, links, gx, bz, src, -1.0, [gx - bx, 0.0]);
        }
        if let Some(gz) = mz {
            push(x, z, links, bx, gz, src, -1.0, [0.0, gz - bz]);
        }
        if let (Some(gx), Some(gz)) = (mx, mz) {
            push(x, z, links, gx, gz, src, -1.0, [gx - bx, gz - bz]);
        }
    }
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn push(
    x: &mut Vec<f64>,
    z: &mut Vec<f64>,
    links: &mut Vec<GhostLink>,
    gx: f64,
    gz: f64,
    src: usize,
    vel_sign: f64,
    dr: [f64; 2],
) {
    x.push(gx);
    z.push(gz);
    links.push(GhostLink {
        src: src as u32,
        vel_sign,
        dr,
    });
}

/// Keeps particles inside the tank ("wall guard", a named stability aid outside the paper):
/// a particle that crossed a wall is reflected back to the fluid side and its normal velocity
/// reversed; in a periodic channel x is wrapped. Returns how many particles were clamped.
pub fn guard(
    geom: &Geometry,
    margin: f64,
    x: &mut [f64],
    z: &mut [f64],
    u: &mut [f64],
    w: &mut [f64],
    enabled: bool,
) -> usize {
    let mut clamped = 0;
    for i in 0..x.len() {
        if geom.periodic_x {
            if x[i] < 0.0 {
                x[i] += geom.length;
            } else if x[i] >= geom.length {
                x[i] -= geom.length;
            }
        }
        if !enabled {
            continue;
        }
        let mut hit = false;
        if !geom.periodic_x {
            if x[i] < margin {
                x[i] = (2.0 * margin - x[i]).min(geom.length * 0.5);
                u[i] = u[i].abs();
                hit = true;
            } else if x[i] > geom.length - margin {
                x[i] = (2.0 * (geom.length - margin) - x[i]).max(geom.length * 0.5);
                u[i] = -u[i].abs();
                hit = true;
            }
        }
        if z[i] < margin {
            z[i] = (2.0 * margin - z[i]).min(geom.height * 0.5);
            w[i] = w[i].abs();
            hit = true;
        } else if z[i] > geom.height - margin {
            z[i] = (2.0 * (geom.height - margin) - z[i]).max(geom.height * 0.5);
            w[i] = -w[i].abs();
            hit = true;
        }
        if hit {
            clamped += 1;
        }
    }
    clamped
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_distances_are_symmetric() {
        let g = Geometry {
            length: 1.0,
            height: 0.5,
            periodic_x: false,
        };
        let mut x = vec![0.01, 0.03, 0.02, 0.97, 0.04];
        let mut z = vec![0.02, 0.01, 0.48, 0.015, 0.03];
        let mut links = vec![];
        make_ghosts(&g, 0.05, &mut x, &mut z, &mut links);
        let nf = 5;
        // a ghost is identified by (source, which wall side in x, which in z)
        let key = |k: usize| {
            (
                links[k].src,
                (x[nf + k] < 0.0, x[nf + k] > 1.0),
                (z[nf + k] < 0.0, z[nf + k] > 0.5),
            )
        };
        let dist = |a: usize, k: usize| ((x[a] - x[nf + k]).powi(2) + (z[a] - z[nf + k]).powi(2)).sqrt();
        let mut pairs = 0;
        for k in 0..links.len() {
            let (b, sx, sz) = key(k);
            for a in 0..nf {
                if let Some(k2) = (0..links.len()).find(|&k2| key(k2) == (a as u32, sx, sz)) {
                    assert!((dist(a, k) - dist(b as usize, k2)).abs() < 1e-12);
                    pairs += 1;
                }
            }
        }
        assert!(pairs > 10);
        // the corner particle has three ghosts, the near-roof one only one
        assert_eq!(links.iter().filter(|l| l.src == 0).count(), 3);
        assert_eq!(links.iter().filter(|l| l.src == 2).count(), 3);
    }

    #[test]
    fn guard_reflects_and_wraps() {
        let g = Geometry {
            length: 1.0,
            height: 1.0,
            periodic_x: false,
        };
        let (mut x, mut z, mut u, mut w) = (vec![-0.01, 0.5], vec![0.5, 1.02], vec![-1.0, 0.0], vec![0.0, 2.0]);
        assert_eq!(guard(&g, 0.0, &mut x, &mut z, &mut u, &mut w, true), 2);
        assert!((x[0] - 0.01).abs() < 1e-15 && u[0] == 1.0);
        assert!((z[1] - 0.98).abs() < 1e-12 && w[1] == -2.0);
        let gp = Geometry {
            length: 1.0,
            height: 1.0,
            periodic_x: true,
        };
        let mut x = vec![1.05];
        assert_eq!(guard(&gp, 0.0, &mut x, &mut [0.5], &mut [0.0], &mut [0.0], true), 0);
        assert!((x[0] - 0.05).abs() < 1e-12);
    }
}
