//! Cell-list neighbour search. Rows are built for the first `rows` points (the fluid
//! particles); columns index all points (fluid particles then wall/periodic ghosts).

use super::par;

/// Neighbours within `radius` of each row point, in compressed-row form. Order inside a row
/// is fixed by the cell scan order, so the list (and all that is summed over it) is
/// deterministic.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    /// Row i's neighbours are `idx[start[i]..start[i + 1]]`.
    pub start: Vec<usize>,
    pub idx: Vec<u32>,
    /// Search radius (m).
    pub radius: f64,
}

impl NeighbourList {
    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.idx[self.start[i]..self.start[i + 1]]
    }
    pub fn rows(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
}

/// Uniform grid of cells of side ≥ radius holding point indices sorted by cell.
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    x0: f64,
    z0: f64,
    inv: f64,
    nx: usize,
    nz: usize,
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    cell_of: Vec<u32>,
}

impl CellGrid {
    /// Bins `x`, `z` into cells of side `radius` (counting sort, deterministic). The grid
    /// spans `bounds` = (xmin, xmax, zmin, zmax); points outside (or NaN) go to the edge
    /// cells, so a stray particle can never make the grid large.
    pub fn build(&mut self, x: &[f64], z: &[f64], radius: f64, bounds: [f64; 4]) {
        let n = x.len();
        let [xmin, xmax, zmin, zmax] = bounds;
        self.x0 = xmin;
        self.z0 = zmin;
        self.inv = 1.0 / radius;
        self.nx = (((xmax - xmin) * self.inv) as usize + 1).clamp(1, 1 << 20);
        self.nz = (((zmax - zmin) * self.inv) as usize + 1).clamp(1, 1 << 20);
        let ncell = self.nx * self.nz;
        self.cell_of.resize(n, 0);
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for i in 0..n {
            let c = self.cell_index(x[i], z[i]);
            self.cell_of[i] = c as u32;
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        let mut fill: Vec<u32> = self.cell_start[..ncell].to_vec();
        self.sorted.resize(n, 0);
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            self.sorted[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
    }

    #[inline(always)]
    fn cell_coords(&self, x: f64, z: f64) -> (usize, usize) {
        let cx = (((x - self.x0) * self.inv).max(0.0) as usize).min(self.nx - 1);
        let cz = (((z - self.z0) * self.inv).max(0.0) as usize).min(self.nz - 1);
        (cx, cz)
    }

    #[inline(always)]
    fn cell_index(&self, x: f64, z: f64) -> usize {
        let (cx, cz) = self.cell_coords(x, z);
        cz * self.nx + cx
    }

    /// Calls `f(j, r²)` for every point j ≠ `skip` within `radius` of (x, z).
    #[inline]
    pub fn visit<F: FnMut(usize, f64)>(
        &self,
        x: &[f64],
        z: &[f64],
        px: f64,
        pz: f64,
        radius: f64,
        skip: usize,
        mut f: F,
    ) {
        if self.sorted.is_empty() {
            return;
        }
        let r2max = radius * radius;
        let (cx, cz) = self.cell_coords(px, pz);
        let reach = (radius * self.inv).ceil() as usize;
        for gz in cz.saturating_sub(reach)..=(cz + reach).min(self.nz - 1) {
            let row = gz * self.nx;
            let lo = self.cell_start[row + cx.saturating_sub(reach)] as usize;
            let hi = self.cell_start[row + (cx + reach).min(self.nx - 1) + 1] as usize;
            // cells of one grid row are contiguous in `sorted`
            for &j in &self.sorted[lo..hi] {
                let j = j as usize;
                if j == skip {
                    continue;
                }
                let dx = x[j] - px;
                let dz = z[j] - pz;
                let r2 = dx * dx + dz * dz;
                if r2 < r2max {
                    f(j, r2);
                }
            }
        }
    }
}

/// Builds the neighbour list of the first `rows` points among all of `x`, `z`.
pub fn build(
    grid: &mut CellGrid,
    list: &mut NeighbourList,
    x: &[f64],
    z: &[f64],
    rows: usize,
    radius: f64,
    bounds: [f64; 4],
) {
    grid.build(x, z, radius, bounds);
    let grid = &*grid;
    let mut counts = vec![0usize; rows];
    par::fill(&mut counts, |i| {
        let mut c = 0;
        grid.visit(x, z, x[i], z[i], radius, i, |_, _| c += 1);
        c
    });
    fill_rows(list, &counts, radius, |i, row| {
        let mut k = 0;
        grid.visit(x, z, x[i], z[i], radius, i, |j, _| {
            row[k] = j as u32;
            k += 1;
        });
    });
}

/// `short` = the rows of `long` restricted to the pairs with `√(dx² + dz²) < radius`, in the
/// same order (so a sum over `short` of terms that vanish beyond `radius` is bit-identical to
/// the same sum over `long`). Computed with the expression the kernels use for r.
pub fn restrict(long: &NeighbourList, x: &[f64], z: &[f64], radius: f64, short: &mut NeighbourList) {
    let keep = |i: usize, j: u32| {
        let j = j as usize;
        let (dx, dz) = (x[j] - x[i], z[j] - z[i]);
        (dx * dx + dz * dz).sqrt() < radius
    };
    let mut counts = vec![0usize; long.rows()];
    par::fill(&mut counts, |i| long.of(i).iter().filter(|&&j| keep(i, j)).count());
    fill_rows(short, &counts, radius, |i, row| {
        for (o, &j) in row.iter_mut().zip(long.of(i).iter().filter(|&&j| keep(i, j))) {
            *o = j;
        }
    });
}

/// Lays out `list` with `counts[i]` entries in row i and fills the rows in parallel.
fn fill_rows(list: &mut NeighbourList, counts: &[usize], radius: f64, fill: impl Fn(usize, &mut [u32]) + Sync + Send) {
    list.start.clear();
    list.start.reserve(counts.len() + 1);
    list.start.push(0);
    let mut acc = 0;
    for c in counts {
        acc += c;
        list.start.push(acc);
    }
    list.idx.clear();
    list.idx.resize(acc, 0);
    list.radius = radius;
    let mut slices = split_rows(&mut list.idx, &list.start);
    let mut done = vec![(); counts.len()];
    par::for_each2(&mut slices, &mut done, |i, row, _| fill(i, row));
}

/// Splits a flat buffer into one disjoint slice per row of the compressed-row offsets `start`
/// (row i is `buf[start[i]..start[i + 1]]`), so rows can be written in parallel.
pub fn split_rows<'a, T>(buf: &'a mut [T], start: &[usize]) -> Vec<&'a mut [T]> {
    let mut slices = Vec::with_capacity(start.len().saturating_sub(1));
    let mut rest = buf;
    for w in start.windows(2) {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(w[1] - w[0]);
        slices.push(head);
        rest = tail;
    }
    slices
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(x: &[f64], z: &[f64], i: usize, r: f64) -> Vec<u32> {
        let mut v: Vec<u32> = (0..x.len())
            .filter(|&j| j != i && (x[j] - x[i]).powi(2) + (z[j] - z[i]).powi(2) < r * r)
            .map(|j| j as u32)
            .collect();
        v.sort();
        v
    }

    proptest! {
        // As in splashsurf: compare with a brute-force oracle; pairs within r(1 ± 1e-4) of the
        // radius are ambiguous in floating point and are allowed either way.
        #[test]
        fn matches_brute_force(pts in prop::collection::vec((0.0f64..1.0, 0.0f64..0.7), 1..300),
                               r in 0.01f64..0.2, rows_frac in 0.1f64..1.0) {
            let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
            let z: Vec<f64> = pts.iter().map(|p| p.1).collect();
            let rows = ((x.len() as f64 * rows_frac) as usize).max(1);
            let mut g = CellGrid::default();
            let mut l = NeighbourList::default();
            build(&mut g, &mut l, &x, &z, rows, r, [0.0, 1.0, 0.0, 0.7]);
            for i in 0..rows {
                let mut got: Vec<u32> = l.of(i).to_vec();
                got.sort();
                let inner = brute(&x, &z, i, r * (1.0 - 1e-4));
                let outer = brute(&x, &z, i, r * (1.0 + 1e-4));
                for j in &inner { prop_assert!(got.contains(j)); }
                for j in &got { prop_assert!(outer.contains(j)); }
            }
            // the restricted list: the long rows' pairs within r/2, in the long rows' order
            let mut s = NeighbourList::default();
            restrict(&l, &x, &z, 0.5 * r, &mut s);
            for i in 0..rows {
                let want: Vec<u32> = l.of(i).iter().copied()
                    .filter(|&j| ((x[j as usize] - x[i]).powi(2) + (z[j as usize] - z[i]).powi(2)).sqrt() < 0.5 * r)
                    .collect();
                prop_assert_eq!(s.of(i), &want[..]);
                let inner = brute(&x, &z, i, 0.5 * r * (1.0 - 1e-4));
                for j in &inner { prop_assert!(s.of(i).contains(j)); }
            }
        }
    }
}
