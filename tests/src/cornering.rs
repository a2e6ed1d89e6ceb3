//! A probe of cornering grip: a client that holds one speed all the way
//! round, steering along the track axis as the traction-control client does
//! (`traction::axis_steer`, a weak pull back to the centre line). Its
//! steering answers the car's drift, so how far each corner pushes it off
//! the centre line at a given speed is the car's understeer there, and the
//! speed at which it leaves the track is the corner's grip limit: the same
//! for TORCS and the simulator if their tyres saturate alike.

use runtime::{Action, Sensors};

use crate::traction::{axis_steer, gear_for_speed};

/// Throttle per km/h under the target speed.
const THROTTLE_GAIN: f32 = 0.2;
/// Brake per km/h over it.
const BRAKE_GAIN: f32 = 0.05;

/// Holds `target_kmh` (throttle and brake in proportion to the error).
#[derive(Clone, Copy, Debug)]
pub struct SteadySpeedDriver {
    /// The speed held, km/h.
    pub target_kmh: f32,
}

impl SteadySpeedDriver {
    /// One tick.
    pub fn act(&self, s: &Sensors) -> Action {
        let error = self.target_kmh - s.speed_x;
        Action {
            accel: (error * THROTTLE_GAIN).clamp(0.0, 1.0),
            brake: (-error * BRAKE_GAIN).clamp(0.0, 1.0),
            gear: gear_for_speed(s.speed_x),
            steer: axis_steer(s),
            clutch: 0.0,
            focus: 0,
            meta: 0,
        }
    }
}

/// One stretch of a drive: where it is, the speed held through it, and how
/// far off the centre line the car went (`trackPos`, + left).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stretch {
    /// Start, m from the line.
    pub from_m: f32,
    /// The lap's clock when the car entered the stretch, s.
    pub entered_s: f32,
    /// Mean speed, km/h.
    pub mean_kmh: f32,
    /// Mean `trackPos`.
    pub mean_track_pos: f32,
    /// Largest |`trackPos`|.
    pub max_abs_track_pos: f32,
    /// Lowest forward gear driven in it.
    pub min_gear: i32,
}

/// The first lap of a stream cut into `length_m` stretches by
/// `distFromStart` (the lap from the start line on; the grid's run-up before
/// the line is left out).
pub fn stretches(stream: &[(Sensors, Action)], length_m: f32) -> Vec<Stretch> {
    lap_stretches(stream, 1, length_m)
}

/// The ticks of lap `lap` (1 = the first from the start line; the grid's
/// run-up before the line is left out), counted by each change of
/// `lastLapTime`.
pub fn lap_ticks(stream: &[(Sensors, Action)], lap: u32) -> Vec<&(Sensors, Action)> {
    let mut done = 0;
    let mut last_lap_time = 0.0;
    stream
        .iter()
        .skip_while(|(s, _)| s.dist_raced <= 0.0 || s.dist_from_start > s.dist_raced)
        .filter(|(s, _)| {
            if s.last_lap_time != last_lap_time {
                done += 1;
                last_lap_time = s.last_lap_time;
            }
            done + 1 == lap
        })
        .collect()
}

/// Lap `lap` (1 = the first from the start line) of a stream cut into
/// `length_m` stretches by `distFromStart`.
pub fn lap_stretches(stream: &[(Sensors, Action)], lap: u32, length_m: f32) -> Vec<Stretch> {
    let lap = lap_ticks(stream, lap).into_iter().map(|(s, _)| s);
    let mut out: Vec<(Stretch, u32)> = Vec::new();
    for s in lap {
        let k = (s.dist_from_start / length_m) as usize;
        while out.len() <= k {
            let from_m = out.len() as f32 * length_m;
            let entered_s = s.cur_lap_time;
            out.push((Stretch { from_m, entered_s, mean_kmh: 0.0, mean_track_pos: 0.0, max_abs_track_pos: 0.0, min_gear: i32::MAX }, 0));
        }
        let (st, n) = &mut out[k];
        st.mean_kmh += s.speed_x;
        st.mean_track_pos += s.track_pos;
        st.max_abs_track_pos = st.max_abs_track_pos.max(s.track_pos.abs());
        st.min_gear = st.min_gear.min(s.gear.max(1));
        *n += 1;
    }
    out.into_iter()
        .filter(|(_, n)| *n > 0)
        .map(|(mut st, n)| {
            st.mean_kmh /= n as f32;
            st.mean_track_pos /= n as f32;
            st
        })
        .collect()
}
