//! isph-r: a 2D numerical wave tank solved with ISPH_R — incompressible SPH whose pressure
//! equation is rewritten with a Rankine source solution, so that no second derivative of
//! pressure is approximated (Zheng, Hu, Ma & Duan 2015; Zheng, Ma & Duan 2014).
//!
//! The physics core ([`solver`], [`particles`], [`kernel`], [`neighbors`], [`voronoi`],
//! [`geometry`], [`sensors`]) does no I/O; the front ends and outputs sit at the edge: every output is a
//! [`sink::Sink`] fed one [`sink::Frame`] per step ([`output`], [`record`]), and [`msgs`] holds
//! the ROS 2 messages they carry; [`shm`] publishes frames over iceoryx2 shared memory;
//! [`ros2`] is the ROS 2 node (the piston input, the topics).

pub mod case;
pub mod checkpoint;
pub mod diagnostics;
pub mod fmu;
pub mod geometry;
pub mod kernel;
pub mod msgs;
pub mod neighbors;
pub mod output;
pub mod particles;
pub mod plot;
pub mod record;
pub mod ros2;
pub mod sensors;
pub mod shm;
pub mod signals;
pub mod simulation;
pub mod sink;
pub mod solver;
pub mod voronoi;
pub mod wavemaker;

pub use simulation::{NoWaveMaker, SimState, Simulation, StateMismatch, StepError, StepReport};
