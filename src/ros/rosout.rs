//! `/rosout`: the node's log lines as rcl_interfaces/Log, as rcl nodes publish them. A
//! [`tracing`] layer copies each of slosh's own events (those the `--log-level` filter lets
//! through) into a bounded queue; the `rosout` thread publishes them. Why a queue and a thread:
//! a log call on the solver thread must never wait on DDS (a reliable publish may block for a
//! slow reader), and lines logged before the node exists (the configuration, the recorder)
//! are kept and published once the writer is there.

use super::qos::reliable_qos;
use super::wall_ns;
use ros2_client::builtin_interfaces::Time;
use ros2_client::qos::Durability;
use ros2_client::{Log, Node, Publisher};
use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::sync::Arc;
use std::time::Duration;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::Context;
use tracing_subscriber::Layer;

/// Lines held for the writer: rcl's `/rosout` depth (rcl/logging_rosout.c, 1000).
pub(crate) const QUEUE: usize = 1000;

/// One log line, as the layer saw it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Line {
    pub stamp_ns: i64,
    /// rcl_interfaces/Log level: DEBUG 10, INFO 20, WARN 30, ERROR 40 (FATAL 50 is not used).
    pub level: u8,
    pub msg: String,
    pub file: &'static str,
    pub function: &'static str,
    pub line: u32,
}

/// The tracing layer: slosh's own events into the queue, never blocking. Events of other crates
/// (RustDDS, ros2-client) stay on stderr only: the publish itself logs through them, and a
/// line about publishing a line would feed itself.
pub(crate) struct RosoutLayer {
    tx: SyncSender<Line>,
    dropped: Arc<AtomicU64>,
}

/// The layer and the queue's receiving end, plus the count of lines dropped on a full queue.
pub(crate) fn layer() -> (RosoutLayer, Receiver<Line>, Arc<AtomicU64>) {
    let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE);
    let dropped = Arc::new(AtomicU64::new(0));
    (
        RosoutLayer {
            tx,
            dropped: dropped.clone(),
        },
        rx,
        dropped,
    )
}

/// rcl_interfaces/Log's level constants.
pub(crate) fn level(l: &Level) -> u8 {
    match *l {
        Level::ERROR => 40,
        Level::WARN => 30,
        Level::INFO => 20,
        _ => 10,
    }
}

/// The message field as written, other fields after it as ` key=value` (tracing's fmt style).
#[derive(Default)]
struct Text(String);
impl Visit for Text {
    fn record_str(&mut self, f: &Field, v: &str) {
        if f.name() == "message" {
            self.0.insert_str(0, v);
        } else {
            let _ = write!(self.0, " {}={v}", f.name());
        }
    }
    fn record_debug(&mut self, f: &Field, v: &dyn std::fmt::Debug) {
        if f.name() == "message" {
            self.0.insert_str(0, &format!("{v:?}"));
        } else {
            let _ = write!(self.0, " {}={v:?}", f.name());
        }
    }
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, ev: &Event<'_>, _: Context<'_, S>) {
        let m = ev.metadata();
        if !m.target().starts_with("slosh") {
            return;
        }
        let mut t = Text::default();
        ev.record(&mut t);
        let line = Line {
            stamp_ns: wall_ns(),
            level: level(m.level()),
            msg: t.0,
            file: m.file().unwrap_or(""),
            function: m.module_path().unwrap_or(""),
            line: m.line().unwrap_or(0),
        };
        if self.tx.try_send(line).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The logger name rcl gives a node: its fully qualified name without the leading slash,
/// with dots for slashes ("/ship/slosh_node" → "ship.slosh_node").
pub(crate) fn logger_name(fqn: &str) -> String {
    fqn.trim_start_matches('/').replace('/', ".")
}

/// `/rosout`'s QoS as rcl sets it (rcl/logging_rosout.c): reliable, transient local, depth
/// 1000, lifespan 10 s, so a tool that starts a moment later still sees the start-up lines.
pub(crate) fn rosout_qos() -> ros2_client::QosProfile {
    reliable_qos(QUEUE)
        .durability(Durability::TransientLocal)
        .lifespan(Some(Duration::from_secs(10)))
}

/// The `rosout` thread's state: the writer, the node's logger name and the queue's drop count.
pub(crate) struct Rosout {
    writer: Publisher<Log>,
    name: String,
    dropped: Arc<AtomicU64>,
    reported: u64,
}

impl Rosout {
    /// The `/rosout` writer of `node` (ros2-client's own is off: its QoS keeps one line).
    pub(crate) fn advertise(
        node: &mut Node,
        topic: &rustdds::Topic,
        fqn: &str,
        dropped: Arc<AtomicU64>,
    ) -> Result<Self, String> {
        let writer = node
            .create_publisher::<Log>(topic, Some(rosout_qos()))
            .map_err(|e| format!("/rosout: {e:?}"))?;
        Ok(Self {
            writer,
            name: logger_name(fqn),
            dropped,
            reported: 0,
        })
    }

    /// Publishes queued lines until `stop`, then what is left in the queue.
    pub(crate) fn run(mut self, stop: &AtomicBool, rx: &Receiver<Line>) {
        loop {
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(l) => self.publish(l),
                Err(RecvTimeoutError::Timeout) if !stop.load(Ordering::Relaxed) => {}
                Err(_) => break,
            }
            self.report_drops();
        }
        while let Ok(l) = rx.try_recv() {
            self.publish(l);
        }
        self.report_drops();
    }

    /// Lines lost on a full queue are said on `/rosout` itself, once per burst.
    fn report_drops(&mut self) {
        let n = self.dropped.load(Ordering::Relaxed);
        if n > self.reported {
            let msg = format!(
                "{} log lines dropped: the /rosout queue ({QUEUE}) was full",
                n - self.reported
            );
            self.reported = n;
            self.publish(Line {
                stamp_ns: wall_ns(),
                level: 30,
                msg,
                file: file!(),
                function: module_path!(),
                line: line!(),
            });
        }
    }

    fn publish(&self, l: Line) {
        // a failure is not logged through tracing: that line would come back here
        let _ = self.writer.publish(log_message(&self.name, l));
    }
}

/// The rcl_interfaces/Log message of a line.
pub(crate) fn log_message(name: &str, l: Line) -> Log {
    Log {
        stamp: Time::from_nanos(l.stamp_ns),
        level: l.level,
        name: name.to_string(),
        msg: l.msg,
        file: l.file.to_string(),
        function: l.function.to_string(),
        line: l.line,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn slosh_events_become_log_lines_with_their_level_and_source() {
        let (layer, rx, dropped) = layer();
        let sub = tracing_subscriber::registry().with(layer);
        tracing::subscriber::with_default(sub, || {
            tracing::warn!(target: "slosh::ros::test", "set {} refused: {}", "solver.dx", "structural");
            tracing::info!(target: "slosh::ros::test", n = 3, "running");
            // another crate's events are not forwarded
            tracing::error!(target: "rustdds::writer", "discovery chatter");
        });
        let lines: Vec<Line> = rx.try_iter().collect();
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert_eq!(
            (lines[0].level, lines[0].msg.as_str()),
            (30, "set solver.dx refused: structural")
        );
        assert_eq!((lines[1].level, lines[1].msg.as_str()), (20, "running n=3"));
        assert!(
            lines[0].file.ends_with("rosout.rs") && lines[0].line > 0,
            "{:?}",
            lines[0]
        );
        assert_eq!(lines[0].function, "slosh::ros::rosout::tests");
        assert_eq!(dropped.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn a_full_queue_drops_and_counts_instead_of_blocking() {
        let (layer, rx, dropped) = layer();
        let sub = tracing_subscriber::registry().with(layer);
        tracing::subscriber::with_default(sub, || {
            for k in 0..QUEUE + 25 {
                tracing::info!(target: "slosh::ros::test", "line {k}");
            }
        });
        assert_eq!(rx.try_iter().count(), QUEUE);
        assert_eq!(dropped.load(Ordering::Relaxed), 25);
    }

    #[test]
    fn logger_names_and_messages_follow_rcl() {
        assert_eq!(logger_name("/slosh_node"), "slosh_node");
        assert_eq!(logger_name("/ship/tanks/slosh_node"), "ship.tanks.slosh_node");
        let l = Line {
            stamp_ns: 1_700_000_000_123_456_789,
            level: 20,
            msg: "m".into(),
            file: "src/ros/node.rs",
            function: "slosh::ros::node",
            line: 7,
        };
        let m = log_message("slosh_node", l);
        assert_eq!(
            (m.stamp.to_nanos(), m.level, m.line),
            (1_700_000_000_123_456_789, 20, 7)
        );
        assert_eq!((m.name.as_str(), m.file.as_str()), ("slosh_node", "src/ros/node.rs"));
    }
}
