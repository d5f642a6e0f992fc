//! `record:` section (SPEC §7): what the node records. The recorder itself is
//! `crate::record`, which also holds the topic selection and the bag naming of this section.

use super::error::{err, ConfigError};
use serde::{Deserialize, Serialize};

/// Recording of a run to a rosbag2 bag directory (MCAP files and metadata.yaml).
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
    /// Bytes, target uncompressed chunk size; a chunk is closed once it is larger. The writer
    /// reserves a buffer of this size, and a burst that fills it doubles it, so it bounds the
    /// recorder's memory; at the node's usual rates a chunk closes by `chunk_interval` at a few
    /// tens of kB anyway. Default 131072 (128 KiB). Range [1024, 268435456].
    pub chunk_size: u64,
    /// s, a chunk is closed at the latest this long after its first message, so a killed process
    /// loses at most this much data; metadata.yaml is rewritten at each close. Default 1.0.
    /// Range [0.01, 60].
    pub chunk_interval: f64,
    /// Chunk compression: "zstd", "lz4" or "none". Default "zstd".
    pub compression: String,
    /// s of log time, a new MCAP file (`<dir name>_<n>.mcap`) is started once the current one
    /// spans this long from its first message (rosbag2's `max_bagfile_duration`); 0 = no time
    /// split. The writer holds each open file's summary index (a chunk index per chunk, a few
    /// hundred bytes) in memory until the file closes, so a bounded file bounds the node's
    /// memory over a recording of any length. Default 600. Range 0 or [1, 604800].
    pub max_bagfile_duration: f64,
    /// Bytes, a new MCAP file is started once the current one holds this many bytes of chunks
    /// after its header and configuration record (rosbag2's `max_bagfile_size`; checked between
    /// messages, so a file may exceed it by up to one chunk, plus its closing records and
    /// summary); 0 = no size split. Default 0. Range 0 or [4096, 2^50].
    pub max_bagfile_size: u64,
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            path: String::new(),
            include: vec![],
            exclude: vec![],
            queue_depth: 4096,
            chunk_size: 1 << 17,
            chunk_interval: 1.0,
            compression: "zstd".into(),
            max_bagfile_duration: 600.0,
            max_bagfile_size: 0,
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
        let d = self.max_bagfile_duration;
        if !(d == 0.0 || (d.is_finite() && (1.0..=604_800.0).contains(&d))) {
            return Err(err(
                "record.max_bagfile_duration",
                d,
                "0 (no time split) or a number in [1, 604800] s",
            ));
        }
        let b = self.max_bagfile_size;
        if !(b == 0 || (4096..=1 << 50).contains(&b)) {
            return Err(err(
                "record.max_bagfile_size",
                b,
                "0 (no size split) or an integer in [4096, 1125899906842624] bytes",
            ));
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
        for d in [0.5, -1.0, f64::NAN, 1e6] {
            let c = RecordConfig {
                max_bagfile_duration: d,
                ..Default::default()
            };
            assert_eq!(c.validate().unwrap_err().key, "record.max_bagfile_duration", "{d}");
        }
        let c = RecordConfig {
            max_bagfile_size: 100,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "record.max_bagfile_size");
        for (d, b) in [(0.0, 0), (1.0, 4096)] {
            let c = RecordConfig {
                max_bagfile_duration: d,
                max_bagfile_size: b,
                ..Default::default()
            };
            c.validate().unwrap();
        }
    }
}
