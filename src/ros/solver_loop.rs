//! The solver thread: [`SolverLoop`] turns platform samples (or the prescribed motion on the
//! wall clock or `/clock`) into solver steps and outputs. It talks to the other threads only
//! through its queues and the live-parameter slot, so it runs (and is tested) without DDS.

use super::catch_up::{self, Skips};
use super::diagnostics::{self, LinearReport, Snapshot, Window};
use super::inputs::In;
use super::linear_history::{Compare, LinearShared, WINDOW_S};
use super::outputs::{self, Out};
use super::params::NodeParams;
use super::{wall_ns, Ring, Tap, TimeBase};
use crate::case::Case;
use crate::config::{Config, MotionConfig};
use crate::motion::platform::{Event, PlatformConfig, PlatformMotion};
use crate::motion::{self, Motion};
use crate::mps::Kinematics;
use crate::msgs::*;
use crate::probe::LoadMeter;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{error, info, warn};

/// The live-parameter slot: the I/O thread puts a validated change (the whole new configuration
/// and node settings) here, the solver thread takes it; a newer change replaces an unread one.
pub(crate) type Live = Mutex<Option<(Config, NodeParams)>>;

/// A case at rest in equilibrium with body force `kin` (the interfaces normal to g − a_O).
/// The tilt is clamped to [`max_rest_tilt_deg`], so the liquid stays inside the tank. A body
/// force too steep even for that (its surface would uncover the bottom; a legal acceleration of
/// 0.7 g does it in the node's test tank) gets the steepest tilt, in tenths of it, that the case
/// can be built with: not in equilibrium, but running.
pub fn rest_case(cfg: &Config, kin: &Kinematics, keep_initial: bool) -> Result<Case, String> {
    let mut c = cfg.clone();
    let f = [kin.g[0] - kin.a_o[0], kin.g[1] - kin.a_o[1]];
    let max_tilt = max_rest_tilt_deg(cfg);
    let tilt = if f[1] < 0.0 {
        f[0].atan2(-f[1]).to_degrees().clamp(-max_tilt, max_tilt)
    } else {
        0.0
    };
    if !keep_initial {
        c.initial.mode = 0;
        c.initial.amplitude = 0.0;
    }
    let mut k = 10;
    loop {
        c.motion = MotionConfig {
            gravity: cfg.motion.gravity,
            tilt_deg: tilt * k as f64 / 10.0,
            ..Default::default()
        };
        match Case::new(&c) {
            Err(_) if k > 0 && tilt != 0.0 => k -= 1,
            r => return r,
        }
    }
}

/// The largest tilt (degrees, at most 45) of a rest state whose plane free surface stays one
/// particle spacing below the roof and above the bottom at both walls. Why: a reset in a body
/// force tilted further (a sway acceleration of 45 m/s², soak run of 2026-12-18) was built at
/// 45°, which put the Molin tank's liquid up to 0.28 m above its roof; the solver then diverged
/// on the first step of every reset, 28 times in a row, each step taking 0.25 s.
pub fn max_rest_tilt_deg(cfg: &Config) -> f64 {
    let depth = cfg.layers.depth();
    let room = (cfg.tank.height - depth).min(depth) - cfg.solver.dx;
    (room.max(0.0) / (0.5 * cfg.tank.length)).atan().to_degrees().min(45.0)
}

/// Where the kinematics come from.
enum Drive {
    Platform(Box<PlatformMotion>),
    Prescribed(Box<dyn Motion>),
}

pub(crate) fn platform_config(cfg: &Config, np: &NodeParams) -> PlatformConfig {
    PlatformConfig {
        mount_xyz: np.mount_xyz(),
        mount_rpy: np.mount_rpy(),
        gravity: cfg.motion.gravity,
        cutoff_hz: np.input.filter_cutoff,
        twist_in_body: np.input.twist_in_body,
        twist_tolerance: np.input.twist_tolerance,
        max_linear_acceleration: np.input.max_linear_acceleration,
        max_angular_acceleration: np.input.max_angular_acceleration,
        max_gap: np.input.max_gap,
        restart_threshold: np.input.restart_threshold,
        max_samples: 200_000,
    }
}

/// The solver thread's state. Times are seconds: solver time runs from 0 at each (re)start,
/// and `t0` places it on the node's time line (seconds since the [`TimeBase`]).
pub(crate) struct SolverLoop {
    cfg: Config,
    np: NodeParams,
    case: Option<Case>,
    meter: Option<LoadMeter>,
    drive: Drive,
    /// stamp (s, relative to `base`) of solver time 0
    t0: f64,
    base: Arc<TimeBase>,
    clock: Option<f64>,
    wall_start: Instant,
    next_out: f64,
    next_cloud: f64,
    last_input_wall: Option<Instant>,
    holding_warned: bool,
    win: Window,
    total_resets: usize,
    total_divergences: usize,
    total_nonfinite: usize,
    /// every skip ahead to the newest input (`output.max_lag`, [`SolverLoop::catch_up`])
    skips_total: Skips,
    input_topic: String,
    tap: Arc<dyn Tap>,
    /// the linear model's outputs by stamp (None: the node runs without the linear thread)
    linear: Option<Arc<LinearShared>>,
    compare: Compare,
    /// input time-line restarts (platform resets, `/clock` jumping back), counted as the
    /// linear thread counts them
    input_epoch: u64,
    /// the linear thread's non-finite count at the last diagnostics
    linear_nonfinite_seen: u64,
}

impl SolverLoop {
    /// `input_topic`: the topic named in the hold warning and the "waiting" status (empty for
    /// prescribed motion). On the wall clock, prescribed motion starts at once.
    pub(crate) fn new(
        cfg: Config,
        np: NodeParams,
        input_topic: String,
        base: Arc<TimeBase>,
        tap: Arc<dyn Tap>,
    ) -> Self {
        let drive = if np.input.source == "prescribed" {
            Drive::Prescribed(motion::from_config(&cfg.motion).expect("checked at start"))
        } else {
            Drive::Platform(Box::new(PlatformMotion::new(platform_config(&cfg, &np))))
        };
        let mut s = Self {
            case: None,
            meter: None,
            drive,
            t0: 0.0,
            base,
            clock: None,
            wall_start: Instant::now(),
            next_out: 0.0,
            next_cloud: 0.0,
            last_input_wall: None,
            holding_warned: false,
            win: Window::default(),
            total_resets: 0,
            total_divergences: 0,
            total_nonfinite: 0,
            skips_total: Skips::default(),
            input_topic,
            tap,
            linear: None,
            compare: Compare::default(),
            input_epoch: 0,
            linear_nonfinite_seen: 0,
            cfg,
            np,
        };
        if let Drive::Prescribed(_) = s.drive {
            if !s.np.use_sim_time {
                // the wall clock drives prescribed motion: stamps count from now
                s.base.start_at(wall_ns());
                s.start_case(0.0, None, true);
            }
        }
        s
    }

    /// Compares each MPS output with the linear model's outputs in `shared`.
    pub(crate) fn with_linear(mut self, shared: Arc<LinearShared>) -> Self {
        self.linear = Some(shared);
        self
    }

    fn start_case(&mut self, t_solver: f64, kin: Option<Kinematics>, keep_initial: bool) {
        let built = match (&self.drive, kin) {
            (Drive::Prescribed(_), None) if keep_initial => Case::new(&self.cfg),
            (_, Some(k)) => rest_case(&self.cfg, &k, keep_initial),
            (Drive::Prescribed(m), None) => rest_case(&self.cfg, &m.kinematics(t_solver), false),
            (Drive::Platform(_), None) => rest_case(
                &self.cfg,
                &Kinematics {
                    g: [0.0, -self.cfg.motion.gravity],
                    ..Default::default()
                },
                keep_initial,
            ),
        };
        match built {
            Ok(mut c) => {
                c.solver.t = t_solver;
                let full = c.next_dt();
                self.meter = Some(LoadMeter::new(&c.solver));
                self.case = Some(c);
                // a reset on the same time line (divergence) keeps the output grid; an output
                // time the diverged step reached (`case::reached`, as in `step`) is skipped
                let out_dt = 1.0 / self.cfg.run.output_rate;
                if crate::case::reached(t_solver, self.next_out, full) {
                    self.next_out += out_dt;
                }
                if !(self.next_out > t_solver && self.next_out <= t_solver + out_dt + 1e-9) {
                    self.next_out = t_solver + out_dt;
                }
                self.next_cloud = t_solver;
            }
            Err(e) => error!("cannot build the case: {e}"),
        }
    }

    /// Solver time the solver may advance to now (never past the newest input), if any.
    fn target(&self) -> Option<f64> {
        match &self.drive {
            Drive::Platform(pm) => pm.newest_time().map(|t| t - self.t0),
            Drive::Prescribed(_) => {
                if self.np.use_sim_time {
                    self.clock.map(|c| c - self.t0)
                } else {
                    Some(self.wall_start.elapsed().as_secs_f64())
                }
            }
        }
    }

    fn kinematics(&self, t: f64) -> Kinematics {
        match &self.drive {
            Drive::Platform(pm) => pm.kinematics_at(self.t0 + t),
            Drive::Prescribed(m) => m.kinematics(t),
        }
    }

    fn stamp(&self, t: f64) -> Time {
        Time::from_nanos(self.base.ns() + ((self.t0 + t) * 1e9).round() as i64)
    }

    fn handle_input(&mut self, msgs: Vec<In>) {
        for m in msgs {
            match m {
                In::Clock(c) => {
                    if self.clock.is_some_and(|old| c < old - 1.0) {
                        warn!(
                            "/clock jumped back by {:.3} s: solver reset to rest",
                            self.clock.unwrap_or(c) - c
                        );
                        self.win.reason("/clock jumped back: solver reset to rest");
                        self.win.resets += 1;
                        self.input_epoch += 1;
                        self.case = None;
                    }
                    self.clock = Some(c);
                    self.last_input_wall = Some(Instant::now());
                    if self.case.is_none() {
                        if let Drive::Prescribed(_) = self.drive {
                            self.t0 = c;
                            self.start_case(0.0, None, true);
                        }
                    }
                }
                In::Sample(s) => {
                    let Drive::Platform(pm) = &mut self.drive else { continue };
                    let events = pm.push(s);
                    self.last_input_wall = Some(Instant::now());
                    let mut reset = false;
                    for e in &events {
                        warn!("input: {}", e.reason());
                        self.win.reason(e.reason());
                        match e {
                            Event::Rejected(_) => self.win.rejected += 1,
                            Event::Clamped(_) => self.win.clamped_inputs += 1,
                            Event::Reset(_) => {
                                self.win.resets += 1;
                                self.input_epoch += 1;
                                reset = true
                            }
                        }
                    }
                    let newest = pm.newest_time();
                    // with an IMU the first case waits for a pose paired with it, so it starts in
                    // equilibrium with the measured acceleration
                    let ready = !self.np.input.use_imu || pm.imu_used > 0 || self.case.is_some();
                    if let (Some(tn), true) = (newest, ready) {
                        if reset || self.case.is_none() {
                            // (re)start at rest, in equilibrium with the newest sample
                            let kin = pm.kinematics_at(tn);
                            let first = self.case.is_none() && self.total_resets == 0 && !reset;
                            if reset {
                                self.total_resets += 1;
                            }
                            self.t0 = tn;
                            self.start_case(0.0, Some(kin), first);
                            if first {
                                info!("first platform sample: solver starts at rest");
                            }
                        }
                    }
                }
            }
        }
    }

    /// A live parameter change: the filter and bounds of the platform input, the output rate,
    /// the probes, `linear.*` (named in the diagnostics; the linear thread rebuilds its model)
    /// and the node's output settings. Structural parameters never reach here.
    fn apply_live(&mut self, cfg: Config, np: NodeParams) {
        if let Drive::Platform(pm) = &mut self.drive {
            pm.set_filter(
                np.input.filter_cutoff,
                np.input.max_linear_acceleration,
                np.input.max_angular_acceleration,
            );
        }
        if let Some(c) = &self.case {
            if cfg.run.output_rate != self.cfg.run.output_rate {
                self.next_out = c.solver.t + 1.0 / cfg.run.output_rate;
            }
        }
        self.cfg.run = cfg.run;
        self.cfg.probes = cfg.probes;
        self.cfg.linear = cfg.linear;
        self.np = np;
    }

    /// The solver thread: [`SolverLoop::turn`] until `stop`, and a diagnostics message every
    /// 1/`output.diagnostics_rate` s of wall time.
    pub(crate) fn run(mut self, stop: &AtomicBool, in_ring: &Ring<In>, out: &Ring<Out>, live: &Live) {
        let mut next_diag = Instant::now() + Duration::from_secs_f64(1.0 / self.np.output.diagnostics_rate);
        self.win.wall0 = Some(Instant::now());
        while !stop.load(Ordering::Relaxed) {
            self.turn(in_ring, out, live);
            if Instant::now() >= next_diag {
                out.push(Out::Diag(self.diagnostics(in_ring.dropped(), out.dropped())));
                next_diag = Instant::now() + Duration::from_secs_f64(1.0 / self.np.output.diagnostics_rate);
            }
        }
    }

    /// One pass of the loop: a live change, the queued input, then one step if the target
    /// allows it; otherwise the hold check and a wait of up to 0.5 ms for input. True if it
    /// stepped.
    fn turn(&mut self, in_ring: &Ring<In>, out: &Ring<Out>, live: &Live) -> bool {
        if let Some((c, n)) = live.lock().unwrap_or_else(|e| e.into_inner()).take() {
            self.apply_live(c, n);
        }
        let msgs = in_ring.drain();
        self.handle_input(msgs);
        self.catch_up();
        let can_step = match (&self.case, self.target()) {
            (Some(c), Some(target)) => {
                let dt = c.dt_toward(self.next_out);
                (c.solver.t + dt <= target + 1e-9).then_some(dt)
            }
            _ => None,
        };
        if let Some(dt) = can_step {
            self.step(dt, out);
            true
        } else {
            self.check_hold();
            let wait = in_ring.wait_drain(Duration::from_micros(500));
            self.handle_input(wait);
            false
        }
    }

    /// The catch-up rule (`output.max_lag`, `ros::catch_up`): more than `max_lag` behind the
    /// newest input, the solver skips ahead to it (to less than one step before it, on whole
    /// steps). The liquid state is kept and its time moves forward, so the next step runs under
    /// the newest input's kinematics. The output grid is kept (the next output time is the
    /// first grid time after the new time); the load meter starts again at the new time (the
    /// first loads after a skip average the steps since it); the comparison with the linear
    /// model starts a new window; the platform history is pruned as at an output. Counted,
    /// warned about (the first skip of each diagnostics period) and listed among the period's
    /// reasons.
    fn catch_up(&mut self) {
        let Some(target) = self.target() else { return };
        let Some(c) = self.case.as_mut() else { return };
        let from = c.solver.t;
        let Some(to) = catch_up::skip_to(self.np.output.max_lag, from, target, c.next_dt()) else {
            return;
        };
        c.solver.t = to;
        self.meter = Some(LoadMeter::new(&c.solver));
        // the next output time: the first on the grid after `to`, with room for a whole step
        // (not one of ~1 ns, see `start_case`)
        let out_dt = 1.0 / self.cfg.run.output_rate;
        if self.next_out <= to + 1e-6 {
            self.next_out += (((to + 1e-6 - self.next_out) / out_dt).floor() + 1.0) * out_dt;
        }
        self.compare.cut();
        if let Drive::Platform(pm) = &mut self.drive {
            pm.prune_before(self.t0 + to - 1.0);
        }
        let (a, b) = (self.stamp(from), self.stamp(to));
        self.win.skips.add(a, b, to - from);
        self.skips_total.add(a, b, to - from);
        if self.win.skips.count == 1 {
            warn!(
                "solver {:.3} s behind the newest input (more than output.max_lag {} s): skipped ahead from \
                 stamp {} to {}, the liquid state kept ({} skips, {:.3} s in all; lag_skips in /diagnostics)",
                target - from,
                self.np.output.max_lag,
                catch_up::stamp_text(a),
                catch_up::stamp_text(b),
                self.skips_total.count,
                self.skips_total.seconds
            );
        }
        self.win
            .reason("solver behind by more than output.max_lag: skipped ahead to the newest input");
    }

    fn check_hold(&mut self) {
        let Drive::Platform(_) = self.drive else { return };
        let idle = self.last_input_wall.map(|t| t.elapsed().as_secs_f64());
        match idle {
            Some(s) if s > self.np.input.timeout => {
                if !self.holding_warned {
                    let t = self.case.as_ref().map(|c| c.solver.t).unwrap_or(0.0);
                    warn!(
                        "no platform input for {s:.1} s on {}: solver holds at t = {t:.3} s",
                        self.input_topic
                    );
                    self.holding_warned = true;
                }
            }
            _ => self.holding_warned = false,
        }
    }

    fn step(&mut self, dt: f64, out: &Ring<Out>) {
        let t = self.case.as_ref().map(|c| c.solver.t).unwrap_or(0.0);
        let kin = self.kinematics(t);
        let w0 = Instant::now();
        let (Some(case), Some(meter)) = (self.case.as_mut(), self.meter.as_mut()) else {
            return;
        };
        let st = case.solver.step(&kin, dt);
        let wall = w0.elapsed().as_secs_f64();
        self.win.steps += 1;
        self.win.step_wall += wall;
        self.win.step_wall_max = self.win.step_wall_max.max(wall);
        self.win.ppe_iter += st.ppe.iterations;
        self.win.ppe_res_max = self.win.ppe_res_max.max(st.ppe.residual);
        self.win.ppe_unconverged += (!st.ppe.converged) as usize;
        self.win.clamped += st.clamped;
        self.win.collisions += st.collisions;
        meter.add(&st);
        let t_new = case.solver.t;
        let vmax = self.np.output.max_particle_speed;
        let too_fast = vmax > 0.0 && case.solver.max_speed() > vmax;
        if st.diverged || too_fast {
            warn!(
                "solver diverged at t = {t_new:.3} s ({}): reset to rest (README \"What still fails\")",
                if st.diverged {
                    "solver guard".to_string()
                } else {
                    format!("a particle faster than output.max_particle_speed {vmax} m/s")
                }
            );
            self.win.divergences += 1;
            self.total_divergences += 1;
            self.win.reason("solver diverged: reset to rest");
            self.start_case(t_new, Some(kin), false);
            return;
        }
        if crate::case::reached(t_new, self.next_out, case.next_dt()) {
            self.output(t_new, out);
        }
    }

    /// The outputs of an output time: heights, loads, and the particle cloud when it is due.
    fn output(&mut self, t_new: f64, out: &Ring<Out>) {
        let stamp = self.stamp(t_new);
        let frame = self.np.frames.tank.clone();
        let Some(case) = self.case.as_ref() else { return };
        let heights = outputs::heights(case, &self.cfg.probes, stamp, &frame);
        // what the linear model is compared with: the first probe, then the loads
        let mut mps = heights.probes.first().map(|p| p.elevation.clone()).unwrap_or_default();
        out.push(Out::Heights(heights));
        let breadth = case.cfg.tank.breadth;
        let loads = match self.meter.as_mut().and_then(|m| m.take(&case.solver)) {
            Some(l) => self.emit_loads(l, breadth, t_new, stamp, out),
            None => None,
        };
        let t_abs = self.t0 + t_new;
        if let Some(lin) = &self.linear {
            mps.extend(loads.unwrap_or([f64::NAN; 3]));
            self.compare.add(&lin.history, self.input_epoch, t_abs, mps);
        }
        if let Drive::Platform(pm) = &mut self.drive {
            pm.prune_before(t_abs - 1.0);
        }
        self.next_out += 1.0 / self.cfg.run.output_rate;
        if self.next_out <= t_new {
            self.next_out = t_new + 1.0 / self.cfg.run.output_rate;
        }
        if self.np.output.cloud_rate > 0.0 && t_new >= self.next_cloud {
            if let Some(case) = self.case.as_ref() {
                out.push(Out::Cloud(outputs::cloud(case, stamp, &frame)));
            }
            self.next_cloud = t_new + 1.0 / self.np.output.cloud_rate;
        }
    }

    /// Publishes the loads of an output time (and returns them as published), or counts them
    /// (`nonfinite_outputs`) when a component is not finite; the first such drop of each
    /// diagnostics period is a WARN.
    fn emit_loads(&mut self, l: [f64; 3], breadth: f64, t: f64, stamp: Time, out: &Ring<Out>) -> Option<[f64; 3]> {
        match outputs::loads(l, breadth, stamp, &self.np.frames.tank) {
            Some(m) => {
                let (f, tq) = (m.wrench.force, m.wrench.torque);
                out.push(Out::Loads(m));
                Some([f.x, f.z, tq.y])
            }
            None => {
                if self.win.nonfinite_outputs == 0 {
                    warn!(
                        "loads at t = {t:.3} s are not finite ({l:?}): not published (counted in \
                         nonfinite_outputs in /diagnostics)"
                    );
                }
                self.win.nonfinite_outputs += 1;
                self.total_nonfinite += 1;
                None
            }
        }
    }

    /// The linear model's part of the diagnostics: the rms differences of the window, counts.
    fn linear_report(&mut self) -> Option<LinearReport> {
        use std::sync::atomic::Ordering::Relaxed;
        let lin = self.linear.as_ref()?;
        let nonfinite_total = lin.nonfinite.load(Relaxed);
        let nonfinite = nonfinite_total - self.linear_nonfinite_seen;
        self.linear_nonfinite_seen = nonfinite_total;
        let (rms, compared) = self.compare.rms();
        Some(LinearReport {
            enabled: self.cfg.linear.enabled,
            error: lin.error.lock().unwrap_or_else(|e| e.into_inner()).clone(),
            probe: self.cfg.probes.names.first().cloned(),
            interfaces: crate::case::interface_names(&self.cfg),
            rms,
            compared,
            window_s: WINDOW_S,
            published_total: lin.published.load(Relaxed),
            nonfinite,
            nonfinite_total,
            uncompared_total: self.compare.missed,
        })
    }

    /// The diagnostics message of the period since the last one (which it closes).
    fn diagnostics(&mut self, in_dropped: u64, out_dropped: u64) -> DiagnosticArray {
        let w = std::mem::take(&mut self.win);
        let wall = w.wall0.map(|t| t.elapsed().as_secs_f64()).unwrap_or(1.0).max(1e-9);
        let sim_now = self.case.as_ref().map(|c| c.solver.t).unwrap_or(0.0);
        let lag = match (self.case.as_ref(), self.target()) {
            (Some(c), Some(tg)) => (tg - c.solver.t).max(0.0),
            _ => 0.0,
        };
        self.win.wall0 = Some(Instant::now());
        self.win.sim0 = sim_now;
        let idle = self.last_input_wall.map(|t| t.elapsed().as_secs_f64());
        let stale = match &self.drive {
            Drive::Platform(_) => idle.is_none_or(|s| s > self.np.input.timeout),
            Drive::Prescribed(_) => self.np.use_sim_time && idle.is_none_or(|s| s > self.np.input.timeout),
        };
        let (out_of_plane, accepted, imu_used) = match &self.drive {
            Drive::Platform(pm) => (
                pm.out_of_plane_at(pm.newest_time().unwrap_or(0.0)),
                pm.accepted,
                pm.imu_used,
            ),
            Drive::Prescribed(_) => (Default::default(), 0, 0),
        };
        let stamp = if self.np.use_sim_time {
            self.clock.map(|c| self.stamp(c - self.t0)).unwrap_or_default()
        } else {
            Time::from_nanos(wall_ns())
        };
        let snapshot = Snapshot {
            wall,
            running: self.case.is_some(),
            sim_now,
            lag,
            particles: self.case.as_ref().map(|c| c.solver.particles.len()).unwrap_or(0),
            waiting_for: if self.input_topic.is_empty() {
                "/clock".into()
            } else {
                self.input_topic.clone()
            },
            total_divergences: self.total_divergences,
            total_nonfinite_outputs: self.total_nonfinite,
            skips_total: self.skips_total,
            max_lag: self.np.output.max_lag,
            input_age: idle,
            stale,
            source: self.np.input.source.clone(),
            out_of_plane,
            accepted,
            imu_used,
            in_dropped,
            out_dropped,
            stamp,
            tap: self.tap.status(),
            linear: self.linear_report(),
        };
        diagnostics::array(&w, snapshot)
    }
}

#[cfg(test)]
#[path = "solver_loop_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "input_path_proptests.rs"]
mod input_path_proptests;
