//! The QoS profiles a recording stores per channel (rosbag2's `offered_qos_profiles`).

use serde::Serialize;

/// Reliability QoS policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}
/// Durability QoS policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}
/// History QoS policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum History {
    KeepLast(u32),
    KeepAll,
}

/// The QoS a publisher offers, as rosbag2 records it (per channel, `offered_qos_profiles`).
/// Deadline, lifespan and liveliness lease are `None` for "infinite" (the ROS default).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub history: History,
    pub deadline_ns: Option<u64>,
    pub lifespan_ns: Option<u64>,
    pub liveliness_lease_ns: Option<u64>,
}

impl Qos {
    /// Reliable, volatile, keep last `depth`.
    pub fn reliable(depth: u32) -> Self {
        Self {
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            history: History::KeepLast(depth),
            deadline_ns: None,
            lifespan_ns: None,
            liveliness_lease_ns: None,
        }
    }
    /// Best effort, volatile, keep last `depth`.
    pub fn best_effort(depth: u32) -> Self {
        Self {
            reliability: Reliability::BestEffort,
            ..Self::reliable(depth)
        }
    }
    /// rclcpp's sensor-data profile: best effort, keep last 5.
    pub fn sensor_data() -> Self {
        Self::best_effort(5)
    }
    /// Reliable, transient local, keep last `depth` (e.g. /tf_static with depth 1).
    pub fn transient_local(depth: u32) -> Self {
        Self {
            durability: Durability::TransientLocal,
            ..Self::reliable(depth)
        }
    }
}

/// rosbag2 (metadata version 9) serialisation of a list of offered QoS profiles: a YAML list
/// of dicts with policy names as strings and durations as {sec, nsec}.
pub fn qos_profiles_yaml(profiles: &[Qos]) -> String {
    #[derive(Serialize)]
    struct T {
        sec: u64,
        nsec: u64,
    }
    #[derive(Serialize)]
    struct P {
        history: &'static str,
        depth: u32,
        reliability: &'static str,
        durability: &'static str,
        deadline: T,
        lifespan: T,
        liveliness: &'static str,
        liveliness_lease_duration: T,
        avoid_ros_namespace_conventions: bool,
    }
    // rmw's "infinite" duration, as recorded from real publishers
    let t = |d: Option<u64>| match d {
        None => T {
            sec: 9_223_372_036,
            nsec: 854_775_807,
        },
        Some(ns) => T {
            sec: ns / 1_000_000_000,
            nsec: ns % 1_000_000_000,
        },
    };
    let list: Vec<P> = profiles
        .iter()
        .map(|q| P {
            history: match q.history {
                History::KeepLast(_) => "keep_last",
                History::KeepAll => "keep_all",
            },
            depth: match q.history {
                History::KeepLast(d) => d,
                History::KeepAll => 0,
            },
            reliability: match q.reliability {
                Reliability::Reliable => "reliable",
                Reliability::BestEffort => "best_effort",
            },
            durability: match q.durability {
                Durability::Volatile => "volatile",
                Durability::TransientLocal => "transient_local",
            },
            deadline: t(q.deadline_ns),
            lifespan: t(q.lifespan_ns),
            liveliness: "automatic",
            liveliness_lease_duration: t(q.liveliness_lease_ns),
            avoid_ros_namespace_conventions: false,
        })
        .collect();
    serde_yaml_ng::to_string(&list).expect("QoS list serialises")
}
