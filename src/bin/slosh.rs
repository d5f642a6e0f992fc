//! `slosh`: the offline command line — linear modes, offline runs, benchmark.

/// mimalloc: per-step work arrays are allocated from parallel tasks (README "Benchmark").
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::{Parser, Subcommand};
use slosh::case::{interface_names, layer_specs, modal_spec, Case};
use slosh::config::Config;
use slosh::modes::state_space::StateSpace;
use slosh::record::offline::OfflineRecorder;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "slosh", version, about = "Multiphase MPS sloshing simulator (offline tools)")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Linear natural frequencies and mode shapes (n = 1..4) of the configured layers; with
    /// --state-space, also the forced, damped modal model (the `linear:` section) as a JSON
    /// state space (A, B, C, D) for control design.
    Modes {
        config: PathBuf,
        /// Write the modal model's continuous-time state space to FILE (JSON).
        #[arg(long, value_name = "FILE")]
        state_space: Option<PathBuf>,
        /// With --state-space: write the zero-order-hold discretisation with sample time DT (s).
        #[arg(long, value_name = "DT", requires = "state_space")]
        discrete: Option<f64>,
    },
    /// Run a case offline and write probes.csv, loads.csv, summary.json, elevations.png.
    Run {
        config: PathBuf,
        /// Simulated duration in s (default: run.duration of the config).
        #[arg(long)]
        duration: Option<f64>,
        /// Particle spacing in m (default: solver.dx of the config); solver.dt (the step, or the
        /// cap of the CFL step) is scaled in proportion, as `slosh bench` does.
        #[arg(long)]
        dx: Option<f64>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Also record the interface heights and loads to a rosbag2 MCAP bag directory DIR
        /// (must not exist or be empty), stamped with simulation time.
        #[arg(long, value_name = "DIR")]
        record: Option<PathBuf>,
    },
    /// Print the RIHS01 type hash (ROS 2 REP 2011) of every message type the recorder has a
    /// definition for, one `TYPE HASH` line each, the same hashes the bags' metadata.yaml holds.
    TypeHashes {
        /// Also hash TYPE from a .msg FILE (`pkg/msg/Type=path`; repeatable; may be referenced
        /// by the other types given).
        #[arg(long = "msg", value_name = "TYPE=FILE")]
        msgs: Vec<String>,
    },
    /// Real-time factors of the Molin roll case (dx 0.02, 0.01, 0.005 m) and peer_sway (0.02, 0.01 m),
    /// with the configured dt scaled in proportion to dx.
    Bench {
        /// Folder holding molin_roll.yaml and peer_sway.yaml.
        #[arg(long, default_value = "config")]
        configs: PathBuf,
        /// Simulated seconds timed per case at dx = 0.02 m (halved at each finer dx).
        #[arg(long, default_value_t = 2.0)]
        duration: f64,
        /// Simulated seconds run before the timing starts, so a developed flow is timed and not
        /// the quiet start (issue 15).
        #[arg(long, default_value_t = 5.0)]
        spin_up: f64,
        /// Cases as `name:dx` (comma-separated); default all five.
        #[arg(long, value_delimiter = ',')]
        cases: Vec<String>,
    },
}

fn load(path: &std::path::Path, dx: Option<f64>) -> Result<Config, String> {
    Config::from_file_at_dx(path, dx).map_err(|e| e.to_string())
}

/// The case of a configuration file, with `--dx` applied ([`load`]).
fn load_case(path: &std::path::Path, dx: Option<f64>) -> Result<Case, String> {
    Case::new(&load(path, dx)?)
}

/// Process CPU time (user + system) in seconds, from /proc/self/stat.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = 100.0; // USER_HZ on Linux
    match (
        f.get(11).and_then(|v| v.parse::<f64>().ok()),
        f.get(12).and_then(|v| v.parse::<f64>().ok()),
    ) {
        (Some(u), Some(sy)) => (u + sy) / tick,
        _ => f64::NAN,
    }
}

/// `slosh modes`: the table, and the state-space file when asked for.
fn modes(config: &std::path::Path, state_space: Option<&std::path::Path>, discrete: Option<f64>) -> Result<(), String> {
    let cfg = load(config, None)?;
    let g = cfg.motion.gravity;
    let table = slosh::modes::format_table(&layer_specs(&cfg), &cfg.layers.names, cfg.tank.length, g, 4)
        .map_err(|e| e.to_string())?;
    print!("{table}");
    let Some(path) = state_space else {
        return Ok(());
    };
    let model = slosh::modes::forced::ModalModel::new(&modal_spec(&cfg)).map_err(|e| e.to_string())?;
    let (probes, interfaces) = (&cfg.probes.names, interface_names(&cfg));
    let ss = match discrete {
        Some(dt) if dt.is_finite() && dt > 0.0 => StateSpace::discrete(&model, probes, &interfaces, dt),
        Some(dt) => return Err(format!("--discrete = {dt}: expected a positive sample time in s")),
        None => StateSpace::continuous(&model, probes, &interfaces),
    };
    std::fs::write(path, ss.to_json()).map_err(|e| format!("{}: {e}", path.display()))?;
    println!(
        "state space: {} states, {} inputs, {} outputs ({}) -> {}",
        ss.a.len(),
        ss.inputs.len(),
        ss.outputs.len(),
        ss.time_domain,
        path.display()
    );
    Ok(())
}

/// `slosh type-hashes`: the built-in types, then those given with `--msg`.
fn type_hashes(msgs: &[String]) -> Result<(), String> {
    use slosh::record::{schema, type_hash};
    let mut extra = Vec::new();
    for m in msgs {
        let (name, path) = m
            .split_once('=')
            .ok_or_else(|| format!("--msg {m}: expected pkg/msg/Type=FILE"))?;
        let text = std::fs::read_to_string(path).map_err(|e| format!("--msg {m}: {e}"))?;
        extra.push((name.to_string(), text));
    }
    let names = schema::builtin_types()
        .map(str::to_string)
        .chain(extra.iter().map(|(n, _)| n.clone()));
    for name in names {
        println!("{name} {}", type_hash::rihs01(&name, &extra)?);
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Modes {
            config,
            state_space,
            discrete,
        } => match modes(&config, state_space.as_deref(), discrete) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::TypeHashes { msgs } => match type_hashes(&msgs) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Run {
            config,
            duration,
            dx,
            out,
            quiet,
            record,
        } => {
            let mut case = match load_case(&config, dx) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let dur = duration.unwrap_or(case.cfg.run.duration);
            if !(dur > 0.0 && dur.is_finite()) {
                eprintln!("error: --duration = {dur}: expected a positive number of seconds");
                return ExitCode::from(2);
            }
            let bar = indicatif::ProgressBar::new((dur * 1000.0) as u64);
            if quiet {
                bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            }
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {msg} ETA {eta}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let mut recorder = match record.as_deref().map(|d| OfflineRecorder::open(d, &case)).transpose() {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: --record: {e}");
                    return ExitCode::from(2);
                }
            };
            let start = std::time::Instant::now();
            let series = slosh::run::simulate(&mut case, dur, |t, s| {
                if let Some(r) = recorder.as_mut() {
                    r.update(s);
                }
                bar.set_position((t * 1000.0) as u64);
                let rtf = t / start.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!("t = {t:.2} s  RTF {rtf:.2}"));
            });
            bar.finish_and_clear();
            if let Some(mut r) = recorder.take() {
                r.update(&series);
                match r.finish() {
                    Ok(sum) => {
                        if sum.dropped > 0 || sum.error.is_some() {
                            eprintln!(
                                "warning: recording {}: {} messages dropped, {} lost to write errors{}",
                                sum.dir.display(),
                                sum.dropped,
                                sum.lost_to_errors,
                                sum.error.map(|e| format!(" ({e})")).unwrap_or_default()
                            );
                        } else {
                            println!("recorded {} messages to {}", sum.messages, sum.dir.display());
                        }
                    }
                    Err(e) => eprintln!("warning: closing the recording: {e}"),
                }
            }
            if let Err(e) = slosh::run::write_outputs(&out, &series, &case) {
                eprintln!("error: writing {}: {e}", out.display());
                return ExitCode::from(1);
            }
            if let Some(t) = series.diverged_at {
                eprintln!("error: the solver diverged at t = {t:.3} s (a particle exceeded 20 m/s or the state became non-finite); outputs up to then are in {}", out.display());
                return ExitCode::from(3);
            }
            println!(
                "{} particles, {} steps, {:.2} s simulated in {:.2} s (RTF {:.3}); outputs in {}",
                series.particles_start,
                series.steps,
                dur,
                series.wall_seconds,
                dur / series.wall_seconds,
                out.display()
            );
            ExitCode::SUCCESS
        }
        Cmd::Bench {
            configs,
            duration,
            spin_up,
            cases,
        } => {
            let all = [
                ("molin_roll", 0.02),
                ("molin_roll", 0.01),
                ("molin_roll", 0.005),
                ("peer_sway", 0.02),
                ("peer_sway", 0.01),
            ];
            let mut chosen: Vec<(String, f64)> = vec![];
            for c in &cases {
                match c.split_once(':').map(|(n, d)| (n, d.parse::<f64>())) {
                    Some((n, Ok(d))) if d > 0.0 => chosen.push((n.to_string(), d)),
                    _ => {
                        eprintln!("error: --cases entry `{c}`: expected name:dx, e.g. molin_roll:0.02");
                        return ExitCode::from(2);
                    }
                }
            }
            if chosen.is_empty() {
                chosen = all.iter().map(|(n, d)| (n.to_string(), *d)).collect();
            }
            if !(spin_up >= 0.0 && spin_up.is_finite()) {
                eprintln!("error: --spin-up = {spin_up}: expected a non-negative number of seconds");
                return ExitCode::from(2);
            }
            println!("Timed over {duration} s × dx/0.02 of simulated time after a {spin_up} s spin-up (not timed).");
            println!();
            println!("| case | dx (m) | particles | mean dt (s) | steps/s | real-time factor | CPU-s per sim-s | mean PPE iters | ns per particle-step |");
            println!("|---|---|---|---|---|---|---|---|---|");
            // the stage split of each case, printed after the main table
            let mut splits = Vec::new();
            for (name, dx) in chosen {
                let path = configs.join(format!("{name}.yaml"));
                let mut case = match load_case(&path, Some(dx)) {
                    Ok(c) => c,
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(2);
                    }
                };
                let dur = duration * dx / 0.02;
                let spun = slosh::run::simulate(&mut case, spin_up, |_, _| {});
                if let Some(t) = spun.diverged_at {
                    eprintln!("warning: {name} at dx = {dx} diverged during the spin-up at t = {t:.2} s; skipped");
                    continue;
                }
                let n = case.solver.particles.len();
                let cpu0 = cpu_seconds();
                let s = slosh::run::simulate(&mut case, dur, |_, _| {});
                let cpu = cpu_seconds() - cpu0;
                let steps = s.steps as f64;
                let dur = match s.diverged_at {
                    Some(t) => {
                        eprintln!(
                            "warning: {name} at dx = {dx} diverged at t = {t:.2} s; rates are over the steps before it"
                        );
                        t
                    }
                    None => dur,
                };
                println!(
                    "| {name} | {dx} | {n} | {:.2e} | {:.0} | {:.3} | {:.2} | {:.1} | {:.0} |",
                    dur / steps,
                    steps / s.wall_seconds,
                    dur / s.wall_seconds,
                    cpu / dur,
                    s.ppe_iterations as f64 / steps,
                    s.wall_seconds * 1e9 / (steps * n as f64)
                );
                splits.push((name, dx, s.stage_times, s.probe_seconds, s.wall_seconds));
            }
            println!();
            println!("Share of the wall time per stage (%; `mps::StageTimes`, probes = sampling outputs):");
            println!();
            println!("| case | dx (m) | search | predict | PPE assembly | PPE solve | correction | stabilisers | probes | other |");
            println!("|---|---|---|---|---|---|---|---|---|---|");
            for (name, dx, t, probes, wall) in splits {
                let pc = |v: f64| 100.0 * v / wall.max(1e-12);
                println!(
                    "| {name} | {dx} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                    pc(t.search),
                    pc(t.predict),
                    pc(t.assemble),
                    pc(t.solve),
                    pc(t.correct),
                    pc(t.stabilise),
                    pc(probes),
                    pc(wall - t.total() - probes)
                );
            }
            ExitCode::SUCCESS
        }
    }
}

#[cfg(test)]
mod tests {
    use super::load;
    use slosh::config::DtMode;

    fn config(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config")
            .join(name)
    }

    #[test]
    fn dx_override_scales_the_step_or_its_cap() {
        // the CFL cap of the Molin files (0.008 s at dx 0.02) keeps its ratio to dx
        let c = load(&config("molin_roll.yaml"), Some(0.01)).unwrap();
        assert_eq!(c.solver.dt_mode, DtMode::Cfl);
        assert!(
            (c.solver.dx - 0.01).abs() < 1e-15 && (c.solver.dt - 0.004).abs() < 1e-15,
            "{}",
            c.solver.dt
        );
        // a fixed step scales the same way; no override leaves the file's values
        let fixed = std::env::temp_dir().join(format!("slosh_dx_override_{}.yaml", std::process::id()));
        std::fs::write(
            &fixed,
            "slosh_node:\n  ros__parameters:\n    solver: {dx: 0.02, dt: 0.002}\n",
        )
        .unwrap();
        let c = load(&fixed, Some(0.04));
        std::fs::remove_file(&fixed).unwrap();
        let c = c.unwrap();
        assert_eq!(c.solver.dt_mode, DtMode::Fixed);
        assert!((c.solver.dt - 0.004).abs() < 1e-15, "{}", c.solver.dt);
        let c = load(&config("peer_sway.yaml"), None).unwrap();
        assert_eq!((c.solver.dx, c.solver.dt), (0.01, 0.004));
        // an override out of range is refused by name
        let e = load(&config("molin_roll.yaml"), Some(0.5)).unwrap_err();
        assert!(e.contains("solver.dx"), "{e}");
    }
}
