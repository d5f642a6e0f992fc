//! metadata.yaml as rosbag2 (version 9) writes it: the bag's counts and time bounds, one entry
//! per MCAP file in `relative_file_paths` and `files`, each topic with its QoS and type hash.

use super::writer::Inner;
use super::Shared;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

pub(super) struct MetaWriter {
    pub(super) dir: PathBuf,
}

impl MetaWriter {
    /// Writes metadata.yaml via a temporary file and rename, so a reader (or a kill) never sees
    /// a partial one.
    pub(super) fn write(&self, inner: &Inner, shared: &Shared, complete: bool) -> std::io::Result<()> {
        let text = self.yaml(inner, shared, complete);
        let tmp = self.dir.join(".metadata.yaml.tmp");
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, self.dir.join("metadata.yaml"))
    }

    pub(super) fn yaml(&self, inner: &Inner, shared: &Shared, complete: bool) -> String {
        use serde_yaml_ng::{Mapping, Value};
        let ns = |v: u64| {
            let mut m = Mapping::new();
            m.insert("nanoseconds".into(), v.into());
            Value::Mapping(m)
        };
        let since = |v: u64| {
            let mut m = Mapping::new();
            m.insert("nanoseconds_since_epoch".into(), v.into());
            Value::Mapping(m)
        };
        let (start, end) = inner.bounds.unwrap_or((0, 0));
        let total: u64 = inner.topics.values().map(|t| t.count).sum();
        let topics: Vec<Value> = inner
            .topics
            .values()
            .map(|t| {
                let mut tm = Mapping::new();
                tm.insert("name".into(), t.name.clone().into());
                tm.insert("type".into(), t.type_name.clone().into());
                tm.insert("serialization_format".into(), "cdr".into());
                // rosbag2 keeps the profiles as a YAML string inside the YAML
                tm.insert("offered_qos_profiles".into(), t.qos_yaml.clone().into());
                tm.insert("type_description_hash".into(), t.type_hash.clone().into());
                let mut m = Mapping::new();
                m.insert("topic_metadata".into(), Value::Mapping(tm));
                m.insert("message_count".into(), t.count.into());
                Value::Mapping(m)
            })
            .collect();
        let files: Vec<Value> = inner
            .files
            .iter()
            .map(|f| {
                let (a, b) = f.bounds.unwrap_or((0, 0));
                let mut m = Mapping::new();
                m.insert("path".into(), f.name.clone().into());
                m.insert("starting_time".into(), since(a));
                m.insert("duration".into(), ns(b - a));
                m.insert("message_count".into(), f.count.into());
                Value::Mapping(m)
            })
            .collect();
        let paths: Vec<Value> = inner.files.iter().map(|f| f.name.clone().into()).collect();
        let mut custom = Mapping::new();
        let c = |v: u64| Value::from(v.to_string());
        custom.insert("slosh.complete".into(), complete.to_string().into());
        custom.insert(
            "slosh.dropped_queue_full".into(),
            c(shared.dropped.load(Ordering::Relaxed)),
        );
        custom.insert("slosh.lost_write_errors".into(), c(shared.lost.load(Ordering::Relaxed)));
        if let Some(e) = shared.error.lock().ok().and_then(|e| e.clone()) {
            custom.insert("slosh.write_error".into(), e.into());
        }
        let mut info = Mapping::new();
        info.insert("version".into(), 9.into());
        info.insert("storage_identifier".into(), "mcap".into());
        info.insert("duration".into(), ns(end - start));
        info.insert("starting_time".into(), since(start));
        info.insert("message_count".into(), total.into());
        info.insert("topics_with_message_count".into(), Value::Sequence(topics));
        info.insert("compression_format".into(), "".into());
        info.insert("compression_mode".into(), "".into());
        info.insert("relative_file_paths".into(), Value::Sequence(paths));
        info.insert("files".into(), Value::Sequence(files));
        info.insert("custom_data".into(), Value::Mapping(custom));
        info.insert("ros_distro".into(), "kilted".into());
        let mut root = Mapping::new();
        root.insert("rosbag2_bagfile_information".into(), Value::Mapping(info));
        serde_yaml_ng::to_string(&Value::Mapping(root)).expect("metadata serialises")
    }
}
