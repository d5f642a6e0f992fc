//! Recorder tests against the mcap crate's own readers.

use super::*;
use std::time::Instant;

#[derive(Serialize, serde::Deserialize, Debug, PartialEq, Clone)]
struct Time {
    sec: i32,
    nanosec: u32,
}
#[derive(Serialize, serde::Deserialize, Debug, PartialEq, Clone)]
struct Header {
    stamp: Time,
    frame_id: String,
}
#[derive(Serialize, serde::Deserialize, Debug, PartialEq, Clone)]
pub(super) struct Clock {
    clock: Time,
}
impl Clock {
    pub(super) fn at_ms(ms: u32) -> Self {
        Clock {
            clock: Time {
                sec: (ms / 1000) as i32,
                nanosec: (ms % 1000) * 1_000_000,
            },
        }
    }
}
#[derive(Serialize, serde::Deserialize, Debug, PartialEq, Clone)]
pub(super) struct PoseStamped {
    header: Header,
    pose: [f64; 7],
}

pub(super) fn pose(k: u32) -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp: Time {
                sec: (k / 10) as i32,
                nanosec: (k % 10) * 100_000_000,
            },
            frame_id: "map".into(),
        },
        pose: [k as f64, 0.5, -1.0, 0.0, 0.0, 0.0, 1.0],
    }
}

pub(super) fn cfg(dir: &Path) -> RecordConfig {
    RecordConfig {
        path: dir.to_string_lossy().into_owned(),
        ..Default::default()
    }
}

/// The "/p" PoseStamped channel (reliable, depth 1) that most tests write to.
pub(super) fn pose_channel(rec: &Recorder) -> ChannelHandle {
    rec.channel("/p", "geometry_msgs/msg/PoseStamped", &Qos::reliable(1))
        .unwrap()
        .unwrap()
}

pub(super) fn decode<'a, T: serde::Deserialize<'a>>(data: &'a [u8]) -> T {
    assert_eq!(&data[..4], &[0, 1, 0, 0], "CDR little-endian encapsulation header");
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&data[4..])
        .unwrap()
        .0
}

#[test]
fn cdr_has_header_and_aligned_body() {
    let b = cdr(&Time { sec: 1, nanosec: 2 });
    assert_eq!(b, [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]);
    let b = cdr(&Header {
        stamp: Time { sec: 1, nanosec: 2 },
        frame_id: "ab".into(),
    });
    // string: u32 length including the NUL, bytes, NUL
    assert_eq!(&b[12..], &[3, 0, 0, 0, b'a', b'b', 0]);
    // a float64 after a 7-byte string is aligned to 8 from the body start (= byte 4)
    let b = cdr(&PoseStamped {
        header: Header {
            stamp: Time { sec: 0, nanosec: 0 },
            frame_id: "ab".into(),
        },
        pose: [1.0; 7],
    });
    assert_eq!(b.len(), 4 + 16 + 8 * 7, "{b:?}");
    assert_eq!(&b[4 + 16..4 + 24], &1.0f64.to_le_bytes());
}

#[test]
fn round_trip_with_the_mcap_reader() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let config_yaml = "slosh_node:\n  ros__parameters:\n    tank: {length: 1.0}\n";
    let rec = Recorder::open(&cfg(&dir), config_yaml).unwrap();
    let pose_ch = rec
        .channel("/platform/pose", "geometry_msgs/msg/PoseStamped", &Qos::sensor_data())
        .unwrap()
        .unwrap();
    let clock_ch = rec
        .channel("/clock", "rosgraph_msgs/msg/Clock", &Qos::reliable(10))
        .unwrap()
        .unwrap();
    let h = rec.handle();
    let h2 = h.clone();
    // a second thread writes too: the handle is Send
    let t = std::thread::spawn(move || {
        for k in 0..300u32 {
            assert!(h2.write(
                clock_ch,
                k as u64 * 1_000_000,
                k as u64 * 1_000_000,
                cdr(&Clock {
                    clock: Time {
                        sec: 0,
                        nanosec: k * 1_000_000
                    }
                })
            ));
        }
    });
    for k in 0..500u32 {
        let (log, publish) = (10_000 + k as u64, 20_000 + k as u64);
        assert!(if k % 2 == 0 {
            h.write(pose_ch, log, publish, cdr(&pose(k)))
        } else {
            h.write_msg(pose_ch, log, publish, &pose(k))
        });
    }
    t.join().unwrap();
    let s = rec.finish().unwrap();
    assert_eq!(s.messages, 800);
    assert_eq!(s.dropped, 0);
    assert!(s.error.is_none());
    assert_eq!(
        s.topics[0],
        ("/platform/pose".into(), "geometry_msgs/msg/PoseStamped".into(), 500)
    );

    let bytes = std::fs::read(&s.mcap).unwrap();
    assert_eq!(s.mcap, dir.join("bag_0.mcap"));
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary section");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, 800);
    assert_eq!(stats.channel_count, 2);
    assert_eq!(stats.schema_count, 2);
    assert!(!summary.chunk_indexes.is_empty(), "chunked");
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "cdr");
        let schema = c.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "ros2msg");
        let text = std::str::from_utf8(&schema.data).unwrap();
        assert_eq!(text, schema::full_text(&schema.name, &[]).unwrap());
        // rosbag2's MCAP storage keeps the REP 2011 type hash in the channel metadata
        assert_eq!(
            c.metadata["topic_type_hash"],
            super::type_hash::rihs01(&schema.name, &[]).unwrap()
        );
        let qos: serde_yaml_ng::Value = serde_yaml_ng::from_str(&c.metadata["offered_qos_profiles"]).unwrap();
        let want = if c.topic == "/clock" { "reliable" } else { "best_effort" };
        assert_eq!(qos[0]["reliability"].as_str(), Some(want));
        assert_eq!(qos[0]["deadline"]["sec"].as_u64(), Some(9_223_372_036));
    }
    let names: Vec<&str> = summary.metadata_indexes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["slosh_config", "slosh_recording", "rosbag2"]);
    let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(m.metadata["config_yaml"], config_yaml);
    let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[1]).unwrap();
    assert_eq!(m.metadata["dropped_queue_full"], "0");
    assert_eq!(m.metadata["count:/platform/pose"], "500");

    // every message back, in order per channel, values equal
    let (mut np, mut nc) = (0u32, 0u32);
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        if msg.channel.topic == "/platform/pose" {
            assert_eq!(decode::<PoseStamped>(&msg.data), pose(np));
            assert_eq!(
                (msg.log_time, msg.publish_time),
                (10_000 + np as u64, 20_000 + np as u64)
            );
            assert_eq!(msg.sequence, np + 1);
            np += 1;
        } else {
            let c: Clock = decode(&msg.data);
            assert_eq!(c.clock.nanosec, nc * 1_000_000);
            nc += 1;
        }
    }
    assert_eq!((np, nc), (500, 300));

    // metadata.yaml: rosbag2 layout and counts
    let y: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&std::fs::read_to_string(dir.join("metadata.yaml")).unwrap()).unwrap();
    let info = &y["rosbag2_bagfile_information"];
    assert_eq!(info["version"].as_u64(), Some(9));
    assert_eq!(info["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(info["message_count"].as_u64(), Some(800));
    assert_eq!(info["relative_file_paths"][0].as_str(), Some("bag_0.mcap"));
    assert_eq!(info["files"][0]["message_count"].as_u64(), Some(800));
    assert_eq!(info["starting_time"]["nanoseconds_since_epoch"].as_u64(), Some(0));
    assert_eq!(info["duration"]["nanoseconds"].as_u64(), Some(299_000_000));
    assert_eq!(info["custom_data"]["slosh.complete"].as_str(), Some("true"));
    let t0 = &info["topics_with_message_count"][0];
    assert_eq!(t0["message_count"].as_u64(), Some(500));
    assert_eq!(t0["topic_metadata"]["serialization_format"].as_str(), Some("cdr"));
    // the installed Kilted geometry_msgs/msg/PoseStamped.json (see type_hash_tests.rs)
    assert_eq!(
        t0["topic_metadata"]["type_description_hash"].as_str(),
        Some("RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8")
    );
    assert!(
        t0["topic_metadata"]["offered_qos_profiles"].is_string(),
        "rosbag2 keeps it as a string"
    );
}

/// Messages readable from the start of a file cut at `len` bytes: the mcap crate's linear reader
/// until it reports the truncation.
fn readable(bytes: &[u8]) -> Vec<mcap::Message<'_>> {
    let mut out = vec![];
    let Ok(stream) = mcap::MessageStream::new(bytes) else {
        return out;
    };
    for m in stream {
        match m {
            Ok(m) => out.push(m),
            Err(_) => break,
        }
    }
    out
}

#[test]
fn truncated_file_reads_up_to_its_last_complete_chunk() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let c = RecordConfig {
        chunk_size: 4096,
        compression: "lz4".into(),
        ..cfg(&dir)
    };
    let rec = Recorder::open(&c, "").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    for k in 0..2000u32 {
        h.write(ch, k as u64, k as u64, cdr(&pose(k)));
    }
    let s = rec.finish().unwrap();
    let bytes = std::fs::read(&s.mcap).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary.chunk_indexes.len() > 10,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    // messages per chunk, from the summary's chunk index
    let per_chunk: Vec<(u64, usize)> = summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let n = summary.stream_chunk(&bytes, ci).unwrap().count();
            (ci.chunk_start_offset + ci.chunk_length, n)
        })
        .collect();
    // cut inside every chunk and at its end: all messages of complete chunks, none of the cut one
    for (k, &(end, _)) in per_chunk.iter().enumerate().step_by(3) {
        for cut in [end - 1, end, end + 5] {
            let want: usize = per_chunk.iter().filter(|(e, _)| *e <= cut).map(|(_, n)| n).sum();
            let got = readable(&bytes[..cut as usize]);
            // the crate's streaming reader may also yield the start of the cut chunk
            let cut_chunk = per_chunk.iter().find(|(e, _)| *e > cut).map_or(0, |(_, n)| *n);
            assert!(
                got.len() >= want && got.len() <= want + cut_chunk,
                "cut at {cut} (chunk {k}): {} messages, complete chunks hold {want}",
                got.len()
            );
            for (i, m) in got.iter().enumerate() {
                assert_eq!(decode::<PoseStamped>(&m.data), pose(i as u32));
            }
        }
    }
}

#[test]
fn a_kill_loses_at_most_one_chunk_interval() {
    // Messages every 10 ms; the file is copied mid-run, as a kill -9 would leave it.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let interval = 0.2;
    let c = RecordConfig {
        chunk_interval: interval,
        ..cfg(&dir)
    };
    let rec = Recorder::open(&c, "").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    let start = Instant::now();
    let mut snapshot = None;
    for k in 0..150u32 {
        h.write(ch, k as u64, k as u64, cdr(&pose(k)));
        if k == 104 {
            let meta = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
            snapshot = Some((k + 1, std::fs::read(rec.mcap_path()).unwrap(), meta));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let wall = start.elapsed().as_secs_f64();
    rec.finish().unwrap();
    let (sent, bytes, meta) = snapshot.unwrap();
    let got = readable(&bytes);
    let lost = sent as usize - got.len();
    // seconds of data lost = lost messages × the mean spacing of this run
    let spacing = wall / 150.0;
    eprintln!(
        "kill snapshot: {sent} sent, {} readable: lost {lost} = {:.3} s (chunk interval {interval} s)",
        got.len(),
        lost as f64 * spacing
    );
    assert!(
        lost as f64 * spacing <= interval + 0.05,
        "lost {lost} messages = {:.3} s (interval {interval} s)",
        lost as f64 * spacing
    );
    assert!(!got.is_empty());
    // the killed bag's metadata.yaml counts what the file holds up to the last rewrite
    let y: serde_yaml_ng::Value = serde_yaml_ng::from_str(&meta).unwrap();
    let counted = y["rosbag2_bagfile_information"]["message_count"].as_u64().unwrap();
    assert!(
        counted as usize <= got.len() && counted > 0,
        "metadata.yaml {counted}, file {}",
        got.len()
    );
    assert_eq!(
        y["rosbag2_bagfile_information"]["custom_data"]["slosh.complete"].as_str(),
        Some("false")
    );
}

#[test]
fn include_exclude_select_channels() {
    let tmp = tempfile::tempdir().unwrap();
    let c = RecordConfig {
        include: vec!["/slosh/*".into(), "/clock".into()],
        exclude: vec!["/slosh/particles".into()],
        ..cfg(&tmp.path().join("bag"))
    };
    let rec = Recorder::open(&c, "").unwrap();
    let q = Qos::reliable(10);
    assert!(rec
        .channel("/slosh/loads", "geometry_msgs/msg/WrenchStamped", &q)
        .unwrap()
        .is_some());
    assert!(rec.channel("/clock", "rosgraph_msgs/msg/Clock", &q).unwrap().is_some());
    assert!(rec
        .channel("/slosh/particles", "sensor_msgs/msg/PointCloud2", &q)
        .unwrap()
        .is_none());
    assert!(rec
        .channel("/platform/pose", "geometry_msgs/msg/PoseStamped", &q)
        .unwrap()
        .is_none());
    assert!(matches!(
        rec.channel("/slosh/x", "foo_msgs/msg/Bar", &q),
        Err(RecordError::UnknownType(t)) if t == "foo_msgs/msg/Bar"
    ));
    let s = rec.finish().unwrap();
    let bytes = std::fs::read(&s.mcap).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut topics: Vec<&str> = summary.channels.values().map(|c| c.topic.as_str()).collect();
    topics.sort();
    assert_eq!(topics, ["/clock", "/slosh/loads"]);
}

#[test]
fn a_full_queue_drops_and_counts_without_blocking() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    let c = RecordConfig {
        queue_depth: 8,
        ..cfg(&dir)
    };
    let rec = Recorder::open(&c, "").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    let n = 1000u32;
    let slowest;
    {
        // storage that cannot keep up: the writer thread waits on this lock
        let _stall = rec.inner.lock().unwrap();
        let mut worst = Duration::ZERO;
        for k in 0..n {
            let t = Instant::now();
            h.write(ch, k as u64, k as u64, cdr(&pose(k)));
            worst = worst.max(t.elapsed());
        }
        slowest = worst;
    }
    assert!(slowest < Duration::from_millis(20), "a write blocked for {slowest:?}");
    let dropped = h.dropped();
    // at most queue_depth queued plus one the writer thread already held
    assert!(dropped >= (n - 9) as u64, "dropped {dropped}");
    let s = rec.finish().unwrap();
    assert_eq!(s.dropped, dropped);
    assert_eq!(s.messages + s.dropped, n as u64);
    let y: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&std::fs::read_to_string(dir.join("metadata.yaml")).unwrap()).unwrap();
    let custom = &y["rosbag2_bagfile_information"]["custom_data"];
    assert_eq!(
        custom["slosh.dropped_queue_full"].as_str(),
        Some(dropped.to_string().as_str())
    );
    let bytes = std::fs::read(&s.mcap).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "slosh_recording")
        .unwrap();
    let m = mcap::read::metadata(&bytes, idx).unwrap();
    assert_eq!(m.metadata["dropped_queue_full"], dropped.to_string());
}

#[test]
fn unusable_paths_fail_at_open_with_the_path() {
    let tmp = tempfile::tempdir().unwrap();
    // parent is a regular file (root ignores permission bits, so this is the portable case)
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let e = Recorder::open(&cfg(&file.join("bag")), "").err().unwrap();
    assert!(matches!(e, RecordError::Create { .. }), "{e}");
    assert!(e.to_string().contains(&file.display().to_string()), "{e}");
    // the path is a file
    let e = Recorder::open(&cfg(&file), "").err().unwrap();
    assert!(matches!(e, RecordError::NotADirectory(_)), "{e}");
    // existing non-empty directory
    let full = tmp.path().join("used");
    std::fs::create_dir(&full).unwrap();
    std::fs::write(full.join("old.mcap"), "x").unwrap();
    let e = Recorder::open(&cfg(&full), "").err().unwrap();
    assert!(matches!(e, RecordError::Exists(_)), "{e}");
    // an empty existing directory is fine
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    Recorder::open(&cfg(&empty), "").unwrap().finish().unwrap();
    // invalid configuration
    let e = Recorder::open(
        &RecordConfig {
            compression: "gzip".into(),
            ..cfg(&tmp.path().join("x"))
        },
        "",
    )
    .err()
    .unwrap();
    assert!(matches!(e, RecordError::Config(_)), "{e}");
    // a full device: the header cannot be written, so open fails
    let dev_full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let d = tmp.path().join("dev_full");
    std::fs::create_dir(&d).unwrap();
    let e = Recorder::start(
        &cfg(&d),
        d.clone(),
        "/dev/full".into(),
        Box::new(std::io::BufWriter::new(dev_full)),
        "",
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("/dev/full"), "{e}");
}

/// A sink that fails (like a full disk) once `limit` bytes have been written.
struct FailAfter {
    inner: std::io::Cursor<Vec<u8>>,
    limit: u64,
}
impl Write for FailAfter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.inner.position() + buf.len() as u64 > self.limit {
            return Err(std::io::Error::from_raw_os_error(28)); // ENOSPC
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
impl Seek for FailAfter {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}
impl Sink for FailAfter {}

#[test]
fn a_disk_full_during_the_run_is_reported_and_publishing_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("bag");
    std::fs::create_dir(&d).unwrap();
    let c = RecordConfig {
        chunk_size: 1024,
        compression: "none".into(),
        ..cfg(&d)
    };
    let sink = FailAfter {
        inner: Default::default(),
        limit: 20_000,
    };
    let rec = Recorder::start(&c, d.clone(), d.join("bag_0.mcap"), Box::new(sink), "").unwrap();
    let ch = pose_channel(&rec);
    let h = rec.handle();
    for k in 0..2000u32 {
        let t = Instant::now();
        h.write(ch, k as u64, k as u64, cdr(&pose(k)));
        assert!(t.elapsed() < Duration::from_millis(20));
        if k % 100 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let s = rec.finish().unwrap();
    let e = s.error.clone().expect("the write error is reported");
    assert!(e.contains("bag_0.mcap"), "{e}");
    assert!(s.lost_to_errors > 0);
    assert_eq!(s.messages + s.lost_to_errors + s.dropped, 2000);
    assert!(h.error().is_some());
    let y: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&std::fs::read_to_string(d.join("metadata.yaml")).unwrap()).unwrap();
    let custom = &y["rosbag2_bagfile_information"]["custom_data"];
    assert_eq!(custom["slosh.complete"].as_str(), Some("false"));
    assert!(custom["slosh.write_error"].as_str().unwrap().contains("bag_0.mcap"));
}

#[test]
fn qos_yaml_is_rosbag2_v9() {
    let y = qos_profiles_yaml(&[Qos::transient_local(1)]);
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(&y).unwrap();
    let p = &v[0];
    assert_eq!(p["history"].as_str(), Some("keep_last"));
    assert_eq!(p["depth"].as_u64(), Some(1));
    assert_eq!(p["reliability"].as_str(), Some("reliable"));
    assert_eq!(p["durability"].as_str(), Some("transient_local"));
    assert_eq!(p["liveliness"].as_str(), Some("automatic"));
    assert_eq!(p["lifespan"]["nsec"].as_u64(), Some(854_775_807));
    assert_eq!(p["avoid_ros_namespace_conventions"].as_bool(), Some(false));
}
