//! The linear modal model beside the MPS (SPEC §6, `crate::modes::forced`) on its own thread,
//! `linear`. The I/O thread hands it every sample it hands the solver; it turns them into tank
//! kinematics with its own `PlatformMotion` (the same settings and samples, so the same
//! kinematics as the solver's), advances the model from the previous accepted stamp to the new
//! one (exactly: the kinematics are linear between samples, and so is the model's drive) and
//! publishes `linear/interface_heights` and `linear/loads` at the first sample at or after each
//! output time, stamped with that sample's stamp. The solver thread is not on this path, so its
//! lag never delays them. With prescribed motion the model follows the wall clock (or `/clock`)
//! and publishes on the output grid, the MPS's stamps.
//!
//! Every accepted stamp's outputs go into the [`History`](super::linear_history::History) that
//! the solver thread compares the MPS outputs with (`slosh_node: linear` in `/diagnostics`).

use super::inputs::In;
use super::linear_history::{LinearShared, Values};
use super::node::topics;
use super::out_pub::{OutPub, SharedNode};
use super::outputs::{self, Out};
use super::params::NodeParams;
use super::qos::reliable_qos;
use super::solver_loop::{platform_config, Live};
use super::{wall_ns, Ring, Tap, TimeBase};
use crate::case;
use crate::config::Config;
use crate::modes::forced::{Drive, ModalModel, ModalState};
use crate::modes::{find_branch, natural_modes};
use crate::motion::platform::{Event, PlatformMotion, Sample};
use crate::motion::{self, Motion};
use crate::msgs::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tracing::{info, warn};

/// s, longest step of the model under prescribed motion (a first-order hold of a sinusoid at
/// 2 rad/s over 5 ms is off by (Ωh)²/12 ≈ 1e-5 of it).
const MAX_H: f64 = 0.005;

/// Where the drive comes from (as in the solver loop).
enum Source {
    Platform(Box<PlatformMotion>),
    Prescribed(Box<dyn Motion>),
}

/// The model of `cfg`, `None` when `linear.enabled` is false.
pub(crate) fn build_model(cfg: &Config) -> Result<Option<ModalModel>, String> {
    if !cfg.linear.enabled {
        return Ok(None);
    }
    ModalModel::new(&case::modal_spec(cfg))
        .map(Some)
        .map_err(|e| format!("linear model: {e:?} (linear.enabled: false runs the MPS alone)"))
}

/// The modes' static response to the constant drive `d` (the equilibrium a case at rest starts
/// in, as the MPS does).
fn equilibrium(m: &ModalModel, d: &Drive) -> ModalState {
    let a = d.as_array();
    let q = m
        .modes
        .iter()
        .map(|f| (0..3).map(|k| f.force[k] * a[k]).sum::<f64>() / (f.omega * f.omega))
        .collect::<Vec<_>>();
    ModalState {
        qd: vec![0.0; q.len()],
        q,
    }
}

/// The linear thread's state. Times are seconds: model time runs from 0 at each (re)start and
/// `t0` places it on the node's time line (seconds since the [`TimeBase`]), as in the solver
/// loop, so both stamp an output time alike.
pub(crate) struct LinearLoop {
    cfg: Config,
    np: NodeParams,
    model: Option<ModalModel>,
    interfaces: Vec<String>,
    source: Source,
    state: ModalState,
    /// model time of the state and the drive there; `None` before the (re)start
    last: Option<(f64, Drive)>,
    next_out: f64,
    t0: f64,
    clock: Option<f64>,
    /// input time-line restarts (platform resets, `/clock` jumping back), counted as the
    /// solver thread counts them, so a comparison never mixes two time lines
    epoch: u64,
    platform_resets: u64,
    base: Arc<TimeBase>,
    shared: Arc<LinearShared>,
}

impl LinearLoop {
    /// Builds the model (an error is a configuration error: the node does not start).
    pub(crate) fn new(cfg: Config, np: NodeParams, base: Arc<TimeBase>) -> Result<Self, String> {
        let model = build_model(&cfg)?;
        let source = if np.input.source == "prescribed" {
            Source::Prescribed(motion::from_config(&cfg.motion)?)
        } else {
            Source::Platform(Box::new(PlatformMotion::new(platform_config(&cfg, &np))))
        };
        Ok(Self {
            interfaces: case::interface_names(&cfg),
            shared: Arc::new(LinearShared::new(model.is_some())),
            model,
            source,
            state: ModalState::default(),
            last: None,
            next_out: 0.0,
            t0: 0.0,
            clock: None,
            epoch: 0,
            platform_resets: 0,
            base,
            cfg,
            np,
        })
    }

    /// What the solver thread reads (history and counts).
    pub(crate) fn shared(&self) -> Arc<LinearShared> {
        self.shared.clone()
    }

    fn stamp(&self, t: f64) -> Time {
        Time::from_nanos(self.base.ns() + ((self.t0 + t) * 1e9).round() as i64)
    }

    fn out_dt(&self) -> f64 {
        1.0 / self.cfg.run.output_rate
    }

    /// A new input time line: the next sample (or clock) starts the model again.
    fn new_epoch(&mut self) {
        self.epoch += 1;
        self.last = None;
        self.shared
            .history
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .restart(self.epoch);
    }

    /// (Re)starts at stamp `t_rel` in equilibrium with `d`; `first`: the configured initial
    /// mode shape too (the MPS's first case starts in it).
    fn start(&mut self, t_rel: f64, d: Drive, first: bool) {
        self.t0 = t_rel;
        self.last = Some((0.0, d));
        self.next_out = self.out_dt();
        if let Some(m) = &self.model {
            self.state = equilibrium(m, &d);
            let ini = &self.cfg.initial;
            if first && ini.mode > 0 && ini.amplitude > 0.0 {
                let layers = case::layer_specs(&self.cfg);
                let branch = natural_modes(&layers, self.cfg.tank.length, self.cfg.motion.gravity, ini.mode)
                    .ok()
                    .and_then(|ms| find_branch(&ms, &ini.branch).map(|b| b.branch));
                // only odd n are in the model (even n are not driven by sway or roll)
                if let Some(k) = m.modes.iter().position(|f| Some(f.branch) == branch && f.n == ini.mode) {
                    self.state.q[k] += ini.amplitude;
                }
            }
        }
        self.record(0.0);
    }

    /// Advances the state from the last time to `t` with the drive linear from the last one
    /// to `d`.
    fn advance_to(&mut self, t: f64, d: Drive) {
        let Some((tl, dl)) = self.last else { return };
        if t <= tl {
            return;
        }
        if let Some(m) = &self.model {
            m.advance(&mut self.state, t - tl, &dl, &d);
        }
        self.last = Some((t, d));
    }

    /// The outputs at the current state into the history; `None` (dropped, counted, the state
    /// restarted in equilibrium) when one is not finite.
    fn record(&mut self, t: f64) -> Option<Vec<f64>> {
        let (m, (_, d)) = (self.model.as_ref()?, self.last?);
        let y = m.outputs(&self.state, &d);
        if !y.iter().all(|v| v.is_finite()) {
            if self.shared.nonfinite.fetch_add(1, Ordering::Relaxed) == 0 {
                warn!(
                    "linear outputs at t = {:.3} s are not finite: not published (counted in \
                     linear_nonfinite_outputs in /diagnostics)",
                    self.t0 + t
                );
            }
            self.state = if d.as_array().iter().all(|v| v.is_finite()) {
                equilibrium(m, &d)
            } else {
                m.rest_state()
            };
            return None;
        }
        let nl = m.interfaces();
        let loads = m.c.len() - 3;
        let mut v: Values = if self.cfg.probes.x.is_empty() {
            vec![]
        } else {
            y[..nl].to_vec()
        };
        v.extend_from_slice(&y[loads..]);
        self.shared
            .history
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(self.t0 + t, v);
        Some(y)
    }

    /// At an output time: the outputs `y` as messages, and the next output time.
    fn emit(&mut self, t: f64, y: Option<Vec<f64>>, out: &mut Vec<Out>) {
        if let (Some(m), Some(y)) = (&self.model, y) {
            let (stamp, frame) = (self.stamp(t), &self.np.frames.tank);
            let nl = m.interfaces();
            let probes = (self.cfg.probes.names.iter().zip(&self.cfg.probes.x).enumerate())
                .map(|(p, (name, &x))| ProbeHeights {
                    name: name.clone(),
                    x,
                    interfaces: self.interfaces.clone(),
                    elevation: y[p * nl..(p + 1) * nl].to_vec(),
                    found: vec![true; nl],
                    rest_level: m.y_rest[p * nl..(p + 1) * nl].to_vec(),
                })
                .collect();
            out.push(Out::Heights(InterfaceHeights {
                header: Header {
                    stamp,
                    frame_id: frame.clone(),
                },
                probes,
            }));
            let f = y.len() - 3;
            // the model's loads are times the breadth already
            if let Some(w) = outputs::loads([y[f], y[f + 1], y[f + 2]], 1.0, stamp, frame) {
                out.push(Out::Loads(w));
            }
            self.shared.published.fetch_add(1, Ordering::Relaxed);
        }
        self.next_out += self.out_dt();
        if self.next_out <= t {
            self.next_out = t + self.out_dt();
        }
    }

    /// One platform sample, as the solver loop takes it.
    fn sample(&mut self, s: Sample, out: &mut Vec<Out>) {
        let Source::Platform(pm) = &mut self.source else { return };
        let before = pm.newest_time();
        let reset = pm.push(s).iter().any(|e| matches!(e, Event::Reset(_)));
        let ready = !self.np.input.use_imu || pm.imu_used > 0 || self.last.is_some();
        let Some(tn) = pm.newest_time().filter(|_| ready) else {
            if reset {
                self.new_epoch();
            }
            return;
        };
        let d = Drive::from_kinematics(&pm.kinematics_at(tn), self.cfg.motion.gravity);
        pm.prune_before(tn - 1.0);
        if reset || self.last.is_none() {
            let first = self.last.is_none() && self.platform_resets == 0 && !reset;
            if reset {
                self.platform_resets += 1;
                self.new_epoch();
            }
            self.start(tn, d, first);
            return;
        }
        if before == Some(tn) {
            return; // a twist or IMU sample: no new stamp
        }
        let t = tn - self.t0;
        self.advance_to(t, d);
        let y = self.record(t);
        if t >= self.next_out - 1e-9 {
            self.emit(t, y, out);
        }
    }

    fn prescribed_drive(&self, t: f64) -> Drive {
        match &self.source {
            Source::Prescribed(m) => Drive::from_kinematics(&m.kinematics(t), self.cfg.motion.gravity),
            Source::Platform(_) => Drive::default(),
        }
    }

    /// Prescribed motion: every output time up to `now` (model time), in steps of at most
    /// [`MAX_H`], published on the output grid.
    fn prescribed_to(&mut self, now: f64, out: &mut Vec<Out>) {
        // a long stall is caught up over several passes, not in one
        for _ in 0..1000 {
            let Some((tl, _)) = self.last else { return };
            let t = self.next_out;
            if t > now + 1e-9 {
                return;
            }
            let n = ((t - tl) / MAX_H).ceil().max(1.0) as usize;
            for k in 1..=n {
                let tk = if k == n { t } else { tl + (t - tl) * k as f64 / n as f64 };
                let d = self.prescribed_drive(tk);
                self.advance_to(tk, d);
            }
            let y = self.record(t);
            self.emit(t, y, out);
        }
    }

    /// The queued input, in order; outputs into `out`.
    pub(crate) fn handle(&mut self, msgs: Vec<In>, out: &mut Vec<Out>) {
        for m in msgs {
            match m {
                In::Sample(s) => self.sample(s, out),
                In::Clock(c) => {
                    // as the solver loop: a clock more than 1 s back restarts the time line
                    if self.clock.is_some_and(|old| c < old - 1.0) {
                        self.new_epoch();
                    }
                    self.clock = Some(c);
                    if let Source::Prescribed(_) = self.source {
                        if self.last.is_none() {
                            let d = self.prescribed_drive(0.0);
                            self.start(c, d, true);
                        }
                        self.prescribed_to(c - self.t0, out);
                    }
                }
            }
        }
    }

    /// Prescribed motion on the wall clock: the outputs due by now (the solver thread sets the
    /// time base when it starts; until then nothing is due).
    pub(crate) fn tick(&mut self, out: &mut Vec<Out>) {
        if !matches!(self.source, Source::Prescribed(_)) || self.np.use_sim_time {
            return;
        }
        let Some(b) = self.base.get() else { return };
        if self.last.is_none() {
            let d = self.prescribed_drive(0.0);
            self.start(0.0, d, true);
        }
        self.prescribed_to((wall_ns() - b) as f64 * 1e-9, out);
    }

    /// A live parameter change: `linear.*` and the probes rebuild the model (modes kept by
    /// n and branch keep their state), the output rate moves the next output time, and the
    /// input filter follows the solver's.
    pub(crate) fn apply_live(&mut self, cfg: Config, np: NodeParams) {
        if let Source::Platform(pm) = &mut self.source {
            pm.set_filter(
                np.input.filter_cutoff,
                np.input.max_linear_acceleration,
                np.input.max_angular_acceleration,
            );
        }
        if cfg.run.output_rate != self.cfg.run.output_rate {
            if let Some((t, _)) = self.last {
                self.next_out = t + 1.0 / cfg.run.output_rate;
            }
        }
        let rebuild = cfg.linear != self.cfg.linear || cfg.probes != self.cfg.probes;
        self.cfg.run = cfg.run;
        self.cfg.probes = cfg.probes;
        self.cfg.linear = cfg.linear;
        self.np = np;
        if !rebuild {
            return;
        }
        let old = self.model.take();
        let model = build_model(&self.cfg).unwrap_or_else(|e| {
            warn!("{e}: the linear outputs stop");
            *self.shared.error.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
            None
        });
        if model.is_some() || !self.cfg.linear.enabled {
            *self.shared.error.lock().unwrap_or_else(|e| e.into_inner()) = None;
        }
        if let (Some(m), Some((_, d))) = (&model, self.last) {
            let mut st = equilibrium(m, &d);
            if let Some(o) = &old {
                for (k, f) in m.modes.iter().enumerate() {
                    if let Some(j) = o.modes.iter().position(|g| g.n == f.n && g.branch == f.branch) {
                        (st.q[k], st.qd[k]) = (self.state.q[j], self.state.qd[j]);
                    }
                }
            }
            self.state = st;
        }
        info!(
            "linear model: {}",
            match &model {
                Some(m) => format!("{} modes", m.modes.len()),
                None => "off".into(),
            }
        );
        self.model = model;
        let mut h = self.shared.history.lock().unwrap_or_else(|e| e.into_inner());
        // the probe (and so the compared values) may have changed: start the history again
        h.set_enabled(false);
        h.set_enabled(self.model.is_some());
    }

    /// How long the thread may wait for input: until the next output time under prescribed
    /// motion on the wall clock, else 20 ms (live changes are looked at between waits).
    fn wait(&self) -> Duration {
        let idle = Duration::from_millis(20);
        if !matches!(self.source, Source::Prescribed(_)) || self.np.use_sim_time || self.last.is_none() {
            return idle;
        }
        let Some(b) = self.base.get() else { return idle };
        let due = self.t0 + self.next_out - (wall_ns() - b) as f64 * 1e-9;
        Duration::from_secs_f64(due.clamp(0.0, 0.02))
    }

    /// The linear thread, until `stop`.
    pub(crate) fn run(mut self, stop: &AtomicBool, ring: &Ring<In>, live: &Live, mut pubs: LinearPubs, tap: &dyn Tap) {
        let mut out = vec![];
        while !stop.load(Ordering::Relaxed) {
            if let Some((c, n)) = live.lock().unwrap_or_else(|e| e.into_inner()).take() {
                self.apply_live(c, n);
            }
            let msgs = ring.wait_drain(self.wait());
            self.handle(msgs, &mut out);
            self.tick(&mut out);
            for o in out.drain(..) {
                pubs.send(o, tap);
            }
        }
    }
}

/// The two linear publishers; they live on the linear thread, so a slow reliable reader holds
/// only it.
pub(crate) struct LinearPubs {
    heights: OutPub<InterfaceHeights>,
    loads: OutPub<WrenchStamped>,
}

impl LinearPubs {
    /// Creates `linear/interface_heights` and `linear/loads` with the QoS of the MPS topics.
    pub(crate) fn advertise(
        node: &SharedNode,
        resolve: &dyn Fn(&str) -> String,
        tap: &dyn Tap,
    ) -> Result<Self, String> {
        Ok(Self {
            heights: OutPub::advertise(node, &resolve(topics::LINEAR_HEIGHTS), reliable_qos(10), tap)?,
            loads: OutPub::advertise(node, &resolve(topics::LINEAR_LOADS), reliable_qos(10), tap)?,
        })
    }

    fn send(&mut self, o: Out, tap: &dyn Tap) {
        match o {
            Out::Heights(m) => {
                let s = m.header.stamp;
                self.heights.send(m, &s, tap)
            }
            Out::Loads(m) => {
                let s = m.header.stamp;
                self.loads.send(m, &s, tap)
            }
            Out::Cloud(_) | Out::Diag(_) => {}
        }
    }
}

#[cfg(test)]
#[path = "linear_tests.rs"]
mod tests;
