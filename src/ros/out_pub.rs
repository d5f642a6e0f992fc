//! `OutPub`: a reliable output publisher that one unacknowledging subscriber cannot throttle.
//!
//! Why it exists (README "Soak and faults", stuck reader): a reliable RustDDS 0.15.1 writer
//! lets at most 8192 samples (`DEFAULT_WRITER_MAX_SAMPLES`, or `resource_limits.max_samples`)
//! be unacknowledged by its slowest matched reliable reader. Its KEEP_LAST depth only trims
//! while no reliable reader is matched (`WriterSendBuffer::insert_locked`); with one, the
//! oldest unacknowledged sample is never replaced, although DDS says a KEEP_LAST writer does
//! so. Once one reliable reader stops acknowledging (a keep-all rclpy subscriber that is never
//! spun stops when its history is full, 5000 samples by the timing; a stopped process at once),
//! every `write` (`admit_blocking`, `has_room`) blocks for `max_blocking_time` and fails, and
//! the sample is lost for every reader.
//!
//! What this does instead: when a write fails that way, it creates a new DDS writer for the
//! topic, waits (at most `MATCH_WAIT`) until the new writer has matched as many readers as the
//! old one, and writes the sample there. The old writer is kept `RETIRE_AFTER` so that what it
//! still owes the healthy readers can be repaired, then dropped. The stuck reader matches the
//! new writer too and fills its window again, so with a reader stuck for good this happens
//! once every 8192 samples (164 s at 50 Hz); its samples are lost to it, as they would be from
//! a KEEP_LAST writer of another DDS. The renewals are counted (`renewals_total`, in
//! `/diagnostics`) and each is logged.

use super::node::topic;
use super::{tap_msg, wall_ns, Tap};
use crate::msgs::{RosType, Time};
use ros2_client::{Message, Node, Publisher, QosProfile, WriteError};
use rustdds::Topic;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{debug, warn};

/// The node, shared by the threads that may have to create a writer after set-up.
pub(crate) type SharedNode = Arc<Mutex<Node>>;

/// How long a new writer may take to match the old one's readers before the sample is written
/// anyway (a reader that matches later gets it by the heartbeat's repair, ~1 s).
const MATCH_WAIT: Duration = Duration::from_millis(250);
/// How long a replaced writer lives on, for the repairs its healthy readers may still ask.
const RETIRE_AFTER: Duration = Duration::from_secs(2);
/// At most one renewal per topic this often: a writer whose new window fills at once is not
/// held by one stuck reader, and renewing it again would not help.
const MIN_RENEWAL_INTERVAL: Duration = Duration::from_secs(1);

/// Writer renewals of all output topics since start (`/diagnostics`:
/// `publisher_renewals_total`).
pub(crate) static RENEWALS: AtomicU64 = AtomicU64::new(0);

/// The number of writer renewals since the node started.
pub(crate) fn renewals_total() -> u64 {
    RENEWALS.load(Ordering::Relaxed)
}

/// One reliable output topic: its writer, and what it takes to make a new one.
pub(crate) struct OutPub<M: Message> {
    name: String,
    node: SharedNode,
    topic: Topic,
    qos: QosProfile,
    current: Publisher<M>,
    retired: Vec<(Publisher<M>, Instant)>,
    last_renewal: Option<Instant>,
}

impl<M: Message + RosType> OutPub<M> {
    /// A publisher on the absolute topic `name`, declared to the tap.
    pub(crate) fn advertise(node: &SharedNode, name: &str, qos: QosProfile, tap: &dyn Tap) -> Result<Self, String> {
        let mut n = node.lock().map_err(|_| "node lock poisoned".to_string())?;
        let t = topic::<M>(&mut n, name, &qos, tap)?;
        let current = n
            .create_publisher(&t, Some(qos.clone()))
            .map_err(|e| format!("publisher {name}: {e:?}"))?;
        drop(n);
        Ok(Self {
            name: name.to_string(),
            node: node.clone(),
            topic: t,
            qos,
            current,
            retired: vec![],
            last_renewal: None,
        })
    }

    /// Taps and publishes one message (stamp = its header's). A write that fails because a
    /// reader has left the writer's window full goes to a new writer (module doc).
    pub(crate) fn send(&mut self, m: M, stamp: &Time, tap: &dyn Tap) {
        tap_msg(tap, &self.name, &m, wall_ns(), stamp.to_nanos());
        let now = Instant::now();
        self.retired.retain(|(_, t)| now.duration_since(*t) < RETIRE_AFTER);
        match self.current.publish(m) {
            Ok(()) => {}
            Err(WriteError::WouldBlock { data }) => {
                if self
                    .last_renewal
                    .is_some_and(|t| now.duration_since(t) < MIN_RENEWAL_INTERVAL)
                {
                    debug!(
                        "publish on {} timed out again within {MIN_RENEWAL_INTERVAL:?} of a renewal",
                        self.name
                    );
                    return;
                }
                self.last_renewal = Some(now);
                match self.renew() {
                    Ok(()) => {
                        if let Err(e) = self.current.publish(data) {
                            warn!("{}: publish on the renewed writer failed: {e}", self.name);
                        }
                    }
                    Err(e) => warn!("{}: writer renewal failed, sample dropped: {e}", self.name),
                }
            }
            Err(e) => debug!("publish on {}: {e}", self.name),
        }
    }

    /// Replaces the current writer by a new one that has matched the old one's readers (or
    /// `MATCH_WAIT` has passed). The old one is retired, not dropped.
    fn renew(&mut self) -> Result<(), String> {
        let t0 = Instant::now();
        let (new, want) = {
            let mut n = self.node.lock().map_err(|_| "node lock poisoned".to_string())?;
            let want = self.current.get_subscription_count(&n);
            let new = n
                .create_publisher(&self.topic, Some(self.qos.clone()))
                .map_err(|e| format!("{e:?}"))?;
            (new, want)
        };
        // ros2-client logs an error when asked about a writer that has matched nothing yet:
        // give discovery a moment before the first look, then look every 10 ms
        let matched = loop {
            std::thread::sleep(Duration::from_millis(10));
            let got = {
                let n = self.node.lock().map_err(|_| "node lock poisoned".to_string())?;
                new.get_subscription_count(&n)
            };
            if got >= want || t0.elapsed() >= MATCH_WAIT {
                break got;
            }
        };
        let old = std::mem::replace(&mut self.current, new);
        self.retired.push((old, Instant::now()));
        let n = RENEWALS.fetch_add(1, Ordering::Relaxed) + 1;
        warn!(
            "{}: a reliable subscriber left the writer's window full (8192 unacknowledged samples); \
             new writer, matched {matched} of {want} subscribers in {:.0} ms (renewal {n})",
            self.name,
            t0.elapsed().as_secs_f64() * 1e3
        );
        Ok(())
    }
}
