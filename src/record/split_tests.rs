//! Bag splitting (`record.max_bagfile_duration`, `record.max_bagfile_size`): every file complete
//! and readable on its own, every message in exactly one file, metadata.yaml listing them all.

use super::tests::{cfg, decode, pose, pose_channel, PoseStamped};
use super::*;

fn yaml(dir: &Path) -> serde_yaml_ng::Value {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    serde_yaml_ng::from_str(&text).unwrap()
}

/// (topic, log time, sequence, CDR bytes) of a message read back.
type Msg = (String, u64, u32, Vec<u8>);

/// Reads one file through its summary: the summary, and every message in file order.
fn read_file(path: &Path) -> (mcap::Summary, Vec<Msg>) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a complete file has a summary");
    let msgs = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time, m.sequence, m.data.to_vec())
        })
        .collect();
    (summary, msgs)
}

/// A recorder on `<tmp>/bag` with `cfg(dir)` changed by `with`, and its "/p" channel.
fn open(
    config_yaml: &str,
    with: impl FnOnce(RecordConfig) -> RecordConfig,
) -> (tempfile::TempDir, PathBuf, Recorder, ChannelHandle) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let rec = Recorder::open(&with(cfg(&dir)), config_yaml).unwrap();
    let ch = pose_channel(&rec);
    (tmp, dir, rec, ch)
}

/// Writes pose `k` at log time `log_ns(k)` for k in 0..n to `ch`, pausing now and then so the
/// queue never fills, and finishes.
fn write_poses(rec: Recorder, ch: ChannelHandle, n: u32, log_ns: impl Fn(u32) -> u64) -> RecordSummary {
    let h = rec.handle();
    for k in 0..n {
        assert!(h.write(ch, log_ns(k), k as u64, cdr(&pose(k))));
        if k % 500 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    rec.finish().unwrap()
}

/// The file names of a summary.
fn names(s: &RecordSummary) -> Vec<String> {
    s.files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn a_duration_split_gives_complete_files_that_hold_every_message_once() {
    let (_tmp, dir, rec, ch) = open("cfg: 1\n", |c| RecordConfig {
        max_bagfile_duration: 1.0,
        ..c
    });
    // 3500 messages 1 ms apart in log time
    let s = write_poses(rec, ch, 3500, |k| k as u64 * 1_000_000);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.messages, 3500);
    // rosbag2's rule: a new file once a message comes more than the duration after the
    // current file's first one, so [0, 1000], [1001, 2001], [2002, 3002], [3003, 3499] ms
    let first = [0u32, 1001, 2002, 3003, 3500];
    assert_eq!(names(&s), ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap", "bag_3.mcap"]);
    assert_eq!(s.mcap, s.files[0]);
    let mut k = 0u32;
    for (i, f) in s.files.iter().enumerate() {
        let (summary, msgs) = read_file(f);
        let want = (first[i + 1] - first[i]) as usize;
        assert_eq!(msgs.len(), want, "{}", f.display());
        assert_eq!(summary.stats.as_ref().unwrap().message_count, want as u64);
        // each file is self-describing: schema, channel (same id), configuration, counts
        let chan = &summary.channels[&ch.0];
        assert_eq!(chan.schema.as_ref().unwrap().name, "geometry_msgs/msg/PoseStamped");
        assert!(chan.metadata.contains_key("offered_qos_profiles"));
        let bytes = std::fs::read(f).unwrap();
        let records: Vec<&str> = summary.metadata_indexes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(records, ["slosh_config", "slosh_recording", "rosbag2"]);
        let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(m.metadata["config_yaml"], "cfg: 1\n");
        let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[1]).unwrap();
        assert_eq!(m.metadata["count:/p"], want.to_string());
        for (_, log, seq, data) in msgs {
            assert_eq!(decode::<PoseStamped>(&data), pose(k));
            assert_eq!(log, k as u64 * 1_000_000);
            // the sequence counts on across files, as the topic's does
            assert_eq!(seq, k + 1);
            k += 1;
        }
    }
    assert_eq!(k, 3500);

    let y = yaml(&dir);
    let info = &y["rosbag2_bagfile_information"];
    assert_eq!(info["message_count"].as_u64(), Some(3500));
    let paths: Vec<&str> = info["relative_file_paths"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(paths, names(&s));
    let files = info["files"].as_sequence().unwrap();
    assert_eq!(files.len(), 4);
    for (i, f) in files.iter().enumerate() {
        assert_eq!(f["path"].as_str(), Some(names(&s)[i].as_str()));
        let start = f["starting_time"]["nanoseconds_since_epoch"].as_u64().unwrap();
        assert_eq!(start, first[i] as u64 * 1_000_000);
        let n = (first[i + 1] - first[i]) as u64;
        assert_eq!(f["message_count"].as_u64(), Some(n));
        assert_eq!(f["duration"]["nanoseconds"].as_u64(), Some((n - 1) * 1_000_000));
    }
    assert_eq!(info["duration"]["nanoseconds"].as_u64(), Some(3_499_000_000));
    assert_eq!(info["custom_data"]["slosh.complete"].as_str(), Some("true"));
}

#[test]
fn a_channel_registered_after_a_split_keeps_its_id_in_later_files_only() {
    let (_tmp, _dir, rec, p) = open("", |c| RecordConfig {
        max_bagfile_duration: 1.0,
        ..c
    });
    let h = rec.handle();
    let clock = |k: u32| cdr(&super::tests::Clock::at_ms(k));
    // poses at 0..=1500 ms; "/clock" registered once the first split has happened
    for k in 0..=1500u32 {
        assert!(h.write(p, k as u64 * 1_000_000, 0, cdr(&pose(k))));
    }
    while h.written() < 1501 {
        std::thread::sleep(Duration::from_millis(5));
    }
    let c1 = rec
        .channel("/clock", "rosgraph_msgs/msg/Clock", &Qos::reliable(10))
        .unwrap()
        .unwrap();
    // the same topic, type and QoS again: the same channel
    let again = rec
        .channel("/clock", "rosgraph_msgs/msg/Clock", &Qos::reliable(10))
        .unwrap()
        .unwrap();
    assert_eq!(c1, again);
    assert_ne!(c1, p);
    for k in 1501..3500u32 {
        assert!(h.write(p, k as u64 * 1_000_000, 0, cdr(&pose(k))));
        assert!(h.write(c1, k as u64 * 1_000_000, 0, clock(k)));
        if k % 500 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let s = rec.finish().unwrap();
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.files.len(), 4);
    for (i, f) in s.files.iter().enumerate() {
        let (summary, msgs) = read_file(f);
        let bytes = std::fs::read(f).unwrap();
        let counts = mcap::read::metadata(&bytes, &summary.metadata_indexes[1])
            .unwrap()
            .metadata;
        let n_clock = msgs.iter().filter(|m| m.0 == "/clock").count();
        assert_eq!(counts["count:/p"], (msgs.len() - n_clock).to_string());
        if i == 0 {
            assert!(
                !summary.channels.contains_key(&c1.0),
                "file 0 closed before /clock existed"
            );
            assert_eq!(n_clock, 0);
        } else {
            let ch = &summary.channels[&c1.0];
            assert_eq!(ch.topic, "/clock");
            assert_eq!(ch.schema.as_ref().unwrap().name, "rosgraph_msgs/msg/Clock");
            assert_eq!(summary.channels[&p.0].topic, "/p");
            assert!(n_clock > 0);
            assert_eq!(counts["count:/clock"], n_clock.to_string());
        }
    }
    assert_eq!(s.topics[1], ("/clock".into(), "rosgraph_msgs/msg/Clock".into(), 1999));
}

#[test]
fn a_failed_split_stops_the_recording_once_and_keeps_what_was_written() {
    let (_tmp, dir, rec, ch) = open("", |c| RecordConfig {
        max_bagfile_duration: 1.0,
        ..c
    });
    // something else already holds the next file's name: the split cannot create it
    std::fs::write(dir.join("bag_1.mcap"), b"not ours").unwrap();
    let s = write_poses(rec, ch, 3000, |k| k as u64 * 1_000_000);
    let e = s.error.clone().expect("the failed split is reported");
    assert!(e.contains("creating") && e.contains("bag_1.mcap"), "{e}");
    // everything up to the split is in bag_0, complete; the rest is counted lost
    assert_eq!(s.messages, 1001);
    assert_eq!(s.lost_to_errors, 1999);
    assert_eq!(names(&s), ["bag_0.mcap"]);
    let (_, msgs) = read_file(&s.files[0]);
    assert_eq!(msgs.len(), 1001);
    // no further file was tried, the foreign one is untouched
    assert_eq!(std::fs::read(dir.join("bag_1.mcap")).unwrap(), b"not ours");
    assert!(!dir.join("bag_2.mcap").exists());
    let y = yaml(&dir);
    let info = &y["rosbag2_bagfile_information"];
    assert_eq!(info["relative_file_paths"].as_sequence().unwrap().len(), 1);
    assert_eq!(info["custom_data"]["slosh.complete"].as_str(), Some("false"));
    assert!(info["custom_data"]["slosh.write_error"]
        .as_str()
        .unwrap()
        .contains("bag_1.mcap"));
}

#[test]
fn a_size_split_bounds_each_file() {
    let (_tmp, dir, rec, ch) = open("", |c| RecordConfig {
        max_bagfile_duration: 0.0,
        max_bagfile_size: 8192,
        chunk_size: 1024,
        compression: "none".into(),
        ..c
    });
    let s = write_poses(rec, ch, 2000, |k| k as u64);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert!(s.files.len() >= 5, "{} files", s.files.len());
    let y = yaml(&dir);
    let listed = y["rosbag2_bagfile_information"]["files"].as_sequence().unwrap().clone();
    assert_eq!(listed.len(), s.files.len());
    let mut total = 0;
    for (f, entry) in s.files.iter().zip(&listed) {
        let (summary, msgs) = read_file(f);
        total += msgs.len();
        assert_eq!(entry["message_count"].as_u64(), Some(msgs.len() as u64));
        // the split comes at the first message after the chunk that crossed the limit; the
        // closing records and the summary come on top (the "rosbag2" record grows with the
        // number of files, as rosbag2's does)
        let chunks: u64 = summary.chunk_indexes.iter().map(|c| c.chunk_length).sum();
        assert!(chunks < 8192 + 2048, "{}: chunks of {chunks} bytes", f.display());
        assert!(
            chunks >= 8192 || f == s.files.last().unwrap(),
            "{}: {chunks}",
            f.display()
        );
    }
    assert_eq!(total, 2000);
}

#[test]
fn without_a_limit_the_bag_is_one_file() {
    let (_tmp, dir, rec, ch) = open("", |c| RecordConfig {
        max_bagfile_duration: 0.0,
        ..c
    });
    // an hour of log time, 1 s apart
    let s = write_poses(rec, ch, 3600, |k| k as u64 * 1_000_000_000);
    assert_eq!(s.files, [dir.join("bag_0.mcap")]);
    assert_eq!(s.messages, 3600);
}
