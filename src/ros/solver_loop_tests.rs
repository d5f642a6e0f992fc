//! [`SolverLoop`] without DDS: platform samples and `/clock` times go straight into its input
//! queue, and its outputs are read from its output queue. The case is config/node_test_tilt.yaml
//! (one water layer 0.2 m deep in a 0.6 m tank, 300 particles, dt 2 ms, outputs at 50 Hz).

use super::*;
use crate::motion::platform::Sample;
use crate::ros::diagnostics::value;
use crate::ros::params::ParamSet;
use crate::ros::NoTap;
use serde_yaml_ng::Value;

/// The time base of every test: stamps are this plus the node's relative time.
const BASE_NS: i64 = 1_700_000_000_000_000_000;
/// The output interval of the test case (run.output_rate 50 Hz), ns.
const OUT_NS: i64 = 20_000_000;
/// Weight of the test case's water: ρ L h b g = 1000 · 0.6 · 0.2 · 0.5 · 9.81, N.
const WEIGHT: f64 = 588.6;
/// Its moment about the tank origin at rest: the weight at the centroid x = L/2, N·m.
const MOMENT: f64 = WEIGHT * 0.3;

fn config(overrides: &[(&str, Value)]) -> (Config, NodeParams) {
    let mut p = ParamSet::declare();
    let file = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/node_test_tilt.yaml"));
    p.apply_file(file, "slosh_node").unwrap();
    for (k, v) in overrides {
        p.set_initial(k, v).unwrap();
    }
    p.resolve().unwrap()
}

/// A solver loop with its queues, and what came out of it so far.
struct Rig {
    sl: SolverLoop,
    input: Ring<In>,
    out: Ring<Out>,
    live: Live,
    /// the newest time fed (s since the base): the solver must never pass it
    newest: f64,
    heights: Vec<InterfaceHeights>,
    loads: Vec<WrenchStamped>,
    clouds: usize,
}

impl Rig {
    fn new(cfg: Config, np: NodeParams) -> Self {
        let base = Arc::new(TimeBase::default());
        base.start_at(BASE_NS);
        Self {
            sl: SolverLoop::new(cfg, np, "/platform/pose".into(), base, Arc::new(NoTap)),
            input: Ring::new(2000),
            out: Ring::new(100_000),
            live: Mutex::new(None),
            newest: f64::NEG_INFINITY,
            heights: vec![],
            loads: vec![],
            clouds: 0,
        }
    }

    fn platform() -> Self {
        let (cfg, np) = config(&[]);
        Self::new(cfg, np)
    }

    /// The platform at rest at time `t`: its twist, then its pose (the pairing's order).
    fn rest_sample(&mut self, t: f64) {
        self.roll_sample(t, 0.0, 0.0);
    }

    /// The platform at its origin rolled by `theta` (rad) about +y, turning at `omega` (rad/s),
    /// at time `t`: its twist, then its pose.
    fn roll_sample(&mut self, t: f64, theta: f64, omega: f64) {
        self.input.push(In::Sample(Sample::Twist {
            t,
            v: [0.0; 3],
            w: [0.0, omega, 0.0],
        }));
        self.input.push(In::Sample(Sample::Pose {
            t,
            p: [0.0; 3],
            q: [0.0, (0.5 * theta).sin(), 0.0, (0.5 * theta).cos()],
        }));
        self.newest = self.newest.max(t);
    }

    fn clock(&mut self, t: f64) {
        self.input.push(In::Clock(t));
        self.newest = t;
    }

    /// Solver time on the node's time line, s since the base.
    fn now(&self) -> f64 {
        self.sl.t0 + self.sl.case.as_ref().expect("running").solver.t
    }

    /// Turns the loop until it may step no further; after every turn the solver is no later
    /// than the newest input. Returns the number of steps.
    fn settle(&mut self) -> usize {
        let mut steps = 0;
        while self.sl.turn(&self.input, &self.out, &self.live) {
            steps += 1;
            assert!(self.now() <= self.newest + 1e-9, "{} past {}", self.now(), self.newest);
        }
        self.collect();
        steps
    }

    fn collect(&mut self) {
        for o in self.out.drain() {
            match o {
                Out::Heights(m) => self.heights.push(m),
                Out::Loads(m) => self.loads.push(m),
                Out::Cloud(_) => self.clouds += 1,
                Out::Diag(_) => panic!("diagnostics come from run() only"),
            }
        }
    }

    fn diag(&mut self) -> DiagnosticArray {
        self.sl.diagnostics(self.input.dropped(), self.out.dropped())
    }
}

/// Relative stamps (ns since the base) of a run of messages.
fn stamps<'a>(headers: impl Iterator<Item = &'a Header>) -> Vec<i64> {
    headers.map(|h| h.stamp.to_nanos() - BASE_NS).collect()
}

/// The stamps are one output interval apart (to 1 ns), starting at `first` ns.
fn assert_grid(s: &[i64], first: i64) {
    for (k, &v) in s.iter().enumerate() {
        let want = first + k as i64 * OUT_NS;
        assert!(
            (v - want).abs() <= 1,
            "stamp {k}: {v} ns, expected {want} ns (all: {s:?})"
        );
    }
}

/// Hydrostatic loads of the water at rest: F = (0, −W), M_y = W L/2, each within `tol` of the
/// weight or moment (measured: 0.01 %, and 0.13 % in the first interval after a reset).
fn assert_hydrostatic(loads: &[WrenchStamped], tol: f64) {
    for w in loads {
        let (f, m) = (w.wrench.force, w.wrench.torque);
        assert!(f.x.abs() < tol * WEIGHT, "fx {} N", f.x);
        assert!(
            (f.z + WEIGHT).abs() < tol * WEIGHT,
            "fz {} N, expected {}",
            f.z,
            -WEIGHT
        );
        assert!((m.y - MOMENT).abs() < tol * MOMENT, "my {} N m, expected {MOMENT}", m.y);
        assert_eq!([f.y, m.x, m.z], [0.0; 3]);
    }
}

#[test]
fn platform_input_gives_outputs_on_the_stamp_grid_never_past_the_newest_sample() {
    let mut r = Rig::platform();
    assert!(r.sl.case.is_none(), "no case before the first sample");
    assert_eq!(r.settle(), 0);
    // 100 Hz samples to 0.3 s, arriving five at a time
    for batch in 0..6 {
        for k in 0..5 {
            r.rest_sample((batch * 5 + k) as f64 * 0.01);
        }
        r.settle();
        // it went as far as the newest sample allows: less than one step short of it
        assert!(r.newest - r.now() < 0.002 + 1e-9, "{} behind {}", r.now(), r.newest);
    }
    r.rest_sample(0.30);
    let steps = r.settle();
    assert!(steps >= 5, "{steps} steps from 0.29 to 0.30");
    assert!((r.now() - 0.30).abs() < 1e-9, "{}", r.now());
    assert_eq!(r.sl.t0, 0.0, "solver time 0 is the first sample");
    // one heights and one loads message per 20 ms, stamped on the grid from the first sample
    assert_eq!(r.heights.len(), 15);
    assert_eq!(r.loads.len(), 15);
    assert_grid(&stamps(r.heights.iter().map(|m| &m.header)), OUT_NS);
    assert_grid(&stamps(r.loads.iter().map(|m| &m.header)), OUT_NS);
    // the particle cloud at 1 Hz: the first output time only
    assert_eq!(r.clouds, 1);
    // at rest: the level surface and the weight
    for m in &r.heights {
        assert_eq!(m.header.frame_id, "tank");
        assert_eq!(m.probes.len(), 2);
        for p in &m.probes {
            assert_eq!(p.found, vec![true]);
            assert_eq!(p.rest_level, vec![0.2]);
            assert!(
                (p.elevation[0] - 0.2).abs() < 0.3 * 0.02,
                "{}: {:?}",
                p.name,
                p.elevation
            );
        }
    }
    assert_hydrostatic(&r.loads, 0.005);
    let d = r.diag();
    assert!(
        (d.header.stamp.to_nanos() - wall_ns()).abs() < 1_000_000_000,
        "stamped with the wall clock"
    );
    assert_eq!(d.status[0].message, "running");
    assert_eq!(value(&d, "slosh_node: solver", "particles"), Some("300"));
    assert_eq!(value(&d, "slosh_node: solver", "steps"), Some("150"));
    assert_eq!(value(&d, "slosh_node: solver", "divergence_resets_total"), Some("0"));
    assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs_total"), Some("0"));
    assert_eq!(value(&d, "slosh_node: input", "samples_accepted_total"), Some("31"));
    assert_eq!(value(&d, "slosh_node: input", "rejected"), Some("0"));
    assert_eq!(d.status[1].message, "ok");
}

#[test]
fn bad_samples_are_counted_and_do_not_move_the_solver() {
    let mut r = Rig::platform();
    for k in 0..=10 {
        r.rest_sample(k as f64 * 0.01);
    }
    r.settle();
    let (t, n) = (r.now(), r.heights.len());
    // a duplicated stamp, a NaN position and a zero quaternion
    r.rest_sample(0.10);
    for (p, q) in [([f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), ([0.0; 3], [0.0; 4])] {
        r.input.push(In::Sample(Sample::Pose { t: 0.11, p, q }));
    }
    r.settle();
    assert_eq!((r.now(), r.heights.len()), (t, n));
    let d = r.diag();
    assert_eq!(value(&d, "slosh_node: input", "rejected"), Some("3"));
    assert_eq!(value(&d, "slosh_node: input", "samples_accepted_total"), Some("11"));
    assert_eq!(d.status[1].level, DiagnosticStatus::WARN);
    // the next window starts from zero
    assert_eq!(value(&r.diag(), "slosh_node: input", "rejected"), Some("0"));
}

#[test]
fn an_input_stall_holds_the_solver_warns_and_resumes_on_the_grid() {
    let (cfg, mut np) = config(&[]);
    np.input.timeout = 0.3;
    let mut r = Rig::new(cfg, np);
    for k in 0..=10 {
        r.rest_sample(k as f64 * 0.01);
    }
    r.settle();
    let held = r.now();
    assert!((held - 0.10).abs() < 1e-9);
    assert_eq!(r.heights.len(), 5);
    // no input for longer than input.timeout: no steps, no outputs, one warning
    std::thread::sleep(Duration::from_millis(400));
    for _ in 0..3 {
        assert!(!r.sl.turn(&r.input, &r.out, &r.live));
    }
    r.collect();
    assert!(r.sl.holding_warned);
    assert_eq!((r.now(), r.heights.len(), r.loads.len()), (held, 5, 5));
    let d = r.diag();
    assert_eq!(d.status[1].level, DiagnosticStatus::WARN);
    assert!(
        d.status[1].message.starts_with("no input for ") && d.status[1].message.ends_with(" s: solver holds"),
        "{}",
        d.status[1].message
    );
    let age: f64 = value(&d, "slosh_node: input", "input_age_s").unwrap().parse().unwrap();
    assert!(age >= 0.4, "input age {age} s");
    // the input comes back: the solver goes on from where it held, on the same output grid
    for k in 11..=20 {
        r.rest_sample(k as f64 * 0.01);
    }
    r.settle();
    assert!(!r.sl.holding_warned);
    assert!((r.now() - 0.20).abs() < 1e-9);
    assert_eq!(r.heights.len(), 10);
    assert_grid(&stamps(r.heights.iter().map(|m| &m.header)), OUT_NS);
    assert_hydrostatic(&r.loads, 0.005);
    // the hold cost no reset: one case throughout
    assert_eq!(r.sl.total_resets, 0);
    assert_eq!(value(&r.diag(), "slosh_node: input", "resets"), Some("0"));
}

#[test]
fn a_forced_divergence_resets_to_rest_once_and_is_counted() {
    let mut r = Rig::platform();
    for k in 0..=10 {
        r.rest_sample(k as f64 * 0.01);
    }
    r.settle();
    let moving = r.sl.case.as_ref().unwrap().solver.max_speed();
    assert!(moving > 1e-9, "particles settle with some speed: {moving}");
    // a live output.max_particle_speed below every particle's speed: the next step diverges
    let (cfg, mut np) = (r.sl.cfg.clone(), r.sl.np.clone());
    np.output.max_particle_speed = moving * 1e-3;
    *r.live.lock().unwrap() = Some((cfg.clone(), np.clone()));
    r.rest_sample(0.11);
    assert!(r.sl.turn(&r.input, &r.out, &r.live), "it steps once");
    let c = r.sl.case.as_ref().unwrap();
    assert_eq!(r.sl.total_divergences, 1);
    assert_eq!(r.sl.win.divergences, 1);
    // the new case is at rest, on the same time line (a step after the hold point)
    assert_eq!(c.solver.max_speed(), 0.0);
    assert!((c.solver.t - 0.102).abs() < 1e-9, "{}", c.solver.t);
    // the bound back to its default: the run goes on without another reset
    np.output.max_particle_speed = 2.0;
    *r.live.lock().unwrap() = Some((cfg, np));
    for k in 12..=30 {
        r.rest_sample(k as f64 * 0.01);
    }
    r.settle();
    assert_eq!(r.sl.total_divergences, 1);
    assert!((r.now() - 0.30).abs() < 1e-9);
    // every output time has its message, stamps monotonic through the reset, loads hydrostatic
    assert_eq!(r.heights.len(), 15);
    assert_eq!(r.loads.len(), 15);
    assert_grid(&stamps(r.heights.iter().map(|m| &m.header)), OUT_NS);
    assert_grid(&stamps(r.loads.iter().map(|m| &m.header)), OUT_NS);
    assert_hydrostatic(&r.loads, 0.005);
    let d = r.diag();
    assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
    assert_eq!(d.status[0].message, "solver diverged 1 time(s): reset to rest");
    assert_eq!(value(&d, "slosh_node: solver", "divergence_resets"), Some("1"));
    assert_eq!(value(&d, "slosh_node: solver", "divergence_resets_total"), Some("1"));
    assert_eq!(d.status[1].message, "solver diverged: reset to rest (x1)");
    // the next period: no new divergence, the total kept
    let d = r.diag();
    assert_eq!(d.status[0].message, "running");
    assert_eq!(value(&d, "slosh_node: solver", "divergence_resets"), Some("0"));
    assert_eq!(value(&d, "slosh_node: solver", "divergence_resets_total"), Some("1"));
}

#[test]
fn a_divergence_on_the_step_to_an_output_time_resets_once() {
    let mut r = Rig::platform();
    for k in 0..=10 {
        r.rest_sample(k as f64 * 0.01);
    }
    r.settle();
    for k in 11..=12 {
        r.rest_sample(k as f64 * 0.01);
    }
    // nine steps of 2 ms toward the output time 0.12, then the step that reaches it diverges;
    // the output time lies a rounding residue (1e-12 s) beyond where that step ends
    for _ in 0..9 {
        assert!(r.sl.turn(&r.input, &r.out, &r.live));
    }
    let t = r.sl.case.as_ref().unwrap().solver.t;
    r.sl.next_out = t + 0.002 + 1e-12;
    let (cfg, mut np) = (r.sl.cfg.clone(), r.sl.np.clone());
    let moving = r.sl.case.as_ref().unwrap().solver.max_speed();
    np.output.max_particle_speed = moving * 1e-3;
    *r.live.lock().unwrap() = Some((cfg.clone(), np.clone()));
    assert!(r.sl.turn(&r.input, &r.out, &r.live));
    assert_eq!(r.sl.total_divergences, 1);
    let t_reset = r.sl.case.as_ref().unwrap().solver.t;
    np.output.max_particle_speed = 2.0;
    *r.live.lock().unwrap() = Some((cfg, np));
    for k in 13..=14 {
        r.rest_sample(k as f64 * 0.01);
    }
    // the next step is a whole one (it was ~1 ns, and diverged: the solver guard, at the same t)
    assert!(r.sl.turn(&r.input, &r.out, &r.live));
    let dt = r.sl.case.as_ref().unwrap().solver.t - t_reset;
    assert!((dt - 0.002).abs() < 1e-9, "step after the reset: {dt} s");
    r.settle();
    assert_eq!(r.sl.total_divergences, 1);
}

#[test]
fn a_rest_state_in_a_violent_body_force_stays_inside_the_tank() {
    // the Molin tank (liquid 0.639 m deep, roof at 0.9 m, 1.08 m long) at dx 0.04, in a sway
    // acceleration of 45 m/s²: the body force is 78° off the vertical; the rest state's free
    // surface may tilt only until it comes one spacing below the roof
    let mut p = ParamSet::declare();
    let file = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/molin_roll.yaml"));
    p.apply_file(file, "slosh_node").unwrap();
    p.set_initial("solver.dx", &Value::from(0.04)).unwrap();
    p.set_initial("solver.dt", &Value::from(0.004)).unwrap();
    let (cfg, _) = p.resolve().unwrap();
    let max_tilt = max_rest_tilt_deg(&cfg);
    let want = ((0.9f64 - 0.639 - 0.04) / 0.54).atan().to_degrees();
    assert!((max_tilt - want).abs() < 1e-9, "{max_tilt} vs {want}");
    let kin = Kinematics {
        g: [0.0, -9.81],
        a_o: [-45.0, 0.0],
        ..Default::default()
    };
    let mut c = rest_case(&cfg, &kin, false).unwrap();
    let s = &c.solver.particles;
    assert!(
        s.z.iter().all(|&z| z > 0.0 && z < 0.9),
        "max z {}",
        s.z.iter().cloned().fold(0.0, f64::max)
    );
    assert!(s.x.iter().all(|&x| x > 0.0 && x < 1.08));
    // the first steps in that body force do not diverge (at 45° they did, on the first step)
    for _ in 0..5 {
        let st = c.solver.step(&kin, 0.004);
        assert!(
            !st.diverged && c.solver.max_speed() < 2.0,
            "speed {}",
            c.solver.max_speed()
        );
    }
    // small tilts are untouched: node_test_tilt at 4°
    let (cfg, _) = config(&[]);
    assert!(max_rest_tilt_deg(&cfg) > 30.0);
}

#[test]
fn prescribed_motion_on_sim_time_follows_the_clock_and_restarts_when_it_jumps_back() {
    let (cfg, np) = config(&[
        ("input.source", Value::from("prescribed")),
        ("use_sim_time", Value::from(true)),
    ]);
    let mut r = Rig::new(cfg, np);
    assert!(r.sl.case.is_none(), "waits for /clock");
    let d = r.diag();
    assert_eq!(d.header.stamp, Time::default(), "no clock yet");
    assert_eq!(d.status[1].message, "no input received yet");
    for k in 0..=4 {
        r.clock(k as f64 * 0.05);
        r.settle();
        assert!(r.newest - r.now() < 0.002 + 1e-9);
    }
    assert_eq!(r.sl.t0, 0.0);
    assert_eq!(r.heights.len(), 10);
    assert_grid(&stamps(r.heights.iter().map(|m| &m.header)), OUT_NS);
    assert_hydrostatic(&r.loads, 0.005);
    // diagnostics are stamped with the clock
    let d = r.diag();
    assert_eq!(d.header.stamp.to_nanos(), BASE_NS + 200_000_000);
    assert_eq!(value(&d, "slosh_node: input", "source"), Some("prescribed"));
    // a bag restarted 1.1 s earlier: one reset, and the outputs restart on the new time line
    r.clock(-0.9);
    r.clock(-0.85);
    r.settle();
    assert_eq!(r.sl.t0, -0.9);
    assert_eq!(r.heights.len(), 12);
    assert_grid(&stamps(r.heights[10..].iter().map(|m| &m.header)), -880_000_000);
    let d = r.diag();
    assert_eq!(value(&d, "slosh_node: input", "resets"), Some("1"));
    assert_eq!(d.status[1].message, "/clock jumped back: solver reset to rest (x1)");
}

#[test]
fn prescribed_motion_on_the_wall_clock_starts_at_once_and_keeps_behind_it() {
    let (cfg, np) = config(&[("input.source", Value::from("prescribed"))]);
    let t_start = wall_ns();
    // a fresh time base (the rig's is preset): the loop sets it from the wall clock
    let base = Arc::new(TimeBase::default());
    let mut sl = SolverLoop::new(cfg, np, String::new(), base.clone(), Arc::new(NoTap));
    assert!(sl.case.is_some());
    assert!((base.ns() - t_start).abs() < 1_000_000_000);
    let (input, out, live) = (Ring::new(10), Ring::new(10_000), Mutex::new(None));
    std::thread::sleep(Duration::from_millis(30));
    // ten steps (20 ms of solver time) are due after 30 ms of wall time; none passes the wall clock
    for _ in 0..10 {
        assert!(sl.turn(&input, &out, &live));
        let t = sl.case.as_ref().unwrap().solver.t;
        assert!(t <= sl.wall_start.elapsed().as_secs_f64(), "t {t} s");
    }
    assert!((sl.case.as_ref().unwrap().solver.t - 0.02).abs() < 1e-9);
    let heights: Vec<_> = out
        .drain()
        .into_iter()
        .filter_map(|o| match o {
            Out::Heights(m) => Some(m.header.stamp.to_nanos()),
            _ => None,
        })
        .collect();
    assert_eq!(heights.len(), 1);
    assert!((heights[0] - (base.ns() + OUT_NS)).abs() <= 1);
    let d = sl.diagnostics(0, 0);
    assert_eq!(d.status[1].message, "ok", "the wall clock is never stale");
    assert_eq!(value(&d, "slosh_node: input", "input_age_s"), Some("inf"));
}

#[test]
fn non_finite_loads_are_counted_and_not_published() {
    let mut r = Rig::platform();
    r.rest_sample(0.0);
    r.settle();
    let stamp = Time::from_nanos(BASE_NS + OUT_NS);
    r.sl.emit_loads([f64::NAN, -1176.0, 352.0], 0.5, 0.02, stamp, &r.out);
    r.sl.emit_loads([0.0, f64::INFINITY, 0.0], 0.5, 0.02, stamp, &r.out);
    r.sl.emit_loads([0.0, -1176.0, 352.0], 0.5, 0.02, stamp, &r.out);
    r.collect();
    assert_eq!(r.loads.len(), 1, "the finite one only");
    assert_eq!(r.loads[0].wrench.force.z, -588.0);
    assert_eq!(r.loads[0].wrench.torque.y, 176.0);
    assert_eq!((r.sl.win.nonfinite_outputs, r.sl.total_nonfinite), (2, 2));
    let d = r.diag();
    assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
    assert_eq!(d.status[0].message, "2 non-finite load(s) not published");
    assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs"), Some("2"));
    assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs_total"), Some("2"));
    let d = r.diag();
    assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs"), Some("0"));
    assert_eq!(value(&d, "slosh_node: solver", "nonfinite_outputs_total"), Some("2"));
}

#[test]
fn mps_outputs_are_compared_with_the_linear_model_at_their_stamps() {
    let (cfg, np) = config(&[]);
    let mut lin = crate::ros::linear::LinearLoop::new(cfg.clone(), np.clone(), Arc::new(TimeBase::default())).unwrap();
    let mut r = Rig::new(cfg, np);
    r.sl.linear = Some(lin.shared());
    let d = r.diag();
    assert_eq!(d.status[2].name, "slosh_node: linear");
    assert_eq!(d.status[2].message, "running; no MPS output compared yet");
    // the same samples into both, the linear thread first (as in the node: it is not behind)
    let mut published = vec![];
    for k in 0..=50 {
        let t = k as f64 * 0.01;
        r.rest_sample(t);
        let (tw, po) = (
            Sample::Twist {
                t,
                v: [0.0; 3],
                w: [0.0; 3],
            },
            Sample::Pose {
                t,
                p: [0.0; 3],
                q: [0.0, 0.0, 0.0, 1.0],
            },
        );
        lin.handle(vec![In::Sample(tw), In::Sample(po)], &mut published);
    }
    r.settle();
    assert_eq!(r.heights.len(), 25);
    let d = r.diag();
    let v = |k: &str| -> f64 { value(&d, "slosh_node: linear", k).unwrap().parse().unwrap() };
    assert_eq!(v("linear_rms_compared_outputs"), 25.0);
    assert_eq!(v("linear_uncompared_outputs_total"), 0.0);
    assert_eq!(v("linear_rms_window_s"), 10.0);
    assert_eq!(value(&d, "slosh_node: linear", "linear_rms_probe"), Some("left"));
    // at rest the linear model is the rest state exactly, so these are the MPS's own errors:
    // within the tolerances of the hydrostatic checks above (0.3 dx, 0.5 % of weight and moment)
    let eta = v("linear rms diff free_surface [mm]");
    assert!(eta < 0.3 * 0.02 * 1e3, "{eta} mm");
    assert!(v("linear rms diff fx [N]") < 0.005 * WEIGHT);
    assert!(v("linear rms diff fz [N]") < 0.005 * WEIGHT);
    assert!(v("linear rms diff my [N·m]") < 0.005 * MOMENT);
    // the elevation difference is the mean of the MPS's (the model is at the rest level)
    let mps: Vec<f64> = r.heights.iter().map(|m| m.probes[0].elevation[0] - 0.2).collect();
    let want = (mps.iter().map(|e| e * e).sum::<f64>() / 25.0).sqrt() * 1e3;
    assert!((eta - want).abs() < 1e-3, "{eta} vs {want} mm");
    assert!(d.status[2]
        .message
        .starts_with("running; rms of linear - MPS over the last 10 s"));
    assert_eq!(d.status[2].level, DiagnosticStatus::OK);
}

/// The catch-up rule (`output.max_lag`), with this file's rig.
#[path = "catch_up_tests.rs"]
mod catch_up_tests;
