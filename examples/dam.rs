// Dam-break development aid: runs row g's case and writes /tmp/dam_<T>.csv at given T.
use slosh::case::Case;
use slosh::config::Config;
fn main() {
    let a = 0.1;
    let mut cfg = Config::default();
    cfg.solver.dx = a / 20.0;
    cfg.solver.dt = 0.0005;
    cfg.tank.length = 5.0 * a;
    cfg.tank.height = 3.0 * a;
    cfg.layers.names = vec!["water".into()];
    cfg.layers.density = vec![1000.0];
    cfg.layers.viscosity = vec![1e-3];
    cfg.layers.thickness = vec![2.0 * a];
    cfg.layers.surface_tension = vec![0.0];
    cfg.probes.x = vec![0.01];
    if let Ok(k) = std::env::var("DK") {
        cfg.solver.density_kernel = k;
    }
    let mut case = Case::new(&cfg).unwrap();
    let p = &mut case.solver.particles;
    let keep: Vec<usize> = (0..p.len()).filter(|&i| p.x[i] < a).collect();
    for v in [&mut p.x, &mut p.z, &mut p.u, &mut p.w, &mut p.p] {
        *v = keep.iter().map(|&i| v[i]).collect();
    }
    p.phase = keep.iter().map(|&i| p.phase[i]).collect();
    let ts = (a / (2.0 * 9.81)).sqrt();
    let kin = case.motion.kinematics(0.0);
    for tt in std::env::args().skip(1).map(|s| s.parse::<f64>().unwrap()) {
        while case.solver.t < tt * ts - 1e-12 {
            let dt = (tt * ts - case.solver.t).min(0.0005);
            let st = case.solver.step(&kin, dt);
            if case.solver.max_speed() > 2.9 {
                let p = &case.solver.particles;
                let i = (0..p.len())
                    .max_by(|&a, &b| (p.u[a].hypot(p.w[a])).total_cmp(&p.u[b].hypot(p.w[b])))
                    .unwrap();
                eprintln!(
                    "t {:.4} fastest x {:.2} z {:.2} dx  u {:.3} w {:.3} p {:.0} surf {} it {} res {:.1e}",
                    case.solver.t,
                    p.x[i] / 0.005,
                    p.z[i] / 0.005,
                    p.u[i],
                    p.w[i],
                    p.p[i],
                    case.solver.surface_flags()[i],
                    st.ppe.iterations,
                    st.ppe.residual
                );
            }
            if st.collisions > 0 || st.clamped > 0 {
                eprintln!(
                    "t {:.4} coll {} clamped {} vmax {:.3}",
                    case.solver.t,
                    st.collisions,
                    st.clamped,
                    case.solver.max_speed()
                );
            }
        }
        let p = &case.solver.particles;
        let s = case.solver.surface_flags();
        let mut o = String::from("x,z,u,w,p,s\n");
        for i in 0..p.len() {
            o += &format!(
                "{},{},{},{},{},{}\n",
                p.x[i], p.z[i], p.u[i], p.w[i], p.p[i], s[i] as u8
            );
        }
        std::fs::write(format!("/tmp/dam_{tt}.csv"), o).unwrap();
        println!("T {tt} vmax {:.3}", case.solver.max_speed());
    }
}
