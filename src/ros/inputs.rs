//! The I/O thread's subscriptions: one generic [`Input`] per topic, so taking a message,
//! tapping it for the recorder and turning it into solver input is written once for the five
//! message types; [`Inputs`] holds the ones the input settings use and drains them in order.

use super::node::{topic, topics};
use super::pairing::Pairing;
use super::params::NodeParams;
use super::qos::sensor_qos;
use super::{tap_msg, wall_ns, Tap, TimeBase};
use crate::motion::platform::Sample;
use crate::msgs::*;
use ros2_client::{Message, Node, Subscription};
use tracing::{info, warn};

/// What the I/O thread hands the solver thread (and the same to the linear thread).
#[derive(Clone, Copy, Debug)]
pub(crate) enum In {
    Sample(Sample),
    Clock(f64),
}

/// A subscribed message type: where its stamp is, and what the solver gets from it.
pub(crate) trait InputMsg: Message + RosType + serde::Serialize + 'static {
    /// What the message becomes: a platform sample, or a `/clock` time.
    type Value;
    /// The stamp, ns since the epoch.
    fn stamp_ns(&self) -> i64;
    /// The value, with its time `t` in seconds since the node's time base.
    fn value(&self, t: f64) -> Self::Value;
}

impl InputMsg for Imu {
    type Value = Sample;
    fn stamp_ns(&self) -> i64 {
        self.header.stamp.to_nanos()
    }
    fn value(&self, t: f64) -> Sample {
        Sample::Imu {
            t,
            f: self.linear_acceleration.arr(),
        }
    }
}

impl InputMsg for TwistStamped {
    type Value = Sample;
    fn stamp_ns(&self) -> i64 {
        self.header.stamp.to_nanos()
    }
    fn value(&self, t: f64) -> Sample {
        Sample::Twist {
            t,
            v: self.twist.linear.arr(),
            w: self.twist.angular.arr(),
        }
    }
}

impl InputMsg for PoseStamped {
    type Value = Sample;
    fn stamp_ns(&self) -> i64 {
        self.header.stamp.to_nanos()
    }
    fn value(&self, t: f64) -> Sample {
        let (p, q) = (self.pose.position, self.pose.orientation);
        Sample::Pose {
            t,
            p: [p.x, p.y, p.z],
            q: [q.x, q.y, q.z, q.w],
        }
    }
}

impl InputMsg for Odometry {
    type Value = Sample;
    fn stamp_ns(&self) -> i64 {
        self.header.stamp.to_nanos()
    }
    fn value(&self, t: f64) -> Sample {
        let (p, q) = (self.pose.pose.position, self.pose.pose.orientation);
        Sample::Odometry {
            t,
            p: [p.x, p.y, p.z],
            q: [q.x, q.y, q.z, q.w],
            v: self.twist.twist.linear.arr(),
            w: self.twist.twist.angular.arr(),
        }
    }
}

impl InputMsg for Clock {
    type Value = f64;
    fn stamp_ns(&self) -> i64 {
        self.clock.to_nanos()
    }
    fn value(&self, t: f64) -> f64 {
        t
    }
}

/// One subscription and its resolved (absolute) topic name.
pub(crate) struct Input<M: InputMsg> {
    sub: Subscription<M>,
    topic: String,
}

impl<M: InputMsg> Input<M> {
    /// Subscribes to the absolute topic `name` with the sensor QoS and declares it to the tap.
    pub(crate) fn subscribe(node: &mut Node, name: &str, tap: &dyn Tap) -> Result<Self, String> {
        let qos = sensor_qos();
        let t = topic::<M>(node, name, &qos, tap)?;
        info!("subscribing to {name} ({})", M::TYPE_NAME);
        Ok(Self {
            sub: node
                .create_subscription(&t, Some(qos))
                .map_err(|e| format!("subscription {name}: {e:?}"))?,
            topic: name.to_string(),
        })
    }

    /// Takes every waiting message: taps it (log time now, publish time its stamp) and hands
    /// `f` its stamp (ns) and value. True if any message came.
    pub(crate) fn drain(&self, tap: &dyn Tap, base: &TimeBase, f: &mut dyn FnMut(i64, M::Value)) -> bool {
        let mut busy = false;
        while let Some(m) = self.take() {
            busy = true;
            let st = m.stamp_ns();
            tap_msg(tap, &self.topic, &m, wall_ns(), st);
            f(st, m.value(base.relative(st)));
        }
        busy
    }

    /// Next message; a sample that does not decode is logged and skipped.
    fn take(&self) -> Option<M> {
        loop {
            match self.sub.take() {
                Ok(m) => return m.map(|(m, _)| m),
                Err(e) => warn!("{}: message dropped: {e:?}", self.topic),
            }
        }
    }
}

/// [`Input::drain`] of a subscription the settings may leave out.
fn drain<M: InputMsg>(i: &Option<Input<M>>, tap: &dyn Tap, base: &TimeBase, f: &mut dyn FnMut(i64, M::Value)) -> bool {
    i.as_ref().is_some_and(|i| i.drain(tap, base, f))
}

/// The node's subscriptions (each only where the input settings use it) and the pose/twist
/// pairing between them.
pub(crate) struct Inputs {
    pose: Option<Input<PoseStamped>>,
    twist: Option<Input<TwistStamped>>,
    odom: Option<Input<Odometry>>,
    imu: Option<Input<Imu>>,
    clock: Option<Input<Clock>>,
    pairing: Pairing,
}

impl Inputs {
    /// Subscribes to what `input.source`, `input.use_imu` and `use_sim_time` ask for, on the
    /// names `resolve` gives, in the order pose, twist, odometry, IMU, `/clock` (the order the
    /// recorder declares its channels).
    pub(crate) fn subscribe(
        node: &mut Node,
        resolve: &dyn Fn(&str) -> String,
        np: &NodeParams,
        tap: &dyn Tap,
    ) -> Result<Self, String> {
        let src = np.input.source.as_str();
        fn when<M: InputMsg>(
            on: bool,
            node: &mut Node,
            name: String,
            tap: &dyn Tap,
        ) -> Result<Option<Input<M>>, String> {
            on.then(|| Input::subscribe(node, &name, tap)).transpose()
        }
        Ok(Self {
            pose: when(src == "pose_twist", node, resolve(topics::POSE), tap)?,
            twist: when(src == "pose_twist", node, resolve(topics::TWIST), tap)?,
            odom: when(src == "odometry", node, resolve(topics::ODOM), tap)?,
            imu: when(src != "prescribed" && np.input.use_imu, node, resolve(topics::IMU), tap)?,
            clock: when(np.use_sim_time, node, resolve(topics::CLOCK), tap)?,
            pairing: Pairing::default(),
        })
    }

    /// One pass of the I/O loop over the subscriptions, handing `push` the solver input in
    /// order: IMU and twist before poses (a pose pairs with the samples of its stamp), then
    /// odometry and `/clock`. True if any message came.
    pub(crate) fn poll(&mut self, tap: &dyn Tap, base: &TimeBase, push: &mut dyn FnMut(In)) -> bool {
        let mut busy = drain(&self.imu, tap, base, &mut |_, s| push(In::Sample(s)));
        let mut twists = vec![];
        busy |= drain(&self.twist, tap, base, &mut |st, s| twists.push((st, s)));
        let mut poses = vec![];
        busy |= drain(&self.pose, tap, base, &mut |st, s| poses.push((st, s)));
        self.pairing.feed(twists, poses, &mut |s| push(In::Sample(s)));
        self.pairing.tick(&mut |s| push(In::Sample(s)));
        busy |= drain(&self.odom, tap, base, &mut |_, s| push(In::Sample(s)));
        busy |= drain(&self.clock, tap, base, &mut |_, t| push(In::Clock(t)));
        busy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(sec: i32, nanosec: u32) -> Header {
        Header {
            stamp: Time { sec, nanosec },
            frame_id: String::new(),
        }
    }

    #[test]
    fn each_message_type_gives_its_stamp_and_sample() {
        let base = TimeBase::default();
        // the first stamp sets the base: times are seconds after it
        let mut pose = PoseStamped {
            header: header(100, 0),
            ..Default::default()
        };
        pose.pose.position.x = 1.5;
        pose.pose.orientation = Quaternion {
            x: 0.0,
            y: 0.6,
            z: 0.0,
            w: 0.8,
        };
        assert_eq!(pose.stamp_ns(), 100_000_000_000);
        let Sample::Pose { t, p, q } = pose.value(base.relative(pose.stamp_ns())) else {
            panic!()
        };
        assert_eq!((t, p, q), (0.0, [1.5, 0.0, 0.0], [0.0, 0.6, 0.0, 0.8]));

        let mut twist = TwistStamped {
            header: header(100, 250_000_000),
            ..Default::default()
        };
        twist.twist.linear.y = 2.0;
        twist.twist.angular.z = -3.0;
        let Sample::Twist { t, v, w } = twist.value(base.relative(twist.stamp_ns())) else {
            panic!()
        };
        assert_eq!((t, v, w), (0.25, [0.0, 2.0, 0.0], [0.0, 0.0, -3.0]));

        let mut imu = Imu {
            header: header(101, 0),
            ..Default::default()
        };
        imu.linear_acceleration.z = 9.81;
        let Sample::Imu { t, f } = imu.value(base.relative(imu.stamp_ns())) else {
            panic!()
        };
        assert_eq!((t, f), (1.0, [0.0, 0.0, 9.81]));

        let mut odom = Odometry {
            header: header(99, 500_000_000),
            ..Default::default()
        };
        odom.pose.pose.position.z = -1.0;
        odom.twist.twist.linear.x = 0.5;
        odom.twist.twist.angular.y = 0.25;
        let Sample::Odometry { t, p, q, v, w } = odom.value(base.relative(odom.stamp_ns())) else {
            panic!()
        };
        assert_eq!(t, -0.5);
        assert_eq!(
            (p, q, v, w),
            (
                [0.0, 0.0, -1.0],
                [0.0, 0.0, 0.0, 1.0],
                [0.5, 0.0, 0.0],
                [0.0, 0.25, 0.0]
            )
        );

        let clock = Clock {
            clock: Time { sec: 102, nanosec: 1 },
        };
        assert_eq!(clock.stamp_ns(), 102_000_000_001);
        assert_eq!(clock.value(base.relative(clock.stamp_ns())), 2.000000001);
    }
}
