//! What the solver thread needs to compare the MPS with the linear model: the linear outputs
//! by stamp ([`History`], written by the linear thread, read by the solver thread through
//! [`LinearShared`]) and the rms of their differences over the last [`WINDOW_S`] seconds of
//! MPS output stamps ([`Compare`], on the solver thread). The MPS lags (seconds at dx 0.02 on
//! two cores), so the history reaches back [`History::SPAN_S`] seconds.

use std::collections::VecDeque;
use std::sync::atomic::AtomicU64;
use std::sync::Mutex;

/// s of MPS output stamps that the rms differences in `/diagnostics` cover.
pub(crate) const WINDOW_S: f64 = 10.0;

/// The compared values, in this order: the first probe's interface elevations (m, free
/// surface first), then F_x, F_z (N) and M_y (N·m) as published (times the breadth).
pub(crate) type Values = Vec<f64>;

/// What the history holds at a stamp.
#[derive(Debug, PartialEq)]
pub(crate) enum Lookup {
    /// interpolated linearly between the two entries around the stamp
    Found(Values),
    /// not yet: the linear thread has not reached this stamp (or this epoch) yet
    Later,
    /// never: older than the history, from an earlier epoch, or the model is off
    Gone,
}

/// The linear outputs of one epoch (an input time line; a reset of the inputs starts the
/// next), by stamp in seconds since the node's time base, increasing.
#[derive(Debug)]
pub(crate) struct History {
    epoch: u64,
    enabled: bool,
    entries: VecDeque<(f64, Values)>,
}

impl History {
    /// s of stamps kept: more than the MPS lag of a run of minutes at dx 0.02.
    pub(crate) const SPAN_S: f64 = 120.0;
    /// entries kept at most (120 s of 500 Hz input).
    pub(crate) const CAP: usize = 60_000;
    /// s, the closest stamps kept: the comparison interpolates to the MPS's output stamps (tens
    /// of Hz), so input faster than 1 kHz adds nothing but memory (a 10 kHz burst of 5 s
    /// filled the history to its cap, 6 MB, for the next 120 s; soak, 2026-12-18).
    pub(crate) const MIN_SPACING_S: f64 = 1e-3;

    pub(crate) fn new(enabled: bool) -> Self {
        Self {
            epoch: 0,
            enabled,
            entries: VecDeque::new(),
        }
    }

    /// A new input time line (after a reset of the inputs): forgets the old one.
    pub(crate) fn restart(&mut self, epoch: u64) {
        self.epoch = epoch;
        self.entries.clear();
    }

    /// The model switched on or off (`linear.enabled`); off forgets everything.
    pub(crate) fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
        if !on {
            self.entries.clear();
        }
    }

    /// Adds the outputs at stamp `t`; a stamp not after the newest is ignored (the time line
    /// only goes back through [`History::restart`]), and so is one within
    /// [`History::MIN_SPACING_S`] of it.
    pub(crate) fn push(&mut self, t: f64, v: Values) {
        if self
            .entries
            .back()
            .is_some_and(|(last, _)| t < *last + Self::MIN_SPACING_S)
        {
            return;
        }
        self.entries.push_back((t, v));
        while self.entries.len() > Self::CAP || self.entries.front().is_some_and(|(t0, _)| *t0 < t - Self::SPAN_S) {
            self.entries.pop_front();
        }
        // drained to a quarter of its capacity (a burst of input aged out): give the rest back
        if self.entries.capacity() > 4 * self.entries.len().max(1024) {
            self.entries.shrink_to(2 * self.entries.len().max(1024));
        }
    }

    /// The outputs at stamp `t` of epoch `epoch` (the asker's count of input resets).
    pub(crate) fn at(&self, epoch: u64, t: f64) -> Lookup {
        if !self.enabled || epoch < self.epoch {
            return Lookup::Gone;
        }
        if epoch > self.epoch {
            return Lookup::Later;
        }
        let (Some((first, _)), Some((last, lv))) = (self.entries.front(), self.entries.back()) else {
            return Lookup::Later;
        };
        // the solver's clipped steps land within 1e-9 s of a sample stamp, either side
        const EPS: f64 = 1e-6;
        if t < *first - EPS {
            return Lookup::Gone;
        }
        if t > *last + EPS {
            return Lookup::Later;
        }
        // clamp first: with one entry, a t just below it (within EPS) is that entry
        let t = t.max(*first);
        if t >= *last {
            return Lookup::Found(lv.clone());
        }
        // first <= t < last, so 1 <= k <= len − 1; clamped all the same (stamps out of order
        // must not take the solver thread down)
        let k = self
            .entries
            .partition_point(|(s, _)| *s <= t)
            .clamp(1, self.entries.len() - 1);
        let ((ta, a), (tb, b)) = (&self.entries[k - 1], &self.entries[k]);
        let s = (t - ta) / (tb - ta);
        Lookup::Found(a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect())
    }

    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }
}

/// What the linear thread shares with the solver thread.
pub(crate) struct LinearShared {
    pub history: Mutex<History>,
    /// linear heights/loads message pairs published
    pub published: AtomicU64,
    /// linear outputs dropped because a value was not finite
    pub nonfinite: AtomicU64,
    /// why the model is not running although `linear.enabled` is true (a failed rebuild)
    pub error: Mutex<Option<String>>,
}

impl LinearShared {
    pub(crate) fn new(enabled: bool) -> Self {
        Self {
            history: Mutex::new(History::new(enabled)),
            published: 0.into(),
            nonfinite: 0.into(),
            error: Mutex::new(None),
        }
    }
}

/// The solver thread's side: MPS outputs waiting for their linear counterpart, and the
/// differences (linear − MPS) of the last [`WINDOW_S`] seconds of MPS stamps.
#[derive(Default)]
pub(crate) struct Compare {
    pending: VecDeque<(u64, f64, Values)>,
    diffs: VecDeque<(f64, Values)>,
    diffs_epoch: u64,
    /// MPS outputs that found no linear output (older than the history, another epoch, off)
    pub missed: u64,
}

impl Compare {
    /// MPS outputs held at most while the linear thread catches up (it is normally ahead).
    const PENDING: usize = 64;

    /// The MPS output `mps` at stamp `t` of input epoch `epoch`: compared now, or as soon as
    /// the history reaches it (retried at each later call). A NaN value (an interface the
    /// MPS probe did not find, non-finite loads) is left out of its component's rms.
    pub(crate) fn add(&mut self, history: &Mutex<History>, epoch: u64, t: f64, mps: Values) {
        self.pending.push_back((epoch, t, mps));
        if self.pending.len() > Self::PENDING {
            self.pending.pop_front();
            self.missed += 1;
        }
        let h = history.lock().unwrap_or_else(|e| e.into_inner());
        let mut keep = VecDeque::with_capacity(self.pending.len());
        for (e, t, m) in self.pending.drain(..) {
            match h.at(e, t) {
                Lookup::Found(lin) if lin.len() == m.len() => {
                    // a new input time line starts a new window
                    if e != self.diffs_epoch {
                        self.diffs.clear();
                        self.diffs_epoch = e;
                    }
                    self.diffs
                        .push_back((t, lin.iter().zip(&m).map(|(l, m)| l - m).collect()));
                }
                Lookup::Later => keep.push_back((e, t, m)),
                _ => self.missed += 1,
            }
        }
        drop(h);
        self.pending = keep;
        if let Some(&(newest, _)) = self.diffs.back() {
            while self.diffs.front().is_some_and(|(t, _)| *t <= newest - WINDOW_S) {
                self.diffs.pop_front();
            }
        }
    }

    /// The MPS skipped ahead to the newest input (`output.max_lag`): its outputs before and
    /// after the skip are not one trajectory, so no window spans a skip. The window starts
    /// again; outputs still waiting for the linear thread are dropped, counted in `missed`.
    pub(crate) fn cut(&mut self) {
        self.missed += self.pending.len() as u64;
        self.pending.clear();
        self.diffs.clear();
    }

    /// The rms of each component over the window (NaN where it has no finite difference) and
    /// the number of MPS outputs compared.
    pub(crate) fn rms(&self) -> (Vec<f64>, usize) {
        let n = self.diffs.front().map_or(0, |(_, d)| d.len());
        let mut sum = vec![0.0; n];
        let mut count = vec![0usize; n];
        for (_, d) in &self.diffs {
            for (k, v) in d.iter().enumerate().take(n) {
                if v.is_finite() {
                    sum[k] += v * v;
                    count[k] += 1;
                }
            }
        }
        let rms = sum
            .iter()
            .zip(&count)
            .map(|(s, &c)| if c > 0 { (s / c as f64).sqrt() } else { f64::NAN })
            .collect();
        (rms, self.diffs.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: one entry and a stamp just below it (within the 1e-6 s slack) indexed past
    /// the end and took the solver thread down (seen after `linear.enabled` off and on).
    #[test]
    fn a_single_entry_answers_a_stamp_just_below_it() {
        let mut h = History::new(true);
        h.push(2.0, vec![1.0, 2.0]);
        assert_eq!(h.at(0, 2.0 - 1e-7), Lookup::Found(vec![1.0, 2.0]));
        assert_eq!(h.at(0, 2.0 + 1e-7), Lookup::Found(vec![1.0, 2.0]));
        assert_eq!(h.at(0, 1.99), Lookup::Gone);
    }

    #[test]
    fn the_history_interpolates_by_stamp_and_knows_what_is_not_there_yet() {
        let mut h = History::new(true);
        h.push(1.0, vec![0.0, 10.0]);
        h.push(1.01, vec![1.0, 20.0]);
        h.push(1.01, vec![5.0, 5.0]); // not after the newest: ignored
        h.push(1.02, vec![3.0, 20.0]);
        assert_eq!(h.at(0, 1.0), Lookup::Found(vec![0.0, 10.0]));
        let Lookup::Found(v) = h.at(0, 1.005) else { panic!() };
        assert!((v[0] - 0.5).abs() < 1e-12 && (v[1] - 15.0).abs() < 1e-9, "{v:?}");
        let Lookup::Found(v) = h.at(0, 1.0175) else { panic!() };
        assert!((v[0] - 2.5).abs() < 1e-9, "{v:?}");
        assert_eq!(h.at(0, 1.02), Lookup::Found(vec![3.0, 20.0]));
        // a solver step lands within 1e-9 s of a stamp, either side
        assert_eq!(h.at(0, 1.02 + 1e-9), Lookup::Found(vec![3.0, 20.0]));
        assert_eq!(h.at(0, 1.0 - 1e-9), Lookup::Found(vec![0.0, 10.0]));
        assert_eq!(h.at(0, 0.99), Lookup::Gone);
        assert_eq!(h.at(0, 1.03), Lookup::Later);
        // the asker is in a later epoch than the history: wait; an earlier one: never
        assert_eq!(h.at(1, 1.01), Lookup::Later);
        h.restart(1);
        assert_eq!(h.at(0, 1.01), Lookup::Gone);
        assert_eq!(h.at(1, 1.01), Lookup::Later);
        h.push(0.5, vec![0.0, 0.0]);
        assert_eq!(h.at(1, 0.5), Lookup::Found(vec![0.0, 0.0]));
        h.set_enabled(false);
        assert_eq!((h.at(1, 0.5), h.len()), (Lookup::Gone, 0));
    }

    #[test]
    fn the_history_keeps_its_span() {
        let mut h = History::new(true);
        for k in 0..=13_000 {
            h.push(k as f64 * 0.01, vec![k as f64]);
        }
        // 130 s of 100 Hz stamps: the first 10 s are gone
        assert_eq!(h.at(0, 9.99), Lookup::Gone);
        assert_eq!(h.at(0, 10.0), Lookup::Found(vec![1000.0]));
        assert_eq!(h.len(), 12_001);
    }

    /// A 5 s burst of 10 kHz input is kept at 1 kHz; once it has aged out, the capacity goes
    /// back (soak, 2026-12-18: 2 MB of deque held for the rest of the run).
    #[test]
    fn a_burst_that_aged_out_gives_its_capacity_back() {
        let mut h = History::new(true);
        let mut t = 0.0;
        for _ in 0..50_000 {
            t += 1e-4;
            h.push(t, vec![t]);
        }
        // kept at 1 kHz at most
        assert!((4_500..=5_000).contains(&h.len()), "{}", h.len());
        for _ in 0..13_000 {
            t += 0.01;
            h.push(t, vec![t]);
        }
        // 120 s of 100 Hz stamps (the boundary one in or out with the summed stamps' rounding)
        assert!((12_000..=12_001).contains(&h.len()), "{}", h.len());
        assert!(h.entries.capacity() <= 4 * 12_001, "{}", h.entries.capacity());
        assert!(matches!(h.at(0, t - 60.0), Lookup::Found(_)));
    }

    #[test]
    fn rms_over_the_window_with_pending_outputs_and_gaps() {
        let h = Mutex::new(History::new(true));
        let mut c = Compare::default();
        // an MPS output before the linear thread got there waits for it
        c.add(&h, 0, 0.05, vec![1.0, 0.0]);
        assert_eq!(c.rms().1, 0);
        {
            let mut g = h.lock().unwrap();
            for k in 0..=2000 {
                let t = k as f64 * 0.01;
                g.push(t, vec![1.0 + 0.003, 100.0 * t]);
            }
        }
        // linear − MPS: 3 mm on the elevation; on the load 100 t − (100 t − 2) = 2 for t ≤ 10,
        // 4 after; one output without a load (NaN) counts for the elevation only
        for k in 1..=200 {
            let t = k as f64 * 0.1;
            let load = if k == 50 {
                f64::NAN
            } else {
                100.0 * t - if t <= 10.0 { 2.0 } else { 4.0 }
            };
            c.add(&h, 0, t, vec![1.0, load]);
        }
        let (rms, n) = c.rms();
        // the window is (10, 20]: 100 outputs (the pending one at 0.05 s was compared, then left it)
        assert_eq!(n, 100);
        assert!((rms[0] - 0.003).abs() < 1e-12, "{rms:?}");
        assert!((rms[1] - 4.0).abs() < 1e-9, "{rms:?}");
        assert_eq!(c.missed, 0);
        // an output older than the history is missed; a component never finite is NaN
        c.add(&h, 0, -1.0, vec![1.0, 0.0]);
        assert_eq!(c.missed, 1);
        let h2 = Mutex::new(History::new(true));
        h2.lock().unwrap().push(0.0, vec![0.0, 0.0]);
        h2.lock().unwrap().push(1.0, vec![0.0, 0.0]);
        let mut c2 = Compare::default();
        c2.add(&h2, 0, 0.5, vec![0.1, f64::NAN]);
        let (rms, n) = c2.rms();
        assert_eq!(n, 1);
        assert!((rms[0] - 0.1).abs() < 1e-15 && rms[1].is_nan(), "{rms:?}");
        // more pending outputs than it holds: the oldest are missed
        let mut c3 = Compare::default();
        for k in 0..70 {
            c3.add(&h2, 0, 2.0 + k as f64, vec![0.0, 0.0]);
        }
        assert_eq!(c3.missed, 6);
    }
}
