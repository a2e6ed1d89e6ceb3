//! The embedded TORCS-compatible simulator: real TORCS track XML as exact
//! geometry, car dynamics after TORCS's simuv2, every SCR sensor, and an SCR
//! UDP server, so a client cannot tell it from TORCS. Deterministic: the same
//! track, car, seed and actions give a bit-identical sensor stream.
//!
//! * [`params`]: TORCS parameter files (XML, units);
//! * [`track`]: geometry, projection, rangefinders.
pub mod params;
pub mod track;


pub use track::{Track, TrackError};
