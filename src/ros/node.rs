//! The node: setup, the I/O loop (subscriptions, parameter services, signals), the solver
//! thread and the publisher thread.

use super::args::RosArgs;
use super::params::{NodeParams, PType, ParamSet};
use super::{wall_ns, Ring, Tap};
use crate::case::Case;
use crate::config::{Config, MotionConfig};
use crate::motion::platform::{Event, PlatformConfig, PlatformMotion, Sample};
use crate::motion::{self, Motion};
use crate::mps::Kinematics;
use crate::msgs::*;
use crate::probe::{self, LoadMeter};
use crate::record::cdr as cdr_bytes;
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    Context, Message, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Server,
    ServiceMapping, ServiceTypeName, Subscription,
};
use serde_yaml_ng::Value;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{error, info, warn};

macro_rules! messages {
    ($($t:ty),*) => { $(impl Message for $t {})* };
}
messages!(
    PoseStamped,
    TwistStamped,
    WrenchStamped,
    Odometry,
    Imu,
    PointCloud2,
    DiagnosticArray,
    Clock,
    TFMessage,
    InterfaceHeights
);

const USAGE: &str = "slosh_node: multiphase MPS sloshing tank driven by platform topics (ROS 2).
usage: slosh_node --ros-args [--params-file FILE] [-p name:=value]... [-r __ns:=/ns] [-r __node:=name]
                  [-r from:=to]... [--log-level debug|info|warn|error]
Start it through scripts/netns.sh on shared machines (loopback-only DDS). See README.";

/// Topic names as the node spells them (relative ones live in the node's namespace).
pub mod topics {
    pub const POSE: &str = "platform/pose";
    pub const TWIST: &str = "platform/twist";
    pub const ODOM: &str = "platform/odom";
    pub const IMU: &str = "platform/imu";
    pub const CLOCK: &str = "/clock";
    pub const HEIGHTS: &str = "interface_heights";
    pub const LOADS: &str = "loads";
    pub const CLOUD: &str = "particles";
    pub const DIAGNOSTICS: &str = "/diagnostics";
    pub const TF_STATIC: &str = "/tf_static";
}

/// Makes the tap once the configuration is known: (solver configuration, node settings,
/// resolved parameter file text). The recorder opens its bag here.
pub type TapFactory = Box<dyn FnOnce(&Config, &NodeParams, &str) -> Result<Arc<dyn Tap>, String>>;

/// Why the node stopped with an error, and the exit code: 2 for a configuration or recording
/// problem found at start (nothing was published), 1 otherwise.
#[derive(Debug)]
pub struct Exit {
    pub code: i32,
    pub msg: String,
}
impl From<String> for Exit {
    fn from(msg: String) -> Self {
        Exit { code: 1, msg }
    }
}
fn config_error(msg: String) -> Exit {
    Exit { code: 2, msg }
}

/// Entry point of the binary; returns the process exit code.
pub fn main_with_tap(make_tap: TapFactory) -> i32 {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    match run(argv, make_tap) {
        Ok(()) => 0,
        Err(Exit { code, msg }) => {
            eprintln!("slosh_node: {msg}");
            error!("{msg}");
            code
        }
    }
}

fn sensor_qos() -> QosProfile {
    // best effort, so both best-effort and reliable publishers match
    QosProfile::subscription_default().history(History::KeepLast { depth: 5 })
}
fn reliable_qos(depth: usize) -> QosProfile {
    // a publish waits at most 20 ms for a slow reader, on the publisher thread only
    QosProfile::publisher_default()
        .history(History::KeepLast { depth })
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(20)),
        })
}

/// The QoS profile as the recorder stores it (`offered_qos_profiles`). For subscribed topics
/// this is the node's own subscription profile (the publishers' offers are not looked up).
pub fn record_qos(q: &QosProfile) -> crate::record::Qos {
    use crate::record as r;
    let ns = |d: Option<Duration>| d.map(|d| d.as_nanos().min(u64::MAX as u128) as u64);
    r::Qos {
        reliability: match q.reliability {
            Reliability::BestEffort => r::Reliability::BestEffort,
            Reliability::Reliable { .. } => r::Reliability::Reliable,
        },
        durability: match q.durability {
            Durability::Volatile => r::Durability::Volatile,
            Durability::TransientLocal => r::Durability::TransientLocal,
        },
        history: match q.history {
            History::KeepLast { depth } => r::History::KeepLast(depth.min(u32::MAX as usize) as u32),
            History::KeepAll => r::History::KeepAll,
        },
        deadline_ns: ns(q.deadline),
        lifespan_ns: ns(q.lifespan),
        liveliness_lease_ns: ns(q.liveliness_lease),
    }
}

fn absolute(name: &str, ns: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else if ns == "/" {
        format!("/{name}")
    } else {
        format!("{ns}/{name}")
    }
}

fn parse_name(full: &str) -> Result<Name, String> {
    Name::parse(full).map_err(|e| format!("topic name `{full}`: {e:?}"))
}

struct Topics {
    ns: String,
    args: RosArgs,
}
impl Topics {
    fn resolve(&self, name: &str) -> String {
        absolute(&self.args.remap(name, &self.ns), &self.ns)
    }
}

/// What the I/O thread hands the solver thread.
enum In {
    Sample(Sample),
    Clock(f64),
}

/// What the solver thread hands the publisher thread.
enum Out {
    Heights(InterfaceHeights),
    Loads(WrenchStamped),
    Cloud(PointCloud2),
    Diag(DiagnosticArray),
}

fn logging(level: Option<&str>) {
    let filter = match level {
        Some(l) => tracing_subscriber::EnvFilter::new(format!("{l},rustdds=error,ros2_client=warn")),
        None => tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,rustdds=error,ros2_client=warn")),
    };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// Domain id and loopback-only setting from the environment (rcl's variables).
pub fn dds_environment() -> Result<(u16, bool), String> {
    let domain = match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| format!("ROS_DOMAIN_ID = {s}: expected an integer in [0, 232]"))?,
        _ => 0,
    };
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
    let localhost =
        range.eq_ignore_ascii_case("LOCALHOST") || std::env::var("ROS_LOCALHOST_ONLY").as_deref() == Ok("1");
    Ok((domain, localhost))
}

/// Runs the node until SIGINT/SIGTERM.
pub fn run(argv: Vec<String>, make_tap: TapFactory) -> Result<(), Exit> {
    let args = RosArgs::parse(argv, "slosh_node").map_err(config_error)?;
    if args.other.iter().any(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return Ok(());
    }
    if let Some(a) = args.other.first() {
        return Err(config_error(format!(
            "unexpected argument `{a}` (ROS arguments go after --ros-args)\n{USAGE}"
        )));
    }
    logging(args.log_level.as_deref());
    let node_name = args.node_name.clone().unwrap_or_else(|| "slosh_node".into());
    let ns = args.namespace.clone().unwrap_or_else(|| "/".into());
    let mut params = ParamSet::declare();
    for f in &args.params_files {
        params.apply_file(f, &node_name).map_err(config_error)?;
    }
    for (k, v) in &args.params {
        params
            .set_initial(k, v)
            .map_err(|e| config_error(format!("-p {k}: {e}")))?;
    }
    let (cfg, np) = params.resolve().map_err(config_error)?;
    // build the case first: a bad configuration fails before any DDS traffic
    Case::new(&cfg).map_err(config_error)?;
    // the recorder opens its bag here: an unusable path fails before any DDS traffic too
    let tap = make_tap(&cfg, &np, &params.to_yaml(&node_name)).map_err(config_error)?;
    let (domain, localhost) = dds_environment()?;
    let mut dpb = rustdds::DomainParticipantBuilder::new(domain);
    if localhost {
        dpb = dpb.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let dp = dpb.build().map_err(|e| format!("DDS participant: {e:?}"))?;
    let ctx = Context::from_domain_participant(dp).map_err(|e| format!("ROS context: {e:?}"))?;
    let mut node = ctx
        .new_node(
            NodeName::new(&ns, &node_name).map_err(|e| format!("node name {ns} {node_name}: {e:?}"))?,
            NodeOptions::new().enable_rosout(true).start_parameter_services(false),
        )
        .map_err(|e| format!("node: {e:?}"))?;
    let fqn = node.fully_qualified_name();
    info!(
        "{fqn}: domain {domain}{}, input {}, dx {} m, {} layers",
        if localhost { " (loopback only)" } else { "" },
        np.input.source,
        cfg.solver.dx,
        cfg.layers.density.len()
    );
    let topics = Topics { ns: ns.clone(), args };

    // ---- subscriptions
    fn sub<M: Message + RosType + 'static>(
        node: &mut Node,
        name: &str,
        qos: QosProfile,
        tap: &dyn Tap,
    ) -> Result<(Subscription<M>, String), String> {
        let (pkg, ty) = M::package_and_type();
        let t = node
            .create_topic(&parse_name(name)?, MessageTypeName::new(pkg, ty), &qos)
            .map_err(|e| format!("topic {name}: {e:?}"))?;
        tap.declare(name, M::TYPE_NAME, &record_qos(&qos));
        info!("subscribing to {name} ({})", M::TYPE_NAME);
        Ok((
            node.create_subscription(&t, Some(qos))
                .map_err(|e| format!("subscription {name}: {e:?}"))?,
            name.to_string(),
        ))
    }
    fn publ<M: Message + RosType>(
        node: &mut Node,
        name: &str,
        qos: QosProfile,
        tap: &dyn Tap,
    ) -> Result<(Publisher<M>, String), String> {
        let (pkg, ty) = M::package_and_type();
        let t = node
            .create_topic(&parse_name(name)?, MessageTypeName::new(pkg, ty), &qos)
            .map_err(|e| format!("topic {name}: {e:?}"))?;
        tap.declare(name, M::TYPE_NAME, &record_qos(&qos));
        Ok((
            node.create_publisher(&t, Some(qos))
                .map_err(|e| format!("publisher {name}: {e:?}"))?,
            name.to_string(),
        ))
    }
    let src = np.input.source.as_str();
    let pose_sub = if src == "pose_twist" {
        Some(sub::<PoseStamped>(
            &mut node,
            &topics.resolve(topics::POSE),
            sensor_qos(),
            &*tap,
        )?)
    } else {
        None
    };
    let twist_sub = if src == "pose_twist" {
        Some(sub::<TwistStamped>(
            &mut node,
            &topics.resolve(topics::TWIST),
            sensor_qos(),
            &*tap,
        )?)
    } else {
        None
    };
    let odom_sub = if src == "odometry" {
        Some(sub::<Odometry>(
            &mut node,
            &topics.resolve(topics::ODOM),
            sensor_qos(),
            &*tap,
        )?)
    } else {
        None
    };
    let imu_sub = if src != "prescribed" && np.input.use_imu {
        Some(sub::<Imu>(
            &mut node,
            &topics.resolve(topics::IMU),
            sensor_qos(),
            &*tap,
        )?)
    } else {
        None
    };
    let clock_sub = if np.use_sim_time {
        Some(sub::<Clock>(
            &mut node,
            &topics.resolve(topics::CLOCK),
            sensor_qos(),
            &*tap,
        )?)
    } else {
        None
    };

    // ---- publishers
    let pubs = Pubs {
        heights: publ(&mut node, &topics.resolve(topics::HEIGHTS), reliable_qos(10), &*tap)?,
        loads: publ(&mut node, &topics.resolve(topics::LOADS), reliable_qos(10), &*tap)?,
        cloud: publ(&mut node, &topics.resolve(topics::CLOUD), reliable_qos(2), &*tap)?,
        diag: publ(&mut node, &topics.resolve(topics::DIAGNOSTICS), reliable_qos(10), &*tap)?,
    };
    let tf_qos = reliable_qos(1).durability(Durability::TransientLocal);
    let tf_pub = publ::<TFMessage>(&mut node, &topics.resolve(topics::TF_STATIC), tf_qos, &*tap)?;

    // ---- parameter services (our own: ros2-client's describe has no descriptions)
    let services = ParamServices::new(&mut node, &fqn)?;

    // ---- spinner (discovery) on its own executor thread
    let spinner = node.spinner().map_err(|e| format!("spinner: {e:?}"))?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = futures::executor::block_on(spinner.spin()) {
                error!("spinner stopped: {e:?}");
            }
        })
        .map_err(|e| e.to_string())?;

    // ---- static transform platform → tank
    let tf = TFMessage {
        transforms: vec![TransformStamped {
            header: Header {
                stamp: Time::from_nanos(wall_ns()),
                frame_id: np.frames.platform.clone(),
            },
            child_frame_id: np.frames.tank.clone(),
            transform: Transform {
                translation: Vector3::from_arr(np.mount_xyz()),
                rotation: {
                    let q = motion::platform::rpy_to_quat(np.mount_rpy());
                    Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    }
                },
            },
        }],
    };
    tap_msg(
        &*tap,
        &tf_pub.1,
        &tf,
        wall_ns(),
        tf.transforms[0].header.stamp.to_nanos(),
    );
    if let Err(e) = tf_pub.0.publish(tf) {
        warn!("tf_static publish: {e:?}");
    }

    // ---- threads
    let stop = Arc::new(AtomicBool::new(false));
    let in_ring: Arc<Ring<In>> = Arc::new(Ring::new(2000));
    let out_ring: Arc<Ring<Out>> = Arc::new(Ring::new(64));
    let live: Arc<Mutex<Option<(Config, NodeParams)>>> = Arc::new(Mutex::new(None));
    let base_ns: Arc<Mutex<Option<i64>>> = Arc::new(Mutex::new(None));
    let input_topic = match src {
        "odometry" => topics.resolve(topics::ODOM),
        "pose_twist" => topics.resolve(topics::POSE),
        _ => String::new(),
    };
    let solver = {
        let (stop, in_ring, out_ring, live, base_ns, tap) = (
            stop.clone(),
            in_ring.clone(),
            out_ring.clone(),
            live.clone(),
            base_ns.clone(),
            tap.clone(),
        );
        let (cfg, np) = (cfg.clone(), np.clone());
        std::thread::Builder::new()
            .name("solver".into())
            .spawn(move || {
                SolverLoop::new(cfg, np, input_topic, base_ns, tap).run(&stop, &in_ring, &out_ring, &live);
            })
            .map_err(|e| e.to_string())?
    };
    let publisher = {
        let (stop, out_ring, tap) = (stop.clone(), out_ring.clone(), tap.clone());
        std::thread::Builder::new()
            .name("publisher".into())
            .spawn(move || pubs.run(&stop, &out_ring, &*tap))
            .map_err(|e| e.to_string())?
    };

    // ---- I/O loop until a signal
    let term = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, term.clone()).map_err(|e| format!("signal handler: {e}"))?;
    }
    let rel = |ns_stamp: i64| -> f64 {
        let mut b = base_ns.lock().unwrap_or_else(|e| e.into_inner());
        let base = *b.get_or_insert(ns_stamp);
        (ns_stamp - base) as f64 * 1e-9
    };
    let mut pairing = Pairing::default();
    info!("{fqn} running");
    while !term.load(Ordering::Relaxed) {
        let mut busy = false;
        // IMU and twist before poses: a pose pairs with the samples of its stamp
        if let Some((s, topic)) = &imu_sub {
            while let Some((m, _)) = take(s, topic) {
                busy = true;
                let st = m.header.stamp.to_nanos();
                tap_msg(&*tap, topic, &m, wall_ns(), st);
                in_ring.push(In::Sample(Sample::Imu {
                    t: rel(st),
                    f: m.linear_acceleration.arr(),
                }));
            }
        }
        let mut twists = vec![];
        if let Some((s, topic)) = &twist_sub {
            while let Some((m, _)) = take(s, topic) {
                busy = true;
                let st = m.header.stamp.to_nanos();
                tap_msg(&*tap, topic, &m, wall_ns(), st);
                twists.push((
                    st,
                    Sample::Twist {
                        t: rel(st),
                        v: m.twist.linear.arr(),
                        w: m.twist.angular.arr(),
                    },
                ));
            }
        }
        let mut poses = vec![];
        if let Some((s, topic)) = &pose_sub {
            while let Some((m, _)) = take(s, topic) {
                busy = true;
                let st = m.header.stamp.to_nanos();
                tap_msg(&*tap, topic, &m, wall_ns(), st);
                let (p, q) = (m.pose.position, m.pose.orientation);
                poses.push((
                    st,
                    Sample::Pose {
                        t: rel(st),
                        p: [p.x, p.y, p.z],
                        q: [q.x, q.y, q.z, q.w],
                    },
                ));
            }
        }
        pairing.feed(twists, poses, &mut |s| in_ring.push(In::Sample(s)));
        pairing.tick(&mut |s| in_ring.push(In::Sample(s)));
        if let Some((s, topic)) = &odom_sub {
            while let Some((m, _)) = take(s, topic) {
                busy = true;
                let st = m.header.stamp.to_nanos();
                tap_msg(&*tap, topic, &m, wall_ns(), st);
                let (p, q) = (m.pose.pose.position, m.pose.pose.orientation);
                in_ring.push(In::Sample(Sample::Odometry {
                    t: rel(st),
                    p: [p.x, p.y, p.z],
                    q: [q.x, q.y, q.z, q.w],
                    v: m.twist.twist.linear.arr(),
                    w: m.twist.twist.angular.arr(),
                }));
            }
        }
        if let Some((s, topic)) = &clock_sub {
            while let Some((m, _)) = take(s, topic) {
                busy = true;
                let st = m.clock.to_nanos();
                tap_msg(&*tap, topic, &m, wall_ns(), st);
                in_ring.push(In::Clock(rel(st)));
            }
        }
        busy |= services.poll(&mut params, &live);
        if !busy {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
    let t_stop = Instant::now();
    info!("{fqn}: signal received, shutting down");
    stop.store(true, Ordering::Relaxed);
    in_ring.wake();
    out_ring.wake();
    let _ = solver.join();
    let _ = publisher.join();
    // the recorder finalises here (SPEC §7)
    shutdown_hook(&*tap);
    info!("{fqn}: stopped in {:.0} ms", t_stop.elapsed().as_secs_f64() * 1e3);
    // the DDS participant is not torn down gracefully: peers notice through its lease
    std::mem::forget(node);
    std::mem::forget(ctx);
    Ok(())
}

/// Hands poses and twists to the solver so that each pose comes after the twist of its stamp,
/// whatever their arrival timing (DDS delivers the two topics independently): the two streams
/// are merged by stamp (each keeps its arrival order, so bad stamps stay visible), and a pose
/// whose twist has not arrived yet waits for it, for the next pose, or for
/// [`Pairing::MAX_WAIT`] of wall time. Before any twist has come, only the first
/// [`Pairing::STARTUP_POSES`] poses wait (so a pose-only source gains no latency after that).
/// Why: players (replay.py, `ros2 bag play`) send the pose of a stamp just before its twist, so
/// without this the I/O loop's timing decided whether a pose met its own twist or the previous
/// one (also within `input.twist_tolerance` at 50 Hz), and two replays of one bag could differ.
#[derive(Default)]
struct Pairing {
    pending: Option<(i64, Sample, Instant)>,
    last_twist: Option<i64>,
    poses: usize,
}

impl Pairing {
    const MAX_WAIT: Duration = Duration::from_millis(100);
    const STARTUP_POSES: usize = 10;

    fn feed(&mut self, twists: Vec<(i64, Sample)>, poses: Vec<(i64, Sample)>, out: &mut dyn FnMut(Sample)) {
        let mut tw = twists.into_iter().peekable();
        for (st, pose) in poses {
            while let Some((ts, _)) = tw.peek() {
                if *ts > st {
                    break;
                }
                let (ts, t) = tw.next().expect("peeked");
                self.twist(ts, t, out);
            }
            // a newer pose releases the waiting one
            if let Some((_, p, _)) = self.pending.take() {
                out(p);
            }
            self.poses += 1;
            let wait = match self.last_twist {
                Some(ts) => ts < st,
                None => self.poses <= Self::STARTUP_POSES,
            };
            if wait {
                self.pending = Some((st, pose, Instant::now()));
            } else {
                out(pose)
            }
        }
        for (ts, t) in tw {
            self.twist(ts, t, out);
        }
    }

    fn twist(&mut self, ts: i64, t: Sample, out: &mut dyn FnMut(Sample)) {
        out(t);
        self.last_twist = Some(ts);
        if self.pending.as_ref().is_some_and(|(ps, _, _)| *ps <= ts) {
            if let Some((_, p, _)) = self.pending.take() {
                out(p);
            }
        }
    }

    fn tick(&mut self, out: &mut dyn FnMut(Sample)) {
        if self
            .pending
            .as_ref()
            .is_some_and(|(_, _, w)| w.elapsed() > Self::MAX_WAIT)
        {
            if let Some((_, p, _)) = self.pending.take() {
                out(p);
            }
        }
    }
}

/// The shutdown sequence after the threads have stopped: finalise recordings.
pub fn shutdown_hook(tap: &dyn Tap) {
    tap.finish();
}

/// Next message of a subscription; a sample that does not decode is logged and skipped.
fn take<M: Message + 'static>(s: &Subscription<M>, topic: &str) -> Option<(M, ros2_client::MessageInfo)> {
    loop {
        match s.take() {
            Ok(m) => return m,
            Err(e) => warn!("{topic}: message dropped: {e:?}"),
        }
    }
}

fn tap_msg<T: serde::Serialize + RosType>(tap: &dyn Tap, topic: &str, m: &T, log_ns: i64, pub_ns: i64) {
    if tap.enabled() {
        tap.tap(topic, T::TYPE_NAME, &cdr_bytes(m), log_ns, pub_ns);
    }
}

struct Pubs {
    heights: (Publisher<InterfaceHeights>, String),
    loads: (Publisher<WrenchStamped>, String),
    cloud: (Publisher<PointCloud2>, String),
    diag: (Publisher<DiagnosticArray>, String),
}

impl Pubs {
    fn run(self, stop: &AtomicBool, ring: &Ring<Out>, tap: &dyn Tap) {
        fn send<M: Message + RosType>(p: &(Publisher<M>, String), m: M, stamp: &Time, tap: &dyn Tap) {
            tap_msg(tap, &p.1, &m, wall_ns(), stamp.to_nanos());
            if p.0.publish(m).is_err() {
                // a reliable reader that did not acknowledge in time: this sample is dropped
                tracing::debug!("publish on {} timed out", p.1);
            }
        }
        loop {
            let batch = ring.wait_drain(Duration::from_millis(50));
            for o in batch {
                match o {
                    Out::Heights(m) => {
                        let s = m.header.stamp;
                        send(&self.heights, m, &s, tap)
                    }
                    Out::Loads(m) => {
                        let s = m.header.stamp;
                        send(&self.loads, m, &s, tap)
                    }
                    Out::Cloud(m) => {
                        let s = m.header.stamp;
                        send(&self.cloud, m, &s, tap)
                    }
                    Out::Diag(m) => {
                        let s = m.header.stamp;
                        send(&self.diag, m, &s, tap)
                    }
                }
            }
            if stop.load(Ordering::Relaxed) {
                break;
            }
        }
    }
}

// ------------------------------------------------------------------------------------------
// parameter services

type Srv<Q, R> = Server<Q, R>;

struct ParamServices {
    get: Srv<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Srv<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Srv<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomic: Srv<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    list: Srv<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    describe: Srv<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
}

fn to_raw(v: &Value, ty: PType) -> raw::ParameterValue {
    let mut r = raw::ParameterValue {
        ptype: ty as u8,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: vec![],
        bool_array: vec![],
        int_array: vec![],
        double_array: vec![],
        string_array: vec![],
    };
    let seq = || v.as_sequence().cloned().unwrap_or_default();
    match ty {
        PType::Bool => r.boolean_value = v.as_bool().unwrap_or(false),
        PType::Integer => r.int_value = v.as_i64().unwrap_or(0),
        PType::Double => r.double_value = v.as_f64().unwrap_or(f64::NAN),
        PType::String => r.string_value = v.as_str().unwrap_or("").to_string(),
        PType::BoolArray => r.bool_array = seq().iter().filter_map(|x| x.as_bool()).collect(),
        PType::IntegerArray => r.int_array = seq().iter().filter_map(|x| x.as_i64()).collect(),
        PType::DoubleArray => r.double_array = seq().iter().filter_map(|x| x.as_f64()).collect(),
        PType::StringArray => r.string_array = seq().iter().filter_map(|x| x.as_str().map(str::to_string)).collect(),
    }
    r
}

fn from_raw(r: &raw::ParameterValue) -> Result<Value, String> {
    use raw::ParameterType as T;
    Ok(match r.ptype {
        T::BOOL => Value::from(r.boolean_value),
        T::INTEGER => Value::from(r.int_value),
        T::DOUBLE => Value::from(r.double_value),
        T::STRING => Value::from(r.string_value.clone()),
        T::BOOL_ARRAY => Value::Sequence(r.bool_array.iter().map(|b| Value::from(*b)).collect()),
        T::INTEGER_ARRAY => Value::Sequence(r.int_array.iter().map(|b| Value::from(*b)).collect()),
        T::DOUBLE_ARRAY => Value::Sequence(r.double_array.iter().map(|b| Value::from(*b)).collect()),
        T::STRING_ARRAY => Value::Sequence(r.string_array.iter().map(|b| Value::from(b.clone())).collect()),
        T::NOT_SET => return Err("parameters cannot be undeclared (NOT_SET)".into()),
        t => return Err(format!("parameter type {t} is not supported")),
    })
}

fn set_result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

impl ParamServices {
    fn new(node: &mut Node, fqn: &str) -> Result<Self, String> {
        let qos = reliable_qos(10);
        macro_rules! srv {
            ($name:expr, $ty:expr) => {
                node.create_server(
                    ServiceMapping::Enhanced,
                    &Name::new(fqn, $name).map_err(|e| format!("service {fqn}/{}: {e:?}", $name))?,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| format!("service {fqn}/{}: {e:?}", $name))?
            };
        }
        Ok(Self {
            get: srv!("get_parameters", "GetParameters"),
            types: srv!("get_parameter_types", "GetParameterTypes"),
            set: srv!("set_parameters", "SetParameters"),
            set_atomic: srv!("set_parameters_atomically", "SetParametersAtomically"),
            list: srv!("list_parameters", "ListParameters"),
            describe: srv!("describe_parameters", "DescribeParameters"),
        })
    }

    /// Answers pending requests; true if there were any.
    fn poll(&self, params: &mut ParamSet, live: &Mutex<Option<(Config, NodeParams)>>) -> bool {
        let mut busy = false;
        let reply = |r: Result<(), ros2_client::ros2::WriteError<()>>| {
            if let Err(e) = r {
                warn!("parameter service reply: {e:?}");
            }
        };
        while let Ok(Some((id, req))) = self.get.receive_request() {
            busy = true;
            let values = req
                .names
                .iter()
                .map(|n| match (params.values.get(n), params.decls.get(n)) {
                    (Some(v), Some(d)) => to_raw(v, d.ty),
                    _ => ros2_client::ParameterValue::NotSet.into(),
                })
                .collect();
            reply(self.get.send_response(id, rcl::GetParametersResponse { values }));
        }
        while let Ok(Some((id, req))) = self.types.receive_request() {
            busy = true;
            let values = req
                .names
                .iter()
                .map(|n| params.decls.get(n).map(|d| d.ty as u8).unwrap_or(0))
                .collect();
            reply(self.types.send_response(id, rcl::GetParameterTypesResponse { values }));
        }
        while let Ok(Some((id, req))) = self.list.receive_request() {
            busy = true;
            let (names, prefixes) = params.list(&req.prefixes, req.depth);
            reply(self.list.send_response(
                id,
                rcl::ListParametersResponse {
                    result: rcl::ListParametersResult { names, prefixes },
                },
            ));
        }
        while let Ok(Some((id, req))) = self.describe.receive_request() {
            busy = true;
            let values = req
                .names
                .iter()
                .map(|n| match params.decls.get(n) {
                    Some(d) => raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: d.ty as u8,
                        description: d.description.clone(),
                        additional_constraints: if d.live {
                            "may change while the node runs".into()
                        } else {
                            "structural: set at start (parameter file or -p), refused at run time".into()
                        },
                        read_only: !d.live,
                        dynamic_typing: false,
                        floating_point_range: vec![],
                        integer_range: vec![],
                    },
                    None => raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: 0,
                        description: "not declared by this node".into(),
                        additional_constraints: String::new(),
                        read_only: true,
                        dynamic_typing: false,
                        floating_point_range: vec![],
                        integer_range: vec![],
                    },
                })
                .collect();
            reply(
                self.describe
                    .send_response(id, rcl::DescribeParametersResponse { values }),
            );
        }
        let mut apply = |changes: Vec<(String, Value)>| -> Result<(), String> {
            let (values, cfg, np) = params.try_set(&changes)?;
            params.values = values;
            for (k, _) in &changes {
                info!(
                    "parameter {k} set to {}",
                    serde_yaml_ng::to_string(&params.values[k]).unwrap_or_default().trim()
                );
            }
            *live.lock().unwrap_or_else(|e| e.into_inner()) = Some((cfg, np));
            Ok(())
        };
        while let Ok(Some((id, req))) = self.set.receive_request() {
            busy = true;
            let results = req
                .parameter
                .iter()
                .map(|p| {
                    let r = from_raw(&p.value).and_then(|v| apply(vec![(p.name.clone(), v)]));
                    if let Err(e) = &r {
                        warn!("set {} refused: {e}", p.name);
                    }
                    set_result(r)
                })
                .collect();
            reply(self.set.send_response(id, rcl::SetParametersResponse { results }));
        }
        while let Ok(Some((id, req))) = self.set_atomic.receive_request() {
            busy = true;
            let changes: Result<Vec<(String, Value)>, String> = req
                .parameter
                .iter()
                .map(|p| from_raw(&p.value).map(|v| (p.name.clone(), v)))
                .collect();
            let r = changes.and_then(&mut apply);
            if let Err(e) = &r {
                warn!("atomic set refused: {e}");
            }
            reply(
                self.set_atomic
                    .send_response(id, rcl::SetParametersAtomicallyResponse { result: set_result(r) }),
            );
        }
        busy
    }
}

// ------------------------------------------------------------------------------------------
// solver thread

/// A case at rest in equilibrium with body force `kin` (the interfaces normal to g − a_O).
pub fn rest_case(cfg: &Config, kin: &Kinematics, keep_initial: bool) -> Result<Case, String> {
    let mut c = cfg.clone();
    let f = [kin.g[0] - kin.a_o[0], kin.g[1] - kin.a_o[1]];
    let tilt = if f[1] < 0.0 {
        f[0].atan2(-f[1]).to_degrees().clamp(-45.0, 45.0)
    } else {
        0.0
    };
    c.motion = MotionConfig {
        gravity: cfg.motion.gravity,
        tilt_deg: tilt,
        ..Default::default()
    };
    if !keep_initial {
        c.initial.mode = 0;
        c.initial.amplitude = 0.0;
    }
    Case::new(&c)
}

#[derive(Default)]
struct Window {
    wall0: Option<Instant>,
    sim0: f64,
    steps: usize,
    step_wall: f64,
    step_wall_max: f64,
    ppe_iter: usize,
    ppe_res_max: f64,
    ppe_unconverged: usize,
    clamped: usize,
    collisions: usize,
    rejected: usize,
    clamped_inputs: usize,
    resets: usize,
    divergences: usize,
    /// (shape, first text, count)
    reasons: Vec<(String, String, usize)>,
}

impl Window {
    fn reason(&mut self, r: &str) {
        // "pose at t=12.3: ..." -> "pose: ..."; reasons that differ only in numbers share an
        // entry (the first text is shown), so one noisy reason cannot crowd out the others
        let text = match r.split_once(": ") {
            Some((head, tail))
                if head.starts_with("pose at") || head.starts_with("twist at") || head.starts_with("imu at") =>
            {
                format!("{}: {}", head.split(" at").next().unwrap_or(head), tail)
            }
            _ => r.to_string(),
        };
        let shape: String = text.chars().filter(|c| !c.is_ascii_digit() && *c != '.').collect();
        if let Some(e) = self.reasons.iter_mut().find(|(k, _, _)| *k == shape) {
            e.2 += 1;
        } else if self.reasons.len() < 16 {
            self.reasons.push((shape, text, 1));
        }
    }
}

enum Drive {
    Platform(Box<PlatformMotion>),
    Prescribed(Box<dyn Motion>),
}

struct SolverLoop {
    cfg: Config,
    np: NodeParams,
    case: Option<Case>,
    meter: Option<LoadMeter>,
    drive: Drive,
    /// stamp (s, relative to `base_ns`) of solver time 0
    t0: f64,
    base_ns: Arc<Mutex<Option<i64>>>,
    clock: Option<f64>,
    wall_start: Instant,
    next_out: f64,
    next_cloud: f64,
    last_input_wall: Option<Instant>,
    holding_warned: bool,
    win: Window,
    total_resets: usize,
    total_divergences: usize,
    last_ppe: (usize, f64),
    input_topic: String,
    tap: Arc<dyn Tap>,
}

impl SolverLoop {
    fn new(
        cfg: Config,
        np: NodeParams,
        input_topic: String,
        base_ns: Arc<Mutex<Option<i64>>>,
        tap: Arc<dyn Tap>,
    ) -> Self {
        let drive = if np.input.source == "prescribed" {
            Drive::Prescribed(motion::from_config(&cfg.motion).expect("checked at start"))
        } else {
            Drive::Platform(Box::new(PlatformMotion::new(platform_config(&cfg, &np))))
        };
        let mut s = Self {
            case: None,
            meter: None,
            drive,
            t0: 0.0,
            base_ns,
            clock: None,
            wall_start: Instant::now(),
            next_out: 0.0,
            next_cloud: 0.0,
            last_input_wall: None,
            holding_warned: false,
            win: Window::default(),
            total_resets: 0,
            total_divergences: 0,
            last_ppe: (0, 0.0),
            input_topic,
            tap,
            cfg,
            np,
        };
        if let Drive::Prescribed(_) = s.drive {
            if !s.np.use_sim_time {
                // the wall clock drives prescribed motion: stamps count from now
                let mut b = s.base_ns.lock().unwrap_or_else(|e| e.into_inner());
                b.get_or_insert(wall_ns());
                drop(b);
                s.start_case(0.0, None, true);
            }
        }
        s
    }

    fn start_case(&mut self, t_solver: f64, kin: Option<Kinematics>, keep_initial: bool) {
        let built = match (&self.drive, kin) {
            (Drive::Prescribed(_), None) if keep_initial => Case::new(&self.cfg),
            (_, Some(k)) => rest_case(&self.cfg, &k, keep_initial),
            (Drive::Prescribed(m), None) => rest_case(&self.cfg, &m.kinematics(t_solver), false),
            (Drive::Platform(_), None) => rest_case(
                &self.cfg,
                &Kinematics {
                    g: [0.0, -self.cfg.motion.gravity],
                    ..Default::default()
                },
                keep_initial,
            ),
        };
        match built {
            Ok(mut c) => {
                c.solver.t = t_solver;
                self.meter = Some(LoadMeter::new(&c.solver));
                self.case = Some(c);
                // a reset on the same time line (divergence) keeps the output grid
                let out_dt = 1.0 / self.cfg.run.output_rate;
                if !(self.next_out > t_solver && self.next_out <= t_solver + out_dt + 1e-9) {
                    self.next_out = t_solver + out_dt;
                }
                self.next_cloud = t_solver;
            }
            Err(e) => error!("cannot build the case: {e}"),
        }
    }

    /// Solver time the solver may advance to now (never past the newest input), if any.
    fn target(&self) -> Option<f64> {
        match &self.drive {
            Drive::Platform(pm) => pm.newest_time().map(|t| t - self.t0),
            Drive::Prescribed(_) => {
                if self.np.use_sim_time {
                    self.clock.map(|c| c - self.t0)
                } else {
                    Some(self.wall_start.elapsed().as_secs_f64())
                }
            }
        }
    }

    fn kinematics(&self, t: f64) -> Kinematics {
        match &self.drive {
            Drive::Platform(pm) => pm.kinematics_at(self.t0 + t),
            Drive::Prescribed(m) => m.kinematics(t),
        }
    }

    fn stamp(&self, t: f64) -> Time {
        let base = self.base_ns.lock().unwrap_or_else(|e| e.into_inner()).unwrap_or(0);
        Time::from_nanos(base + ((self.t0 + t) * 1e9).round() as i64)
    }

    fn handle_input(&mut self, msgs: Vec<In>) {
        for m in msgs {
            match m {
                In::Clock(c) => {
                    if self.clock.is_some_and(|old| c < old - 1.0) {
                        warn!(
                            "/clock jumped back by {:.3} s: solver reset to rest",
                            self.clock.unwrap_or(c) - c
                        );
                        self.win.reason("/clock jumped back: solver reset to rest");
                        self.win.resets += 1;
                        self.case = None;
                    }
                    self.clock = Some(c);
                    self.last_input_wall = Some(Instant::now());
                    if self.case.is_none() {
                        if let Drive::Prescribed(_) = self.drive {
                            self.t0 = c;
                            self.start_case(0.0, None, true);
                        }
                    }
                }
                In::Sample(s) => {
                    let Drive::Platform(pm) = &mut self.drive else { continue };
                    let events = pm.push(s);
                    self.last_input_wall = Some(Instant::now());
                    let mut reset = false;
                    for e in &events {
                        warn!("input: {}", e.reason());
                        self.win.reason(e.reason());
                        match e {
                            Event::Rejected(_) => self.win.rejected += 1,
                            Event::Clamped(_) => self.win.clamped_inputs += 1,
                            Event::Reset(_) => {
                                self.win.resets += 1;
                                reset = true
                            }
                        }
                    }
                    let newest = pm.newest_time();
                    // with an IMU the first case waits for a pose paired with it, so it starts in
                    // equilibrium with the measured acceleration
                    let ready = !self.np.input.use_imu || pm.imu_used > 0 || self.case.is_some();
                    if let (Some(tn), true) = (newest, ready) {
                        if reset || self.case.is_none() {
                            // (re)start at rest, in equilibrium with the newest sample
                            let kin = pm.kinematics_at(tn);
                            let first = self.case.is_none() && self.total_resets == 0 && !reset;
                            if reset {
                                self.total_resets += 1;
                            }
                            self.t0 = tn;
                            self.start_case(0.0, Some(kin), first);
                            if first {
                                info!("first platform sample: solver starts at rest");
                            }
                        }
                    }
                }
            }
        }
    }

    fn apply_live(&mut self, cfg: Config, np: NodeParams) {
        if let Drive::Platform(pm) = &mut self.drive {
            pm.set_filter(
                np.input.filter_cutoff,
                np.input.max_linear_acceleration,
                np.input.max_angular_acceleration,
            );
        }
        if let Some(c) = &self.case {
            if cfg.run.output_rate != self.cfg.run.output_rate {
                self.next_out = c.solver.t + 1.0 / cfg.run.output_rate;
            }
        }
        self.cfg.run = cfg.run;
        self.cfg.probes = cfg.probes;
        self.np = np;
    }

    fn run(
        mut self,
        stop: &AtomicBool,
        in_ring: &Ring<In>,
        out: &Ring<Out>,
        live: &Mutex<Option<(Config, NodeParams)>>,
    ) {
        let mut next_diag = Instant::now() + Duration::from_secs_f64(1.0 / self.np.output.diagnostics_rate);
        self.win.wall0 = Some(Instant::now());
        while !stop.load(Ordering::Relaxed) {
            if let Some((c, n)) = live.lock().unwrap_or_else(|e| e.into_inner()).take() {
                self.apply_live(c, n);
            }
            let msgs = in_ring.drain();
            self.handle_input(msgs);
            let can_step = match (&self.case, self.target()) {
                (Some(c), Some(target)) => {
                    let dt = c.next_dt().min(self.next_out - c.solver.t).max(1e-9);
                    (c.solver.t + dt <= target + 1e-9).then_some(dt)
                }
                _ => None,
            };
            if let Some(dt) = can_step {
                self.step(dt, out);
            } else {
                self.check_hold();
                let wait = in_ring.wait_drain(Duration::from_micros(500));
                self.handle_input(wait);
            }
            if Instant::now() >= next_diag {
                out.push(Out::Diag(self.diagnostics(in_ring.dropped(), out.dropped())));
                next_diag = Instant::now() + Duration::from_secs_f64(1.0 / self.np.output.diagnostics_rate);
            }
        }
    }

    fn check_hold(&mut self) {
        let Drive::Platform(_) = self.drive else { return };
        let idle = self.last_input_wall.map(|t| t.elapsed().as_secs_f64());
        match idle {
            Some(s) if s > self.np.input.timeout => {
                if !self.holding_warned {
                    let t = self.case.as_ref().map(|c| c.solver.t).unwrap_or(0.0);
                    warn!(
                        "no platform input for {s:.1} s on {}: solver holds at t = {t:.3} s",
                        self.input_topic
                    );
                    self.holding_warned = true;
                }
            }
            _ => self.holding_warned = false,
        }
    }

    fn step(&mut self, dt: f64, out: &Ring<Out>) {
        let t = self.case.as_ref().map(|c| c.solver.t).unwrap_or(0.0);
        let kin = self.kinematics(t);
        let w0 = Instant::now();
        let (Some(case), Some(meter)) = (self.case.as_mut(), self.meter.as_mut()) else {
            return;
        };
        let st = case.solver.step(&kin, dt);
        let wall = w0.elapsed().as_secs_f64();
        self.win.steps += 1;
        self.win.step_wall += wall;
        self.win.step_wall_max = self.win.step_wall_max.max(wall);
        self.win.ppe_iter += st.ppe.iterations;
        self.win.ppe_res_max = self.win.ppe_res_max.max(st.ppe.residual);
        self.win.ppe_unconverged += (!st.ppe.converged) as usize;
        self.win.clamped += st.clamped;
        self.win.collisions += st.collisions;
        self.last_ppe = (st.ppe.iterations, st.ppe.residual);
        meter.add(&st);
        let t_new = case.solver.t;
        let vmax = self.np.output.max_particle_speed;
        let too_fast = vmax > 0.0 && case.solver.max_speed() > vmax;
        if st.diverged || too_fast {
            warn!(
                "solver diverged at t = {t_new:.3} s ({}): reset to rest (README \"What still fails\")",
                if st.diverged {
                    "solver guard".to_string()
                } else {
                    format!("a particle faster than output.max_particle_speed {vmax} m/s")
                }
            );
            self.win.divergences += 1;
            self.total_divergences += 1;
            self.win.reason("solver diverged: reset to rest");
            self.start_case(t_new, Some(kin), false);
            return;
        }
        if t_new >= self.next_out - 1e-9 {
            let stamp = self.stamp(t_new);
            let frame = self.np.frames.tank.clone();
            let case = self.case.as_ref().expect("present");
            let mut probes = vec![];
            for (name, &x) in self.cfg.probes.names.iter().zip(&self.cfg.probes.x) {
                let e = probe::elevations(&case.solver, x);
                probes.push(ProbeHeights {
                    name: name.clone(),
                    x,
                    interfaces: case.interface_names.clone(),
                    elevation: e.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
                    found: e.iter().map(|v| v.is_some()).collect(),
                    rest_level: case.rest_levels.clone(),
                });
            }
            out.push(Out::Heights(InterfaceHeights {
                header: Header {
                    stamp,
                    frame_id: frame.clone(),
                },
                probes,
            }));
            let b = case.cfg.tank.breadth;
            if let Some(l) = self.meter.as_mut().and_then(|m| m.take(&case.solver)) {
                if l.iter().all(|v| v.is_finite()) {
                    out.push(Out::Loads(WrenchStamped {
                        header: Header {
                            stamp,
                            frame_id: frame.clone(),
                        },
                        wrench: Wrench {
                            force: Vector3 {
                                x: l[0] * b,
                                y: 0.0,
                                z: l[1] * b,
                            },
                            torque: Vector3 {
                                x: 0.0,
                                y: l[2] * b,
                                z: 0.0,
                            },
                        },
                    }));
                }
            }
            let t_abs = self.t0 + t_new;
            if let Drive::Platform(pm) = &mut self.drive {
                pm.prune_before(t_abs - 1.0);
            }
            self.next_out += 1.0 / self.cfg.run.output_rate;
            if self.next_out <= t_new {
                self.next_out = t_new + 1.0 / self.cfg.run.output_rate;
            }
            if self.np.output.cloud_rate > 0.0 && t_new >= self.next_cloud {
                out.push(Out::Cloud(cloud(case, stamp, &frame)));
                self.next_cloud = t_new + 1.0 / self.np.output.cloud_rate;
            }
        }
    }

    fn diagnostics(&mut self, in_dropped: u64, out_dropped: u64) -> DiagnosticArray {
        let w = std::mem::take(&mut self.win);
        let wall = w.wall0.map(|t| t.elapsed().as_secs_f64()).unwrap_or(1.0).max(1e-9);
        let sim_now = self.case.as_ref().map(|c| c.solver.t).unwrap_or(0.0);
        let sim_adv = if w.resets > 0 { f64::NAN } else { sim_now - w.sim0 };
        let rtf = sim_adv / wall;
        let lag = match (self.case.as_ref(), self.target()) {
            (Some(c), Some(tg)) => (tg - c.solver.t).max(0.0),
            _ => 0.0,
        };
        self.win.wall0 = Some(Instant::now());
        self.win.sim0 = sim_now;
        let kv = |k: &str, v: String| KeyValue {
            key: k.into(),
            value: v,
        };
        let n = self.case.as_ref().map(|c| c.solver.particles.len()).unwrap_or(0);
        let steps = w.steps.max(1) as f64;
        let behind = lag > 0.5;
        let mut solver_msg = String::new();
        if self.case.is_none() {
            solver_msg = format!(
                "waiting for input on {}",
                if self.input_topic.is_empty() {
                    "/clock"
                } else {
                    &self.input_topic
                }
            );
        } else if w.divergences > 0 {
            solver_msg = format!("solver diverged {} time(s): reset to rest", w.divergences);
        } else if behind {
            solver_msg = format!("cannot keep up: real-time factor {rtf:.2}, lag {lag:.2} s");
        } else {
            solver_msg.push_str("running");
        }
        let solver_level = if self.case.is_none() || w.divergences > 0 || behind {
            DiagnosticStatus::WARN
        } else {
            DiagnosticStatus::OK
        };
        let solver = DiagnosticStatus {
            level: solver_level,
            name: "slosh_node: solver".into(),
            message: solver_msg,
            hardware_id: "slosh".into(),
            values: vec![
                kv("real_time_factor", format!("{rtf:.4}")),
                kv("lag_s", format!("{lag:.4}")),
                kv("sim_time_s", format!("{sim_now:.4}")),
                kv("steps", w.steps.to_string()),
                kv("step_time_mean_ms", format!("{:.3}", 1e3 * w.step_wall / steps)),
                kv("step_time_max_ms", format!("{:.3}", 1e3 * w.step_wall_max)),
                kv("ppe_iterations_mean", format!("{:.1}", w.ppe_iter as f64 / steps)),
                kv("ppe_residual_max", format!("{:.3e}", w.ppe_res_max)),
                kv("ppe_unconverged_steps", w.ppe_unconverged.to_string()),
                kv("particles", n.to_string()),
                kv("clamped_particles", w.clamped.to_string()),
                kv("collisions", w.collisions.to_string()),
                kv("divergence_resets", w.divergences.to_string()),
                kv("divergence_resets_total", self.total_divergences.to_string()),
            ],
        };
        let idle = self.last_input_wall.map(|t| t.elapsed().as_secs_f64());
        let stale = match &self.drive {
            Drive::Platform(_) => idle.is_none_or(|s| s > self.np.input.timeout),
            Drive::Prescribed(_) => self.np.use_sim_time && idle.is_none_or(|s| s > self.np.input.timeout),
        };
        let mut reasons: Vec<String> = w.reasons.iter().map(|(_, r, c)| format!("{r} (x{c})")).collect();
        if stale {
            reasons.insert(
                0,
                match idle {
                    Some(s) => format!("no input for {s:.1} s: solver holds"),
                    None => "no input received yet".into(),
                },
            );
        }
        let (oop, accepted, imu_used) = match &self.drive {
            Drive::Platform(pm) => (
                pm.out_of_plane_at(pm.newest_time().unwrap_or(0.0)),
                pm.accepted,
                pm.imu_used,
            ),
            Drive::Prescribed(_) => (Default::default(), 0, 0),
        };
        let input = DiagnosticStatus {
            level: if reasons.is_empty() {
                DiagnosticStatus::OK
            } else {
                DiagnosticStatus::WARN
            },
            name: "slosh_node: input".into(),
            message: if reasons.is_empty() {
                "ok".into()
            } else {
                reasons.join("; ")
            },
            hardware_id: "slosh".into(),
            values: vec![
                kv("source", self.np.input.source.clone()),
                kv("samples_accepted_total", accepted.to_string()),
                kv("samples_with_imu_total", imu_used.to_string()),
                kv("rejected", w.rejected.to_string()),
                kv("clamped", w.clamped_inputs.to_string()),
                kv("resets", w.resets.to_string()),
                kv(
                    "input_age_s",
                    idle.map(|s| format!("{s:.3}")).unwrap_or_else(|| "inf".into()),
                ),
                kv("out_of_plane_gravity_m_s2", format!("{:.4}", oop.gravity)),
                kv("out_of_plane_acceleration_m_s2", format!("{:.4}", oop.acceleration)),
                kv("out_of_plane_omega_rad_s", format!("{:.4}", oop.omega)),
                kv("out_of_plane_alpha_rad_s2", format!("{:.4}", oop.alpha)),
                kv("input_queue_dropped_total", in_dropped.to_string()),
                kv("output_queue_dropped_total", out_dropped.to_string()),
            ],
        };
        let stamp = if self.np.use_sim_time {
            self.clock.map(|c| self.stamp(c - self.t0)).unwrap_or_default()
        } else {
            Time::from_nanos(wall_ns())
        };
        let mut status = vec![solver, input];
        if let Some(ts) = self.tap.status() {
            status.push(DiagnosticStatus {
                level: if ts.warning.is_some() {
                    DiagnosticStatus::WARN
                } else {
                    DiagnosticStatus::OK
                },
                name: "slosh_node: recording".into(),
                message: ts.warning.unwrap_or_else(|| "recording".into()),
                hardware_id: "slosh".into(),
                values: ts.values.into_iter().map(|(k, v)| kv(&k, v)).collect(),
            });
        }
        DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status,
        }
    }
}

fn platform_config(cfg: &Config, np: &NodeParams) -> PlatformConfig {
    PlatformConfig {
        mount_xyz: np.mount_xyz(),
        mount_rpy: np.mount_rpy(),
        gravity: cfg.motion.gravity,
        cutoff_hz: np.input.filter_cutoff,
        twist_in_body: np.input.twist_in_body,
        twist_tolerance: np.input.twist_tolerance,
        max_linear_acceleration: np.input.max_linear_acceleration,
        max_angular_acceleration: np.input.max_angular_acceleration,
        max_gap: np.input.max_gap,
        restart_threshold: np.input.restart_threshold,
        max_samples: 200_000,
    }
}

/// Particles as x, y = 0, z, phase, pressure (float32 each).
fn cloud(case: &Case, stamp: Time, frame: &str) -> PointCloud2 {
    let p = &case.solver.particles;
    let n = p.len();
    let mut data = Vec::with_capacity(n * 20);
    for i in 0..n {
        for v in [p.x[i] as f32, 0.0, p.z[i] as f32, p.phase[i] as f32, p.p[i] as f32] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let field = |name: &str, offset: u32| PointField {
        name: name.into(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    PointCloud2 {
        header: Header {
            stamp,
            frame_id: frame.into(),
        },
        height: 1,
        width: n as u32,
        fields: vec![
            field("x", 0),
            field("y", 4),
            field("z", 8),
            field("phase", 12),
            field("pressure", 16),
        ],
        is_bigendian: false,
        point_step: 20,
        row_step: 20 * n as u32,
        data,
        is_dense: true,
    }
}

#[cfg(test)]
mod pairing_tests {
    use super::*;

    fn pose(t: f64) -> (i64, Sample) {
        (
            (t * 1e9) as i64,
            Sample::Pose {
                t,
                p: [0.0; 3],
                q: [0.0, 0.0, 0.0, 1.0],
            },
        )
    }
    fn twist(t: f64) -> (i64, Sample) {
        (
            (t * 1e9) as i64,
            Sample::Twist {
                t,
                v: [0.0; 3],
                w: [0.0; 3],
            },
        )
    }
    fn kinds(v: &[Sample]) -> String {
        v.iter()
            .map(|s| match s {
                Sample::Pose { t, .. } => format!("p{t}"),
                Sample::Twist { t, .. } => format!("t{t}"),
                _ => "?".into(),
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    #[test]
    fn a_pose_waits_for_the_twist_of_its_stamp_whatever_the_arrival_order() {
        // arrival: pose 1 alone, then twist 1, twist 2 and pose 2 together, then pose 3, twist 3
        let mut a = Pairing::default();
        let mut out = vec![];
        a.feed(vec![], vec![pose(1.0)], &mut |s| out.push(s));
        assert!(out.is_empty());
        a.feed(vec![twist(1.0), twist(2.0)], vec![pose(2.0)], &mut |s| out.push(s));
        a.feed(vec![], vec![pose(3.0)], &mut |s| out.push(s));
        a.feed(vec![twist(3.0)], vec![], &mut |s| out.push(s));
        assert_eq!(kinds(&out), "t1 p1 t2 p2 t3 p3");
        // the same samples arriving one by one in stamp order give the same sequence
        let mut b = Pairing::default();
        let mut out2 = vec![];
        for k in 1..=3 {
            let t = k as f64;
            b.feed(vec![twist(t)], vec![], &mut |s| out2.push(s));
            b.feed(vec![], vec![pose(t)], &mut |s| out2.push(s));
        }
        assert_eq!(kinds(&out2), kinds(&out));
    }

    #[test]
    fn a_stamp_going_back_keeps_its_place() {
        let mut a = Pairing::default();
        let mut out = vec![];
        a.feed(
            vec![twist(1.0), twist(2.0)],
            vec![pose(1.0), pose(2.0), pose(1.5)],
            &mut |s| out.push(s),
        );
        assert_eq!(kinds(&out), "t1 p1 t2 p2 p1.5");
    }
}
