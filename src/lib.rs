//! slosh: multiphase MPS simulation of liquid sloshing in a tank on a moving platform.
//!
//! Data flow: [`config`] → [`motion`] → [`mps`] → [`probe`] → the ROS 2 node `ros` (binary
//! `slosh_node`, behind the `ros` feature) and [`record`] (rosbag2 MCAP bags). [`modes`] is the
//! linear theory (a user feature and a test oracle); [`case`] builds a solver from a
//! configuration and [`run`] drives offline runs (binary `slosh`); [`msgs`] holds the ROS
//! message types. ARCHITECTURE.md describes the data flow, the node's threads and where each of
//! the paper's equations is implemented.

pub mod case;
pub mod config;
pub mod heap;
pub mod modes;
pub mod motion;
pub mod mps;
pub mod msgs;
pub mod probe;
pub mod record;
#[cfg(feature = "ros")]
pub mod ros;
pub mod run;
