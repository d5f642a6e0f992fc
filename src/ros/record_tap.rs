//! The node's recording (SPEC §7): a [`Tap`] that writes every subscribed and published topic
//! (selected by `record.include` / `record.exclude`) through a [`RecordHandle`] into a rosbag2
//! bag directory. Writing never blocks the node: a full queue drops and counts (WARN and the
//! `slosh_node: recording` diagnostic); a write error (disk full) stops the recording with a
//! WARN while publishing goes on; [`Tap::finish`] (SIGINT/SIGTERM) writes the summary and the
//! final metadata.yaml.

use super::{Tap, TapStatus};
use crate::record::{ChannelHandle, Qos, RecordConfig, RecordError, RecordHandle, Recorder};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, RwLock};
use tracing::{info, warn};

/// The recorder as the node's tap.
pub struct RecordTap {
    rec: Mutex<Option<Recorder>>,
    h: RecordHandle,
    channels: RwLock<HashMap<String, ChannelHandle>>,
    dir: PathBuf,
    /// `dropped()` at the last status call
    dropped_seen: AtomicU64,
    error_warned: AtomicBool,
}

impl RecordTap {
    /// Opens the bag (an unusable path fails here, before any DDS traffic).
    pub fn open(cfg: &RecordConfig, resolved_yaml: &str) -> Result<Self, RecordError> {
        let rec = Recorder::open(cfg, resolved_yaml)?;
        let dir = rec.dir().to_path_buf();
        let split = match (cfg.max_bagfile_duration, cfg.max_bagfile_size) {
            (0.0, 0) => "one file".to_string(),
            (d, 0) => format!("a new file every {d} s"),
            (0.0, b) => format!("a new file every {b} bytes"),
            (d, b) => format!("a new file every {d} s or {b} bytes"),
        };
        info!(
            "recording to {} (chunks every {} s at most, queue {} messages, {split})",
            dir.display(),
            cfg.chunk_interval,
            cfg.queue_depth
        );
        Ok(Self {
            h: rec.handle(),
            rec: Mutex::new(Some(rec)),
            channels: RwLock::new(HashMap::new()),
            dir,
            dropped_seen: AtomicU64::new(0),
            error_warned: AtomicBool::new(false),
        })
    }

    /// The bag directory.
    pub fn dir(&self) -> &std::path::Path {
        &self.dir
    }
}

impl Tap for RecordTap {
    fn declare(&self, topic: &str, ros_type: &str, qos: &Qos) {
        let rec = self.rec.lock().unwrap_or_else(|e| e.into_inner());
        let Some(rec) = rec.as_ref() else { return };
        match rec.channel(topic, ros_type, qos) {
            Ok(Some(ch)) => {
                self.channels
                    .write()
                    .unwrap_or_else(|e| e.into_inner())
                    .insert(topic.to_string(), ch);
            }
            Ok(None) => info!("{topic}: not recorded (record.include / record.exclude)"),
            Err(e) => warn!("{topic}: cannot record it: {e}"),
        }
    }

    fn enabled(&self) -> bool {
        true
    }

    fn tap(&self, topic: &str, _ros_type: &str, cdr: &[u8], log_time_ns: i64, publish_time_ns: i64) {
        let ch = self
            .channels
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(topic)
            .copied();
        if let Some(ch) = ch {
            self.h.write(
                ch,
                log_time_ns.max(0) as u64,
                publish_time_ns.max(0) as u64,
                cdr.to_vec(),
            );
        }
    }

    fn finish(&self) {
        let rec = self.rec.lock().unwrap_or_else(|e| e.into_inner()).take();
        let Some(rec) = rec else { return };
        match rec.finish() {
            Ok(s) => {
                let per_topic: Vec<String> = s.topics.iter().map(|(t, _, n)| format!("{t} {n}")).collect();
                info!(
                    "recording finished: {} messages in {} ({}); dropped {}, lost to write errors {}{}",
                    s.messages,
                    s.dir.display(),
                    per_topic.join(", "),
                    s.dropped,
                    s.lost_to_errors,
                    s.error.map(|e| format!("; write error: {e}")).unwrap_or_default()
                );
            }
            Err(e) => warn!("recording to {} could not be finalised: {e}", self.dir.display()),
        }
    }

    fn status(&self) -> Option<TapStatus> {
        let dropped = self.h.dropped();
        let before = self.dropped_seen.swap(dropped, Ordering::Relaxed);
        let error = self.h.error();
        let mut warning = vec![];
        if dropped > before {
            let n = dropped - before;
            warn!("recording: {n} message(s) dropped (queue full, storage too slow); {dropped} in all");
            warning.push(format!("{n} message(s) dropped: queue full"));
        }
        if let Some(e) = &error {
            if !self.error_warned.swap(true, Ordering::Relaxed) {
                warn!("recording stopped by a write error, publishing goes on: {e}");
            }
            warning.push(format!("recording stopped: {e}"));
        }
        Some(TapStatus {
            values: vec![
                ("path".into(), self.dir.display().to_string()),
                ("messages_written".into(), self.h.written().to_string()),
                ("messages_dropped_total".into(), dropped.to_string()),
                ("messages_lost_to_errors".into(), self.h.lost_to_errors().to_string()),
                ("error".into(), error.unwrap_or_default()),
            ],
            warning: (!warning.is_empty()).then(|| warning.join("; ")),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Time, Vector3, Wrench, WrenchStamped};

    #[test]
    fn records_declared_topics_honours_exclude_and_reports_status() {
        let dir = std::env::temp_dir().join(format!("slosh_record_tap_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cfg = RecordConfig {
            path: dir.to_string_lossy().into_owned(),
            exclude: vec!["/particles".into()],
            ..Default::default()
        };
        let tap = RecordTap::open(&cfg, "slosh_node: {ros__parameters: {}}\n").unwrap();
        tap.declare("/loads", "geometry_msgs/msg/WrenchStamped", &Qos::reliable(10));
        tap.declare("/particles", "sensor_msgs/msg/PointCloud2", &Qos::reliable(2));
        assert!(tap.enabled());
        let m = WrenchStamped {
            header: Header {
                stamp: Time { sec: 3, nanosec: 5 },
                frame_id: "tank".into(),
            },
            wrench: Wrench {
                force: Vector3 {
                    x: 1.0,
                    y: 0.0,
                    z: -2.0,
                },
                torque: Vector3::default(),
            },
        };
        for k in 0..5 {
            tap.tap(
                "/loads",
                "geometry_msgs/msg/WrenchStamped",
                &crate::record::cdr(&m),
                1_000 + k,
                3_000_000_005,
            );
        }
        tap.tap("/particles", "sensor_msgs/msg/PointCloud2", &[0, 1, 0, 0], 1, 1);
        let st = tap.status().unwrap();
        assert!(st.warning.is_none(), "{st:?}");
        assert!(st.values.iter().any(|(k, v)| k == "messages_dropped_total" && v == "0"));
        tap.finish();
        tap.finish(); // a second call does nothing
        let meta = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        assert!(meta.contains("name: /loads"), "{meta}");
        assert!(!meta.contains("/particles"), "{meta}");
        // the counts as fields of the parsed YAML (a text search for "message_count: 5" would
        // also match 50-59): five /loads, nothing else (the excluded /particles is not counted)
        let y: serde_yaml_ng::Value = serde_yaml_ng::from_str(&meta).unwrap();
        let info = &y["rosbag2_bagfile_information"];
        assert_eq!(info["message_count"].as_u64(), Some(5), "{meta}");
        let topics = info["topics_with_message_count"].as_sequence().unwrap();
        assert_eq!(topics.len(), 1, "{meta}");
        assert_eq!(topics[0]["topic_metadata"]["name"].as_str(), Some("/loads"), "{meta}");
        assert_eq!(topics[0]["message_count"].as_u64(), Some(5), "{meta}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
