//! A client with traction control, after the example driver that ships with
//! gym_torcs's SCR client (snakeoil): it steers along the track axis,
//! creeps its throttle towards 100 km/h by 0.01 a tick, picks gears by speed
//! and cuts the throttle by 0.2 whenever the rear wheels spin more than
//! 5 rad/s faster (summed) than the front ones. Its throttle is stateful, so
//! every cut costs the next 20 ticks: the lap time follows the per-wheel
//! `wheelSpinVel`, which makes this client a probe of the wheel dynamics at
//! a standing start and out of slow corners.

use runtime::{Action, Sensors};

use crate::drive::{self, Stream};

/// Rear-minus-front spin (rad/s, summed over each axle) above which the throttle is cut.
pub const SLIP_LIMIT: f32 = 5.0;
/// How much throttle one tick of excess slip takes off.
pub const THROTTLE_CUT: f32 = 0.2;
/// The speed it aims at, km/h (less in proportion to the steering).
pub const TARGET_SPEED: f32 = 100.0;

/// The traction-control client; its throttle carries over between ticks.
#[derive(Clone, Debug, Default)]
pub struct TractionControlDriver {
    accel: f32,
}

impl TractionControlDriver {
    /// One tick.
    pub fn act(&mut self, s: &Sensors) -> Action {
        let steer = axis_steer(s);
        // The target drops with the steering magnitude's sign as in the
        // original, which slows it in left-hand bends only.
        if s.speed_x < TARGET_SPEED - steer * 50.0 {
            self.accel += 0.01;
        } else {
            self.accel -= 0.01;
        }
        if s.speed_x < 10.0 {
            self.accel += 1.0 / (s.speed_x + 0.1);
        }
        // SCR order: FR, FL, RR, RL.
        let [fr, fl, rr, rl] = s.wheel_spin_vel;
        if (rr + rl) - (fr + fl) > SLIP_LIMIT {
            self.accel -= THROTTLE_CUT;
        }
        self.accel = self.accel.clamp(0.0, 1.0);
        Action { accel: self.accel, brake: 0.0, gear: gear_for_speed(s.speed_x), steer, clutch: 0.0, focus: 0, meta: 0 }
    }
}

/// snakeoil's steering: along the track axis, weakly back to the centre line.
pub fn axis_steer(s: &Sensors) -> f32 {
    (s.angle * 10.0 / core::f32::consts::PI - s.track_pos * 0.10).clamp(-1.0, 1.0)
}

/// snakeoil's gears, by speed (km/h).
pub fn gear_for_speed(speed_kmh: f32) -> i32 {
    match speed_kmh {
        v if v > 170.0 => 6,
        v if v > 140.0 => 5,
        v if v > 110.0 => 4,
        v if v > 80.0 => 3,
        v if v > 50.0 => 2,
        _ => 1,
    }
}

/// The client for `laps` laps of `track` in real TORCS, through the
/// project's robot on `port` (`make torcs` first).
pub fn drive_torcs(track: &str, laps: u32, port: u16) -> Stream {
    let mut driver = TractionControlDriver::default();
    drive::in_torcs(track, laps, port, |s| driver.act(s))
}

/// The client for `laps` laps of `track` in the simulator, in process.
pub fn drive_sim(track: &str, laps: u32) -> Stream {
    let mut driver = TractionControlDriver::default();
    drive::in_sim(track, laps, |s| driver.act(s))
}
