//! Criterion micro-benchmarks: one solver step and one neighbour-list build on the Molin case
//! at dx = 0.02 m. The real-time factor table comes from `slosh bench`.
use criterion::{criterion_group, criterion_main, Criterion};
use slosh::case::Case;
use slosh::config::Config;

fn step(c: &mut Criterion) {
    let mut cfg = Config::default();
    cfg.solver.dx = 0.02;
    let mut case = Case::new(&cfg).unwrap();
    let kin = case.motion.kinematics(0.0);
    c.bench_function("molin_dx0.02_step", |b| b.iter(|| case.solver.step(&kin, 0.002)));
    let p = case.solver.particles.clone();
    c.bench_function("neighbours_dx0.02", |b| {
        let mut g = slosh::mps::neighbours::CellGrid::default();
        let mut l = slosh::mps::neighbours::NeighbourList::default();
        b.iter(|| slosh::mps::neighbours::build(&mut g, &mut l, &p.x, &p.z, p.len(), 0.08, [-0.1, 1.2, -0.1, 1.0]))
    });
}

criterion_group!(benches, step);
criterion_main!(benches);
