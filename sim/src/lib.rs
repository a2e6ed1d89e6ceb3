//! The embedded TORCS-compatible simulator: real TORCS track XML as exact
//! geometry, car dynamics after TORCS's simuv2, every SCR sensor, and an SCR
//! UDP server, so a client cannot tell it from TORCS. Deterministic: the same
//! track, car, seed and actions give a bit-identical sensor stream.
//!
//! * [`params`]: TORCS parameter files (XML, units);
//! * [`track`]: geometry, projection, rangefinders;
//! * [`car`]: the dynamics;
//! * [`session`]: a race in process with every SCR sensor;
//! * [`planner`]: a driver that plans from the whole track (a teacher);
//! * [`reference`]: the controller of the real captures;
//! * [`rng`]: the seedable generator behind noise (and the trainer's);
//! * [`server`]: the SCR UDP server.
pub mod car;
pub mod params;
pub mod planner;
pub mod reference;
pub mod rng;
pub mod server;
pub mod session;
pub mod track;

pub use session::{Session, SessionConfig};
pub use track::{Track, TrackError};
