//! The node's setup and wiring: arguments and parameters, the DDS participant, the endpoints,
//! the threads and the queues between them, the I/O loop and the shutdown sequence. The work
//! of each thread is in its own file (ARCHITECTURE.md, "The node's threads and queues").

use super::args::RosArgs;
use super::inputs::{In, Inputs};
use super::linear::{LinearLoop, LinearPubs};
use super::out_pub::SharedNode;
use super::outputs::{self, Out, Pubs};
use super::param_services::ParamServices;
use super::params::{NodeParams, ParamSet};
use super::qos::tf_static_qos;
use super::rosout::{self, Rosout};
use super::solver_loop::{Live, SolverLoop};
use super::{tap_msg, wall_ns, Ring, Tap, TimeBase};
use crate::case::Case;
use crate::config::Config;
use crate::msgs::*;
use ros2_client::{Context, Message, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};
use rustdds::Topic;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{error, info, warn};

pub use super::qos::record_qos;
pub use super::solver_loop::rest_case;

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
                  [-r from:=to]... [--log-level debug|info|warn|error] [--print-params]
--print-params prints the resolved parameters as a ros2 param dump-style file (readable by
--params-file) and exits without starting the node.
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
    pub const LINEAR_HEIGHTS: &str = "linear/interface_heights";
    pub const LINEAR_LOADS: &str = "linear/loads";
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

/// The DDS topic of message type `M` on the absolute name `name`, declared to the tap (which
/// records the node's own endpoint QoS) before any message passes.
pub(crate) fn topic<M: Message + RosType>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
    tap: &dyn Tap,
) -> Result<Topic, String> {
    let (pkg, ty) = M::package_and_type();
    let t = node
        .create_topic(&parse_name(name)?, MessageTypeName::new(pkg, ty), qos)
        .map_err(|e| format!("topic {name}: {e:?}"))?;
    tap.declare(name, M::TYPE_NAME, &record_qos(qos));
    Ok(t)
}

/// Topic names resolved as rcl does: `-r` remaps first, then relative names into the namespace.
struct Topics {
    ns: String,
    args: RosArgs,
}
impl Topics {
    fn resolve(&self, name: &str) -> String {
        absolute(&self.args.remap(name, &self.ns), &self.ns)
    }
}

/// Log to stderr at `--log-level` (or `RUST_LOG`, default info), with the DDS crates quieter:
/// their info lines are discovery chatter; slosh's own lines also go to `/rosout` (the queue
/// returned, for the `rosout` thread; `None` if a logger was already installed).
fn logging(level: Option<&str>) -> Option<(Receiver<rosout::Line>, Arc<AtomicU64>)> {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let filter = match level {
        Some(l) => tracing_subscriber::EnvFilter::new(format!("{l},rustdds=error,ros2_client=warn")),
        None => tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,rustdds=error,ros2_client=warn")),
    };
    let (layer, rx, dropped) = rosout::layer();
    tracing_subscriber::registry()
        .with(filter)
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .with(layer)
        .try_init()
        .ok()
        .map(|_| (rx, dropped))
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
    let log_queue = logging(args.log_level.as_deref());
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
    if args.print_params {
        // the fully qualified name, as `ros2 param dump` writes it
        let fq = if ns == "/" {
            format!("/{node_name}")
        } else {
            format!("{ns}/{node_name}")
        };
        print!("{}", params.to_yaml(&fq));
        return Ok(());
    }
    // build the case and the linear model first: a bad configuration fails before any DDS
    // traffic
    Case::new(&cfg).map_err(config_error)?;
    let base = Arc::new(TimeBase::default());
    let linear = LinearLoop::new(cfg.clone(), np.clone(), base.clone()).map_err(config_error)?;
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
            NodeOptions::new().enable_rosout(false).start_parameter_services(false),
        )
        .map_err(|e| format!("node: {e:?}"))?;
    let fqn = node.fully_qualified_name();
    // /rosout first: its thread publishes the lines queued since start-up
    let log_stop = Arc::new(AtomicBool::new(false));
    let rosout_thread = match log_queue {
        Some((rx, dropped)) => {
            let r = Rosout::advertise(&mut node, &ctx.get_rosout_topic(), &fqn, dropped)?;
            let stop = log_stop.clone();
            Some(
                std::thread::Builder::new()
                    .name("rosout".into())
                    .spawn(move || r.run(&stop, &rx))
                    .map_err(|e| e.to_string())?,
            )
        }
        None => None,
    };
    info!(
        "{fqn}: domain {domain}{}, input {}, dx {} m, {} layers",
        if localhost { " (loopback only)" } else { "" },
        np.input.source,
        cfg.solver.dx,
        cfg.layers.density.len()
    );
    let topics = Topics { ns: ns.clone(), args };
    let resolve = |name: &str| topics.resolve(name);

    // ---- subscriptions, publishers, parameter services (our own: ros2-client's describe has
    // no descriptions)
    let mut inputs = Inputs::subscribe(&mut node, &resolve, &np, &*tap)?;
    // from here the node is shared: the publisher and linear threads may create a new writer
    // for an output topic that a stuck reader holds (`out_pub::OutPub`)
    let node: SharedNode = Arc::new(Mutex::new(node));
    let pubs = Pubs::advertise(&node, &resolve, &*tap)?;
    let linear_pubs = LinearPubs::advertise(&node, &resolve, &*tap)?;
    let (tf_pub, services, spinner) = {
        let mut n = node.lock().map_err(|_| "node lock poisoned".to_string())?;
        let tf_pub = outputs::publisher::<TFMessage>(&mut n, &resolve(topics::TF_STATIC), tf_static_qos(), &*tap)?;
        let services = ParamServices::new(&mut n, &fqn, &ctx.get_parameter_events_topic())?;
        let spinner = n.spinner().map_err(|e| format!("spinner: {e:?}"))?;
        (tf_pub, services, spinner)
    };

    // ---- spinner (discovery) on its own executor thread
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = futures::executor::block_on(spinner.spin()) {
                error!("spinner stopped: {e:?}");
            }
        })
        .map_err(|e| e.to_string())?;

    // ---- static transform platform → tank
    let tf = outputs::tf_static(&np, Time::from_nanos(wall_ns()));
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
    let live: Arc<Live> = Arc::new(Mutex::new(None));
    let lin_ring: Arc<Ring<In>> = Arc::new(Ring::new(2000));
    let lin_live: Arc<Live> = Arc::new(Mutex::new(None));
    let lin_shared = linear.shared();
    let input_topic = match np.input.source.as_str() {
        "odometry" => topics.resolve(topics::ODOM),
        "pose_twist" => topics.resolve(topics::POSE),
        _ => String::new(),
    };
    let solver = {
        let (stop, in_ring, out_ring, live, base, tap) = (
            stop.clone(),
            in_ring.clone(),
            out_ring.clone(),
            live.clone(),
            base.clone(),
            tap.clone(),
        );
        let (cfg, np) = (cfg.clone(), np.clone());
        std::thread::Builder::new()
            .name("solver".into())
            .spawn(move || {
                SolverLoop::new(cfg, np, input_topic, base, tap)
                    .with_linear(lin_shared)
                    .run(&stop, &in_ring, &out_ring, &live);
            })
            .map_err(|e| e.to_string())?
    };
    let linear = {
        let (stop, lin_ring, lin_live, tap) = (stop.clone(), lin_ring.clone(), lin_live.clone(), tap.clone());
        std::thread::Builder::new()
            .name("linear".into())
            .spawn(move || linear.run(&stop, &lin_ring, &lin_live, linear_pubs, &*tap))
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
    info!("{fqn} running");
    while !term.load(Ordering::Relaxed) {
        // the linear thread takes the same input as the solver, at once
        let mut busy = inputs.poll(&*tap, &base, &mut |m| {
            in_ring.push(m);
            lin_ring.push(m);
        });
        busy |= services.poll(&mut params, &[&live, &lin_live]);
        if !busy {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
    let t_stop = Instant::now();
    info!("{fqn}: signal received, shutting down");
    stop.store(true, Ordering::Relaxed);
    in_ring.wake();
    out_ring.wake();
    lin_ring.wake();
    let _ = solver.join();
    let _ = publisher.join();
    let _ = linear.join();
    // the recorder finalises here (SPEC §7)
    shutdown_hook(&*tap);
    info!("{fqn}: stopped in {:.0} ms", t_stop.elapsed().as_secs_f64() * 1e3);
    log_stop.store(true, Ordering::Relaxed);
    if let Some(t) = rosout_thread {
        let _ = t.join();
    }
    // the DDS participant is not torn down gracefully: peers notice through its lease
    std::mem::forget(node);
    std::mem::forget(ctx);
    Ok(())
}

/// The shutdown sequence after the threads have stopped: finalise recordings.
pub fn shutdown_hook(tap: &dyn Tap) {
    tap.finish();
}
