//! Recording (SPEC §7): a rosbag2 bag directory holding MCAP files (one unless the bag splits,
//! see [`writer`]; profile "ros2", schemas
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

mod metadata;
pub mod offline;
mod qos;
pub mod rules;
pub mod schema;
pub mod type_hash;
mod writer;

pub use crate::config::RecordConfig;
pub use qos::{qos_profiles_yaml, Durability, History, Qos, Reliability};

use metadata::MetaWriter;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use writer::{writer_thread, Cmd, Inner, Topic};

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
    #[error("the recording stopped after a write error: {0}")]
    Stopped(String),
    #[error("the writer thread panicked")]
    WriterPanicked,
}

/// A recorded channel, from [`Recorder::channel`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ChannelHandle(u16);

/// What went to the file, per topic and in all.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordSummary {
    /// The bag directory and its first MCAP file.
    pub dir: PathBuf,
    pub mcap: PathBuf,
    /// Every MCAP file of the bag, in order (one unless `max_bagfile_duration` or
    /// `max_bagfile_size` split it).
    pub files: Vec<PathBuf>,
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
    /// `open` always records. Later files (`_1`, `_2`, ... when the bag splits) are created in
    /// the same directory, each with the same header and records.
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
        let files = writer::Files::new(cfg, &dir, resolved_config_yaml);
        let mcap_path = files.path(0);
        let sink = files.create(0).map_err(|source| RecordError::Create {
            path: mcap_path.clone(),
            source,
        })?;
        Self::start_files(cfg, dir, files, sink, mcap_path)
    }

    /// [`Self::open`] onto a given sink for the first file (the bag directory `dir` must exist
    /// for metadata.yaml). Errors of opening name `mcap_path`; metadata.yaml, the summary and
    /// later errors name the file `<dir name>_0.mcap` in `dir`, and later files of a split are
    /// created there as `<dir name>_<n>.mcap`.
    #[doc(hidden)]
    pub fn start(
        cfg: &RecordConfig,
        dir: PathBuf,
        mcap_path: PathBuf,
        sink: Box<dyn Sink>,
        resolved_config_yaml: &str,
    ) -> Result<Recorder, RecordError> {
        cfg.validate()?;
        let files = writer::Files::new(cfg, &dir, resolved_config_yaml);
        Self::start_files(cfg, dir, files, sink, mcap_path)
    }

    fn start_files(
        cfg: &RecordConfig,
        dir: PathBuf,
        files: writer::Files,
        sink: Box<dyn Sink>,
        mcap_path: PathBuf,
    ) -> Result<Recorder, RecordError> {
        let writer = files.writer(sink).map_err(mcap_err(&mcap_path))?;
        let inner = Arc::new(Mutex::new(Inner {
            writer: Some(writer),
            topics: BTreeMap::new(),
            bounds: None,
            files: vec![writer::FileStats {
                name: files.name(0),
                bounds: None,
                count: 0,
            }],
        }));
        let shared = Arc::new(Shared::default());
        let (tx, rx) = mpsc::sync_channel(cfg.queue_depth);
        let meta = MetaWriter { dir: dir.clone() };
        meta.write(&inner.lock().expect("fresh mutex"), &shared, false)
            .map_err(|source| RecordError::Write {
                path: dir.join("metadata.yaml"),
                source,
            })?;
        let thread = {
            let (inner, shared) = (inner.clone(), shared.clone());
            let interval = Duration::from_secs_f64(cfg.chunk_interval);
            std::thread::Builder::new()
                .name("slosh-record".into())
                .spawn(move || writer_thread(rx, inner, shared, interval, meta, files))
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
        let current = self.dir.join(&inner.files.last().expect("a file is open").name);
        let Some(w) = inner.writer.as_mut() else {
            return Err(match self.shared.error.lock().ok().and_then(|e| e.clone()) {
                Some(e) => RecordError::Stopped(e),
                None => RecordError::Finished,
            });
        };
        let e = mcap_err(&current);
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
            schema_id,
            schema_text: text,
            channel_metadata: md,
            count: 0,
            file_count: 0,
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
    /// The first MCAP file.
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

#[cfg(test)]
mod split_tests;
#[cfg(test)]
mod tests;
