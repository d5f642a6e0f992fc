//! The recorder's writer thread and its MCAP files: messages from the queue go into the current
//! file; a chunk is closed at least every `chunk_interval`; a new file `<dir name>_<n>.mcap` is
//! started when the current one reaches `max_bagfile_duration` or `max_bagfile_size`, as
//! rosbag2 splits bags. A closed file is complete on its own (summary, schemas, channels, the
//! configuration record), and what the writer keeps in memory for the summary (one chunk index
//! per chunk) is freed with it: with a limit set, that memory no longer grows with the length
//! of the recording (what remains per file is its entry in metadata.yaml, about 150 bytes).

use super::metadata::MetaWriter;
use super::{RecordConfig, RecordSummary, Shared, Sink};
use std::collections::BTreeMap;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub(super) enum Cmd {
    Msg {
        ch: u16,
        log: u64,
        publish: u64,
        data: Vec<u8>,
    },
    Finish,
}

pub(super) struct Topic {
    pub(super) name: String,
    pub(super) type_name: String,
    pub(super) qos_yaml: String,
    /// RIHS01 type hash (REP 2011) of the schema text; empty if it could not be computed.
    pub(super) type_hash: String,
    /// The schema (id, text) and channel metadata, to register the channel again in each file.
    pub(super) schema_id: u16,
    pub(super) schema_text: String,
    pub(super) channel_metadata: BTreeMap<String, String>,
    /// Messages in the whole bag, and in the current file.
    pub(super) count: u64,
    pub(super) file_count: u64,
    pub(super) sequence: u32,
}

/// One MCAP file of the bag.
pub(super) struct FileStats {
    pub(super) name: String,
    pub(super) bounds: Option<(u64, u64)>,
    pub(super) count: u64,
}

pub(super) struct Inner {
    pub(super) writer: Option<mcap::Writer<Box<dyn Sink>>>,
    pub(super) topics: BTreeMap<u16, Topic>,
    /// Log-time bounds of the whole bag.
    pub(super) bounds: Option<(u64, u64)>,
    /// Every file so far; the last one is open.
    pub(super) files: Vec<FileStats>,
}

/// A sink that counts the bytes that went through it (the file's size, for the size split).
struct Counted {
    inner: Box<dyn Sink>,
    bytes: Arc<AtomicU64>,
}
impl Write for Counted {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}
impl Seek for Counted {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}
impl Sink for Counted {
    fn sync(&mut self) -> std::io::Result<()> {
        self.inner.sync()
    }
}

/// Creates the bag's MCAP files: options, names, the configuration record, the split rule.
pub(super) struct Files {
    dir: PathBuf,
    stem: String,
    compression: Option<mcap::Compression>,
    chunk_size: u64,
    config_yaml: String,
    /// ns of log time a file may span, bytes it may hold; 0 = no limit
    max_ns: u64,
    max_bytes: u64,
    /// bytes written to the current file, and how many of them are its header and
    /// configuration record (the size rule counts what comes after)
    bytes: Arc<AtomicU64>,
    header_bytes: AtomicU64,
}

fn new_file(path: &Path) -> std::io::Result<Box<dyn Sink>> {
    let file = std::fs::OpenOptions::new().write(true).create_new(true).open(path)?;
    Ok(Box::new(std::io::BufWriter::with_capacity(1 << 16, file)))
}

impl Files {
    pub(super) fn new(cfg: &RecordConfig, dir: &Path, config_yaml: &str) -> Self {
        let stem = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        Self {
            dir: dir.to_path_buf(),
            stem,
            compression: match cfg.compression.as_str() {
                "zstd" => Some(mcap::Compression::Zstd),
                "lz4" => Some(mcap::Compression::Lz4),
                _ => None,
            },
            chunk_size: cfg.chunk_size,
            config_yaml: config_yaml.to_string(),
            max_ns: (cfg.max_bagfile_duration * 1e9).round() as u64,
            max_bytes: cfg.max_bagfile_size,
            bytes: Arc::new(AtomicU64::new(0)),
            header_bytes: AtomicU64::new(0),
        }
    }

    /// `<dir name>_<n>.mcap`, rosbag2's naming.
    pub(super) fn path(&self, n: usize) -> PathBuf {
        self.dir.join(format!("{}_{n}.mcap", self.stem))
    }

    /// Opens file `n` for writing (it must not exist).
    pub(super) fn create(&self, n: usize) -> std::io::Result<Box<dyn Sink>> {
        new_file(&self.path(n))
    }

    /// An MCAP writer on `sink` with profile "ros2" and the metadata record "slosh_config",
    /// flushed to the sink.
    pub(super) fn writer(&self, sink: Box<dyn Sink>) -> mcap::McapResult<mcap::Writer<Box<dyn Sink>>> {
        self.bytes.store(0, Ordering::Relaxed);
        let sink: Box<dyn Sink> = Box::new(Counted {
            inner: sink,
            bytes: self.bytes.clone(),
        });
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("slosh ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
            .compression(self.compression)
            .chunk_size(Some(self.chunk_size))
            // whole chunks are built in memory and written at once: a killed process leaves
            // complete chunks only (plus at most one partly written one)
            .disable_seeking(true)
            // compression runs on the writer thread only, the cores belong to the solver
            .compression_threads(0)
            .create(sink)?;
        let mut meta = BTreeMap::new();
        meta.insert("config_yaml".to_string(), self.config_yaml.clone());
        meta.insert("slosh_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        w.write_metadata(&mcap::records::Metadata {
            name: "slosh_config".into(),
            metadata: meta,
        })?;
        w.flush()?;
        self.header_bytes
            .store(self.bytes.load(Ordering::Relaxed), Ordering::Relaxed);
        Ok(w)
    }

    /// Whether a message logged at `log` goes to a new file: it comes more than
    /// `max_bagfile_duration` after the current file's first message (rosbag2's
    /// `should_split_bagfile` compares with `>` too), or the current file holds
    /// `max_bagfile_size` bytes of chunks after its header and configuration record.
    fn due(&self, current: &FileStats, log: u64) -> bool {
        let by_time = self.max_ns > 0 && current.bounds.is_some_and(|(a, _)| log.saturating_sub(a) > self.max_ns);
        let written = self.bytes.load(Ordering::Relaxed) - self.header_bytes.load(Ordering::Relaxed);
        let by_size = self.max_bytes > 0 && current.count > 0 && written >= self.max_bytes;
        by_time || by_size
    }

    pub(super) fn name(&self, n: usize) -> String {
        self.path(n)
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// Closes the current file: the "slosh_recording" record (drop counts so far, this file's
/// message counts), the "rosbag2" record (metadata.yaml as of now, as rosbag2's MCAP storage
/// keeps it in the file), the summary; then flush and fsync.
fn close_file(g: &mut Inner, shared: &Shared, meta: &MetaWriter, last: bool) -> Result<(), String> {
    let Some(mut w) = g.writer.take() else { return Ok(()) };
    let mut m = BTreeMap::new();
    m.insert(
        "dropped_queue_full".into(),
        shared.dropped.load(Ordering::Relaxed).to_string(),
    );
    m.insert(
        "lost_write_errors".into(),
        shared.lost.load(Ordering::Relaxed).to_string(),
    );
    for t in g.topics.values() {
        m.insert(format!("count:{}", t.name), t.file_count.to_string());
    }
    let mut rosbag2 = BTreeMap::new();
    rosbag2.insert("serialized_metadata".to_string(), meta.yaml(g, shared, last));
    w.write_metadata(&mcap::records::Metadata {
        name: "slosh_recording".into(),
        metadata: m,
    })
    .and_then(|_| {
        w.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: rosbag2,
        })
    })
    .and_then(|_| w.finish().map(|_| ()))
    .map_err(|e| e.to_string())?;
    let mut sink = w.into_inner();
    sink.flush().and_then(|_| sink.sync()).map_err(|e| e.to_string())
}

/// Closes the current file and opens the next, with every channel registered again under the
/// same schema and channel ids (the handles given out stay valid). A file once created is
/// listed in metadata.yaml even if writing its header then fails.
fn rotate(g: &mut Inner, shared: &Shared, meta: &MetaWriter, files: &Files) -> Result<(), String> {
    let path = |n: usize| files.path(n).display().to_string();
    let n = g.files.len();
    close_file(g, shared, meta, false).map_err(|e| format!("finishing {}: {e}", path(n - 1)))?;
    let sink = files.create(n).map_err(|e| format!("creating {}: {e}", path(n)))?;
    g.files.push(FileStats {
        name: files.name(n),
        bounds: None,
        count: 0,
    });
    let mut w = files.writer(sink).map_err(|e| format!("writing {}: {e}", path(n)))?;
    for (&id, t) in &g.topics {
        w.add_schema_with_id(t.schema_id, &t.type_name, "ros2msg", t.schema_text.as_bytes())
            .and_then(|_| w.add_channel_with_id(id, t.schema_id, &t.name, "cdr", &t.channel_metadata))
            .map_err(|e| format!("writing {}: {e}", path(n)))?;
    }
    for t in g.topics.values_mut() {
        t.file_count = 0;
    }
    g.writer = Some(w);
    Ok(())
}

pub(super) fn set_error(shared: &Shared, msg: String) {
    if !shared.failed.swap(true, Ordering::AcqRel) {
        tracing::warn!("recording stopped: {msg}; publishing goes on");
        if let Ok(mut e) = shared.error.lock() {
            *e = Some(msg);
        }
    }
}

fn extend(bounds: &mut Option<(u64, u64)>, t: u64) {
    *bounds = Some(match *bounds {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    });
}

/// Writes one message to the current file (splitting first if due); false if it was lost.
fn write_msg(g: &mut Inner, shared: &Shared, meta: &MetaWriter, files: &Files, msg: (u16, u64, u64, &[u8])) -> bool {
    let (ch, log, publish, data) = msg;
    // after a write error nothing is written, and no new file is tried
    if !shared.failed.load(Ordering::Acquire) && files.due(g.files.last().expect("a file is open"), log) {
        let n = g.files.len();
        match rotate(g, shared, meta, files) {
            Ok(()) => {
                tracing::info!("recording: split, now writing {}", files.path(n).display());
                // list the new file at once, so a kill before the next chunk close leaves it listed
                if let Err(e) = meta.write(g, shared, false) {
                    tracing::warn!("rewriting {}/metadata.yaml: {e}", meta.dir.display());
                }
            }
            Err(e) => set_error(shared, e),
        }
    }
    if shared.failed.load(Ordering::Acquire) {
        shared.lost.fetch_add(1, Ordering::Relaxed);
        return false;
    }
    let Inner {
        writer,
        topics,
        bounds,
        files: stats,
    } = g;
    let seq = topics.get_mut(&ch).map(|t| {
        t.sequence = t.sequence.wrapping_add(1);
        t.sequence
    });
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: seq.unwrap_or(0),
        log_time: log,
        publish_time: publish,
    };
    let res = match writer.as_mut() {
        Some(w) => w.write_to_known_channel(&header, data),
        None => Err(mcap::McapError::AttemptedWriteAfterFailure),
    };
    let file = stats.last_mut().expect("a file is open");
    match res {
        Ok(()) => {
            if let Some(t) = topics.get_mut(&ch) {
                t.count += 1;
                t.file_count += 1;
            }
            extend(bounds, log);
            extend(&mut file.bounds, log);
            file.count += 1;
            shared.written.fetch_add(1, Ordering::Relaxed);
            true
        }
        Err(e) => {
            shared.lost.fetch_add(1, Ordering::Relaxed);
            set_error(shared, format!("writing {}: {e}", meta.dir.join(&file.name).display()));
            false
        }
    }
}

pub(super) fn writer_thread(
    rx: Receiver<Cmd>,
    inner: Arc<Mutex<Inner>>,
    shared: Arc<Shared>,
    interval: Duration,
    meta: MetaWriter,
    files: Files,
) -> RecordSummary {
    let mut chunk_since: Option<Instant> = None;
    let mut finish = false;
    let idle = Duration::from_millis(200).min(interval);
    let current_path = |g: &Inner| meta.dir.join(&g.files.last().expect("a file is open").name);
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
                    if write_msg(&mut g, &shared, &meta, &files, (ch, log, publish, &data)) {
                        chunk_since.get_or_insert_with(Instant::now);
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
            let path = current_path(&g);
            if let Some(w) = g.writer.as_mut() {
                if let Err(e) = w.flush() {
                    set_error(&shared, format!("writing {}: {e}", path.display()));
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
    let path = current_path(&g);
    if !shared.failed.load(Ordering::Acquire) {
        if let Err(e) = close_file(&mut g, &shared, &meta, true) {
            set_error(&shared, format!("finishing {}: {e}", path.display()));
        }
    }
    g.writer = None;
    if let Err(e) = meta.write(&g, &shared, !shared.failed.load(Ordering::Acquire)) {
        set_error(&shared, format!("writing {}/metadata.yaml: {e}", meta.dir.display()));
    }
    let (start_ns, end_ns) = g.bounds.unwrap_or((0, 0));
    let paths: Vec<PathBuf> = g.files.iter().map(|f| meta.dir.join(&f.name)).collect();
    RecordSummary {
        dir: meta.dir.clone(),
        mcap: paths[0].clone(),
        files: paths,
        topics: g
            .topics
            .values()
            .map(|t| (t.name.clone(), t.type_name.clone(), t.count))
            .collect(),
        messages: g.topics.values().map(|t| t.count).sum(),
        dropped: shared.dropped.load(Ordering::Relaxed),
        lost_to_errors: shared.lost.load(Ordering::Relaxed),
        error: shared.error.lock().ok().and_then(|e| e.clone()),
        start_ns,
        end_ns,
    }
}
