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

/// Uniform grid of square cells holding point indices sorted by cell (of side half the list
/// radius as [`build`] makes it; any radius can be visited).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    x0: f64,
    z0: f64,
    inv: f64,
    nx: usize,
    nz: usize,
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    /// The points' coordinates in `sorted` order, so that a scan reads them contiguously.
    sx: Vec<f64>,
    sz: Vec<f64>,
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
        self.sx.resize(n, 0.0);
        self.sz.resize(n, 0.0);
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            let k = fill[c] as usize;
            self.sorted[k] = i as u32;
            self.sx[k] = x[i];
            self.sz[k] = z[i];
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

    /// Per cell, the union of `bits(j)` over the points j binned in it (for [`Self::mask_near`]).
    pub fn cell_masks(&self, bits: impl Fn(usize) -> u64, out: &mut Vec<u64>) {
        let ncell = self.nx * self.nz;
        out.clear();
        out.resize(ncell, 0);
        for (c, m) in out.iter_mut().enumerate() {
            let (lo, hi) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            for &j in &self.sorted[lo..hi] {
                *m |= bits(j as usize);
            }
        }
    }

    /// The union of `masks` over the cells [`Self::visit`] scans for `radius` about (x, z): a
    /// superset of the bits of the points within `radius` (a cheap "is there any ... near").
    pub fn mask_near(&self, masks: &[u64], px: f64, pz: f64, radius: f64) -> u64 {
        self.scan_rows(px, pz, radius)
            .flat_map(|cells| masks[cells].iter())
            .fold(0, |m, &b| m | b)
    }

    /// The cells within reach of `radius` about (x, z), one grid row at a time: each item is
    /// the row's range of cell indices (cells of one grid row are consecutive).
    #[inline]
    fn scan_rows(&self, px: f64, pz: f64, radius: f64) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let (cx, cz) = self.cell_coords(px, pz);
        let reach = (radius * self.inv).ceil() as usize;
        let (lo, hi) = (cx.saturating_sub(reach), (cx + reach).min(self.nx - 1));
        (cz.saturating_sub(reach)..=(cz + reach).min(self.nz - 1))
            .map(move |gz| gz * self.nx + lo..gz * self.nx + hi + 1)
    }

    /// Calls `f(j, r²)` for every point j ≠ i within `radius` of point i of `x`, `z`, the
    /// points the grid was built from (the scan reads the grid's copy of their coordinates).
    #[inline]
    pub fn visit<F: FnMut(usize, f64)>(&self, x: &[f64], z: &[f64], i: usize, radius: f64, mut f: F) {
        if self.sorted.is_empty() {
            return;
        }
        let (px, pz, skip) = (x[i], z[i], i);
        let r2max = radius * radius;
        for cells in self.scan_rows(px, pz, radius) {
            // the points of one grid row's cells are contiguous in `sorted`
            let (lo, hi) = (
                self.cell_start[cells.start] as usize,
                self.cell_start[cells.end] as usize,
            );
            let (ids, xs, zs) = (&self.sorted[lo..hi], &self.sx[lo..hi], &self.sz[lo..hi]);
            for k in 0..ids.len() {
                let dx = xs[k] - px;
                let dz = zs[k] - pz;
                let r2 = dx * dx + dz * dz;
                let j = ids[k] as usize;
                if r2 < r2max && j != skip {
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
    // cells of half the radius: a scan of 5×5 such cells covers 100 l² for a disc of πr² ≈ 50 l²
    // against 144 l² with 3×3 cells of side r (r = 4 l), and the tension's wider disc
    // (r_s = 6 l) scans 196 l² against 400 l² (one ring more where r_s/side rounds up)
    grid.build(x, z, 0.5 * radius, bounds);
    let grid = &*grid;
    fill_rows(list, rows, radius, |i, row| {
        grid.visit(x, z, i, radius, |j, _| row.push(j as u32))
    });
}

/// [`build`] and [`restrict`] of its rows to `short_radius` (≤ `radius`) in one pass: the same
/// two lists, entry for entry (the test of [`restrict`] is made on the r² the scan computes,
/// which is the expression `restrict` uses), without reading the long rows again. Measured:
/// `restrict` was 7 % of a peer_sway step at dx 0.01 (one thread, perf).
#[allow(clippy::too_many_arguments)]
pub fn build_pair(
    grid: &mut CellGrid,
    long: &mut NeighbourList,
    short: &mut NeighbourList,
    x: &[f64],
    z: &[f64],
    rows: usize,
    radius: f64,
    short_radius: f64,
    bounds: [f64; 4],
) {
    grid.build(x, z, 0.5 * radius, bounds);
    let grid = &*grid;
    let within = short_test(short_radius);
    let parts = par::map_ranges(rows, ROWS_PER_TASK, |lo, hi| {
        let (mut la, mut lb) = (Rows::with_rows(hi - lo, 64), Rows::with_rows(hi - lo, 16));
        for i in lo..hi {
            grid.visit(x, z, i, radius, |j, r2| {
                la.idx.push(j as u32);
                if within(r2) {
                    lb.idx.push(j as u32);
                }
            });
            la.end_row();
            lb.end_row();
        }
        (la, lb)
    });
    join_rows(long, rows, radius, parts.iter().map(|p| &p.0));
    join_rows(short, rows, short_radius, parts.iter().map(|p| &p.1));
}

/// `r < radius` for r = √r², decided on r² except within a few ulps of radius² (see [`restrict`]).
fn short_test(radius: f64) -> impl Fn(f64) -> bool + Sync + Send {
    let (lo2, hi2) = (radius * radius * (1.0 - 1e-12), radius * radius * (1.0 + 1e-12));
    move |r2: f64| r2 < lo2 || (r2 <= hi2 && r2.sqrt() < radius)
}

/// `short` = the rows of `long` restricted to the pairs with `√(dx² + dz²) < radius`, in the
/// same order (so a sum over `short` of terms that vanish beyond `radius` is bit-identical to
/// the same sum over `long`). Computed with the expression the kernels use for r.
pub fn restrict(long: &NeighbourList, x: &[f64], z: &[f64], radius: f64, short: &mut NeighbourList) {
    // r² against bounds a few ulps either side of radius² decides all but the pairs at the
    // radius itself, which take the square root (so the test is exactly `r < radius`)
    let within = short_test(radius);
    fill_rows(short, long.rows(), radius, |i, row| {
        for &j in long.of(i) {
            let (dx, dz) = (x[j as usize] - x[i], z[j as usize] - z[i]);
            if within(dx * dx + dz * dz) {
                row.push(j);
            }
        }
    });
}

/// Rows of the parallel list builds, per task (small enough to balance two threads).
const ROWS_PER_TASK: usize = 256;

/// Fills `list` with `rows` rows, `fill(i, out)` appending row i's entries: one pass, ranges of
/// rows in parallel, each into its own buffer, joined in row order.
fn fill_rows(list: &mut NeighbourList, rows: usize, radius: f64, fill: impl Fn(usize, &mut Vec<u32>) + Sync + Send) {
    let parts = par::map_ranges(rows, ROWS_PER_TASK, |lo, hi| {
        let mut part = Rows::with_rows(hi - lo, 64);
        for i in lo..hi {
            fill(i, &mut part.idx);
            part.end_row();
        }
        part
    });
    join_rows(list, rows, radius, parts.iter());
}

/// The rows of one task of a parallel list build: row ends (relative) and entries.
struct Rows {
    ends: Vec<usize>,
    idx: Vec<u32>,
}

impl Rows {
    /// Room for `rows` rows of about `per_row` entries: reserved up front, because growing the
    /// buffers from parallel tasks cost 40 % of the search (measured).
    fn with_rows(rows: usize, per_row: usize) -> Self {
        Self {
            ends: Vec::with_capacity(rows),
            idx: Vec::with_capacity(per_row * rows),
        }
    }

    fn end_row(&mut self) {
        self.ends.push(self.idx.len());
    }
}

/// `list` = the tasks' rows joined in row order.
fn join_rows<'a>(list: &mut NeighbourList, rows: usize, radius: f64, parts: impl Iterator<Item = &'a Rows>) {
    list.start.clear();
    list.start.reserve(rows + 1);
    list.start.push(0);
    list.idx.clear();
    for p in parts {
        let base = list.idx.len();
        list.start.extend(p.ends.iter().map(|e| base + e));
        list.idx.extend_from_slice(&p.idx);
    }
    list.radius = radius;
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
            // the cell masks: a superset of the bits of the points within the radius
            let mut masks = Vec::new();
            g.cell_masks(|j| 1 << (j % 64), &mut masks);
            for i in 0..rows {
                let m = g.mask_near(&masks, x[i], z[i], 1.5 * r);
                for j in brute(&x, &z, i, 1.5 * r) { prop_assert!(m & (1 << (j % 64)) != 0); }
            }
            // the restricted list: the long rows' pairs within r/2, in the long rows' order
            let mut s = NeighbourList::default();
            restrict(&l, &x, &z, 0.5 * r, &mut s);
            // the fused build gives both lists entry for entry
            let (mut g2, mut l2, mut s2) = (CellGrid::default(), NeighbourList::default(), NeighbourList::default());
            build_pair(&mut g2, &mut l2, &mut s2, &x, &z, rows, r, 0.5 * r, [0.0, 1.0, 0.0, 0.7]);
            prop_assert_eq!(&l2.start, &l.start);
            prop_assert_eq!(&l2.idx, &l.idx);
            prop_assert_eq!(&s2.start, &s.start);
            prop_assert_eq!(&s2.idx, &s.idx);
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
