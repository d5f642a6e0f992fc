//! Offline runs: advance a case, sample probes and loads at the output rate, run the linear
//! modal model on the same motion, write `probes.csv`, `loads.csv`, `linear.csv`,
//! `summary.json`, `elevations.png` and `loads.png` ([`plots`]).

pub mod plots;

use crate::case::Case;
use crate::modes::forced::Drive;
use crate::mps::StageTimes;
use crate::probe::{self, LoadMeter};
use std::io::Write;
use std::path::Path;

/// Time series of one run.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub t: Vec<f64>,
    /// Column names `<probe>/<interface>`.
    pub names: Vec<String>,
    /// One column per name, NaN where an interface was not found.
    pub columns: Vec<Vec<f64>>,
    /// (t, fx, fz, my), N, N, N·m in the tank frame, scaled by the tank breadth.
    pub loads: Vec<[f64; 4]>,
    pub particles_start: usize,
    pub particles_end: usize,
    pub steps: usize,
    pub ppe_iterations: usize,
    pub wall_seconds: f64,
    /// Wall time of the solver's stages summed over the run (s).
    pub stage_times: StageTimes,
    /// Wall time of the probe and load sampling (s), after the first sample at the start; the
    /// `on_output` callback (a progress bar) is not in it.
    pub probe_seconds: f64,
    pub clamped: usize,
    /// Simulation time at which the solver diverged (the run stopped there), if it did.
    pub diverged_at: Option<f64>,
    /// The linear modal model at the sample times `t` (`modes::forced`, the `linear:` section):
    /// the elevation columns in the order of `columns`, then fx, fz, my (N, N, N·m, times the
    /// breadth). Empty when `linear.enabled` is false.
    pub linear: Vec<Vec<f64>>,
    /// World pose of the tank origin at the sample times: x, z (m) and θ (rad).
    pub motion: Vec<[f64; 3]>,
}

/// Runs `case` for `duration` simulated seconds. `on_output(t)` is called after each sample
/// (for a progress bar).
pub fn simulate(case: &mut Case, duration: f64, mut on_output: impl FnMut(f64, &Series)) -> Series {
    let cfg = case.cfg.clone();
    let mut s = Series {
        particles_start: case.solver.particles.len(),
        ..Default::default()
    };
    for (pn, _) in cfg.probes.names.iter().zip(&cfg.probes.x) {
        for iname in &case.interface_names {
            s.names.push(format!("{pn}/{iname}"));
        }
    }
    s.columns = vec![vec![]; s.names.len()];
    let out_dt = 1.0 / cfg.run.output_rate;
    let breadth = cfg.tank.breadth;
    let mut meter = LoadMeter::new(&case.solver);
    let t_end = case.solver.t + duration;
    let mut next_out = case.solver.t;
    let start = std::time::Instant::now();
    let g = cfg.motion.gravity;
    let model = if cfg.linear.enabled {
        crate::modes::forced::ModalModel::new(&crate::case::modal_spec(&cfg)).ok()
    } else {
        None
    };
    let mut modal = model.as_ref().map(|m| (m.rest_state(), case.solver.t));
    if let Some(m) = &model {
        s.linear = vec![vec![]; m.c.len()];
    }
    let sample = |case: &Case, s: &mut Series, modal: &mut Option<(crate::modes::forced::ModalState, f64)>| {
        s.t.push(case.solver.t);
        let pose = case.motion.pose(case.solver.t);
        s.motion.push([pose.x, pose.z, pose.theta]);
        if let (Some(m), Some((st, t_last))) = (&model, modal.as_mut()) {
            // two first-order-hold substeps per output interval
            let drive = |t: f64| Drive::from_kinematics(&case.motion.kinematics(t), g);
            let (ta, tb) = (*t_last, case.solver.t);
            let tm = 0.5 * (ta + tb);
            m.advance(st, tm - ta, &drive(ta), &drive(tm));
            m.advance(st, tb - tm, &drive(tm), &drive(tb));
            *t_last = tb;
            for (k, y) in m.outputs(st, &drive(tb)).into_iter().enumerate() {
                s.linear[k].push(y);
            }
        }
        let mut k = 0;
        for &xp in &cfg.probes.x {
            for e in probe::elevations(&case.solver, xp) {
                s.columns[k].push(e.unwrap_or(f64::NAN));
                k += 1;
            }
        }
    };
    sample(case, &mut s, &mut modal);
    next_out += out_dt;
    while case.solver.t < t_end - 1e-12 {
        // land exactly on output times so series are evenly sampled
        let dt = case.dt_toward(next_out);
        let kin = case.motion.kinematics(case.solver.t);
        let st = case.solver.step(&kin, dt);
        meter.add(&st);
        s.steps += 1;
        s.ppe_iterations += st.ppe.iterations;
        s.stage_times.add(&st.times);
        s.clamped += st.clamped;
        if st.diverged {
            s.diverged_at = Some(case.solver.t);
            break;
        }
        if crate::case::reached(case.solver.t, next_out, case.next_dt()) {
            let t_probe = std::time::Instant::now();
            sample(case, &mut s, &mut modal);
            if let Some(l) = meter.take(&case.solver) {
                s.loads
                    .push([case.solver.t, l[0] * breadth, l[1] * breadth, l[2] * breadth]);
            }
            next_out += out_dt;
            s.probe_seconds += t_probe.elapsed().as_secs_f64();
            on_output(case.solver.t, &s);
        }
    }
    s.wall_seconds = start.elapsed().as_secs_f64();
    s.particles_end = case.solver.particles.len();
    s
}

/// The per-stage wall times of a run, s, for `summary.json`.
fn stage_json(t: &StageTimes, probes: f64) -> serde_json::Value {
    serde_json::json!({
        "search": t.search,
        "predict": t.predict,
        "assemble": t.assemble,
        "solve": t.solve,
        "correct": t.correct,
        "stabilise": t.stabilise,
        "probes": probes,
    })
}

/// Dominant angular frequency (rad/s) of a signal: the peak of its periodogram over
/// ω ∈ [ω_min, ω_max] on a grid of 1/16 of the resolution 2π/T, refined by a parabola.
pub fn dominant_frequency(t: &[f64], y: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(_, v)| v.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pts.len() < 8 {
        return None;
    }
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
    let span = pts[pts.len() - 1].0 - pts[0].0;
    if span <= 0.0 {
        return None;
    }
    let dt = span / (pts.len() - 1) as f64;
    let (wmin, wmax) = (2.0 * std::f64::consts::PI / span, std::f64::consts::PI / dt);
    let dw = 2.0 * std::f64::consts::PI / span / 16.0;
    let power = |w: f64| {
        let (mut c, mut s) = (0.0, 0.0);
        for (ti, yi) in &pts {
            c += (yi - mean) * (w * ti).cos();
            s += (yi - mean) * (w * ti).sin();
        }
        c * c + s * s
    };
    let n = ((wmax - wmin) / dw) as usize;
    let (mut best, mut bw) = (0.0, wmin);
    for k in 0..=n {
        let w = wmin + k as f64 * dw;
        let p = power(w);
        if p > best {
            best = p;
            bw = w;
        }
    }
    let (pm, pp) = (power(bw - dw), power(bw + dw));
    let den = pm - 2.0 * best + pp;
    // vertex of the parabola through the three samples, kept within one grid step
    Some(if den < 0.0 {
        bw + (0.5 * dw * (pm - pp) / den).clamp(-dw, dw)
    } else {
        bw
    })
}

/// Summary statistics over the last half of a series: (mean, half peak-to-peak, ω).
pub fn last_half_stats(t: &[f64], y: &[f64]) -> (f64, f64, Option<f64>) {
    let h = t.len() / 2;
    let (tt, yy) = (&t[h..], &y[h..]);
    let fin: Vec<f64> = yy.iter().copied().filter(|v| v.is_finite()).collect();
    if fin.is_empty() {
        return (f64::NAN, f64::NAN, None);
    }
    let mean = fin.iter().sum::<f64>() / fin.len() as f64;
    let (lo, hi) = fin.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    (mean, 0.5 * (hi - lo), dominant_frequency(tt, yy))
}

fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// A CSV of `t` and one column per entry of `cols` (header `t,<names>`), six decimals.
fn write_columns(path: &Path, names: &str, t: &[f64], cols: &[Vec<f64>]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "t,{names}")?;
    for (k, t) in t.iter().enumerate() {
        write!(f, "{t:.6}")?;
        for c in cols {
            write!(f, ",{:.6}", c[k])?;
        }
        writeln!(f)?;
    }
    f.flush()
}

/// Writes the run's files into `dir` (created if needed).
pub fn write_outputs(dir: &Path, s: &Series, case: &Case) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_columns(&dir.join("probes.csv"), &s.names.join(","), &s.t, &s.columns)?;
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("loads.csv"))?);
    writeln!(f, "t,fx,fz,my")?;
    for l in &s.loads {
        writeln!(f, "{:.6},{:.6},{:.6},{:.6}", l[0], l[1], l[2], l[3])?;
    }
    f.flush()?;
    let mut probes = serde_json::Map::new();
    for (k, name) in s.names.iter().enumerate() {
        let (mean, amp, w) = last_half_stats(&s.t, &s.columns[k]);
        probes.insert(name.clone(), serde_json::json!({"mean_m": num(mean), "half_peak_to_peak_m": num(amp), "dominant_frequency_rad_s": w.map(num).unwrap_or(serde_json::Value::Null)}));
    }
    let sim = s.t.last().copied().unwrap_or(0.0) - s.t.first().copied().unwrap_or(0.0);
    let summary = serde_json::json!({
        "probes": probes,
        "particles_start": s.particles_start,
        "particles_end": s.particles_end,
        "steps": s.steps,
        "simulated_s": sim,
        "wall_s": s.wall_seconds,
        "real_time_factor": num(sim / s.wall_seconds.max(1e-9)),
        "mean_ppe_iterations": num(s.ppe_iterations as f64 / s.steps.max(1) as f64),
        "wall_guard_reflections": s.clamped,
        "stage_wall_s": stage_json(&s.stage_times, s.probe_seconds),
        "diverged_at_s": s.diverged_at.map(num).unwrap_or(serde_json::Value::Null),
        "rest_levels_m": case.rest_levels,
        "dx_m": case.cfg.solver.dx,
    });
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
    if !s.linear.is_empty() {
        let header = format!("{},fx,fz,my", s.names.join(","));
        write_columns(&dir.join("linear.csv"), &header, &s.t, &s.linear)?;
    }
    let io = |e: Box<dyn std::error::Error>| std::io::Error::other(e.to_string());
    plots::elevations(&dir.join("elevations.png"), s, &case.interface_names, &case.rest_levels).map_err(io)?;
    // the rest loads: no force along x, minus the weight along z, the weight's moment about the origin
    let cfg = &case.cfg;
    let mass: f64 = (0..cfg.layers.density.len())
        .map(|i| cfg.layers.density[i] * cfg.layers.thickness[i] * cfg.tank.length)
        .sum::<f64>()
        * cfg.tank.breadth;
    let g = cfg.motion.gravity;
    plots::loads(
        &dir.join("loads.png"),
        s,
        [0.0, -mass * g, mass * g * cfg.tank.length / 2.0],
    )
    .map_err(io)?;
    Ok(())
}

/// Registers a system sans font for plot labels (DejaVu on Debian); the plot is drawn
/// without text if none is found.
pub(crate) fn font_available() -> bool {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ONCE.get_or_init(|| {
        for p in [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        ] {
            if let Ok(bytes) = std::fs::read(p) {
                let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, leaked).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}
