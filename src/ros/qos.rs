//! The node's QoS profiles, in one place so that the README's topic table, the endpoints and
//! what the recorder stores (`offered_qos_profiles`) cannot disagree.

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;
use std::time::Duration;

/// Subscriptions: best effort, so both best-effort and reliable publishers match.
pub(crate) fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 5 })
}

/// Publishers and services: reliable, keep last `depth` (rclcpp's default profile is reliable,
/// volatile, keep last 10), so rclpy subscribers with default QoS match. A publish waits at
/// most 20 ms for a slow reader, and only on the publisher (or linear, rosout) thread, so a slow
/// subscriber never holds the solver. RustDDS 0.15.1 applies the depth only while no reliable
/// reader is matched; with one, up to 8192 unacknowledged samples are kept and a write blocks
/// beyond that, whatever the depth. The output topics handle that in `out_pub::OutPub`.
pub(crate) fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .history(History::KeepLast { depth })
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(20)),
        })
}

/// `/tf_static`: reliable and transient local, so a late listener still gets the one message.
pub(crate) fn tf_static_qos() -> QosProfile {
    reliable_qos(1).durability(Durability::TransientLocal)
}

/// The QoS profile as the recorder stores it (`offered_qos_profiles`). For subscribed topics
/// this is the node's own subscription profile (the publishers' offers are not looked up).
pub fn record_qos(q: &QosProfile) -> crate::record::Qos {
    use crate::record as r;
    let ns = |d: Option<Duration>| d.map(|d| d.as_nanos().min(u64::MAX as u128) as u64);
    r::Qos {
        reliability: match q.reliability {
            Reliability::BestEffort => r::Reliability::BestEffort,
            Reliability::Reliable { .. } => r::Reliability::Reliable,
        },
        durability: match q.durability {
            Durability::Volatile => r::Durability::Volatile,
            Durability::TransientLocal => r::Durability::TransientLocal,
        },
        history: match q.history {
            History::KeepLast { depth } => r::History::KeepLast(depth.min(u32::MAX as usize) as u32),
            History::KeepAll => r::History::KeepAll,
        },
        deadline_ns: ns(q.deadline),
        lifespan_ns: ns(q.lifespan),
        liveliness_lease_ns: ns(q.liveliness_lease),
    }
}
