//! Recording (SPEC §7): a rosbag2 bag directory holding one MCAP file (profile "ros2", schemas
//! "ros2msg" with dependencies, message encoding "cdr", channel metadata
//! `offered_qos_profiles` and `topic_type_hash`) and `metadata.yaml` (with each topic's
//! `type_description_hash`, the REP 2011 RIHS01 hash, see [`type_hash`]), with the resolved
//! configuration as an MCAP metadata record.
//!
//! Publishers hand CDR bytes to a [`RecordHandle`] (cheap to clone, never blocks): the message
//! goes into a bounded queue drained by one writer thread, or is dropped and counted when the
//! queue is full. The writer closes the current chunk at least every `chunk_interval` and then
//! rewrites metadata.yaml (atomic rename), so a killed process leaves a file that reads up to its
//! last complete chunk and a metadata.yaml that counts up to it. [`Recorder::finish`] drains the
//! queue and writes the summary and the final metadata.yaml.
//!
//! ```no_run
//! # use slosh::record::*;
//! let rec = Recorder::open(&RecordConfig { path: "bag".into(), ..Default::default() }, "cfg: 1\n")?;
//! let ch = rec.channel("/slosh/loads", "geometry_msgs/msg/WrenchStamped", &Qos::reliable(10))?;
//! let h = rec.handle();
//! if let Some(ch) = ch {
//!     h.write(ch, 1_000, 1_000, vec![0, 1, 0, 0 /* CDR body follows */]);
//! }
//! let summary = rec.finish()?;
//! # Ok::<(), RecordError>(())
//! ```

pub mod offline;
mod qos;
pub mod rules;
pub mod schema;
pub mod type_hash;

pub use crate::config::RecordConfig;
pub use qos::{qos_profiles_yaml, Durability, History, Qos, Reliability};

use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// CDR bytes of a message as on the wire: encapsulation header `00 01 00 00` (CDR, little
/// endian) then the little-endian CDR body. The one encoder of the crate: the node publishes
/// and taps these bytes too, so a bag holds what went over the wire.
pub fn cdr<T: Serialize>(msg: &T) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    // serialising plain serde structs into memory cannot fail short of a broken Serialize impl
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg).expect("message serialises to CDR");
    out.extend_from_slice(&body);
    out
}

/// Errors of opening or closing a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("invalid recording configuration: {0}")]
    Config(#[from] crate::config::ConfigError),
    #[error("bag directory {0} already exists and is not empty: choose another record.path or remove it")]
    Exists(PathBuf),
    #[error("bag path {0} exists and is not a directory")]
    NotADirectory(PathBuf),
    #[error("cannot create the bag at {path}: {source}")]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot write the bag file {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("MCAP error in {path}: {source}")]
    Mcap { path: PathBuf, source: mcap::McapError },
    #[error("no message definition for type {0} (built in: see record::schema::builtin_types)")]
    UnknownType(String),
    #[error("the recorder is already finished")]
    Finished,
    #[error("the writer thread panicked")]
    WriterPanicked,
}

/// A recorded channel, from [`Recorder::channel`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ChannelHandle(u16);

/// What went to the file, per topic and in all.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordSummary {
    /// The bag directory and the MCAP file in it.
    pub dir: PathBuf,
    pub mcap: PathBuf,
    /// (topic, ROS type, messages written), in channel order.
    pub topics: Vec<(String, String, u64)>,
    pub messages: u64,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Messages lost because the file could not be written (disk full, I/O error).
    pub lost_to_errors: u64,
    /// The first write error, if any.
    pub error: Option<String>,
    /// ns, first and last log time (0, 0 without messages).
    pub start_ns: u64,
    pub end_ns: u64,
}

#[derive(Default)]
struct Shared {
    enqueued: AtomicU64,
    dropped: AtomicU64,
    lost: AtomicU64,
    written: AtomicU64,
    closed: AtomicBool,
    failed: AtomicBool,
    error: Mutex<Option<String>>,
}

/// Non-blocking writer side of a recording: `Clone + Send`, one per publisher thread if wished.
#[derive(Clone)]
pub struct RecordHandle {
    tx: SyncSender<Cmd>,
    shared: Arc<Shared>,
}

impl RecordHandle {
    /// Queues one message (CDR bytes with the encapsulation header, see [`cdr`]):
    /// `log_time_ns` = receive time, `publish_time_ns` = message time. Never blocks; returns
    /// false when the message was dropped (queue full, counted in [`Self::dropped`]) or the
    /// recording is finished.
    pub fn write(&self, ch: ChannelHandle, log_time_ns: u64, publish_time_ns: u64, cdr: Vec<u8>) -> bool {
        if self.shared.closed.load(Ordering::Acquire) {
            return false;
        }
        match self.tx.try_send(Cmd::Msg {
            ch: ch.0,
            log: log_time_ns,
            publish: publish_time_ns,
            data: cdr,
        }) {
            Ok(()) => {
                self.shared.enqueued.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Full(_)) => {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }
    /// [`Self::write`] of a serde message struct, serialised here with [`cdr`].
    pub fn write_msg<T: Serialize>(&self, ch: ChannelHandle, log_time_ns: u64, publish_time_ns: u64, msg: &T) -> bool {
        self.write(ch, log_time_ns, publish_time_ns, cdr(msg))
    }
    /// Messages dropped so far because the queue was full (the node WARNs when it grows).
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }
    /// Messages written to the file so far.
    pub fn written(&self) -> u64 {
        self.shared.written.load(Ordering::Relaxed)
    }
    /// Messages lost to write errors so far.
    pub fn lost_to_errors(&self) -> u64 {
        self.shared.lost.load(Ordering::Relaxed)
    }
    /// The first write error (e.g. disk full); recording stops there, publishing goes on.
    pub fn error(&self) -> Option<String> {
        self.shared.error.lock().map(|e| e.clone()).unwrap_or(None)
    }
}

enum Cmd {
    Msg {
        ch: u16,
        log: u64,
        publish: u64,
        data: Vec<u8>,
    },
    Finish,
}

/// The byte sink of the MCAP writer (a buffered file; tests substitute failing sinks).
pub trait Sink: Write + Seek + Send {
    /// Pushes written data to storage (fsync for files).
    fn sync(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
impl Sink for std::io::BufWriter<std::fs::File> {
    fn sync(&mut self) -> std::io::Result<()> {
        self.flush()?;
        self.get_ref().sync_all()
    }
}
impl Sink for std::io::Cursor<Vec<u8>> {}

struct Topic {
    name: String,
    type_name: String,
    qos_yaml: String,
    /// RIHS01 type hash (REP 2011) of the schema text; empty if it could not be computed.
    type_hash: String,
    count: u64,
    sequence: u32,
}

struct Inner {
    writer: Option<mcap::Writer<Box<dyn Sink>>>,
    topics: BTreeMap<u16, Topic>,
    bounds: Option<(u64, u64)>,
}

/// An open recording. Register channels, hand out [`RecordHandle`]s, then [`Self::finish`]
/// (also done, ignoring errors, when dropped).
pub struct Recorder {
    cfg: RecordConfig,
    dir: PathBuf,
    mcap_path: PathBuf,
    inner: Arc<Mutex<Inner>>,
    shared: Arc<Shared>,
    tx: SyncSender<Cmd>,
    thread: Option<std::thread::JoinHandle<RecordSummary>>,
    summary: Option<RecordSummary>,
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> RecordError + '_ {
    move |source| RecordError::Mcap {
        path: path.to_path_buf(),
        source,
    }
}

impl Recorder {
    /// Creates the bag directory (`cfg.bag_dir`; it must not exist, or be empty), the MCAP file
    /// `<dir name>_0.mcap` with profile "ros2" and a metadata record "slosh_config" holding
    /// `resolved_config_yaml`, and a provisional metadata.yaml; starts the writer thread. The
    /// header and the metadata record are flushed to disk here, so an unwritable or full
    /// location fails now, with the path in the error. `cfg.enabled` is the caller's to check:
    /// `open` always records.
    pub fn open(cfg: &RecordConfig, resolved_config_yaml: &str) -> Result<Recorder, RecordError> {
        cfg.validate()?;
        let dir = cfg.bag_dir(std::time::SystemTime::now());
        match std::fs::metadata(&dir) {
            Ok(m) if !m.is_dir() => return Err(RecordError::NotADirectory(dir)),
            Ok(_) => {
                let mut it = std::fs::read_dir(&dir).map_err(|source| RecordError::Create {
                    path: dir.clone(),
                    source,
                })?;
                if it.next().is_some() {
                    return Err(RecordError::Exists(dir));
                }
            }
            Err(_) => std::fs::create_dir_all(&dir).map_err(|source| RecordError::Create {
                path: dir.clone(),
                source,
            })?,
        }
        let stem = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        let mcap_path = dir.join(format!("{stem}_0.mcap"));
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&mcap_path)
            .map_err(|source| RecordError::Create {
                path: mcap_path.clone(),
                source,
            })?;
        let sink: Box<dyn Sink> = Box::new(std::io::BufWriter::with_capacity(1 << 16, file));
        Self::start(cfg, dir, mcap_path, sink, resolved_config_yaml)
    }

    /// [`Self::open`] onto a given sink (the bag directory `dir` must exist for metadata.yaml).
    #[doc(hidden)]
    pub fn start(
        cfg: &RecordConfig,
        dir: PathBuf,
        mcap_path: PathBuf,
        sink: Box<dyn Sink>,
        resolved_config_yaml: &str,
    ) -> Result<Recorder, RecordError> {
        cfg.validate()?;
        let compression = match cfg.compression.as_str() {
            "zstd" => Some(mcap::Compression::Zstd),
            "lz4" => Some(mcap::Compression::Lz4),
            _ => None,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("slosh ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
            .compression(compression)
            .chunk_size(Some(cfg.chunk_size))
            // whole chunks are built in memory and written at once: a killed process leaves
            // complete chunks only (plus at most one partly written one)
            .disable_seeking(true)
            // compression runs on the writer thread only, the cores belong to the solver
            .compression_threads(0)
            .create(sink)
            .map_err(mcap_err(&mcap_path))?;
        let mut meta = BTreeMap::new();
        meta.insert("config_yaml".to_string(), resolved_config_yaml.to_string());
        meta.insert("slosh_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "slosh_config".into(),
                metadata: meta,
            })
            .map_err(mcap_err(&mcap_path))?;
        writer.flush().map_err(mcap_err(&mcap_path))?;
        let inner = Arc::new(Mutex::new(Inner {
            writer: Some(writer),
            topics: BTreeMap::new(),
            bounds: None,
        }));
        let shared = Arc::new(Shared::default());
        let (tx, rx) = mpsc::sync_channel(cfg.queue_depth);
        let rec_meta = MetaWriter {
            dir: dir.clone(),
            mcap_name: mcap_path
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        rec_meta
            .write(&inner.lock().expect("fresh mutex"), &shared, false)
            .map_err(|source| RecordError::Write {
                path: dir.join("metadata.yaml"),
                source,
            })?;
        let thread = {
            let (inner, shared) = (inner.clone(), shared.clone());
            let interval = Duration::from_secs_f64(cfg.chunk_interval);
            let mcap_path = mcap_path.clone();
            std::thread::Builder::new()
                .name("slosh-record".into())
                .spawn(move || writer_thread(rx, inner, shared, interval, rec_meta, mcap_path))
                .map_err(|source| RecordError::Create {
                    path: dir.clone(),
                    source,
                })?
        };
        Ok(Recorder {
            cfg: cfg.clone(),
            dir,
            mcap_path,
            inner,
            shared,
            tx,
            thread: Some(thread),
            summary: None,
        })
    }

    /// Registers a topic: `Ok(None)` when include/exclude leave it out, else its channel (schema
    /// `ros_type_name` e.g. "geometry_msgs/msg/PoseStamped" with encoding "ros2msg" and the
    /// built-in definition text, message encoding "cdr", metadata `offered_qos_profiles` and
    /// `topic_type_hash`, the RIHS01 hash of REP 2011, also in metadata.yaml).
    /// Registering the same topic, type and QoS twice gives the same channel.
    pub fn channel(&self, topic: &str, ros_type_name: &str, qos: &Qos) -> Result<Option<ChannelHandle>, RecordError> {
        self.channel_with_definitions(topic, ros_type_name, qos, &[])
    }

    /// [`Self::channel`] for types without a built-in definition: `extra` holds
    /// (`pkg/msg/Type`, .msg text) for the type and any dependencies not built in.
    pub fn channel_with_definitions(
        &self,
        topic: &str,
        ros_type_name: &str,
        qos: &Qos,
        extra: &[(String, String)],
    ) -> Result<Option<ChannelHandle>, RecordError> {
        if !self.cfg.selects(topic) {
            return Ok(None);
        }
        let text = schema::full_text(ros_type_name, extra).map_err(RecordError::UnknownType)?;
        // the hash is advisory (rosbag2 writes "" when it has none): a definition it cannot
        // parse still records, with a warning
        let type_hash = type_hash::rihs01_of_full_text(ros_type_name, &text).unwrap_or_else(|e| {
            tracing::warn!("no type hash for {ros_type_name} on {topic}: {e}");
            String::new()
        });
        let qos_yaml = qos_profiles_yaml(&[*qos]);
        let mut inner = self.inner.lock().map_err(|_| RecordError::WriterPanicked)?;
        let w = inner.writer.as_mut().ok_or(RecordError::Finished)?;
        let e = mcap_err(&self.mcap_path);
        let schema_id = w.add_schema(ros_type_name, "ros2msg", text.as_bytes()).map_err(&e)?;
        let mut md = BTreeMap::new();
        md.insert("offered_qos_profiles".to_string(), qos_yaml.clone());
        // rosbag2's MCAP storage (rosbag2_storage_mcap create_topic) keeps the topic's type
        // description hash in the channel metadata under this key, and reads it back from there
        md.insert("topic_type_hash".to_string(), type_hash.clone());
        let id = w.add_channel(schema_id, topic, "cdr", &md).map_err(&e)?;
        inner.topics.entry(id).or_insert(Topic {
            name: topic.into(),
            type_name: ros_type_name.into(),
            qos_yaml,
            type_hash,
            count: 0,
            sequence: 0,
        });
        Ok(Some(ChannelHandle(id)))
    }

    /// A writer handle (clone it freely).
    pub fn handle(&self) -> RecordHandle {
        RecordHandle {
            tx: self.tx.clone(),
            shared: self.shared.clone(),
        }
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
    /// The MCAP file.
    pub fn mcap_path(&self) -> &Path {
        &self.mcap_path
    }

    /// Stops accepting messages, writes everything queued, the drop counts (metadata record
    /// "slosh_recording"), the summary and the final metadata.yaml. A write error during the
    /// run is reported in the summary (`error`), not as `Err`: what was written stays readable.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<RecordSummary, RecordError> {
        if let Some(s) = &self.summary {
            return Ok(s.clone());
        }
        let Some(thread) = self.thread.take() else {
            return Err(RecordError::Finished);
        };
        self.shared.closed.store(true, Ordering::Release);
        // blocking send: the writer thread is draining, and Finish must come after every message
        let _ = self.tx.send(Cmd::Finish);
        let s = thread.join().map_err(|_| RecordError::WriterPanicked)?;
        self.summary = Some(s.clone());
        Ok(s)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}

struct MetaWriter {
    dir: PathBuf,
    mcap_name: String,
}

impl MetaWriter {
    /// metadata.yaml as rosbag2 (version 9) writes it, via a temporary file and rename so a
    /// reader (or a kill) never sees a partial one.
    fn write(&self, inner: &Inner, shared: &Shared, complete: bool) -> std::io::Result<()> {
        let text = self.yaml(inner, shared, complete);
        let tmp = self.dir.join(".metadata.yaml.tmp");
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, self.dir.join("metadata.yaml"))
    }

    fn yaml(&self, inner: &Inner, shared: &Shared, complete: bool) -> String {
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
        let mut file = Mapping::new();
        file.insert("path".into(), self.mcap_name.clone().into());
        file.insert("starting_time".into(), since(start));
        file.insert("duration".into(), ns(end - start));
        file.insert("message_count".into(), total.into());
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
        info.insert(
            "relative_file_paths".into(),
            Value::Sequence(vec![self.mcap_name.clone().into()]),
        );
        info.insert("files".into(), Value::Sequence(vec![Value::Mapping(file)]));
        info.insert("custom_data".into(), Value::Mapping(custom));
        info.insert("ros_distro".into(), "kilted".into());
        let mut root = Mapping::new();
        root.insert("rosbag2_bagfile_information".into(), Value::Mapping(info));
        serde_yaml_ng::to_string(&Value::Mapping(root)).expect("metadata serialises")
    }
}

fn set_error(shared: &Shared, msg: String) {
    if !shared.failed.swap(true, Ordering::AcqRel) {
        tracing::warn!("recording stopped: {msg}; publishing goes on");
        if let Ok(mut e) = shared.error.lock() {
            *e = Some(msg);
        }
    }
}

fn writer_thread(
    rx: Receiver<Cmd>,
    inner: Arc<Mutex<Inner>>,
    shared: Arc<Shared>,
    interval: Duration,
    meta: MetaWriter,
    mcap_path: PathBuf,
) -> RecordSummary {
    let mut chunk_since: Option<Instant> = None;
    let mut finish = false;
    let idle = Duration::from_millis(200).min(interval);
    while !finish {
        let wait = match chunk_since {
            Some(t0) => (t0 + interval).saturating_duration_since(Instant::now()),
            None => idle,
        };
        let first = match rx.recv_timeout(wait) {
            Ok(c) => Some(c),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(Cmd::Finish),
        };
        let Ok(mut g) = inner.lock() else { break };
        let mut next = first;
        // batch: write what is queued under one lock, up to a bound so channel() is not starved
        let mut n = 0;
        while let Some(cmd) = next.take() {
            match cmd {
                Cmd::Finish => {
                    finish = true;
                    // messages queued before Finish were received before it; nothing follows
                    break;
                }
                Cmd::Msg { ch, log, publish, data } => {
                    if shared.failed.load(Ordering::Acquire) {
                        shared.lost.fetch_add(1, Ordering::Relaxed);
                    } else {
                        let Inner { writer, topics, bounds } = &mut *g;
                        let seq = topics.get_mut(&ch).map(|t| {
                            t.sequence = t.sequence.wrapping_add(1);
                            t.sequence
                        });
                        let res = match writer.as_mut() {
                            Some(w) => w.write_to_known_channel(
                                &mcap::records::MessageHeader {
                                    channel_id: ch,
                                    sequence: seq.unwrap_or(0),
                                    log_time: log,
                                    publish_time: publish,
                                },
                                &data,
                            ),
                            None => Err(mcap::McapError::AttemptedWriteAfterFailure),
                        };
                        match res {
                            Ok(()) => {
                                if let Some(t) = topics.get_mut(&ch) {
                                    t.count += 1;
                                }
                                *bounds = Some(match *bounds {
                                    None => (log, log),
                                    Some((a, b)) => (a.min(log), b.max(log)),
                                });
                                shared.written.fetch_add(1, Ordering::Relaxed);
                                chunk_since.get_or_insert_with(Instant::now);
                            }
                            Err(e) => {
                                shared.lost.fetch_add(1, Ordering::Relaxed);
                                set_error(&shared, format!("writing {}: {e}", mcap_path.display()));
                            }
                        }
                    }
                }
            }
            n += 1;
            if n < 1024 {
                next = rx.try_recv().ok();
            }
        }
        let due = chunk_since.is_some_and(|t0| t0.elapsed() >= interval);
        if due && !finish && !shared.failed.load(Ordering::Acquire) {
            if let Some(w) = g.writer.as_mut() {
                if let Err(e) = w.flush() {
                    set_error(&shared, format!("writing {}: {e}", mcap_path.display()));
                }
            }
            chunk_since = None;
            if let Err(e) = meta.write(&g, &shared, false) {
                // metadata.yaml is advisory until the end; the MCAP file is the record
                tracing::warn!("rewriting {}/metadata.yaml: {e}", meta.dir.display());
            }
        } else if due {
            chunk_since = None;
        }
    }
    // finish: summary and final metadata.yaml
    let Ok(mut g) = inner.lock() else {
        return RecordSummary::default();
    };
    let dropped = shared.dropped.load(Ordering::Relaxed);
    if let Some(mut w) = g.writer.take() {
        if !shared.failed.load(Ordering::Acquire) {
            let mut m = BTreeMap::new();
            m.insert("dropped_queue_full".into(), dropped.to_string());
            m.insert(
                "lost_write_errors".into(),
                shared.lost.load(Ordering::Relaxed).to_string(),
            );
            for t in g.topics.values() {
                m.insert(format!("count:{}", t.name), t.count.to_string());
            }
            let rosbag2 = {
                let mut mm = BTreeMap::new();
                // rosbag2's MCAP storage keeps its metadata.yaml in the file too
                mm.insert("serialized_metadata".to_string(), meta.yaml(&g, &shared, true));
                mm
            };
            let res = w
                .write_metadata(&mcap::records::Metadata {
                    name: "slosh_recording".into(),
                    metadata: m,
                })
                .and_then(|_| {
                    w.write_metadata(&mcap::records::Metadata {
                        name: "rosbag2".into(),
                        metadata: rosbag2,
                    })
                })
                .and_then(|_| w.finish().map(|_| ()));
            let res = res.map_err(|e| e.to_string()).and_then(|_| {
                let mut sink = w.into_inner();
                sink.flush().and_then(|_| sink.sync()).map_err(|e| e.to_string())
            });
            if let Err(e) = res {
                set_error(&shared, format!("finishing {}: {e}", mcap_path.display()));
            }
        }
    }
    if let Err(e) = meta.write(&g, &shared, !shared.failed.load(Ordering::Acquire)) {
        set_error(&shared, format!("writing {}/metadata.yaml: {e}", meta.dir.display()));
    }
    let (start_ns, end_ns) = g.bounds.unwrap_or((0, 0));
    RecordSummary {
        dir: meta.dir.clone(),
        mcap: mcap_path,
        topics: g
            .topics
            .values()
            .map(|t| (t.name.clone(), t.type_name.clone(), t.count))
            .collect(),
        messages: g.topics.values().map(|t| t.count).sum(),
        dropped,
        lost_to_errors: shared.lost.load(Ordering::Relaxed),
        error: shared.error.lock().ok().and_then(|e| e.clone()),
        start_ns,
        end_ns,
    }
}

#[cfg(test)]
mod tests;
