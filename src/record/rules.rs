//! The recording rules of a [`RecordConfig`]: which topics are recorded (globs) and the bag
//! directory's default name. (The section itself is `crate::config::RecordConfig`.)

use crate::config::RecordConfig;

impl RecordConfig {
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
    fn default_bag_name_is_utc_stamp() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_798_761_600 + 3661); // 2027-01-01 01:01:01
        assert_eq!(
            RecordConfig::default().bag_dir(t),
            std::path::PathBuf::from("slosh_2027_01_01-01_01_01")
        );
    }
}
