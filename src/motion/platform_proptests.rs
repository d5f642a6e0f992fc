//! Property tests of the platform input path (`super`): any sequence of pose, twist, odometry
//! and IMU samples, with NaN and Inf in any field, zero, near-zero and non-unit quaternions,
//! stamps going back, repeated, far ahead, huge gaps, huge values and accelerations at the
//! clamps, and live changes of the filter and bounds. The generators are shared with the node's
//! loop-level property tests (`ros/input_path_proptests.rs`).

use super::*;
use crate::modes::forced::Drive;
use proptest::collection::vec;
use proptest::prelude::*;

/// A value a broken or hostile publisher may put in any field.
pub(crate) fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(1e300),
        Just(-1e300),
        Just(1e154),
        Just(-1e154),
        Just(1e-300),
        Just(0.0),
    ]
}

/// A vector of plain values within ±`scale`, now and then with one wild component.
fn vec3(scale: f64) -> impl Strategy<Value = V3> {
    let plain = [-scale..scale, -scale..scale, -scale..scale];
    prop_oneof![
        8 => plain.clone(),
        1 => (plain, 0..3usize, wild()).prop_map(|(mut v, i, x)| {
            v[i] = x;
            v
        }),
    ]
}

/// Unit quaternions, and the ones a pose must not be taken with (or only normalised).
fn quat() -> impl Strategy<Value = [f64; 4]> {
    let unit = [-0.5..0.5, -0.5..0.5, -3.2..3.2f64].prop_map(rpy_to_quat);
    prop_oneof![
        16 => unit.clone(),
        1 => Just([0.0; 4]),
        // near zero: below and above the 1e-9 norm test, both far from unit
        1 => (1e-12..1e-6f64).prop_map(|s| [0.0, 0.0, 0.0, s]),
        // |q| within and outside the 1e-2 tolerance
        2 => (unit.clone(), 0.97..1.03f64).prop_map(|(q, s)| q.map(|c| c * s)),
        1 => (unit, 0..4usize, wild()).prop_map(|(mut q, i, x)| {
            q[i] = x;
            q
        }),
    ]
}

/// How a sample's stamp follows the previous one of the stream.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Step {
    /// the next sample of a 30–1000 Hz stream
    Next(f64),
    /// 1 ns later
    Tiny,
    /// the same stamp again
    Same,
    /// back by 0–3 s (on both sides of a restart threshold)
    Back(f64),
    /// forward by 0–5 s (on both sides of a gap bound)
    Gap(f64),
    /// 10⁹ s ahead (a stamp in the far future)
    Future,
    /// any value, NaN and Inf included (that sample only)
    Bad(f64),
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        24 => (1e-3..0.033f64).prop_map(Step::Next),
        1 => Just(Step::Tiny),
        2 => Just(Step::Same),
        2 => (0.0..3.0f64).prop_map(Step::Back),
        1 => (0.0..5.0f64).prop_map(Step::Gap),
        1 => Just(Step::Future),
        1 => wild().prop_map(Step::Bad),
    ]
}

/// One input event of a stream.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Input {
    Pose {
        p: V3,
        q: [f64; 4],
    },
    Twist {
        v: V3,
        w: V3,
    },
    Odometry {
        p: V3,
        q: [f64; 4],
        v: V3,
        w: V3,
    },
    Imu {
        f: V3,
    },
    /// an IMU specific force of `ratio` times the IMU bound (max linear acceleration + g)
    ImuAtBound {
        dir: V3,
        ratio: f64,
    },
    /// a live change of the filter cutoff and the acceleration bounds (validated ranges)
    Filter {
        cutoff: f64,
        lin: f64,
        ang: f64,
    },
}

fn bound() -> impl Strategy<Value = f64> {
    prop_oneof![Just(1e-3), 0.1..100.0f64, Just(1e4)]
}

fn input() -> impl Strategy<Value = Input> {
    // positions within 1 cm or 1 m of the origin: smooth motion, and violent accelerations
    let p = prop_oneof![vec3(0.01), vec3(1.0)];
    prop_oneof![
        5 => (p.clone(), quat()).prop_map(|(p, q)| Input::Pose { p, q }),
        3 => (vec3(2.0), vec3(1.0)).prop_map(|(v, w)| Input::Twist { v, w }),
        2 => (p, quat(), vec3(2.0), vec3(1.0)).prop_map(|(p, q, v, w)| Input::Odometry { p, q, v, w }),
        2 => vec3(20.0).prop_map(|f| Input::Imu { f: [f[0], f[1], f[2] + 9.81] }),
        1 => ([-1.0..1.0, -1.0..1.0, 0.1..1.0f64], prop_oneof![0.999..0.999_999_9f64, 1.000_000_1..1.001f64])
            .prop_map(|(dir, ratio)| Input::ImuAtBound { dir, ratio }),
        1 => (prop_oneof![Just(0.0), 0.1..100.0f64], bound(), bound())
            .prop_map(|(cutoff, lin, ang)| Input::Filter { cutoff, lin, ang }),
    ]
}

/// One event of a stream: how the stamp moves, what comes.
pub(crate) fn op() -> impl Strategy<Value = (Step, Input)> {
    (step(), input())
}

/// A stream of `len` events.
pub(crate) fn stream(len: std::ops::Range<usize>) -> impl Strategy<Value = Vec<(Step, Input)>> {
    vec(op(), len)
}

/// Platform settings within the node's validated ranges (`NodeParams::validate`).
pub(crate) fn platform_config() -> impl Strategy<Value = PlatformConfig> {
    (
        [-1.0..1.0, -1.0..1.0, -1.0..1.0f64],
        [-3.2..3.2, -1.5..1.5, -3.2..3.2f64],
        prop_oneof![Just(0.0), 0.1..100.0f64],
        any::<bool>(),
        prop_oneof![Just(0.0), Just(0.02), Just(10.0)],
        bound(),
        bound(),
        prop_oneof![Just(0.05), Just(1.0), Just(1e6)],
        prop_oneof![Just(0.0), Just(1.0), Just(1e6)],
        prop_oneof![Just(2usize), Just(200_000)],
    )
        .prop_map(
            |(mount_xyz, mount_rpy, cutoff_hz, twist_in_body, twist_tolerance, lin, ang, max_gap, rt, n)| {
                PlatformConfig {
                    mount_xyz,
                    mount_rpy,
                    gravity: 9.81,
                    cutoff_hz,
                    twist_in_body,
                    twist_tolerance,
                    max_linear_acceleration: lin,
                    max_angular_acceleration: ang,
                    max_gap,
                    restart_threshold: rt,
                    max_samples: n,
                }
            },
        )
}

/// What the stream hands on: a sample, or a live change of the filter and bounds.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Item {
    Sample(Sample),
    Filter { cutoff: f64, lin: f64, ang: f64 },
}

/// Turns a generated stream into samples: stamps follow `Step`s from a running stream time,
/// IMU forces at the bound use the bound in force when they are sent.
pub(crate) struct Stamper {
    pub cur: f64,
    pub lin: f64,
    pub gravity: f64,
}

impl Stamper {
    pub(crate) fn new(cfg: &PlatformConfig, t0: f64) -> Self {
        Self {
            cur: t0,
            lin: cfg.max_linear_acceleration,
            gravity: cfg.gravity,
        }
    }

    pub(crate) fn item(&mut self, (step, input): (Step, Input)) -> Item {
        let t = match step {
            Step::Next(d) => self.cur + d,
            Step::Tiny => self.cur + 1e-9,
            Step::Same => self.cur,
            Step::Back(d) => self.cur - d,
            Step::Gap(d) => self.cur + d,
            Step::Future => self.cur + 1e9,
            Step::Bad(x) => x,
        };
        // a bad stamp is one sample's: the stream goes on from its own time
        if t.is_finite() && !matches!(step, Step::Bad(_)) {
            self.cur = t;
        }
        Item::Sample(match input {
            Input::Pose { p, q } => Sample::Pose { t, p, q },
            Input::Twist { v, w } => Sample::Twist { t, v, w },
            Input::Odometry { p, q, v, w } => Sample::Odometry { t, p, q, v, w },
            Input::Imu { f } => Sample::Imu { t, f },
            Input::ImuAtBound { dir, ratio } => Sample::Imu {
                t,
                f: scale(dir, ratio * (self.lin + self.gravity) / norm(dir)),
            },
            Input::Filter { cutoff, lin, ang } => {
                self.lin = lin;
                return Item::Filter { cutoff, lin, ang };
            }
        })
    }
}

fn all_finite(s: &Sample) -> bool {
    let f = |a: &[f64]| a.iter().all(|v| v.is_finite());
    match *s {
        Sample::Pose { t, p, q } => f(&[t]) && f(&p) && f(&q),
        Sample::Twist { t, v, w } => f(&[t]) && f(&v) && f(&w),
        Sample::Odometry { t, p, q, v, w } => f(&[t]) && f(&p) && f(&q) && f(&v) && f(&w),
        Sample::Imu { t, f: a } => f(&[t]) && f(&a),
    }
}

pub(crate) fn finite_kinematics(k: &Kinematics) -> bool {
    [k.g[0], k.g[1], k.a_o[0], k.a_o[1], k.omega, k.alpha]
        .iter()
        .all(|v| v.is_finite())
}

/// What the solver and the linear model get from `pm` at any time is finite: the kinematics,
/// the linear model's drive, and the body force the solver makes of them anywhere in a 1 m
/// tank at particle speeds up to the solver's divergence speed (20 m/s).
pub(crate) fn check_drive(pm: &PlatformMotion) -> Result<(), TestCaseError> {
    let mut times = vec![0.0];
    if let (Some(a), Some(b)) = (pm.oldest_time(), pm.newest_time()) {
        times.extend([a - 1.0, a, a + 0.5 * (b - a), b, b + 1.0]);
        let n = pm.history.len();
        if n >= 2 {
            let (c, d) = (pm.history[n - 2].t, pm.history[n - 1].t);
            times.extend([c + 0.25 * (d - c), c + 0.5 * (d - c)]);
        }
    }
    for t in times {
        let k = pm.kinematics_at(t);
        prop_assert!(finite_kinematics(&k), "t {t}: {k:?}");
        let d = Drive::from_kinematics(&k, pm.cfg.gravity).as_array();
        prop_assert!(d.iter().all(|v| v.is_finite()), "t {t}: drive {d:?}");
        for (x, z, u, w) in [
            (1.0, 1.0, 20.0, 20.0),
            (-1.0, 1.0, -20.0, 20.0),
            (1.0, -1.0, 20.0, -20.0),
        ] {
            let f = k.force(x, z, u, w);
            prop_assert!(f[0].is_finite() && f[1].is_finite(), "t {t}: force {f:?} of {k:?}");
        }
    }
    Ok(())
}

/// Pushes `s` and checks what the push did, whatever the sample:
/// - at most one `Rejected` event, and then no other event and no change of state at all (a
///   rejected sample is dropped whole: it cannot act later either);
/// - a sample with a NaN or Inf anywhere is rejected;
/// - a pose (or odometry) is either accepted (counted, the newest stamp) or rejected, never
///   both nor neither; twist and IMU samples never add a stamp;
/// - the accepted stamps increase, but for a `Reset`, which comes exactly when the stamp jumps
///   back by more than the restart threshold or forward by more than the gap bound;
/// - every event has a reason;
/// - an accepted pose's kinematics are within the bounds in force (acceleration clamps, |g|), and the
///   drive is finite at any time (`check_drive`).
pub(crate) fn push_checked(pm: &mut PlatformMotion, s: Sample) -> Result<Vec<Event>, TestCaseError> {
    let before = format!("{pm:?}");
    let (accepted, newest) = (pm.accepted, pm.newest_time());
    let ev = pm.push(s);
    let rejected = ev.iter().filter(|e| matches!(e, Event::Rejected(_))).count();
    prop_assert!(rejected <= 1, "{ev:?}");
    for e in &ev {
        prop_assert!(!e.reason().trim().is_empty(), "{ev:?}");
    }
    if rejected == 1 {
        prop_assert_eq!(ev.len(), 1, "{:?}", ev);
        prop_assert_eq!(format!("{pm:?}"), before, "a rejected sample {:?} changed the state", s);
    }
    if !all_finite(&s) {
        prop_assert_eq!(rejected, 1, "{:?} taken: {:?}", s, ev);
    }
    let reset = ev.iter().any(|e| matches!(e, Event::Reset(_)));
    match s {
        Sample::Pose { t, .. } | Sample::Odometry { t, .. } => {
            prop_assert_eq!(pm.accepted, accepted + (rejected == 0) as u64);
            if rejected == 0 {
                prop_assert_eq!(pm.newest_time(), Some(t));
                if let Some(t0) = newest {
                    let jump = t - t0 > pm.cfg.max_gap || t0 - t > pm.cfg.restart_threshold;
                    prop_assert_eq!(reset, jump, "{} after {}: {:?}", t, t0, ev);
                    if !reset {
                        prop_assert!(t > t0, "{t} accepted after {t0}");
                    }
                } else {
                    prop_assert!(!reset, "{ev:?}");
                }
                if reset {
                    prop_assert_eq!(pm.oldest_time(), Some(t));
                }
            }
        }
        Sample::Twist { .. } | Sample::Imu { .. } => {
            prop_assert_eq!(pm.accepted, accepted);
            prop_assert_eq!(pm.newest_time(), newest);
            prop_assert!(ev.iter().all(|e| matches!(e, Event::Rejected(_))), "{ev:?}");
        }
    }
    // the new stamp's kinematics (older ones keep the bounds of their time)
    if let (Some(t), true) = (pm.newest_time(), pm.accepted > accepted) {
        let k = pm.kinematics_at(t);
        let c = &pm.cfg;
        let a = k.a_o[0].hypot(k.a_o[1]);
        prop_assert!(
            a <= c.max_linear_acceleration * (1.0 + 1e-12),
            "|a_O| {a} > {}",
            c.max_linear_acceleration
        );
        prop_assert!(k.alpha.abs() <= c.max_angular_acceleration * (1.0 + 1e-12), "{k:?}");
        let g = k.g[0].hypot(k.g[1]).hypot(pm.out_of_plane_at(t).gravity);
        prop_assert!((g - c.gravity).abs() < 1e-12 * c.gravity, "|g| {g}");
    }
    check_drive(pm)?;
    Ok(ev)
}

/// An IMU sample is judged against the bound in force: within it (by 1e-7 relative) it is kept,
/// beyond it rejected.
fn check_imu_bound(ev: &[Event], s: &Sample, pm: &PlatformMotion) -> Result<(), TestCaseError> {
    if let Sample::Imu { t, f } = *s {
        let bound = pm.cfg.max_linear_acceleration + pm.cfg.gravity;
        let r = norm(f) / bound;
        if t.is_finite() && (r - 1.0).abs() > 1e-8 && (r - 1.0).abs() < 1e-2 {
            prop_assert_eq!(ev.is_empty(), r < 1.0, "|f|/bound {}: {:?}", r, ev);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, ..ProptestConfig::default() })]

    /// Any stream: no panic, every sample accounted for by `push_checked`, the drive finite.
    #[test]
    fn any_stream_is_accounted_for_and_gives_a_finite_bounded_drive(
        cfg in platform_config(),
        t0 in prop_oneof![Just(0.0), -1e9..1e9f64],
        ops in stream(1..150),
    ) {
        let mut pm = PlatformMotion::new(cfg.clone());
        let mut st = Stamper::new(&cfg, t0);
        check_drive(&pm)?;
        for op in ops {
            match st.item(op) {
                Item::Sample(s) => {
                    let ev = push_checked(&mut pm, s)?;
                    check_imu_bound(&ev, &s, &pm)?;
                }
                Item::Filter { cutoff, lin, ang } => {
                    pm.set_filter(cutoff, lin, ang);
                    check_drive(&pm)?;
                }
            }
        }
    }

    /// Accelerations just inside the clamps pass unchanged (no event) and just outside are
    /// clamped to them exactly (one `Clamped` event each): a platform at rest, then a twist
    /// and pose whose velocity changes by `ratio` × bound × dt (no filter, upright, no mount
    /// offset, so the raw difference is the tank acceleration).
    #[test]
    fn accelerations_inside_the_clamps_pass_and_outside_are_clamped_to_them(
        lin in bound(),
        ang in bound(),
        rl in prop_oneof![0.5..0.999_999f64, 1.000_001..2.0f64],
        ra in prop_oneof![0.5..0.999_999f64, 1.000_001..2.0f64],
        dt in 1e-3..0.05f64,
        dir in 0..3usize,
    ) {
        let cfg = PlatformConfig {
            cutoff_hz: 0.0,
            twist_in_body: false,
            max_linear_acceleration: lin,
            max_angular_acceleration: ang,
            ..Default::default()
        };
        let mut pm = PlatformMotion::new(cfg);
        let id = [0.0, 0.0, 0.0, 1.0];
        pm.push(Sample::Twist { t: 0.0, v: [0.0; 3], w: [0.0; 3] });
        let first = pm.push(Sample::Pose { t: 0.0, p: [0.0; 3], q: id });
        prop_assert!(first.is_empty(), "{first:?}");
        let mut v = [0.0; 3];
        v[[0, 2, 0][dir]] = rl * lin * dt;
        // ω about the section normal (tank y): the α the section feels
        let w = [0.0, ra * ang * dt, 0.0];
        pm.push(Sample::Twist { t: dt, v, w });
        let ev = pm.push(Sample::Pose { t: dt, p: [0.0; 3], q: id });
        let clamped = |pat: &str| ev.iter().filter(|e| matches!(e, Event::Clamped(r) if r.contains(pat))).count();
        prop_assert_eq!(ev.len(), (rl > 1.0) as usize + (ra > 1.0) as usize, "{:?}", ev);
        prop_assert_eq!(clamped("max_linear"), (rl > 1.0) as usize);
        prop_assert_eq!(clamped("max_angular"), (ra > 1.0) as usize);
        let k = pm.kinematics_at(dt);
        let a = k.a_o[0].hypot(k.a_o[1]);
        prop_assert!((a - rl.min(1.0) * lin).abs() <= 1e-9 * lin, "{a} vs {rl} × {lin}");
        prop_assert!((k.alpha.abs() - ra.min(1.0) * ang).abs() <= 1e-9 * ang, "{} vs {ra} × {ang}", k.alpha);
    }
}

/// Regression: velocities beyond f64's range (a position of 1e300 m differenced, a twist of
/// 1e154 rad/s, an IMU at a huge angular velocity) used to reach the solver as NaN: the infinite
/// acceleration was "clamped" by inf × 0. Such a pose is now rejected, whole, with a reason.
#[test]
fn overflowing_velocities_are_rejected_not_handed_on_as_nan() {
    let id = [0.0, 0.0, 0.0, 1.0];
    let mut pm = PlatformMotion::new(PlatformConfig::default());
    assert!(pm
        .push(Sample::Pose {
            t: 0.0,
            p: [0.0; 3],
            q: id
        })
        .is_empty());
    let ev = pm.push(Sample::Pose {
        t: 0.01,
        p: [f64::MAX, 0.0, 0.0],
        q: id,
    });
    assert!(matches!(&ev[..], [Event::Rejected(r)] if r.contains("range")), "{ev:?}");
    assert!(finite_kinematics(&pm.kinematics_at(0.01)));
    assert_eq!(pm.newest_time(), Some(0.0));
    // a twist whose ω squared overflows, with the tank off the platform origin
    let mut pm = PlatformMotion::new(PlatformConfig {
        mount_xyz: [0.5, 0.0, 0.0],
        ..Default::default()
    });
    pm.push(Sample::Twist {
        t: 0.0,
        v: [0.0; 3],
        w: [0.0, 1e200, 0.0],
    });
    let ev = pm.push(Sample::Pose {
        t: 0.0,
        p: [0.0; 3],
        q: id,
    });
    assert!(matches!(&ev[..], [Event::Rejected(_)]), "{ev:?}");
    assert_eq!((pm.accepted, pm.newest_time()), (0, None));
    // the stream recovers: the next plain pose after the twist is gone is accepted
    assert!(pm
        .push(Sample::Twist {
            t: 0.01,
            v: [0.0; 3],
            w: [0.0; 3]
        })
        .is_empty());
    assert!(pm
        .push(Sample::Pose {
            t: 0.01,
            p: [0.0; 3],
            q: id
        })
        .is_empty());
}

/// Regression: an odometry sample whose pose was rejected kept its twist (which the next pose
/// within `twist_tolerance` then used), and a NaN in its twist was dropped without a reason
/// while the pose was taken. Both are now a rejection of the whole sample.
#[test]
fn a_rejected_odometry_sample_leaves_no_trace() {
    let id = [0.0, 0.0, 0.0, 1.0];
    let mut pm = PlatformMotion::new(PlatformConfig::default());
    let odom = |t: f64, q: [f64; 4], v: V3| Sample::Odometry {
        t,
        p: [0.0; 3],
        q,
        v,
        w: [0.0; 3],
    };
    assert!(pm.push(odom(0.0, id, [0.0; 3])).is_empty());
    // zero quaternion with a 1 m/s twist: rejected, and the next pose must not see 1 m/s
    assert!(matches!(&pm.push(odom(0.01, [0.0; 4], [1.0, 0.0, 0.0]))[..], [Event::Rejected(r)] if r.contains("zero")));
    assert!(pm
        .push(Sample::Pose {
            t: 0.01,
            p: [0.0; 3],
            q: id
        })
        .is_empty());
    assert_eq!(pm.last.map(|l| l.v_tank), Some([0.0; 3]));
    let ev = pm.push(odom(0.02, id, [f64::NAN, 0.0, 0.0]));
    assert!(matches!(&ev[..], [Event::Rejected(r)] if r.contains("twist")), "{ev:?}");
    assert_eq!((pm.accepted, pm.newest_time()), (2, Some(0.01)));
}
