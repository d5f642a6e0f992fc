//! Bag splitting (`record.max_bagfile_duration`, `record.max_bagfile_size`): every file complete
//! and readable on its own, every message in exactly one file, metadata.yaml listing them all.

use super::tests::{cfg, decode, pose, pose_channel, PoseStamped};
use super::*;

fn yaml(dir: &Path) -> serde_yaml_ng::Value {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    serde_yaml_ng::from_str(&text).unwrap()
}

/// (messages, in order, with log times) of one file, read through its summary.
fn read_file(path: &Path) -> (mcap::Summary, Vec<(u64, u32, PoseStamped)>) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a complete file has a summary");
    let msgs = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            assert_eq!(m.channel.topic, "/p");
            (m.log_time, m.sequence, decode::<PoseStamped>(&m.data))
        })
        .collect();
    (summary, msgs)
}

#[test]
fn a_duration_split_gives_complete_files_that_hold_every_message_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let c = RecordConfig {
        max_bagfile_duration: 1.0,
        ..cfg(&dir)
    };
    let rec = Recorder::open(&c, "cfg: 1\n").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    // 3500 messages 1 ms apart in log time: files [0, 1), [1, 2), [2, 3), [3, 3.5) s
    for k in 0..3500u32 {
        assert!(h.write(ch, k as u64 * 1_000_000, k as u64, cdr(&pose(k))));
        if k % 500 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let s = rec.finish().unwrap();
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.messages, 3500);
    let names: Vec<String> = s
        .files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap", "bag_3.mcap"]);
    assert_eq!(s.mcap, s.files[0]);
    let mut k = 0u32;
    for (i, f) in s.files.iter().enumerate() {
        let (summary, msgs) = read_file(f);
        let want = if i < 3 { 1000 } else { 500 };
        assert_eq!(msgs.len(), want, "{}", f.display());
        assert_eq!(summary.stats.as_ref().unwrap().message_count, want as u64);
        // each file is self-describing: schema, channel (same id), configuration, counts
        let chan = &summary.channels[&ch.0];
        assert_eq!(chan.schema.as_ref().unwrap().name, "geometry_msgs/msg/PoseStamped");
        assert!(chan.metadata.contains_key("offered_qos_profiles"));
        let bytes = std::fs::read(f).unwrap();
        let names: Vec<&str> = summary.metadata_indexes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["slosh_config", "slosh_recording", "rosbag2"]);
        let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(m.metadata["config_yaml"], "cfg: 1\n");
        let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[1]).unwrap();
        assert_eq!(m.metadata["count:/p"], want.to_string());
        for (log, seq, p) in msgs {
            assert_eq!(p, pose(k));
            assert_eq!(log, k as u64 * 1_000_000);
            // the sequence counts on across files, as the topic's does
            assert_eq!(seq, k + 1);
            assert!(log >= i as u64 * 1_000_000_000 && log < (i as u64 + 1) * 1_000_000_000);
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
    assert_eq!(paths, names);
    let files = info["files"].as_sequence().unwrap();
    assert_eq!(files.len(), 4);
    for (i, f) in files.iter().enumerate() {
        assert_eq!(f["path"].as_str(), Some(names[i].as_str()));
        let start = f["starting_time"]["nanoseconds_since_epoch"].as_u64().unwrap();
        assert_eq!(start, i as u64 * 1_000_000_000);
        let n = if i < 3 { 1000 } else { 500 };
        assert_eq!(f["message_count"].as_u64(), Some(n));
        assert_eq!(f["duration"]["nanoseconds"].as_u64(), Some((n - 1) * 1_000_000));
    }
    assert_eq!(info["duration"]["nanoseconds"].as_u64(), Some(3_499_000_000));
    assert_eq!(info["custom_data"]["slosh.complete"].as_str(), Some("true"));
}

#[test]
fn a_size_split_bounds_each_file() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let c = RecordConfig {
        max_bagfile_duration: 0.0,
        max_bagfile_size: 8192,
        chunk_size: 1024,
        compression: "none".into(),
        ..cfg(&dir)
    };
    let rec = Recorder::open(&c, "").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    for k in 0..2000u32 {
        assert!(h.write(ch, k as u64, k as u64, cdr(&pose(k))));
        if k % 200 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let s = rec.finish().unwrap();
    assert!(s.error.is_none(), "{:?}", s.error);
    assert!(s.files.len() >= 5, "{} files", s.files.len());
    let mut total = 0;
    for f in &s.files {
        let (summary, msgs) = read_file(f);
        total += msgs.len();
        // the split comes at the first message after the chunk that crossed the limit; the
        // closing records and the summary come on top (the "rosbag2" record grows with the
        // number of files, as rosbag2's does)
        let chunks: u64 = summary.chunk_indexes.iter().map(|c| c.chunk_length).sum();
        assert!(chunks < 8192 + 2048, "{}: chunks of {chunks} bytes", f.display());
    }
    assert_eq!(total, 2000);
    let y = yaml(&dir);
    let info = &y["rosbag2_bagfile_information"];
    assert_eq!(info["files"].as_sequence().unwrap().len(), s.files.len());
}

#[test]
fn without_a_limit_the_bag_is_one_file() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let c = RecordConfig {
        max_bagfile_duration: 0.0,
        ..cfg(&dir)
    };
    let rec = Recorder::open(&c, "").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    // an hour of log time, 1 s apart
    for k in 0..3600u32 {
        h.write(ch, k as u64 * 1_000_000_000, 0, cdr(&pose(k)));
    }
    let s = rec.finish().unwrap();
    assert_eq!(s.files, [dir.join("bag_0.mcap")]);
    assert_eq!(s.messages, 3600);
}
