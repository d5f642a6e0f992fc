//! The catch-up rule (`output.max_lag`, `ros::catch_up`) on the solver loop, without DDS:
//! [`Rig`] of solver_loop_tests.rs driven faster than the loop steps, or with a jump in the
//! input. A child of those tests, so it shares their rig and checks.

use super::*;

/// s between two samples of [`drive_faster_than_it_steps`]: not a whole number of the case's
/// 2 ms steps, so a skip to the newest sample's stamp would leave a short step behind it.
const SPACING: f64 = 0.0103;
/// s, the test case's time step.
const DT: f64 = 0.002;

/// The test case at rest, fed [`SPACING`] s of samples per turn of the loop while each turn
/// steps at most [`DT`]: the solver falls 8.3 ms further behind on every turn that does not
/// skip. Returns the skips seen from outside (solver time jumping on a turn that did not step:
/// from, to, in s since the base) and the simulated seconds (the sum of the steps). Every step
/// is a whole one, skips or not.
fn drive_faster_than_it_steps(r: &mut Rig, turns: usize, max_lag: f64) -> (Vec<(f64, f64)>, f64) {
    let (mut seen, mut simulated) = (vec![], 0.0);
    for _ in 0..turns {
        r.rest_sample(if r.newest.is_finite() { r.newest + SPACING } else { 0.0 });
        let before = r.sl.case.as_ref().map(|_| r.now());
        let stepped = r.sl.turn(&r.input, &r.out, &r.live);
        let Some(before) = before else { continue };
        let moved = r.now() - before;
        if stepped {
            assert!((moved - DT).abs() < 1e-9, "a step of {moved} s");
            simulated += moved;
        } else if moved > 0.0 {
            // to less than one step before the newest input, on whole steps
            let (lag, n) = (r.newest - r.now(), moved / DT);
            assert!(
                (0.0..DT).contains(&lag) && (n - n.round()).abs() < 1e-6,
                "lag {lag}, {n} steps"
            );
            seen.push((before, r.now()));
        }
        assert!(r.now() <= r.newest + 1e-9, "{} past {}", r.now(), r.newest);
        // checked where the loop steps or skips: never further behind than max_lag (the node's
        // lag can exceed it by the input that arrives during one step)
        if max_lag > 0.0 {
            assert!(r.newest - r.now() <= max_lag + 1e-9, "lag {} s", r.newest - r.now());
        }
    }
    r.collect();
    (seen, simulated)
}

#[test]
fn a_solver_further_behind_than_max_lag_skips_ahead_keeping_its_state_and_the_grid() {
    let (cfg, mut np) = config(&[]);
    assert_eq!(np.output.max_lag, 0.5, "the default");
    np.output.max_lag = 0.1;
    let mut r = Rig::new(cfg, np);
    // up to the first skip: the particles before and after it are the same
    let (seen, sim0) = drive_faster_than_it_steps(&mut r, 12, 0.1);
    assert!(seen.is_empty(), "{seen:?}");
    let p0 = r.sl.case.as_ref().unwrap().solver.particles.clone();
    let (seen, sim1) = drive_faster_than_it_steps(&mut r, 1, 0.1);
    assert_eq!(sim1, 0.0);
    assert_eq!(seen.len(), 1, "the 13th turn is 0.1016 s behind: it skips");
    let p1 = &r.sl.case.as_ref().unwrap().solver.particles;
    assert!(p1.x == p0.x && p1.z == p0.z && p1.u == p0.u && p1.w == p0.w && p1.p == p0.p);
    // 3 s of stamps in 300 turns
    let (more, sim2) = drive_faster_than_it_steps(&mut r, 287, 0.1);
    let simulated = sim0 + sim2;
    let seen: Vec<_> = seen.into_iter().chain(more).collect();
    let skipped: f64 = seen.iter().map(|(a, b)| b - a).sum();
    // each skip starts more than max_lag behind, and at most one turn's input more; it ends
    // less than a step before the input
    for (a, b) in &seen {
        assert!(b - a > 0.1 - DT && b - a <= 0.1 + SPACING + 1e-9, "skip {a} -> {b}");
    }
    let (now, newest) = (r.now(), r.newest);
    assert!((newest - 299.0 * SPACING).abs() < 1e-9, "{newest}");
    // solver time is the simulated time plus the skipped: nothing else moved it
    assert!((now - simulated - skipped).abs() < 1e-9, "{now} {simulated} {skipped}");
    // a skip every 12 or 13 turns from the 13th
    assert!((22..=25).contains(&seen.len()), "{} skips", seen.len());
    let total = r.sl.skips_total;
    assert_eq!(total.count, seen.len() as u64);
    assert!((total.seconds - skipped).abs() < 1e-9, "{} vs {skipped}", total.seconds);
    // outputs: stamps increasing and on the 20 ms grid from the first sample (a skip leaves a
    // gap in it), every value finite, the loads hydrostatic (at rest)
    for s in [
        stamps(r.heights.iter().map(|m| &m.header)),
        stamps(r.loads.iter().map(|m| &m.header)),
    ] {
        assert!(s.len() >= 20, "{} outputs", s.len());
        assert!(s.windows(2).all(|w| w[1] > w[0]), "stamps not increasing: {s:?}");
        assert!(s.iter().all(|v| (v + 1) % OUT_NS <= 2), "off the grid: {s:?}");
    }
    assert!(r
        .heights
        .iter()
        .all(|m| m.probes.iter().all(|p| p.elevation.iter().all(|e| e.is_finite()))));
    assert_hydrostatic(&r.loads, 0.005);
    // the diagnostics: counts, the last interval as stamps, the real-time factor of the steps
    // only (the window's wall time set to 10 s)
    r.sl.win.wall0 = Some(Instant::now() - Duration::from_secs(10));
    let d = r.diag();
    let v = |k: &str| value(&d, "slosh_node: solver", k).unwrap().to_string();
    assert_eq!(v("lag_skips"), seen.len().to_string());
    assert_eq!(v("lag_skips_total"), seen.len().to_string());
    assert_eq!(v("lag_skipped_total_s"), format!("{skipped:.4}"));
    assert_eq!(v("max_lag_s"), "0.1");
    let (a, b) = seen[seen.len() - 1];
    let text = |t: f64| catch_up::stamp_text(Time::from_nanos(BASE_NS + (t * 1e9).round() as i64));
    assert_eq!((v("lag_last_skip_from"), v("lag_last_skip_to")), (text(a), text(b)));
    let rtf: f64 = v("real_time_factor").parse().unwrap();
    assert!(
        (rtf - simulated / 10.0).abs() < 1e-3 * simulated / 10.0 + 1e-4,
        "{rtf} vs {}",
        simulated / 10.0
    );
    assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
    assert!(
        d.status[0]
            .message
            .contains(&format!("skipped ahead to the newest input {} time(s)", seen.len())),
        "{}",
        d.status[0].message
    );
    assert_eq!(
        d.status[1].message,
        format!(
            "solver behind by more than output.max_lag: skipped ahead to the newest input (x{})",
            seen.len()
        )
    );
    // the next period counts from zero and keeps the totals
    let d = r.diag();
    assert_eq!(value(&d, "slosh_node: solver", "lag_skips"), Some("0"));
    assert_eq!(
        value(&d, "slosh_node: solver", "lag_skips_total"),
        Some(seen.len().to_string().as_str())
    );
}

#[test]
fn max_lag_0_never_skips_and_a_live_max_lag_bounds_the_lag_again() {
    let (cfg, mut np) = config(&[]);
    np.output.max_lag = 0.0;
    let mut r = Rig::new(cfg.clone(), np.clone());
    let (seen, simulated) = drive_faster_than_it_steps(&mut r, 100, 0.0);
    assert!(seen.is_empty() && r.sl.skips_total == Skips::default(), "{seen:?}");
    // every turn stepped but the first (it started the case): 2 ms each; the lag grew to
    // 99 · 10.3 − 198 ms
    assert!(
        (simulated - 0.198).abs() < 1e-9 && (r.now() - 0.198).abs() < 1e-9,
        "{simulated}"
    );
    let d = r.diag();
    assert_eq!(value(&d, "slosh_node: solver", "lag_s"), Some("0.8217"));
    assert_eq!(value(&d, "slosh_node: solver", "lag_skips_total"), Some("0"));
    assert_eq!(value(&d, "slosh_node: solver", "lag_last_skip_from"), Some("none"));
    assert!(d.status[0].message.starts_with("cannot keep up:") && d.status[0].message.ends_with("lag 0.82 s"));
    // output.max_lag set to 0.5 while running: the next turn skips the 0.832 s to the newest
    np.output.max_lag = 0.5;
    *r.live.lock().unwrap() = Some((cfg, np));
    let (seen, _) = drive_faster_than_it_steps(&mut r, 1, 0.5);
    assert_eq!(seen.len(), 1);
    assert!((seen[0].1 - seen[0].0 - 0.832).abs() < 1e-9, "{seen:?}");
    assert!((r.now() - 100.0 * SPACING).abs() < 1e-9);
}

#[test]
fn a_jump_in_the_input_skips_once_and_the_linear_comparison_does_not_span_it() {
    let (cfg, np) = config(&[]);
    let mut lin = crate::ros::linear::LinearLoop::new(cfg.clone(), np.clone(), Arc::new(TimeBase::default())).unwrap();
    let mut r = Rig::new(cfg, np);
    r.sl.linear = Some(lin.shared());
    let mut feed = |r: &mut Rig, t: f64| {
        r.rest_sample(t);
        let tw = Sample::Twist {
            t,
            v: [0.0; 3],
            w: [0.0; 3],
        };
        let po = Sample::Pose {
            t,
            p: [0.0; 3],
            q: [0.0, 0.0, 0.0, 1.0],
        };
        lin.handle(vec![In::Sample(tw), In::Sample(po)], &mut vec![]);
    };
    for k in 0..=20 {
        feed(&mut r, k as f64 * 0.01);
    }
    r.settle();
    let compared = |r: &mut Rig| {
        value(&r.diag(), "slosh_node: linear", "linear_rms_compared_outputs")
            .unwrap()
            .to_string()
    };
    assert_eq!(compared(&mut r), "10");
    // the next sample 0.7 s later (within input.max_gap, so no input reset): one skip of 0.7 s
    // at the default max_lag 0.5
    feed(&mut r, 0.9);
    r.settle();
    assert_eq!(r.sl.skips_total.count, 1);
    assert!((r.sl.skips_total.seconds - 0.7).abs() < 1e-9);
    assert_eq!((r.sl.total_resets, r.heights.len()), (0, 10));
    assert_eq!(compared(&mut r), "0", "the window starts again at the skip");
    for k in 91..=100 {
        feed(&mut r, k as f64 * 0.01);
    }
    r.settle();
    // outputs go on from the first grid time after the skip (0.92 s), finite and hydrostatic
    let s = stamps(r.heights.iter().map(|m| &m.header));
    assert_eq!(s.len(), 15);
    assert_grid(&s[10..], 920_000_000);
    assert_eq!(r.loads.len(), 15);
    assert_hydrostatic(&r.loads, 0.005);
    assert_eq!(compared(&mut r), "5");
    assert_eq!(r.sl.compare.missed, 0);
}

/// The largest departure of a message's F_z from the mean of its two neighbours, N: what a
/// skip that leaves a short step puts into the loads (README "Time"), not the sloshing, which
/// moves F_z smoothly.
fn fz_spike(loads: &[WrenchStamped]) -> f64 {
    let fz: Vec<f64> = loads.iter().map(|w| w.wrench.force.z).collect();
    fz.windows(3)
        .map(|w| (w[1] - 0.5 * (w[0] + w[2])).abs())
        .fold(0.0, f64::max)
}

/// The test case rolled by θ = 2° (1 − cos ωt), ω = 1 rad/s, about the platform origin, its
/// water's centroid on the roll axis (mount.xyz [-0.3, 0, 0]), fed 6 ms of samples per turn of
/// the loop while each turn steps at most 2 ms: a real-time factor of 1/3, as
/// tests/rclpy/test_lag.py's Molin case on the 2-core machine. Returns the loads after the
/// first second of input and the skips.
///
/// Why ω = 1 rad/s: the skips compress the motion's time line by the real-time factor, so the
/// water is rolled at about 3 rad/s, below its first mode (6.3 rad/s). At ω = 2 rad/s it is
/// rolled near that mode; the sloshing grows (F_z swung by up to 6.5 % of the weight
/// within 6 s, README "Time"), which this test is not about.
fn rolled_at_a_third_of_real_time(max_lag: f64, turns: usize) -> (Vec<WrenchStamped>, u64) {
    let (cfg, mut np) = config(&[("mount.xyz", serde_yaml_ng::from_str("[-0.3, 0.0, 0.0]").unwrap())]);
    np.output.max_lag = max_lag;
    let mut r = Rig::new(cfg, np);
    let (amp, w) = (2f64.to_radians(), 1.0);
    for k in 0..turns {
        let t = k as f64 * 0.006;
        r.roll_sample(t, amp * (1.0 - (w * t).cos()), amp * w * (w * t).sin());
        r.sl.turn(&r.input, &r.out, &r.live);
    }
    r.collect();
    let from = BASE_NS + 1_000_000_000;
    let loads = r
        .loads
        .into_iter()
        .filter(|m| m.header.stamp.to_nanos() > from)
        .collect();
    (loads, r.sl.skips_total.count)
}

/// Skips on whole steps leave no spike in F_z: under a skip every 0.25 s simulated, no message
/// departs from the mean of its neighbours by more than 0.5 % of the weight (measured 0.29 %: the
/// water rings after each jump in the motion; 0.10 % for the same input without skips). The
/// short step that skipping to the input's own stamp left put 2.4 % there (Molin dx 0.02,
/// examples/skip_loads.rs) and 10–14 % in the node.
#[test]
fn a_rolled_tank_skipped_on_whole_steps_has_no_spike_in_f_z() {
    let (quiet, none) = rolled_at_a_third_of_real_time(0.0, 1500);
    let (skipped, n) = rolled_at_a_third_of_real_time(0.5, 1500);
    assert_eq!(none, 0);
    assert!(n >= 5, "{n} skips");
    assert!(
        quiet.len() >= 50 && skipped.len() >= 50,
        "{} {}",
        quiet.len(),
        skipped.len()
    );
    let (a, b) = (fz_spike(&quiet) / WEIGHT, fz_spike(&skipped) / WEIGHT);
    assert!(
        b <= 0.005,
        "spike {:.3} % with skips, {:.3} % without",
        100.0 * b,
        100.0 * a
    );
}
