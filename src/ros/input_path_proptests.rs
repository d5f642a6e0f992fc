//! Property tests of the node's input path without DDS, from the messages the I/O thread takes
//! to the drive of the solver thread ([`SolverLoop`]) and of the linear thread
//! ([`LinearLoop`]): random streams of PoseStamped, TwistStamped, Odometry and Imu (NaN and Inf
//! in any field, zero, near-zero and non-unit quaternions, stamps back, repeated, far ahead,
//! huge gaps, malformed stamps, huge accelerations and IMU forces at the bound), `/clock` times,
//! and live changes of the input filter and bounds through the parameter set. Each stream goes
//! through the message conversion (`InputMsg::value` on the shared time base) and the pose/twist
//! [`Pairing`] in I/O passes, then into both loops and into a reference `PlatformMotion` whose
//! every push is checked by `motion::platform::proptests::push_checked`.
//!
//! The case is config/node_test_tilt.yaml (300 particles; the case is built, not stepped: the
//! kinematics a step would get are checked instead).

use super::*;
use crate::motion::platform::proptests::{self as pp, Item, Stamper};
use crate::motion::platform::Sample;
use crate::ros::diagnostics::value;
use crate::ros::inputs::InputMsg;
use crate::ros::linear::LinearLoop;
use crate::ros::pairing::Pairing;
use crate::ros::params::ParamSet;
use crate::ros::NoTap;
use proptest::collection::vec;
use proptest::prelude::*;
use serde_yaml_ng::Value;

/// One event of a node's input: a message, the end of an I/O pass (the pairing hands on what
/// it holds by then), a `/clock` time (s from the stream time), a diagnostics period ending.
#[derive(Clone, Copy, Debug)]
enum Op {
    Msg(pp::Step, pp::Input, Option<Time>),
    Pass,
    Clock(f64),
    Diag,
}

fn ops(len: std::ops::Range<usize>) -> impl Strategy<Value = Vec<Op>> {
    // now and then a raw stamp: any sec, any nanosec (≥ 1e9 included)
    let raw = prop_oneof![8 => Just(None), 1 => (any::<i32>(), any::<u32>()).prop_map(|(sec, nanosec)| Some(Time { sec, nanosec }))];
    vec(
        prop_oneof![
            24 => (pp::op(), raw).prop_map(|((s, i), r)| Op::Msg(s, i, r)),
            4 => Just(Op::Pass),
            1 => (-3.0..3.0f64).prop_map(Op::Clock),
            1 => Just(Op::Diag),
        ],
        len,
    )
}

/// The node's input settings (validated ranges), as parameters over node_test_tilt.yaml.
fn settings() -> impl Strategy<Value = Vec<(&'static str, Value)>> {
    let b = || prop_oneof![Just(1e-3), 0.1..100.0f64, Just(1e4)];
    (
        (prop_oneof![Just(0.0), 0.1..100.0f64], b(), b()),
        (
            prop_oneof![Just(0.05), Just(1.0), Just(1e6)],
            prop_oneof![Just(0.0), Just(1.0), Just(1e6)],
        ),
        (
            prop_oneof![Just(0.0), Just(0.02), Just(10.0)],
            any::<bool>(),
            any::<bool>(),
        ),
        (
            [-1.0..1.0, -1.0..1.0, -1.0..1.0f64],
            [-3.2..3.2, -1.5..1.5, -3.2..3.2f64],
        ),
    )
        .prop_map(|((cut, lin, ang), (gap, rt), (tol, body, imu), (xyz, rpy))| {
            vec![
                ("input.filter_cutoff", Value::from(cut)),
                ("input.max_linear_acceleration", Value::from(lin)),
                ("input.max_angular_acceleration", Value::from(ang)),
                ("input.max_gap", Value::from(gap)),
                ("input.restart_threshold", Value::from(rt)),
                ("input.twist_tolerance", Value::from(tol)),
                ("input.twist_in_body", Value::from(body)),
                ("input.use_imu", Value::from(imu)),
                ("mount.xyz", Value::from(xyz.to_vec())),
                ("mount.rpy", Value::from(rpy.to_vec())),
            ]
        })
}

fn params(settings: &[(&str, Value)]) -> ParamSet {
    let mut p = ParamSet::declare();
    let file = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/node_test_tilt.yaml"));
    p.apply_file(file, "slosh_node").unwrap();
    for (k, v) in settings {
        p.set_initial(k, v).unwrap();
    }
    p
}

/// The ROS message of a sample at `ns` (or at a raw `stamp`), taken as the I/O thread takes it:
/// its stamp (ns) and its sample on the shared time base.
fn taken(s: Sample, ns: i64, raw: Option<Time>, base: &TimeBase) -> (i64, Sample) {
    let header = Header {
        stamp: raw.unwrap_or(Time::from_nanos(ns)),
        frame_id: String::new(),
    };
    let v3 = |a: [f64; 3]| Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    };
    let pose = |p: [f64; 3], q: [f64; 4]| Pose {
        position: Point {
            x: p[0],
            y: p[1],
            z: p[2],
        },
        orientation: Quaternion {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        },
    };
    fn go<M: InputMsg<Value = Sample>>(m: M, base: &TimeBase) -> (i64, Sample) {
        let st = m.stamp_ns();
        (st, m.value(base.relative(st)))
    }
    match s {
        Sample::Pose { p, q, .. } => go(
            PoseStamped {
                header,
                pose: pose(p, q),
            },
            base,
        ),
        Sample::Twist { v, w, .. } => go(
            TwistStamped {
                header,
                twist: Twist {
                    linear: v3(v),
                    angular: v3(w),
                },
            },
            base,
        ),
        Sample::Odometry { p, q, v, w, .. } => {
            let mut m = Odometry {
                header,
                ..Default::default()
            };
            m.pose.pose = pose(p, q);
            m.twist.twist = Twist {
                linear: v3(v),
                angular: v3(w),
            };
            go(m, base)
        }
        Sample::Imu { f, .. } => go(
            Imu {
                header,
                linear_acceleration: v3(f),
                ..Default::default()
            },
            base,
        ),
    }
}

/// Counts of one diagnostics period, from the reference model's events.
#[derive(Default, Debug)]
struct Expected {
    rejected: usize,
    clamped: usize,
    resets: usize,
}

/// Both loops, the reference model and what the checks remember.
struct Rig {
    params: ParamSet,
    sl: SolverLoop,
    lin: LinearLoop,
    reference: PlatformMotion,
    use_imu: bool,
    win: Expected,
    clock: Option<f64>,
    /// the solver's input epoch and newest stamp (s since the base) at the last check
    seen: (u64, Option<f64>),
    /// the newest linear output stamp of the current input epoch (ns)
    linear_stamp: Option<i64>,
    /// samples fed, samples taken (not rejected), rejections the diagnostics reported
    samples: usize,
    taken: usize,
    reported: usize,
}

impl Rig {
    fn new(settings: &[(&str, Value)]) -> Self {
        let params = params(settings);
        let (cfg, np) = params.resolve().unwrap();
        let base = Arc::new(TimeBase::default());
        let reference = PlatformMotion::new(platform_config(&cfg, &np));
        Self {
            sl: SolverLoop::new(
                cfg.clone(),
                np.clone(),
                "/platform/pose".into(),
                base.clone(),
                Arc::new(NoTap),
            ),
            lin: LinearLoop::new(cfg, np.clone(), base).unwrap(),
            params,
            reference,
            use_imu: np.input.use_imu,
            win: Expected::default(),
            clock: None,
            seen: (0, None),
            linear_stamp: None,
            samples: 0,
            taken: 0,
            reported: 0,
        }
    }

    fn pm(&self) -> &PlatformMotion {
        match &self.sl.drive {
            Drive::Platform(pm) => pm,
            Drive::Prescribed(_) => panic!("platform input"),
        }
    }

    /// One input as both threads get it, checked.
    fn feed(&mut self, m: In) -> Result<(), TestCaseError> {
        let mut reset = false;
        match m {
            In::Sample(s) => {
                let ev = pp::push_checked(&mut self.reference, s)?;
                self.samples += 1;
                self.taken += ev.iter().all(|e| !matches!(e, Event::Rejected(_))) as usize;
                for e in &ev {
                    match e {
                        Event::Rejected(_) => self.win.rejected += 1,
                        Event::Clamped(_) => self.win.clamped += 1,
                        Event::Reset(_) => {
                            self.win.resets += 1;
                            reset = true;
                        }
                    }
                }
            }
            In::Clock(c) => {
                if self.clock.is_some_and(|old| c < old - 1.0) {
                    self.win.resets += 1;
                    reset = true;
                }
                self.clock = Some(c);
            }
        }
        self.sl.handle_input(vec![m]);
        let mut out = vec![];
        self.lin.handle(vec![m], &mut out);
        if reset {
            self.linear_stamp = None;
        }
        self.check_solver(matches!(m, In::Sample(_)))?;
        self.check_linear(out)
    }

    /// The solver thread's drive: the same samples taken as the reference took them; a case in
    /// equilibrium with them once a pose is taken (IMU input: a pose paired with an IMU sample);
    /// finite kinematics wherever it may step (from its time to the newest stamp); the newest
    /// stamp never going back within an input epoch.
    fn check_solver(&mut self, sample: bool) -> Result<(), TestCaseError> {
        let (pm, r) = (self.pm(), &self.reference);
        prop_assert_eq!((pm.accepted, pm.newest_time()), (r.accepted, r.newest_time()));
        // (a /clock jumping back drops the case until the next sample)
        if sample && r.newest_time().is_some() && (!self.use_imu || r.imu_used > 0) {
            let why = || {
                let k = pm.kinematics_at(pm.newest_time().unwrap());
                format!("{k:?}: {:?}", rest_case(&self.sl.cfg, &k, false).err())
            };
            prop_assert!(self.sl.case.is_some(), "no case after an accepted pose: {}", why());
        }
        if let (Some(c), Some(target)) = (&self.sl.case, self.sl.target()) {
            let t = c.solver.t;
            for s in [t, 0.5 * (t + target), target] {
                let k = self.sl.kinematics(s);
                prop_assert!(pp::finite_kinematics(&k), "solver time {s}: {k:?}");
                let f = k.force(0.6, 0.4, 20.0, 20.0);
                prop_assert!(f[0].is_finite() && f[1].is_finite(), "{k:?}");
            }
        }
        let now = (self.sl.input_epoch, pm.newest_time());
        if now.0 == self.seen.0 {
            if let (Some(a), Some(b)) = (self.seen.1, now.1) {
                prop_assert!(b >= a, "the newest stamp went back from {a} to {b} in one epoch");
            }
        }
        self.seen = now;
        Ok(())
    }

    /// The linear thread's outputs: finite, none dropped as non-finite, stamps increasing
    /// within an input epoch.
    fn check_linear(&mut self, out: Vec<Out>) -> Result<(), TestCaseError> {
        use std::sync::atomic::Ordering::Relaxed;
        prop_assert_eq!(self.lin.shared().nonfinite.load(Relaxed), 0);
        for o in out {
            let (stamp, values): (Time, Vec<f64>) = match o {
                Out::Heights(h) => (
                    h.header.stamp,
                    h.probes.iter().flat_map(|p| p.elevation.clone()).collect(),
                ),
                Out::Loads(l) => {
                    let (f, t) = (l.wrench.force, l.wrench.torque);
                    (l.header.stamp, vec![f.x, f.y, f.z, t.x, t.y, t.z])
                }
                _ => return Err(TestCaseError::fail("the linear thread sends heights and loads only")),
            };
            prop_assert!(values.iter().all(|v| v.is_finite()), "{values:?}");
            let ns = stamp.to_nanos();
            if let Some(last) = self.linear_stamp {
                prop_assert!(ns >= last, "linear stamp {ns} after {last}");
            }
            self.linear_stamp = Some(ns);
        }
        Ok(())
    }

    /// A live change of the input filter and bounds through the parameter set, as the
    /// parameter service makes it.
    fn filter(&mut self, cutoff: f64, lin: f64, ang: f64) -> Result<(), TestCaseError> {
        let changes = [
            ("input.filter_cutoff".to_string(), Value::from(cutoff)),
            ("input.max_linear_acceleration".to_string(), Value::from(lin)),
            ("input.max_angular_acceleration".to_string(), Value::from(ang)),
        ];
        let (values, cfg, np) = self.params.try_set(&changes).map_err(TestCaseError::fail)?;
        self.params.values = values;
        self.sl.apply_live(cfg.clone(), np.clone());
        self.lin.apply_live(cfg, np);
        self.reference.set_filter(cutoff, lin, ang);
        prop_assert_eq!(&self.pm().cfg, &self.reference.cfg);
        Ok(())
    }

    /// The diagnostics of the period: `rejected`, `clamped` and `resets` are the reference's
    /// counts, and the reasons listed in the input status count every one of them once.
    fn diag(&mut self) -> Result<(), TestCaseError> {
        let d = self.sl.diagnostics(0, 0);
        let e = std::mem::take(&mut self.win);
        let get = |k: &str| value(&d, "slosh_node: input", k).and_then(|v| v.parse::<usize>().ok());
        prop_assert_eq!(get("rejected"), Some(e.rejected));
        self.reported += e.rejected;
        prop_assert_eq!(get("clamped"), Some(e.clamped));
        prop_assert_eq!(get("resets"), Some(e.resets));
        prop_assert_eq!(get("samples_accepted_total"), Some(self.reference.accepted as usize));
        let msg = &d.status.iter().find(|s| s.name == "slosh_node: input").unwrap().message;
        let listed: usize = msg
            .split("; ")
            .filter_map(|r| r.strip_suffix(')')?.rsplit_once(" (x")?.1.parse::<usize>().ok())
            .sum();
        prop_assert_eq!(listed, e.rejected + e.clamped + e.resets, "{}", msg);
        Ok(())
    }
}

/// Sends one I/O pass: IMU samples, then twists and poses through the pairing, then odometry
/// and `/clock`, in the order of `Inputs::poll`.
fn pass(rig: &mut Rig, pairing: &mut Pairing, batch: &mut Vec<(Option<i64>, In)>) -> Result<(), TestCaseError> {
    let (mut imu, mut twists, mut poses, mut rest, mut clock) = (vec![], vec![], vec![], vec![], vec![]);
    for (st, m) in batch.drain(..) {
        match (st, m) {
            (_, In::Sample(s @ Sample::Imu { .. })) => imu.push(In::Sample(s)),
            (Some(st), In::Sample(s @ Sample::Twist { .. })) => twists.push((st, s)),
            (Some(st), In::Sample(s @ Sample::Pose { .. })) => poses.push((st, s)),
            (_, m @ In::Sample(_)) => rest.push(m),
            (_, m) => clock.push(m),
        }
    }
    let mut order = imu;
    pairing.feed(twists, poses, &mut |s| order.push(In::Sample(s)));
    order.extend(rest);
    order.extend(clock);
    for m in order {
        rig.feed(m)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Any input stream: no panic; both threads get the reference's drive, finite; the
    /// diagnostics count every rejected sample once (and every clamp and reset); stamps never
    /// go back within an epoch.
    #[test]
    fn any_input_stream_drives_both_threads_finitely_and_is_counted_once(
        set in settings(),
        ops in ops(1..160),
    ) {
        let mut rig = Rig::new(&set);
        let base = TimeBase::default();
        let mut st = Stamper::new(&rig.reference.cfg, 1.7e9);
        let mut pairing = Pairing::default();
        let mut batch = vec![];
        for op in ops {
            match op {
                Op::Msg(step, input, raw) => match st.item((step, input)) {
                    Item::Sample(s) => {
                        let (ns, s) = taken(s, (s.time() * 1e9) as i64, raw, &base);
                        batch.push((Some(ns), In::Sample(s)));
                    }
                    Item::Filter { cutoff, lin, ang } => {
                        pass(&mut rig, &mut pairing, &mut batch)?;
                        rig.filter(cutoff, lin, ang)?;
                    }
                },
                Op::Clock(dt) => {
                    let ns = ((st.cur + dt) * 1e9) as i64;
                    batch.push((None, In::Clock(base.relative(ns))));
                }
                Op::Pass => pass(&mut rig, &mut pairing, &mut batch)?,
                Op::Diag => {
                    pass(&mut rig, &mut pairing, &mut batch)?;
                    rig.diag()?;
                }
            }
        }
        pass(&mut rig, &mut pairing, &mut batch)?;
        rig.diag()?;
        // over the whole stream: every sample not taken is one reported rejection
        prop_assert_eq!(rig.reported, rig.samples - rig.taken);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// The pairing hands on every sample it is given exactly once, twists and poses each in
    /// their arrival order, whatever the stamps (back, repeated, far apart): only the last
    /// pose may still wait for its twist.
    #[test]
    fn the_pairing_hands_on_every_sample_once_in_arrival_order(
        passes in vec((vec(-3i64..4, 0..4), vec(-3i64..4, 0..4)), 1..40),
    ) {
        let mut p = Pairing::default();
        let (mut stamp, mut id) = (0i64, 0.0);
        let (mut sent_t, mut sent_p, mut out) = (vec![], vec![], vec![]);
        for (tw, po) in passes {
            let mut make = |steps: Vec<i64>, pose: bool, sent: &mut Vec<f64>| -> Vec<(i64, Sample)> {
                steps.into_iter().map(|d| {
                    stamp += d * 10_000_000;
                    id += 1.0;
                    sent.push(id);
                    let s = if pose {
                        Sample::Pose { t: id, p: [0.0; 3], q: [0.0, 0.0, 0.0, 1.0] }
                    } else {
                        Sample::Twist { t: id, v: [0.0; 3], w: [0.0; 3] }
                    };
                    (stamp, s)
                }).collect()
            };
            let t = make(tw, false, &mut sent_t);
            let q = make(po, true, &mut sent_p);
            p.feed(t, q, &mut |s| out.push(s));
        }
        let got = |pose: bool| -> Vec<f64> {
            out.iter().filter(|s| matches!(s, Sample::Pose { .. }) == pose).map(|s| s.time()).collect()
        };
        prop_assert_eq!(got(false), sent_t);
        let poses = got(true);
        prop_assert!(
            poses == sent_p || (poses.len() + 1 == sent_p.len() && sent_p.starts_with(&poses)),
            "{:?} of {:?}", poses, sent_p
        );
    }
}

/// Regression: the diagnostics listed at most 16 distinct reasons a period and dropped the
/// counts of any others, so the listed counts could fall short of the rejections (the input
/// path alone has 20 shapes of reason). Reasons beyond 15 now count in one "other reasons".
#[test]
fn every_reason_is_counted_even_beyond_the_listed_ones() {
    let mut w = crate::ros::diagnostics::Window::default();
    for k in 0..40 {
        w.reason(&format!("reason {}", "x".repeat(k % 20)));
    }
    assert_eq!(w.reasons.len(), 16);
    assert_eq!(w.reasons.iter().map(|r| r.2).sum::<usize>(), 40);
    assert_eq!((w.reasons[15].1.as_str(), w.reasons[15].2), ("other reasons", 10));
}

/// Regression: a body force the liquid cannot lie under at rest (the test tank, 0.2 m of water
/// in 0.6 m, accelerating at 17 m/s² along x, inside the 50 m/s² clamp: an equilibrium tilt of
/// 60°) left the solver without a case, since `Case::new` refuses a tilted surface that uncovers
/// the bottom: the node stopped (an error logged at every sample) until the acceleration fell.
/// The tilt is now clamped to [`max_rest_tilt_deg`] (31.0° here: the surface one spacing, 0.02 m, above
/// the bottom at the wall), which builds; a case that still refused would fall back by tenths.
#[test]
fn a_rest_case_is_built_under_any_body_force_within_the_clamps() {
    let (cfg, _) = params(&[]).resolve().unwrap();
    let tilt = |ax: f64, az: f64| {
        let kin = Kinematics {
            g: [0.0, -9.81],
            a_o: [ax, az],
            ..Default::default()
        };
        rest_case(&cfg, &kin, true).unwrap().cfg.motion.tilt_deg
    };
    let max = max_rest_tilt_deg(&cfg);
    assert!((max - (0.18f64 / 0.3).atan().to_degrees()).abs() < 1e-12, "{max}");
    assert!((tilt(17.0, 0.0) + max).abs() < 1e-12, "{}", tilt(17.0, 0.0));
    assert!((tilt(-17.0, 0.0) - max).abs() < 1e-12);
    // in equilibrium where it can be: 1 m/s² gives atan(1/9.81)
    assert!((tilt(-1.0, 0.0) - (1.0f64 / 9.81).atan().to_degrees()).abs() < 1e-12);
    for ax in [-50.0, -20.0, 0.0, 20.0, 50.0] {
        for az in [-50.0, 0.0, 50.0] {
            tilt(ax, az);
        }
    }
}
