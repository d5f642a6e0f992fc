//! slosh: multiphase MPS simulation of liquid sloshing in a tank on a moving platform.
//!
//! Data flow: [`config`] → [`motion`] → [`mps`] → [`probe`] (→ ROS / recording in later work);
//! [`modes`] is the linear theory (a user feature and a test oracle); [`case`] builds a solver
//! from a configuration and [`run`] drives offline runs.

pub mod case;
pub mod config;
pub mod modes;
pub mod motion;
pub mod mps;
pub mod msgs;
pub mod probe;
pub mod record;
#[cfg(feature = "ros")]
pub mod ros;
pub mod run;
