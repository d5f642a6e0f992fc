//! Parallel loop helpers. With the `parallel` feature these use rayon; without it they run
//! serially. Either way the results are bit-identical: every parallel loop writes one slot per
//! index, and reductions are summed over fixed-size chunks in a fixed order.

#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// Chunk length of the deterministic reductions (independent of the thread count).
const CHUNK: usize = 1024;

/// `out[i] = f(i)` for every i.
pub fn fill<T: Send, F: Fn(usize) -> T + Sync + Send>(out: &mut [T], f: F) {
    #[cfg(feature = "parallel")]
    out.par_iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
    #[cfg(not(feature = "parallel"))]
    out.iter_mut().enumerate().for_each(|(i, o)| *o = f(i));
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
