//! `record:` section (SPEC §7): what the node records. The recorder itself is
//! `crate::record`, which also holds the topic selection and the bag naming of this section.

use super::error::{err, ConfigError};
use serde::{Deserialize, Serialize};

/// Recording of a run to a rosbag2 bag directory (an MCAP file and metadata.yaml).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordConfig {
    /// Record at all. Default true (every node run is recorded, SPEC §1).
    pub enabled: bool,
    /// Bag directory; it must not exist or be empty. Default "" = `slosh_<UTC
    /// YYYY_MM_DD-HH_MM_SS>` in the working directory (rosbag2's naming).
    pub path: String,
    /// Topics to record: exact names or globs (`*` any run of characters, `?` one character).
    /// Default [] = every topic. Empty strings are ignored (ROS parameter arrays cannot be empty).
    pub include: Vec<String>,
    /// Topics never recorded (exact names or globs); wins over `include`. Default [].
    pub exclude: Vec<String>,
    /// Messages, capacity of the queue between publishers and the writer thread; when full, new
    /// messages are dropped and counted (the solver never waits). Default 4096. Range [1, 1000000].
    pub queue_depth: usize,
    /// Bytes, target uncompressed chunk size; a chunk is closed once it is larger.
    /// Default 1048576 (1 MiB). Range [1024, 268435456].
    pub chunk_size: u64,
    /// s, a chunk is closed at the latest this long after its first message, so a killed process
    /// loses at most this much data; metadata.yaml is rewritten at each close. Default 1.0.
    /// Range [0.01, 60].
    pub chunk_interval: f64,
    /// Chunk compression: "zstd", "lz4" or "none". Default "zstd".
    pub compression: String,
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            path: String::new(),
            include: vec![],
            exclude: vec![],
            queue_depth: 4096,
            chunk_size: 1 << 20,
            chunk_interval: 1.0,
            compression: "zstd".into(),
        }
    }
}

impl RecordConfig {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.queue_depth == 0 || self.queue_depth > 1_000_000 {
            return Err(err(
                "record.queue_depth",
                self.queue_depth,
                "an integer in [1, 1000000]",
            ));
        }
        if !(1024..=1 << 28).contains(&self.chunk_size) {
            return Err(err(
                "record.chunk_size",
                self.chunk_size,
                "an integer in [1024, 268435456] bytes",
            ));
        }
        let ci = self.chunk_interval;
        if !(ci.is_finite() && (0.01..=60.0).contains(&ci)) {
            return Err(err("record.chunk_interval", ci, "a number in [0.01, 60] s"));
        }
        if !matches!(self.compression.as_str(), "zstd" | "lz4" | "none") {
            return Err(err(
                "record.compression",
                &self.compression,
                "\"zstd\", \"lz4\" or \"none\"",
            ));
        }
        for (key, list) in [("record.include", &self.include), ("record.exclude", &self.exclude)] {
            for (i, p) in list.iter().enumerate() {
                if !valid_pattern(p) {
                    return Err(err(
                        &format!("{key}[{i}]"),
                        p,
                        "a topic name or glob of letters, digits, / _ ~ { } * ?",
                    ));
                }
            }
        }
        if self.path.contains('\0') {
            return Err(err("record.path", &self.path, "a path without NUL characters"));
        }
        Ok(())
    }
}

fn valid_pattern(p: &str) -> bool {
    p.chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '_' | '~' | '{' | '}' | '*' | '?'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_key() {
        RecordConfig::default().validate().unwrap();
        let c = RecordConfig {
            chunk_interval: 0.0,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "record.chunk_interval");
        let c = RecordConfig {
            compression: "gzip".into(),
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "record.compression");
        let c = RecordConfig {
            exclude: vec!["/ok".into(), "bad topic".into()],
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "record.exclude[1]");
        let c = RecordConfig {
            queue_depth: 0,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "record.queue_depth");
    }
}
