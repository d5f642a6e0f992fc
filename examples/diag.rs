//! Stability diagnostics, a development aid. Steps one case with the solver's own time step
//! (without the output-time clipping of `slosh run`) and prints, every 0.25 s of simulated time
//! and at a divergence, the energy, the phases' centroids and the fastest particle. The
//! divergence traces and dam-break measurements in CHANGELOG.md were made with it.
//!
//! Run it with a configuration file and a simulated duration in s (default 5):
//!
//! ```text
//! cargo run --release --example diag -- config/molin_roll.yaml 10
//! TRACK=120 FROM=5 EVERY=0.1 cargo run --release --example diag -- config/molin_roll.yaml 6
//! ```
//!
//! Each report line holds:
//! - `E`: kinetic plus potential energy per particle, J/kg (potential 9.81 z), relative to the
//!   first report;
//! - `dz/mm`: each phase's centroid height change since the first report, mm;
//! - `front`: the largest x of the particles below z = 2 dx, plus dx/2 (the dam-break front), m;
//! - `t` (s), `ke/N` (kinetic energy per particle, J/kg), `vmax` (m/s) with the fastest particle's
//!   index, position (m), phase and free-surface flag;
//! - `nsurf`: free-surface particles in the last step; `it`: mean PPE iterations since the last
//!   report; `coll`: collisions in the last step.
//!
//! Environment variables:
//! - `PATCH=cx,cz,half`: phase 1 inside the square |x − cx| < half, |z − cz| < half, phase 0
//!   outside (validation row f's patch);
//! - `DAM=a`: keep only the particles with x < a (validation row g's column);
//! - `FROM=t`: first report at t s (default 0);
//! - `EVERY=s`: report interval in s (default 0.25);
//! - `TRACK=k`: also print particle k after every step from `FROM` on (position in units of dx,
//!   velocity, pressure, free-surface flag, PPE iterations, collisions);
//! - `DUMP=t` or `DUMP=t1,t2,...`: write x, z, u, w, p and the free-surface flag of every particle
//!   at that time to /tmp/dump.csv (with several times, /tmp/dump_<t>.csv each).
use slosh::case::Case;
use slosh::config::Config;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&a[1]).unwrap();
    let cfg = Config::from_yaml_str(&text).unwrap();
    let dur: f64 = a.get(2).map(|s| s.parse().unwrap()).unwrap_or(5.0);
    let mut case = Case::new(&cfg).unwrap();
    if let Ok(v) = std::env::var("PATCH") {
        // row f's square patch: phase 1 inside |x-cx|,|z-cz| < half, else phase 0
        let v: Vec<f64> = v.split(',').map(|s| s.parse().unwrap()).collect();
        let p = &mut case.solver.particles;
        for i in 0..p.len() {
            p.phase[i] = ((p.x[i] - v[0]).abs() < v[2] && (p.z[i] - v[1]).abs() < v[2]) as u8;
        }
    }
    if let Ok(v) = std::env::var("DAM") {
        // row g's column: keep only the particles with x < a
        let a: f64 = v.parse().unwrap();
        case.solver.particles.retain_where(|x, _| x < a);
    }
    let mut next: f64 = std::env::var("FROM").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let mut pe0 = 0.0f64;
    let mut cz0: Vec<f64> = Vec::new();
    let mut its = 0usize;
    let mut steps = 0usize;
    while case.solver.t < dur {
        let dt = case.next_dt();
        let kin = case.motion.kinematics(case.solver.t);
        let st = case.solver.step(&kin, dt);
        its += st.ppe.iterations;
        steps += 1;
        if let Ok(tds) = std::env::var("DUMP") {
            // one time, or several separated by commas (then /tmp/dump_<t>.csv each)
            let many = tds.contains(',');
            for td in tds.split(',') {
                let td: f64 = td.parse().unwrap();
                if (case.solver.t - td).abs() < 0.5 * dt {
                    let p = &case.solver.particles;
                    let mut o = String::from("x,z,u,w,p,s\n");
                    let s = case.solver.surface_flags();
                    for i in 0..p.len() {
                        o += &format!(
                            "{},{},{},{},{},{}\n",
                            p.x[i], p.z[i], p.u[i], p.w[i], p.p[i], s[i] as u8
                        );
                    }
                    let path = if many {
                        format!("/tmp/dump_{td}.csv")
                    } else {
                        "/tmp/dump.csv".into()
                    };
                    std::fs::write(path, o).unwrap();
                }
            }
        }
        if let Ok(k) = std::env::var("TRACK") {
            let k: usize = k.parse().unwrap();
            let from: f64 = std::env::var("FROM").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
            if case.solver.t >= from {
                let p = &case.solver.particles;
                println!(
                    "TR t {:.3} x {:.3} z {:.3} u {:.4} w {:.4} p {:.1} surf {} it {} coll {}",
                    case.solver.t,
                    p.x[k] / cfg.solver.dx,
                    p.z[k] / cfg.solver.dx,
                    p.u[k],
                    p.w[k],
                    p.p[k],
                    case.solver.surface_flags()[k] as u8,
                    st.ppe.iterations,
                    st.collisions
                );
            }
        }
        if case.solver.t >= next || st.diverged {
            let p = &case.solver.particles;
            let mut ke = 0.0;
            let mut vmax = 0.0;
            let mut imax = 0;
            let mut pe = 0.0;
            for i in 0..p.len() {
                let v2 = p.u[i] * p.u[i] + p.w[i] * p.w[i];
                ke += 0.5 * v2;
                pe += 9.81 * p.z[i];
                if v2 > vmax {
                    vmax = v2;
                    imax = i;
                }
            }
            if pe0 == 0.0 {
                pe0 = pe;
            }
            print!("E {:9.3e} ", (ke + pe - pe0) / p.len() as f64);
            let mut cz = [0.0f64; 4];
            let mut cn = [0.0f64; 4];
            for i in 0..p.len() {
                cz[p.phase[i] as usize] += p.z[i];
                cn[p.phase[i] as usize] += 1.0;
            }
            if cz0.is_empty() {
                cz0 = (0..4).map(|k| cz[k] / cn[k].max(1.0)).collect();
            }
            print!("dz/mm ");
            for k in 0..4 {
                if cn[k] > 0.0 {
                    print!("{:6.2} ", 1e3 * (cz[k] / cn[k] - cz0[k]));
                }
            }
            let s = case.solver.surface_flags();
            let front = (0..p.len())
                .filter(|&i| p.z[i] < 2.0 * cfg.solver.dx)
                .map(|i| p.x[i])
                .fold(0.0, f64::max);
            print!("front {:.4} ", front + 0.5 * cfg.solver.dx);
            println!(
                "t {:6.2} ke/N {:9.3e} vmax {:7.4} #{} at ({:.3},{:.3}) ph {} surf {} nsurf {} it {:.1} coll {}",
                case.solver.t,
                ke / p.len() as f64,
                vmax.sqrt(),
                imax,
                p.x[imax],
                p.z[imax],
                p.phase[imax],
                s[imax],
                st.surface_particles,
                its as f64 / steps as f64,
                st.collisions
            );
            its = 0;
            steps = 0;
            next += std::env::var("EVERY").ok().and_then(|s| s.parse().ok()).unwrap_or(0.25);
            if st.diverged {
                break;
            }
        }
    }
}
