//! The loads under the node's catch-up skips, offline, a development aid (README "Time",
//! tests/rclpy/test_lag.py). Steps one case as `slosh run` does (outputs on the run.output_rate
//! grid, the loads averaged between outputs), and from time `FROM` on skips `SKIP` s ahead after
//! every `EVERY` s simulated, the liquid state kept, as slosh_node does when it is more than
//! output.max_lag behind: the next output is the first grid time after the skip, and the load
//! meter starts again at it. A skip that is a whole number of steps keeps the solver on its
//! steps; any other leaves a short step before the next output time.
//!
//! ```text
//! cargo run --release --example skip_loads -- config/molin_roll.yaml 3 0.5 0.25 12
//! cargo run --release --example skip_loads -- config/molin_roll.yaml 3 0.5013 0.25 12
//! cargo run --release --example skip_loads -- config/molin_roll.yaml 3 0 0 12   # no skips
//! ```
//!
//! Arguments: config, `FROM` (s), `SKIP` (s, 0 for none), `EVERY` (s simulated between skips),
//! duration (s). Prints each output time with F_z + weight and F_x, then from `FROM` on: the
//! largest |F_z + weight|, the largest departure of one F_z from the mean of its two neighbours
//! (the spike), and the mean F_z + weight, each in % of the weight.
use slosh::case::{reached, Case};
use slosh::config::Config;
use slosh::probe::LoadMeter;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |k: usize| -> f64 { a[k].parse().expect("a number") };
    let cfg = Config::from_yaml_str(&std::fs::read_to_string(&a[1]).unwrap()).unwrap();
    let (from, skip, every, dur) = (arg(2), arg(3), arg(4), arg(5));
    let out_dt = 1.0 / cfg.run.output_rate;
    let mut case = Case::new(&cfg).unwrap();
    let s = &case.solver;
    let weight = cfg.motion.gravity * (0..s.particles.len()).map(|i| s.mass(i)).sum::<f64>();
    let mut meter = LoadMeter::new(&case.solver);
    let (mut next_out, mut next_skip) = (out_dt, from);
    let mut fz = vec![];
    while case.solver.t < dur {
        if skip > 0.0 && case.solver.t >= next_skip - 1e-9 {
            case.solver.t += skip;
            // the node's rule: the first grid time after the new time, with room for a step
            next_out = ((case.solver.t + 1e-6) / out_dt).floor() * out_dt + out_dt;
            meter = LoadMeter::new(&case.solver);
            next_skip = case.solver.t + every;
            println!("skip to {:.4}", case.solver.t);
        }
        let dt = case.dt_toward(next_out);
        let kin = case.motion.kinematics(case.solver.t);
        meter.add(&case.solver.step(&kin, dt));
        if reached(case.solver.t, next_out, case.next_dt()) {
            let l = meter.take(&case.solver).expect("time passed");
            let dev = 100.0 * (l[1] + weight) / weight;
            println!("{:.3} F_z+W {dev:+.3} % F_x {:.1} N/m", case.solver.t, l[0]);
            if case.solver.t >= from {
                fz.push(dev);
            }
            next_out += out_dt;
        }
    }
    let max = fz.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let spike = fz
        .windows(3)
        .fold(0.0f64, |m, w| m.max((w[1] - 0.5 * (w[0] + w[2])).abs()));
    let mean = fz.iter().sum::<f64>() / fz.len().max(1) as f64;
    println!(
        "from {from} s: |F_z + W| max {max:.3} %, spike max {spike:.3} %, mean {mean:+.3} % of the weight ({} outputs)",
        fz.len()
    );
}
