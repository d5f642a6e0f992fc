//! The node's outputs: the messages built from the solver's state (on the solver thread) and
//! the publisher thread that sends them. Building is kept apart from DDS so that the solver loop
//! and its tests need no participant.

use super::node::topic;
use super::out_pub::{OutPub, SharedNode};
use super::params::NodeParams;
use super::qos::reliable_qos;
use super::{Ring, Tap};
use crate::case::Case;
use crate::config::ProbesConfig;
use crate::motion;
use crate::msgs::*;
use crate::probe;
use ros2_client::{Message, Node, Publisher};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What the solver thread hands the publisher thread.
pub(crate) enum Out {
    Heights(InterfaceHeights),
    Loads(WrenchStamped),
    Cloud(PointCloud2),
    Diag(DiagnosticArray),
}

/// Interface elevations at each probe (`NaN` with `found: false` where a probe finds no
/// interface, so the arrays keep one entry per interface).
pub(crate) fn heights(case: &Case, probes: &ProbesConfig, stamp: Time, frame: &str) -> InterfaceHeights {
    let mut out = vec![];
    for (name, &x) in probes.names.iter().zip(&probes.x) {
        let e = probe::elevations(&case.solver, x);
        out.push(ProbeHeights {
            name: name.clone(),
            x,
            interfaces: case.interface_names.clone(),
            elevation: e.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
            found: e.iter().map(|v| v.is_some()).collect(),
            rest_level: case.rest_levels.clone(),
        });
    }
    InterfaceHeights {
        header: Header {
            stamp,
            frame_id: frame.into(),
        },
        probes: out,
    }
}

/// The section's loads `[F_x, F_z, M_y]` per metre times the tank breadth as a wrench in the
/// tank frame; `None` when any is not finite (the caller counts and warns: a NaN wrench would
/// poison every consumer's filter).
pub(crate) fn loads(l: [f64; 3], breadth: f64, stamp: Time, frame: &str) -> Option<WrenchStamped> {
    if !l.iter().all(|v| v.is_finite()) {
        return None;
    }
    Some(WrenchStamped {
        header: Header {
            stamp,
            frame_id: frame.into(),
        },
        wrench: Wrench {
            force: Vector3 {
                x: l[0] * breadth,
                y: 0.0,
                z: l[1] * breadth,
            },
            torque: Vector3 {
                x: 0.0,
                y: l[2] * breadth,
                z: 0.0,
            },
        },
    })
}

/// Particles as x, y = 0, z, phase, pressure (float32 each).
pub(crate) fn cloud(case: &Case, stamp: Time, frame: &str) -> PointCloud2 {
    let p = &case.solver.particles;
    let n = p.len();
    let mut data = Vec::with_capacity(n * 20);
    for i in 0..n {
        for v in [p.x[i] as f32, 0.0, p.z[i] as f32, p.phase[i] as f32, p.p[i] as f32] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let field = |name: &str, offset: u32| PointField {
        name: name.into(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    PointCloud2 {
        header: Header {
            stamp,
            frame_id: frame.into(),
        },
        height: 1,
        width: n as u32,
        fields: vec![
            field("x", 0),
            field("y", 4),
            field("z", 8),
            field("phase", 12),
            field("pressure", 16),
        ],
        is_bigendian: false,
        point_step: 20,
        row_step: 20 * n as u32,
        data,
        is_dense: true,
    }
}

/// The static transform `frames.platform` → `frames.tank` from the mounting.
pub(crate) fn tf_static(np: &NodeParams, stamp: Time) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header {
                stamp,
                frame_id: np.frames.platform.clone(),
            },
            child_frame_id: np.frames.tank.clone(),
            transform: Transform {
                translation: Vector3::from_arr(np.mount_xyz()),
                rotation: {
                    let q = motion::platform::rpy_to_quat(np.mount_rpy());
                    Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    }
                },
            },
        }],
    }
}

/// The four periodic publishers with their resolved topic names. They live on the publisher
/// thread, so a reliable reader that is slow to acknowledge holds only that thread, and one
/// that stops acknowledging gets a new writer (`OutPub`) instead of throttling the others.
pub(crate) struct Pubs {
    heights: OutPub<InterfaceHeights>,
    loads: OutPub<WrenchStamped>,
    cloud: OutPub<PointCloud2>,
    diag: OutPub<DiagnosticArray>,
}

/// A publisher on the absolute topic `name`, declared to the tap (for the one-off `/tf_static`;
/// the periodic outputs use `OutPub`).
pub(crate) fn publisher<M: Message + RosType>(
    node: &mut Node,
    name: &str,
    qos: ros2_client::QosProfile,
    tap: &dyn Tap,
) -> Result<(Publisher<M>, String), String> {
    let t = topic::<M>(node, name, &qos, tap)?;
    Ok((
        node.create_publisher(&t, Some(qos))
            .map_err(|e| format!("publisher {name}: {e:?}"))?,
        name.to_string(),
    ))
}

impl Pubs {
    /// Creates the publishers of heights, loads, particles and diagnostics, in that order
    /// (the order the recorder declares its channels), on the names `resolve` gives.
    pub(crate) fn advertise(
        node: &SharedNode,
        resolve: &dyn Fn(&str) -> String,
        tap: &dyn Tap,
    ) -> Result<Self, String> {
        use super::node::topics;
        Ok(Pubs {
            heights: OutPub::advertise(node, &resolve(topics::HEIGHTS), reliable_qos(10), tap)?,
            loads: OutPub::advertise(node, &resolve(topics::LOADS), reliable_qos(10), tap)?,
            cloud: OutPub::advertise(node, &resolve(topics::CLOUD), reliable_qos(2), tap)?,
            diag: OutPub::advertise(node, &resolve(topics::DIAGNOSTICS), reliable_qos(10), tap)?,
        })
    }

    /// The publisher thread: drains the output queue, taps and publishes each message, until
    /// `stop` is set (the batch in hand is still sent).
    pub(crate) fn run(mut self, stop: &AtomicBool, ring: &Ring<Out>, tap: &dyn Tap) {
        loop {
            let batch = ring.wait_drain(Duration::from_millis(50));
            for o in batch {
                match o {
                    Out::Heights(m) => {
                        let s = m.header.stamp;
                        self.heights.send(m, &s, tap)
                    }
                    Out::Loads(m) => {
                        let s = m.header.stamp;
                        self.loads.send(m, &s, tap)
                    }
                    Out::Cloud(m) => {
                        let s = m.header.stamp;
                        self.cloud.send(m, &s, tap)
                    }
                    Out::Diag(m) => {
                        let s = m.header.stamp;
                        self.diag.send(m, &s, tap)
                    }
                }
            }
            if stop.load(Ordering::Relaxed) {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_scale_by_the_breadth_and_refuse_non_finite_values() {
        let stamp = Time { sec: 3, nanosec: 4 };
        let w = loads([2.0, -4.0, 6.0], 0.5, stamp, "tank").expect("finite");
        assert_eq!(w.header.stamp, stamp);
        assert_eq!(w.header.frame_id, "tank");
        let (f, m) = (w.wrench.force, w.wrench.torque);
        assert_eq!([f.x, f.y, f.z, m.x, m.y, m.z], [1.0, 0.0, -2.0, 0.0, 3.0, 0.0]);
        for bad in [
            [f64::NAN, 0.0, 0.0],
            [0.0, f64::INFINITY, 0.0],
            [0.0, 0.0, f64::NEG_INFINITY],
        ] {
            assert!(loads(bad, 0.5, stamp, "tank").is_none(), "{bad:?}");
        }
    }

    #[test]
    fn the_static_transform_is_the_mounting() {
        let mut np = NodeParams::default();
        np.mount.xyz = vec![1.0, 2.0, 3.0];
        np.mount.rpy = vec![0.0, 0.0, std::f64::consts::FRAC_PI_2];
        let tf = tf_static(&np, Time { sec: 1, nanosec: 0 });
        let t = &tf.transforms[0];
        assert_eq!(t.header.frame_id, np.frames.platform);
        assert_eq!(t.child_frame_id, np.frames.tank);
        let (p, q) = (t.transform.translation, t.transform.rotation);
        assert_eq!([p.x, p.y, p.z], [1.0, 2.0, 3.0]);
        // yaw π/2: (0, 0, sin π/4, cos π/4)
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for (a, b) in [q.x, q.y, q.z, q.w].iter().zip([0.0, 0.0, h, h]) {
            assert!((a - b).abs() < 1e-15, "{:?}", [q.x, q.y, q.z, q.w]);
        }
    }
}
