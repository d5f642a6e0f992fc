//! Recording of an offline run (`slosh run --record DIR`): interface heights as
//! slosh_msgs/msg/InterfaceHeights and loads as geometry_msgs/msg/WrenchStamped, stamped with
//! simulation time (log time = publish time = header stamp), as the node would publish them.
//!
//! The messages are the node's own structs (`crate::msgs`), so both record the same bytes.

use super::{cdr, ChannelHandle, Qos, RecordConfig, RecordError, RecordHandle, RecordSummary, Recorder};
use crate::case::Case;
use crate::msgs::{Header, InterfaceHeights, ProbeHeights, Time, Vector3, Wrench, WrenchStamped};
use crate::run::Series;

/// Topic of the interface heights.
pub const HEIGHTS_TOPIC: &str = "/slosh/interface_heights";
/// Topic of the loads.
pub const LOADS_TOPIC: &str = "/slosh/loads";
/// frame_id of both: the tank frame (x along the tank from the left wall, z up from the bottom).
pub const TANK_FRAME: &str = "tank";

fn stamp(t: f64) -> (Time, u64) {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    (
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        },
        ns,
    )
}

/// Records the samples of a [`Series`] as they appear.
pub struct OfflineRecorder {
    rec: Recorder,
    h: RecordHandle,
    heights: Option<ChannelHandle>,
    loads: Option<ChannelHandle>,
    probes: Vec<(String, f64)>,
    interfaces: Vec<String>,
    rest: Vec<f64>,
    next_sample: usize,
    next_load: usize,
}

impl OfflineRecorder {
    /// Opens a bag at `dir` for the run of `case`, with the case's `record` section (chunking,
    /// compression, splitting; log time is simulated time here) and a queue sized so an offline
    /// run never drops.
    pub fn open(dir: &std::path::Path, case: &Case) -> Result<Self, RecordError> {
        let cfg = RecordConfig {
            path: dir.to_string_lossy().into_owned(),
            queue_depth: 65536,
            include: vec![],
            exclude: vec![],
            ..case.cfg.record.clone()
        };
        let rec = Recorder::open(&cfg, &case.cfg.to_yaml())?;
        let heights = rec.channel(HEIGHTS_TOPIC, "slosh_msgs/msg/InterfaceHeights", &Qos::reliable(10))?;
        let loads = rec.channel(LOADS_TOPIC, "geometry_msgs/msg/WrenchStamped", &Qos::reliable(10))?;
        let probes = case
            .cfg
            .probes
            .names
            .iter()
            .cloned()
            .zip(case.cfg.probes.x.iter().copied())
            .collect();
        Ok(Self {
            h: rec.handle(),
            rec,
            heights,
            loads,
            probes,
            interfaces: case.interface_names.clone(),
            rest: case.rest_levels.clone(),
            next_sample: 0,
            next_load: 0,
        })
    }

    /// Writes the samples and loads of `s` not written yet.
    pub fn update(&mut self, s: &Series) {
        let ni = self.interfaces.len();
        while self.next_sample < s.t.len() {
            let k = self.next_sample;
            let (st, ns) = stamp(s.t[k]);
            let probes = self
                .probes
                .iter()
                .enumerate()
                .map(|(p, (name, x))| {
                    let elevation: Vec<f64> = (0..ni).map(|i| s.columns[p * ni + i][k]).collect();
                    ProbeHeights {
                        name: name.clone(),
                        x: *x,
                        interfaces: self.interfaces.clone(),
                        found: elevation.iter().map(|e| e.is_finite()).collect(),
                        elevation,
                        rest_level: self.rest.clone(),
                    }
                })
                .collect();
            let msg = InterfaceHeights {
                header: Header {
                    stamp: st,
                    frame_id: TANK_FRAME.into(),
                },
                probes,
            };
            if let Some(ch) = self.heights {
                self.h.write(ch, ns, ns, cdr(&msg));
            }
            self.next_sample += 1;
        }
        while self.next_load < s.loads.len() {
            let [t, fx, fz, my] = s.loads[self.next_load];
            let (st, ns) = stamp(t);
            let msg = WrenchStamped {
                header: Header {
                    stamp: st,
                    frame_id: TANK_FRAME.into(),
                },
                // 2-D section in the tank's x–z plane: in-plane force, moment about +y
                wrench: Wrench {
                    force: Vector3 { x: fx, y: 0.0, z: fz },
                    torque: Vector3 { x: 0.0, y: my, z: 0.0 },
                },
            };
            if let Some(ch) = self.loads {
                self.h.write(ch, ns, ns, cdr(&msg));
            }
            self.next_load += 1;
        }
    }

    /// Messages dropped so far (0 unless storage stalls for a long time).
    pub fn dropped(&self) -> u64 {
        self.h.dropped()
    }

    /// Closes the bag.
    pub fn finish(self) -> Result<RecordSummary, RecordError> {
        self.rec.finish()
    }
}
