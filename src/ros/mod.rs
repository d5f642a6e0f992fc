//! The ROS 2 node (`slosh_node`): command line, parameters, subscriptions, the soft real-time
//! solver loop, publishers, diagnostics. See README "The ROS 2 node".
//!
//! Threads: the ros2-client spinner (discovery) on its own executor thread; the I/O thread
//! (subscriptions, parameter services, signals); the solver thread (rayon inside the step);
//! the publisher thread; the linear thread (the modal model, fed by the I/O thread); the rosout
//! thread. They talk through bounded drop-oldest queues ([`Ring`]) only, so a
//! slow peer never blocks the solver. One file per thread's work: `node` (setup and wiring),
//! `inputs`, `pairing` and `param_services` (I/O thread), `solver_loop`, `catch_up` and
//! `diagnostics` (solver thread), `outputs` (message building; the publisher thread), `out_pub`
//! (a reliable output writer that one stuck subscriber cannot throttle), `linear` (the linear
//! modal model's thread) and `linear_history` (its outputs by stamp, for the comparison on the
//! solver thread), `rosout` (the log lines to `/rosout`; its own thread), `qos`.

pub mod args;
mod catch_up;
mod diagnostics;
mod inputs;
mod linear;
mod linear_history;
pub mod node;
mod out_pub;
mod outputs;
mod pairing;
mod param_services;
pub mod params;
mod qos;
pub mod record_tap;
mod rosout;
mod solver_loop;

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// Where every subscribed and published message passes, for the recorder (SPEC §7). The
/// default does nothing; [`node::run`] takes one as a trait object.
pub trait Tap: Send + Sync {
    /// Called once per topic before any message: topic (absolute), ROS type name
    /// ("geometry_msgs/msg/PoseStamped"), the QoS profile of the node's endpoint.
    fn declare(&self, _topic: &str, _ros_type: &str, _qos: &crate::record::Qos) {}
    /// false: skip serialising messages for [`Tap::tap`].
    fn enabled(&self) -> bool {
        false
    }
    /// One message: its CDR bytes with the 4-byte encapsulation header (as on the wire),
    /// log time = receive (or send) time, publish time = message stamp, both ns since epoch.
    /// Must not block.
    fn tap(&self, _topic: &str, _ros_type: &str, _cdr: &[u8], _log_time_ns: i64, _publish_time_ns: i64) {}
    /// Clean shutdown: the last call, where a recorder finalises its file.
    fn finish(&self) {}
    /// For the diagnostics (called about once a second): key/values, and a warning when
    /// something went wrong since the last call (e.g. messages dropped, a write error).
    /// `None`: the tap has nothing to report (no diagnostic status is published for it).
    fn status(&self) -> Option<TapStatus> {
        None
    }
}

/// What a [`Tap`] reports in the diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TapStatus {
    pub values: Vec<(String, String)>,
    pub warning: Option<String>,
}

/// The no-op tap.
pub struct NoTap;
impl Tap for NoTap {}

/// Hands one message to the tap as CDR bytes (serialised only when the tap wants them).
pub(crate) fn tap_msg<T: serde::Serialize + crate::msgs::RosType>(
    tap: &dyn Tap,
    topic: &str,
    m: &T,
    log_ns: i64,
    pub_ns: i64,
) {
    if tap.enabled() {
        tap.tap(topic, T::TYPE_NAME, &crate::record::cdr(m), log_ns, pub_ns);
    }
}

/// The node's time base: the stamp (ns since the epoch) of relative time 0, shared by the I/O
/// thread (which sets it from the first platform or `/clock` message) and the solver thread
/// (which sets it to the wall clock for prescribed motion, and stamps outputs from it). Times
/// inside the node are seconds since this base, so f64 keeps sub-ns resolution for days.
#[derive(Default)]
pub(crate) struct TimeBase(Mutex<Option<i64>>);

impl TimeBase {
    /// Seconds of `ns` since the base; the first call sets the base to `ns`.
    pub(crate) fn relative(&self, ns: i64) -> f64 {
        let mut b = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let base = *b.get_or_insert(ns);
        (ns - base) as f64 * 1e-9
    }
    /// Sets the base to `ns` unless it is set already.
    pub(crate) fn start_at(&self, ns: i64) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(ns);
    }
    /// The base, `None` while unset.
    pub(crate) fn get(&self) -> Option<i64> {
        *self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
    /// The base, 0 while unset.
    pub(crate) fn ns(&self) -> i64 {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).unwrap_or(0)
    }
}

/// ns since the Unix epoch, wall clock.
pub fn wall_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// A bounded queue that drops its oldest entry when full (newest data wins in real time).
pub struct Ring<T> {
    q: Mutex<VecDeque<T>>,
    cv: Condvar,
    cap: usize,
    dropped: std::sync::atomic::AtomicU64,
}

impl<T> Ring<T> {
    pub fn new(cap: usize) -> Self {
        Self {
            q: Mutex::new(VecDeque::with_capacity(cap)),
            cv: Condvar::new(),
            cap: cap.max(1),
            dropped: 0.into(),
        }
    }
    /// Never blocks beyond the lock.
    pub fn push(&self, v: T) {
        let mut q = self.q.lock().unwrap_or_else(|e| e.into_inner());
        if q.len() >= self.cap {
            q.pop_front();
            self.dropped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        q.push_back(v);
        drop(q);
        self.cv.notify_one();
    }
    pub fn drain(&self) -> Vec<T> {
        let mut q = self.q.lock().unwrap_or_else(|e| e.into_inner());
        q.drain(..).collect()
    }
    /// Waits up to `timeout` for an entry, then drains.
    pub fn wait_drain(&self, timeout: Duration) -> Vec<T> {
        let q = self.q.lock().unwrap_or_else(|e| e.into_inner());
        let (mut q, _) = self
            .cv
            .wait_timeout_while(q, timeout, |q| q.is_empty())
            .unwrap_or_else(|e| e.into_inner());
        q.drain(..).collect()
    }
    pub fn wake(&self) {
        self.cv.notify_all();
    }
    pub fn dropped(&self) -> u64 {
        self.dropped.load(std::sync::atomic::Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_drops_oldest() {
        let r = Ring::new(3);
        for k in 0..5 {
            r.push(k);
        }
        assert_eq!(r.drain(), vec![2, 3, 4]);
        assert_eq!(r.dropped(), 2);
        assert!(r.wait_drain(Duration::from_millis(1)).is_empty());
    }

    #[test]
    fn cdr_of_a_pose_stamped() {
        use crate::msgs::*;
        let m = PoseStamped {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "ab".into(),
            },
            pose: Pose::default(),
        };
        let b = crate::record::cdr(&m);
        // header, sec, nanosec, string length 3 ("ab\0"), 3 bytes + 1 padding (f64 align 8), then 7 f64
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4..12], &[1, 0, 0, 0, 2, 0, 0, 0]);
        assert_eq!(&b[12..16], &[3, 0, 0, 0]);
        assert_eq!(&b[16..19], b"ab\0");
        assert_eq!(b.len(), 4 + 8 + 4 + 3 + 1 + 7 * 8);
        // the quaternion default is the identity: w = 1.0 last
        assert_eq!(&b[b.len() - 8..], &1.0f64.to_le_bytes());
        let back: PoseStamped = cdr_encoding::from_bytes::<PoseStamped, byteorder::LittleEndian>(&b[4..])
            .unwrap()
            .0;
        assert_eq!(back, m);
        let odom = Odometry::default();
        let ob = crate::record::cdr(&odom);
        let back: Odometry = cdr_encoding::from_bytes::<Odometry, byteorder::LittleEndian>(&ob[4..])
            .unwrap()
            .0;
        assert_eq!(back, odom);
    }
}
