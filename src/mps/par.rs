//! Parallel loop helpers. With the `parallel` feature these use rayon; without it they run
//! serially. Either way the results are bit-identical: every parallel loop writes one slot per
//! index, and reductions are summed over fixed-size chunks in a fixed order.

#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// Chunk length of the deterministic reductions (independent of the thread count).
const CHUNK: usize = 1024;

/// Runs `f` on a worker thread of the pool (directly if already on one), so that the parallel
/// loops inside it are forked from a worker's queue, where the other workers steal them,
/// instead of each being injected from outside the pool and waited for on a futex (measured:
/// 650 futex calls per step).
pub fn in_pool<R: Send, F: FnOnce() -> R + Send>(f: F) -> R {
    #[cfg(feature = "parallel")]
    return rayon::scope(|_| f());
    #[cfg(not(feature = "parallel"))]
    f()
}

/// `out[i] = f(i)` for every i.
pub fn fill<T: Send, F: Fn(usize) -> T + Sync + Send>(out: &mut [T], f: F) {
    #[cfg(feature = "parallel")]
    out.par_iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
    #[cfg(not(feature = "parallel"))]
    out.iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
}

/// `f(i, &mut out[i])` for every i.
pub fn update<T: Send, F: Fn(usize, &mut T) + Sync + Send>(out: &mut [T], f: F) {
    #[cfg(feature = "parallel")]
    out.par_iter_mut().enumerate().for_each(|(i, o)| f(i, o));
    #[cfg(not(feature = "parallel"))]
    out.iter_mut().enumerate().for_each(|(i, o)| f(i, o));
}

/// `f(i, &mut a[i], &mut b[i])` for every i.
pub fn for_each2<A: Send, B: Send, F: Fn(usize, &mut A, &mut B) + Sync + Send>(a: &mut [A], b: &mut [B], f: F) {
    #[cfg(feature = "parallel")]
    a.par_iter_mut()
        .zip(b.par_iter_mut())
        .enumerate()
        .for_each(|(i, (x, y))| f(i, x, y));
    #[cfg(not(feature = "parallel"))]
    a.iter_mut()
        .zip(b.iter_mut())
        .enumerate()
        .for_each(|(i, (x, y))| f(i, x, y));
}

/// Fills `out` chunk by chunk, `f(offset, chunk)` returning a partial sum; returns the sum of
/// the partials in chunk order (deterministic, as [`sum`]). Fuses a fill with a reduction.
pub fn fill_sum<F: Fn(usize, &mut [f64]) -> f64 + Sync + Send>(out: &mut [f64], f: F) -> f64 {
    #[cfg(feature = "parallel")]
    let parts: Vec<f64> = out
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, o)| f(c * CHUNK, o))
        .collect();
    #[cfg(not(feature = "parallel"))]
    let parts: Vec<f64> = out
        .chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, o)| f(c * CHUNK, o))
        .collect();
    parts.iter().sum()
}

/// Updates three equal-length slices chunk by chunk, `f(offset, a, b, c)` returning two
/// partial sums; returns both sums of the partials in chunk order (deterministic).
pub fn update3_sum2<F>(a: &mut [f64], b: &mut [f64], c: &mut [f64], f: F) -> [f64; 2]
where
    F: Fn(usize, &mut [f64], &mut [f64], &mut [f64]) -> [f64; 2] + Sync + Send,
{
    #[cfg(feature = "parallel")]
    let parts: Vec<[f64; 2]> = a
        .par_chunks_mut(CHUNK)
        .zip(b.par_chunks_mut(CHUNK))
        .zip(c.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(k, ((a, b), c))| f(k * CHUNK, a, b, c))
        .collect();
    #[cfg(not(feature = "parallel"))]
    let parts: Vec<[f64; 2]> = a
        .chunks_mut(CHUNK)
        .zip(b.chunks_mut(CHUNK))
        .zip(c.chunks_mut(CHUNK))
        .enumerate()
        .map(|(k, ((a, b), c))| f(k * CHUNK, a, b, c))
        .collect();
    [parts.iter().map(|p| p[0]).sum(), parts.iter().map(|p| p[1]).sum()]
}

/// `f(lo, hi)` for consecutive ranges of `chunk` indices covering 0..n, results in range order.
pub fn map_ranges<T: Send, F: Fn(usize, usize) -> T + Sync + Send>(n: usize, chunk: usize, f: F) -> Vec<T> {
    let chunks = n.div_ceil(chunk);
    let part = |c: usize| f(c * chunk, ((c + 1) * chunk).min(n));
    #[cfg(feature = "parallel")]
    return (0..chunks).into_par_iter().map(part).collect();
    #[cfg(not(feature = "parallel"))]
    return (0..chunks).map(part).collect();
}

/// Deterministic sum of `f(i)` for i in 0..n.
pub fn sum<F: Fn(usize) -> f64 + Sync + Send>(n: usize, f: F) -> f64 {
    let chunks = n.div_ceil(CHUNK);
    let part = |c: usize| {
        let lo = c * CHUNK;
        let hi = (lo + CHUNK).min(n);
        (lo..hi).map(&f).sum::<f64>()
    };
    #[cfg(feature = "parallel")]
    let parts: Vec<f64> = (0..chunks).into_par_iter().map(part).collect();
    #[cfg(not(feature = "parallel"))]
    let parts: Vec<f64> = (0..chunks).map(part).collect();
    parts.iter().sum()
}

/// Deterministic maximum of `f(i)` (0 when n = 0).
pub fn max<F: Fn(usize) -> f64 + Sync + Send>(n: usize, f: F) -> f64 {
    #[cfg(feature = "parallel")]
    return (0..n).into_par_iter().map(f).reduce(|| 0.0, f64::max);
    #[cfg(not(feature = "parallel"))]
    return (0..n).map(f).fold(0.0, f64::max);
}
