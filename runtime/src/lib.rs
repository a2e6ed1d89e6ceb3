//! The part of the OPGD driver that runs on the car: `no_std`, no allocation,
//! no panics on any input.
//!
//! One control tick (every 20 ms of race time):
//!
//! ```text
//! datagram -> scr::parse_sensors -> obs::encode -> policy forward
//!          -> driver (gear, clutch, recovery, guards) -> scr::emit_action
//! ```
//!
//! [`driver::Driver`] does the whole tick; the trainer calls the same
//! [`obs`] and [`driver`] code, so training and deployment cannot drift apart.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod scr;
pub mod obs;
pub mod policy;
pub mod model;
pub mod driver;
pub mod traffic;

pub use driver::{Driver, DriverConfig, Source};
pub use model::{Model, ModelError};
pub use scr::{Action, Sensors};
