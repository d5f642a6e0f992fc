//! [`LinearLoop`] without DDS: samples and `/clock` times go straight into [`LinearLoop::handle`]
//! and its messages are read back. Reference values: the model run here directly on the same
//! kinematics (the wiring must add nothing), the rest state (rest levels, weight and its moment
//! from the configuration), and the output-time rule of the solver loop.

use super::*;
use crate::ros::linear_history::Lookup;
use crate::ros::params::{PType, ParamSet};
use serde_yaml_ng::Value;

const BASE_NS: i64 = 1_700_000_000_000_000_000;

fn config(file: &str, overrides: &[(&str, Value)]) -> (Config, NodeParams) {
    let mut p = ParamSet::declare();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(file);
    p.apply_file(&path, "slosh_node").unwrap();
    for (k, v) in overrides {
        p.set_initial(k, v).unwrap();
    }
    p.resolve().unwrap()
}

/// The Molin tank (three layers) on platform poses.
fn molin() -> (Config, NodeParams) {
    config("molin_roll.yaml", &[("input.source", Value::from("pose_twist"))])
}

fn lin(cfg: Config, np: NodeParams) -> LinearLoop {
    let base = Arc::new(TimeBase::default());
    base.start_at(BASE_NS);
    LinearLoop::new(cfg, np, base).unwrap()
}

/// A pose rotated by `theta` about the section normal (tank y, mount at the identity).
fn pose(t: f64, theta: f64) -> In {
    In::Sample(Sample::Pose {
        t,
        p: [0.0; 3],
        q: [0.0, (theta / 2.0).sin(), 0.0, (theta / 2.0).cos()],
    })
}

/// Messages of `out`, split.
fn split(out: Vec<Out>) -> (Vec<InterfaceHeights>, Vec<WrenchStamped>) {
    let (mut h, mut l) = (vec![], vec![]);
    for o in out {
        match o {
            Out::Heights(m) => h.push(m),
            Out::Loads(m) => l.push(m),
            _ => panic!("the linear thread sends heights and loads only"),
        }
    }
    (h, l)
}

fn rel_ns(t: &Time) -> i64 {
    t.to_nanos() - BASE_NS
}

/// The times published from a sample stream `ts` (the first starts the model) under the
/// solver loop's output rule: the first sample at or after each output time; a late one moves
/// the grid to itself.
fn expected_output_times(ts: &[f64], dt: f64) -> Vec<f64> {
    let mut next = dt;
    let mut out = vec![];
    for &t in &ts[1..] {
        let t = t - ts[0];
        if t >= next - 1e-9 {
            out.push(ts[0] + t);
            next += dt;
            if next <= t {
                next = t + dt;
            }
        }
    }
    out
}

#[test]
fn at_rest_the_outputs_are_the_rest_levels_and_the_weight() {
    let (cfg, np) = molin();
    let mut l = lin(cfg.clone(), np);
    let mut out = vec![];
    for k in 0..=100 {
        l.handle(vec![pose(k as f64 * 0.01, 0.0)], &mut out);
    }
    let (h, w) = split(out);
    // 1 s of 100 Hz samples at 50 Hz: every other sample, from the first one after 20 ms
    assert_eq!((h.len(), w.len()), (50, 50));
    for (k, (m, wr)) in h.iter().zip(&w).enumerate() {
        let want = ((k + 1) as f64 * 0.02 * 1e9).round() as i64;
        assert!((rel_ns(&m.header.stamp) - want).abs() <= 1, "{k}");
        assert_eq!(m.header.stamp, wr.header.stamp);
        assert_eq!(
            (m.header.frame_id.as_str(), wr.header.frame_id.as_str()),
            ("tank", "tank")
        );
    }
    // the rest levels are the sums of the thicknesses, as in the MPS message
    let th = &cfg.layers.thickness;
    let rest = [th[0] + th[1] + th[2], th[1] + th[2], th[2]];
    let mass: f64 = (0..3).map(|j| cfg.layers.density[j] * th[j]).sum::<f64>() * cfg.tank.length * cfg.tank.breadth;
    for m in &h {
        let p = &m.probes[0];
        assert_eq!((p.name.as_str(), p.x), ("left", 0.02));
        assert_eq!(
            p.interfaces,
            ["free_surface", "cyclohexane/water", "water/dichloromethane"]
        );
        assert_eq!(p.found, [true; 3]);
        for i in 0..3 {
            assert!((p.elevation[i] - rest[i]).abs() < 1e-12, "{:?}", p.elevation);
            assert!((p.rest_level[i] - rest[i]).abs() < 1e-12, "{:?}", p.rest_level);
        }
    }
    for wr in &w {
        let (f, t) = (wr.wrench.force, wr.wrench.torque);
        assert!(f.x.abs() < 1e-9, "{}", f.x);
        let weight = mass * cfg.motion.gravity;
        assert!((f.z + weight).abs() < 1e-12 * weight, "{} vs {}", f.z, -weight);
        // the weight at the centroid, x = L/2
        let my = weight * cfg.tank.length / 2.0;
        assert!((t.y - my).abs() < 1e-12 * my, "{} vs {my}", t.y);
        assert_eq!([f.y, t.x, t.z], [0.0; 3]);
    }
    assert_eq!(l.shared.published.load(Ordering::Relaxed), 50);
}

#[test]
fn each_sample_advances_the_model_from_the_previous_stamp_and_publishes_at_output_times() {
    let (cfg, np) = molin();
    let mut l = lin(cfg.clone(), np.clone());
    // a 1° roll at 1.83 rad/s sampled with jitter (7 to 13 ms), 3 s
    let mut ts = vec![0.0];
    for k in 1..300 {
        ts.push(ts[k - 1] + 0.01 + 0.003 * ((k * 7919 % 13) as f64 / 6.0 - 1.0));
    }
    let theta = |t: f64| 1f64.to_radians() * (1.83 * t).sin();
    let mut out = vec![];
    for &t in &ts {
        l.handle(vec![pose(t, theta(t))], &mut out);
    }
    let (h, w) = split(out);
    // the reference: the same kinematics, the model advanced sample to sample
    let mut pm = PlatformMotion::new(platform_config(&cfg, &np));
    let model = ModalModel::new(&case::modal_spec(&cfg)).unwrap();
    let mut st = None;
    let mut prev = (0.0, Drive::default());
    let mut want = std::collections::BTreeMap::new();
    for &t in &ts {
        let In::Sample(s) = pose(t, theta(t)) else {
            unreachable!()
        };
        assert!(pm.push(s).is_empty());
        let d = Drive::from_kinematics(&pm.kinematics_at(t), cfg.motion.gravity);
        let s = st.get_or_insert_with(|| equilibrium(&model, &d));
        model.advance(s, t - prev.0, &prev.1, &d);
        prev = (t, d);
        want.insert(((t * 1e9).round()) as i64, model.outputs(s, &d));
    }
    let times = expected_output_times(&ts, 0.02);
    assert!(times.len() > 140, "{}", times.len());
    assert_eq!(h.len(), times.len());
    let mut moved = 0.0f64;
    for ((m, wr), t) in h.iter().zip(&w).zip(&times) {
        let ns = rel_ns(&m.header.stamp);
        assert_eq!(ns, (t * 1e9).round() as i64, "stamped with the sample's stamp");
        let y = &want[&ns];
        assert_eq!(m.probes[0].elevation, y[..3], "at {t}");
        let f = wr.wrench;
        assert_eq!([f.force.x, f.force.z, f.torque.y], y[3..], "at {t}");
        moved = moved.max((y[0] - m.probes[0].rest_level[0]).abs());
    }
    // it moves (the free surface by millimetres), so the equality above is not of rest states
    assert!(moved > 1e-4, "{moved}");
    // the history holds every sample's outputs by stamp: the first probe, then the loads
    let hist = l.shared.history.lock().unwrap();
    let t = ts[150];
    let Lookup::Found(v) = hist.at(0, t) else { panic!() };
    assert_eq!(v, want[&((t * 1e9).round() as i64)]);
}

#[test]
fn prescribed_motion_on_the_clock_publishes_on_the_grid_and_restarts_when_it_jumps_back() {
    let (cfg, np) = config(
        "molin_roll.yaml",
        &[
            ("input.source", Value::from("prescribed")),
            ("use_sim_time", Value::from(true)),
        ],
    );
    let mut l = lin(cfg.clone(), np);
    let mut out = vec![];
    for k in 0..=100 {
        l.handle(vec![In::Clock(k as f64 * 0.01)], &mut out);
    }
    let (h, w) = split(out);
    assert_eq!((h.len(), w.len()), (50, 50));
    for (k, m) in h.iter().enumerate() {
        assert!((rel_ns(&m.header.stamp) - (k as i64 + 1) * 20_000_000).abs() <= 1);
    }
    // against the model stepped at 0.1 ms on the same motion (first-order hold both): the
    // 5 ms steps are within 1e-6 m of it
    let model = ModalModel::new(&case::modal_spec(&cfg)).unwrap();
    let mo = motion::from_config(&cfg.motion).unwrap();
    let drive = |t: f64| Drive::from_kinematics(&mo.kinematics(t), cfg.motion.gravity);
    let mut st = equilibrium(&model, &drive(0.0));
    let mut worst = 0.0f64;
    for (k, m) in h.iter().enumerate() {
        for j in 0..200 {
            let t = k as f64 * 0.02 + j as f64 * 1e-4;
            model.advance(&mut st, 1e-4, &drive(t), &drive(t + 1e-4));
        }
        let y = model.outputs(&st, &drive((k + 1) as f64 * 0.02));
        for i in 0..3 {
            worst = worst.max((m.probes[0].elevation[i] - y[i]).abs());
        }
    }
    assert!(worst < 1e-6, "{worst} m");
    // the clock 1.5 s back: a new epoch, the outputs on the grid of the new start
    let mut out = vec![];
    for k in 0..=10 {
        l.handle(vec![In::Clock(-0.5 + k as f64 * 0.01)], &mut out);
    }
    let (h, _) = split(out);
    assert_eq!(l.epoch, 1);
    assert_eq!(h.len(), 5);
    assert!((rel_ns(&h[0].header.stamp) + 480_000_000).abs() <= 1);
    let hist = l.shared.history.lock().unwrap();
    assert_eq!(hist.at(0, 0.5), Lookup::Gone);
    assert!(matches!(hist.at(1, -0.45), Lookup::Found(_)));
}

#[test]
fn a_platform_reset_restarts_the_model_in_a_new_epoch() {
    let (cfg, np) = molin();
    let mut l = lin(cfg, np);
    let mut out = vec![];
    for k in 0..=50 {
        l.handle(vec![pose(10.0 + k as f64 * 0.01, 0.01)], &mut out);
    }
    // the bag restarted 60 s back
    for k in 0..=50 {
        l.handle(vec![pose(-50.0 + k as f64 * 0.01, 0.01)], &mut out);
    }
    let (h, _) = split(out);
    assert_eq!((l.epoch, l.platform_resets), (1, 1));
    assert_eq!(h.len(), 50);
    assert!((rel_ns(&h[25].header.stamp) + 49_980_000_000).abs() <= 1);
    let hist = l.shared.history.lock().unwrap();
    assert!(matches!(hist.at(1, -49.7), Lookup::Found(_)));
    assert_eq!(hist.at(0, 10.2), Lookup::Gone);
}

#[test]
fn non_finite_outputs_are_dropped_counted_and_recovered_from() {
    let (cfg, np) = molin();
    let mut l = lin(cfg, np);
    let mut out = vec![];
    for k in 0..=10 {
        l.handle(vec![pose(k as f64 * 0.01, 0.0)], &mut out);
    }
    assert_eq!(split(std::mem::take(&mut out)).0.len(), 5);
    // a broken model (an infinite forcing coefficient): the state goes NaN
    let good = l.model.as_ref().unwrap().modes[0].force;
    l.model.as_mut().unwrap().modes[0].force[0] = f64::INFINITY;
    for k in 11..=20 {
        l.handle(vec![pose(k as f64 * 0.01, 0.001)], &mut out);
    }
    assert_eq!(
        split(std::mem::take(&mut out)).0.len(),
        0,
        "nothing non-finite is published"
    );
    assert_eq!(l.shared.nonfinite.load(Ordering::Relaxed), 10);
    // mended: it restarts in equilibrium and publishes again
    l.model.as_mut().unwrap().modes[0].force = good;
    for k in 21..=30 {
        l.handle(vec![pose(k as f64 * 0.01, 0.001)], &mut out);
    }
    let (h, _) = split(out);
    assert!(h.len() >= 4, "{}", h.len());
    assert!(h.iter().all(|m| m.probes[0].elevation.iter().all(|v| v.is_finite())));
    assert_eq!(
        l.shared.nonfinite.load(Ordering::Relaxed),
        11,
        "one more: the NaN state it restarted from"
    );
}

#[test]
fn live_changes_rebuild_the_model_keep_common_modes_and_switch_it_off_and_on() {
    let (cfg, np) = molin();
    let mut l = lin(cfg.clone(), np.clone());
    let theta = |t: f64| 1f64.to_radians() * (1.83 * t).sin();
    let mut out = vec![];
    for k in 0..=100 {
        l.handle(vec![pose(k as f64 * 0.01, theta(k as f64 * 0.01))], &mut out);
    }
    assert_eq!(l.model.as_ref().unwrap().modes.len(), 12);
    let before = l.state.clone();
    // two modes per branch (n = 1, 3): the state of those is kept
    let mut c2 = cfg.clone();
    c2.linear.modes = 2;
    c2.run.output_rate = 10.0;
    l.apply_live(c2.clone(), np.clone());
    let m = l.model.as_ref().unwrap();
    assert_eq!(m.modes.len(), 6);
    for (k, f) in m.modes.iter().enumerate() {
        let old = (f.n / 2) * 3 + f.branch; // the old order: n = 1, 3, 5, 7, three branches each
        assert_eq!(
            (l.state.q[k], l.state.qd[k]),
            (before.q[old], before.qd[old]),
            "mode {k}"
        );
    }
    // the output rate: the next output 0.1 s after the last sample
    out.clear();
    for k in 101..=130 {
        l.handle(vec![pose(k as f64 * 0.01, theta(k as f64 * 0.01))], &mut out);
    }
    let (h, _) = split(std::mem::take(&mut out));
    let s: Vec<i64> = h.iter().map(|m| rel_ns(&m.header.stamp)).collect();
    assert_eq!(s.len(), 3);
    for (k, v) in s.iter().enumerate() {
        assert!((v - (1_100_000_000 + k as i64 * 100_000_000)).abs() <= 1, "{s:?}");
    }
    // off: nothing published, the history off; on again: from equilibrium with the drive
    let mut off = c2.clone();
    off.linear.enabled = false;
    l.apply_live(off, np.clone());
    for k in 131..=160 {
        l.handle(vec![pose(k as f64 * 0.01, theta(k as f64 * 0.01))], &mut out);
    }
    assert!(out.is_empty());
    assert_eq!(l.shared.history.lock().unwrap().at(0, 1.5), Lookup::Gone);
    l.apply_live(c2, np);
    for k in 161..=200 {
        l.handle(vec![pose(k as f64 * 0.01, theta(k as f64 * 0.01))], &mut out);
    }
    let (h, _) = split(out);
    assert_eq!(h.len(), 4);
    assert!(matches!(l.shared.history.lock().unwrap().at(0, 1.9), Lookup::Found(_)));
}

#[test]
fn the_linear_parameters_are_declared_described_and_live() {
    let p = ParamSet::declare();
    for (k, ty) in [
        ("linear.enabled", PType::Bool),
        ("linear.modes", PType::Integer),
        ("linear.damping", PType::DoubleArray),
    ] {
        let d = &p.decls[k];
        assert_eq!(d.ty, ty, "{k}");
        assert!(d.live, "{k}");
        assert!(d.description.contains("Default"), "{k}: {}", d.description);
    }
    assert!(p.decls["linear.enabled"].description.contains("linear/loads"));
    assert!(p.decls["linear.damping"].description.contains("[0, 1)"));
    let (_, cfg, _) = p
        .try_set(&[
            ("linear.modes".into(), Value::from(2)),
            ("linear.damping".into(), Value::from(vec![0.01])),
        ])
        .unwrap();
    assert_eq!((cfg.linear.modes, cfg.linear.damping.clone()), (2, vec![0.01]));
    let e = p
        .try_set(&[("linear.damping".into(), Value::from(vec![2.0]))])
        .unwrap_err();
    assert!(e.contains("linear.damping[0]"), "{e}");
    let e = p
        .try_set(&[("linear.damping".into(), Value::from(vec![0.1, 0.2]))])
        .unwrap_err();
    assert!(e.contains("linear.damping"), "{e}");
    // an integer list where doubles are declared
    let (_, cfg, _) = p.try_set(&[("linear.damping".into(), Value::from(vec![0]))]).unwrap();
    assert_eq!(cfg.linear.damping, vec![0.0]);
}
