//! The controller that produced the real TORCS captures in
//! `tests/data/torcs/` (see its README), as a named driver: the simulator's
//! lap-time fidelity is measured by running it closed-loop, and it is a
//! handy smoke test for anything that speaks SCR.

use runtime::{Action, Sensors};

/// car1-trb1's steering lock, rad: `steer = angle / lock` aims the wheels
/// along the track.
const STEER_LOCK: f32 = 0.366_519;

/// The capture's controller; `tick` counts from 1 at the first message.
#[derive(Clone, Debug, Default)]
pub struct ReferenceDriver {
    tick: u32,
}

impl ReferenceDriver {
    /// One tick.
    pub fn act(&mut self, s: &Sensors) -> Action {
        self.tick += 1;
        let steer = (s.angle - s.track_pos * 0.5) / STEER_LOCK;
        let target = 60.0 + s.track[9].min(150.0) * 0.6;
        let accel = if s.speed_x < target { 1.0 } else { 0.0 };
        let brake = if s.speed_x > target + 15.0 { 0.3 } else { 0.0 };
        let mut gear = s.gear.max(1);
        if s.rpm > 8500.0 && gear < 6 {
            gear += 1;
        } else if s.rpm < 3500.0 && gear > 1 {
            gear -= 1;
        }
        let focus = (self.tick * 7 % 180) as i32 - 90;
        Action { accel, brake, gear, steer, clutch: 0.0, focus, meta: 0 }
    }
}
