//! `record:` section of the configuration (SPEC §7), typed and validated like `crate::config`.

use crate::config::ConfigError;
use serde::{Deserialize, Serialize};

fn err(key: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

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

fn valid_pattern(p: &str) -> bool {
    p.chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '_' | '~' | '{' | '}' | '*' | '?'))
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

    /// Whether `topic` is recorded under include/exclude.
    pub fn selects(&self, topic: &str) -> bool {
        let any = |list: &[String]| list.iter().filter(|p| !p.is_empty()).any(|p| glob(p, topic));
        let has_include = self.include.iter().any(|p| !p.is_empty());
        (!has_include || any(&self.include)) && !any(&self.exclude)
    }

    /// The bag directory: `path`, or rosbag2-style `slosh_YYYY_MM_DD-HH_MM_SS` (UTC) for "".
    pub fn bag_dir(&self, now: std::time::SystemTime) -> std::path::PathBuf {
        if !self.path.is_empty() {
            return self.path.clone().into();
        }
        let secs = now
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        let (y, mo, d) = civil_from_days(secs.div_euclid(86400));
        let s = secs.rem_euclid(86400);
        format!(
            "slosh_{y:04}_{mo:02}_{d:02}-{:02}_{:02}_{:02}",
            s / 3600,
            s / 60 % 60,
            s % 60
        )
        .into()
    }
}

/// Proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// Glob match: `*` any run (also across '/'), `?` one character, anything else literal.
pub fn glob(pattern: &str, text: &str) -> bool {
    let (p, t): (Vec<char>, Vec<char>) = (pattern.chars().collect(), text.chars().collect());
    // iterative matcher with one backtrack point (the last '*')
    let (mut i, mut j, mut star, mut mark) = (0, 0, None, 0);
    while j < t.len() {
        if i < p.len() && (p[i] == '?' || p[i] == t[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some(i);
            mark = j;
            i += 1;
        } else if let Some(s) = star {
            i = s + 1;
            mark += 1;
            j = mark;
        } else {
            return false;
        }
    }
    while i < p.len() && p[i] == '*' {
        i += 1;
    }
    i == p.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        assert!(glob("/slosh/*", "/slosh/loads"));
        assert!(glob("*", "/a/b"));
        assert!(glob("/a?c", "/abc"));
        assert!(!glob("/a?c", "/ac"));
        assert!(glob("*heights", "/slosh/interface_heights"));
        assert!(!glob("/slosh/loads", "/slosh/loads2"));
        assert!(glob("/x/*/z*", "/x/y/zz"));
    }

    #[test]
    fn include_exclude() {
        let mut c = RecordConfig::default();
        assert!(c.selects("/anything"));
        c.include = vec!["".into()];
        assert!(c.selects("/anything"), "empty strings are ignored");
        c.include = vec!["/slosh/*".into(), "/clock".into()];
        c.exclude = vec!["/slosh/particles".into()];
        assert!(c.selects("/slosh/loads"));
        assert!(c.selects("/clock"));
        assert!(!c.selects("/slosh/particles"));
        assert!(!c.selects("/platform/pose"));
    }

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

    #[test]
    fn default_bag_name_is_utc_stamp() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_798_761_600 + 3661); // 2027-01-01 01:01:01
        assert_eq!(
            RecordConfig::default().bag_dir(t),
            std::path::PathBuf::from("slosh_2027_01_01-01_01_01")
        );
    }
}
