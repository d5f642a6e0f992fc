//! Free-surface detection (paper Eqs. 18–19) behind the [`SurfaceDetector`] trait.

/// Decides which particles carry the dynamic free-surface condition P = 0.
pub trait SurfaceDetector: Send + Sync {
    /// `n` is the particle's number density (Eq. 6), `f_abs` its |F| (Eq. 18).
    fn is_surface(&self, n: f64, f_abs: f64) -> bool;
}

/// The asymmetry test of Zhang & Wan (Eqs. 18–19) combined with a number-density test:
/// a particle is on the free surface when `n < n_low·n⁰`, or when `n < n_high·n⁰` and
/// `|F| > f_ratio·|F⁰|`. Particles with `n ≥ n_high·n⁰` are interior. Ghost particles count
/// as neighbours, so walls never look like a surface, and all liquids count alike, so a
/// liquid–liquid interface is not a free surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Asymmetry {
    pub n0: f64,
    pub f0: f64,
    /// Default 0.8.
    pub n_low: f64,
    /// Default 0.97.
    pub n_high: f64,
    /// Default 0.9 (Eq. 19).
    pub f_ratio: f64,
}

impl SurfaceDetector for Asymmetry {
    #[inline]
    fn is_surface(&self, n: f64, f_abs: f64) -> bool {
        n < self.n_low * self.n0 || (n < self.n_high * self.n0 && f_abs > self.f_ratio * self.f0)
    }
}
