//! Pose/twist pairing on the I/O thread: DDS delivers `platform/pose` and `platform/twist`
//! independently, and the platform model wants the twist of a stamp before its pose.

use crate::motion::platform::Sample;
use std::time::{Duration, Instant};

/// Hands poses and twists to the solver so that each pose comes after the twist of its stamp,
/// whatever their arrival timing (DDS delivers the two topics independently): the two streams
/// are merged by stamp (each keeps its arrival order, so bad stamps stay visible), and a pose
/// whose twist has not arrived yet waits for it, for the next pose, or for
/// [`Pairing::MAX_WAIT`] of wall time. Before any twist has come, only the first
/// [`Pairing::STARTUP_POSES`] poses wait (so a pose-only source gains no latency after that).
/// Why: players (replay.py, `ros2 bag play`) send the pose of a stamp just before its twist, so
/// without this the I/O loop's timing decided whether a pose met its own twist or the previous
/// one (also within `input.twist_tolerance` at 50 Hz), and two replays of one bag could differ.
#[derive(Default)]
pub(crate) struct Pairing {
    pending: Option<(i64, Sample, Instant)>,
    last_twist: Option<i64>,
    poses: usize,
}

impl Pairing {
    const MAX_WAIT: Duration = Duration::from_millis(100);
    const STARTUP_POSES: usize = 10;

    /// Merges one I/O pass's twists and poses, each `(stamp ns, sample)` in arrival order, and
    /// hands `out` the samples in the order the platform model needs them.
    pub(crate) fn feed(&mut self, twists: Vec<(i64, Sample)>, poses: Vec<(i64, Sample)>, out: &mut dyn FnMut(Sample)) {
        let mut tw = twists.into_iter().peekable();
        for (st, pose) in poses {
            while let Some((ts, _)) = tw.peek() {
                if *ts > st {
                    break;
                }
                let (ts, t) = tw.next().expect("peeked");
                self.twist(ts, t, out);
            }
            // a newer pose releases the waiting one
            if let Some((_, p, _)) = self.pending.take() {
                out(p);
            }
            self.poses += 1;
            let wait = match self.last_twist {
                Some(ts) => ts < st,
                None => self.poses <= Self::STARTUP_POSES,
            };
            if wait {
                self.pending = Some((st, pose, Instant::now()));
            } else {
                out(pose)
            }
        }
        for (ts, t) in tw {
            self.twist(ts, t, out);
        }
    }

    fn twist(&mut self, ts: i64, t: Sample, out: &mut dyn FnMut(Sample)) {
        out(t);
        self.last_twist = Some(ts);
        if self.pending.as_ref().is_some_and(|(ps, _, _)| *ps <= ts) {
            if let Some((_, p, _)) = self.pending.take() {
                out(p);
            }
        }
    }

    /// Releases a pose that has waited longer than [`Pairing::MAX_WAIT`] for its twist.
    pub(crate) fn tick(&mut self, out: &mut dyn FnMut(Sample)) {
        if self
            .pending
            .as_ref()
            .is_some_and(|(_, _, w)| w.elapsed() > Self::MAX_WAIT)
        {
            if let Some((_, p, _)) = self.pending.take() {
                out(p);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(t: f64) -> (i64, Sample) {
        (
            (t * 1e9) as i64,
            Sample::Pose {
                t,
                p: [0.0; 3],
                q: [0.0, 0.0, 0.0, 1.0],
            },
        )
    }
    fn twist(t: f64) -> (i64, Sample) {
        (
            (t * 1e9) as i64,
            Sample::Twist {
                t,
                v: [0.0; 3],
                w: [0.0; 3],
            },
        )
    }
    fn kinds(v: &[Sample]) -> String {
        v.iter()
            .map(|s| match s {
                Sample::Pose { t, .. } => format!("p{t}"),
                Sample::Twist { t, .. } => format!("t{t}"),
                _ => "?".into(),
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    #[test]
    fn a_pose_waits_for_the_twist_of_its_stamp_whatever_the_arrival_order() {
        // arrival: pose 1 alone, then twist 1, twist 2 and pose 2 together, then pose 3, twist 3
        let mut a = Pairing::default();
        let mut out = vec![];
        a.feed(vec![], vec![pose(1.0)], &mut |s| out.push(s));
        assert!(out.is_empty());
        a.feed(vec![twist(1.0), twist(2.0)], vec![pose(2.0)], &mut |s| out.push(s));
        a.feed(vec![], vec![pose(3.0)], &mut |s| out.push(s));
        a.feed(vec![twist(3.0)], vec![], &mut |s| out.push(s));
        assert_eq!(kinds(&out), "t1 p1 t2 p2 t3 p3");
        // the same samples arriving one by one in stamp order give the same sequence
        let mut b = Pairing::default();
        let mut out2 = vec![];
        for k in 1..=3 {
            let t = k as f64;
            b.feed(vec![twist(t)], vec![], &mut |s| out2.push(s));
            b.feed(vec![], vec![pose(t)], &mut |s| out2.push(s));
        }
        assert_eq!(kinds(&out2), kinds(&out));
    }

    #[test]
    fn a_stamp_going_back_keeps_its_place() {
        let mut a = Pairing::default();
        let mut out = vec![];
        a.feed(
            vec![twist(1.0), twist(2.0)],
            vec![pose(1.0), pose(2.0), pose(1.5)],
            &mut |s| out.push(s),
        );
        assert_eq!(kinds(&out), "t1 p1 t2 p2 p1.5");
    }
}
