//! Other cars, which the policy cannot see.
//!
//! The policy's observation (ObsSpec v1) has no opponents, and a racing line
//! learned alone runs into the car it catches: in TORCS on g-track-1 a
//! policy faster than berniw came up behind and to the right of a robot in a
//! 190 km/h corner and steered into it on its way to the apex. The guard
//! reads SCR's opponents sensor every tick and changes the policy's action
//! only near another car:
//!
//! - closing on a car in its path, it lifts, then brakes, so that the gap
//!   does not fall under a time headway;
//! - with a car alongside, it steers no further toward it than the tick
//!   before, and a little away (never toward a track edge it is at).
//!
//! Alone (every sector at 200 m, as in every training episode) it changes
//! nothing, so a policy drives as it trained.

use crate::scr::{Sensors, TICK_S};

/// Sectors of SCR's opponents sensor: 10 degrees each, clockwise seen from
/// above, sector 0 starting straight behind.
const SECTORS: usize = 36;
/// Half a sector: how far a car's bearing may lie from its sector's middle.
const HALF_SECTOR_RAD: f32 = 5.0 * core::f32::consts::PI / 180.0;
/// The opponents sensor's range, m: 200 means no car in that sector.
const RANGE_M: f32 = 200.0;

/// Tunables of [`Traffic`], for car1-trb1 (4.7 m by 1.9 m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrafficConfig {
    /// Off: the policy's action goes out unchanged whatever is around.
    pub enabled: bool,
    /// Centre-to-centre distance at which two cars in line touch, m.
    pub car_length_m: f32,
    /// A car ahead is in this car's path when its centre may be within
    /// this much of the car's axis, m (a car's width and a margin).
    pub path_half_width_m: f32,
    /// A car counts as alongside within this much to the side, m.
    pub side_half_width_m: f32,
    /// Smallest time gap to a car ahead while closing on it, s.
    pub headway_s: f32,
    /// Steering away from a car alongside at no distance (less further
    /// out), in steer units (1 = full lock).
    pub side_steer: f32,
}

impl Default for TrafficConfig {
    fn default() -> Self {
        TrafficConfig {
            enabled: true,
            car_length_m: 5.0,
            path_half_width_m: 2.4,
            side_half_width_m: 4.0,
            headway_s: 0.5,
            side_steer: 0.03,
        }
    }
}

/// Where another car is in this car's frame, m, from its sector's middle.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Seen {
    ahead: f32,
    left: f32,
    /// How far off `left` may be: the sector is 10 degrees wide.
    left_error: f32,
}

/// The cars the opponents sensor sees, one per sector at most.
fn seen(opponents: &[f32; SECTORS]) -> impl Iterator<Item = Seen> + '_ {
    opponents.iter().enumerate().filter(|(_, d)| d.is_finite() && **d >= 0.0 && **d < RANGE_M).map(|(k, &d)| {
        // Bearing clockwise from the heading, to the sector's middle.
        let bearing = (-175.0 + 10.0 * k as f32).to_radians();
        Seen { ahead: d * libm::cosf(bearing), left: -d * libm::sinf(bearing), left_error: d * libm::sinf(HALF_SECTOR_RAD) }
    })
}

/// The guard's state between ticks. Holds no allocation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Traffic {
    /// Bumper gap to the nearest car in the path last tick, m.
    gap_m: Option<f32>,
    /// How fast that gap shrinks, m/s (smoothed).
    closing_ms: f32,
    /// The policy's steer last tick.
    steer: f32,
}

impl Traffic {
    /// Forgets the last tick (after `***restart***`).
    pub fn reset(&mut self) {
        *self = Traffic::default();
    }

    /// The policy's `[steer, accel, brake]` (clipped), with the guard's
    /// changes; the flag says whether it changed anything.
    pub fn apply(&mut self, c: &TrafficConfig, s: &Sensors, pedals: [f32; 3]) -> ([f32; 3], bool) {
        let [policy_steer, mut accel, mut brake] = pedals;
        let last_steer = core::mem::replace(&mut self.steer, policy_steer);
        if !c.enabled {
            return (pedals, false);
        }
        // One pass over the cars seen: the nearest bumper gap in the path,
        // and the steering held away from each car alongside.
        let mut gap: Option<f32> = None;
        let mut steer = policy_steer;
        for o in seen(&s.opponents) {
            // (Nearer than most of a car length, it is alongside instead.)
            if o.ahead > 0.8 * c.car_length_m && o.left.abs() - o.left_error < c.path_half_width_m {
                let g = (o.ahead - c.car_length_m).max(0.0);
                gap = Some(gap.map_or(g, |m| m.min(g)));
            }
            if o.ahead.abs() < c.car_length_m + 3.0 && o.left.abs() < c.side_half_width_m {
                let push = c.side_steer * (1.0 - o.left.abs() / c.side_half_width_m);
                // Positive steer turns left; trackPos +1 is the left edge.
                if o.left > 0.0 {
                    let room = s.track_pos > -0.85;
                    steer = steer.min(last_steer) - if room { push } else { 0.0 };
                } else {
                    let room = s.track_pos < 0.85;
                    steer = steer.max(last_steer) + if room { push } else { 0.0 };
                }
            }
        }
        self.closing_ms = match (gap, self.gap_m) {
            (Some(now), Some(before)) => 0.5 * self.closing_ms + 0.5 * (before - now) / TICK_S,
            _ => 0.0,
        };
        self.gap_m = gap;
        let mut acted = false;
        if let Some(gap) = gap {
            let closing = self.closing_ms.max(0.0);
            let keep = 1.0 + closing * c.headway_s;
            if closing > 0.0 && gap < keep + closing * 0.5 {
                acted |= accel > 0.0;
                accel = 0.0;
            }
            if closing > 0.0 && gap < keep {
                let want = (closing / 10.0).clamp(0.1, 0.5);
                acted |= brake < want;
                brake = brake.max(want);
            }
        }
        acted |= steer != policy_steer;
        ([steer.clamp(-1.0, 1.0), accel, brake], acted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sensors with one car at `dist` m in sector `k`.
    fn one_car(k: usize, dist: f32) -> Sensors {
        let mut s = Sensors { speed_x: 180.0, cur_lap_time: 10.0, ..Sensors::IDLE };
        s.opponents[k] = dist;
        s
    }

    #[test]
    fn alone_nothing_changes() {
        let mut t = Traffic::default();
        let c = TrafficConfig::default();
        for pedals in [[0.3, 1.0, 0.0], [-0.5, 0.2, 0.4]] {
            assert_eq!(t.apply(&c, &Sensors::IDLE, pedals), (pedals, false));
        }
    }

    #[test]
    fn sectors_are_clockwise_from_straight_behind() {
        let mut o = [RANGE_M; SECTORS];
        o[8] = 10.0; // 90..100 degrees to the left of straight ahead
        o[18] = 10.0; // 0..10 degrees to the right
        let mut cars = seen(&o);
        let left = cars.next().unwrap();
        assert!(left.left > 9.0 && left.ahead < 0.0 && left.ahead > -1.0, "{left:?}");
        let right = cars.next().unwrap();
        assert!(right.ahead > 9.0 && right.left < 0.0 && right.left > -1.0, "{right:?}");
    }

    #[test]
    fn closing_on_a_car_ahead_lifts_then_brakes() {
        let mut t = Traffic::default();
        let c = TrafficConfig::default();
        // Straight ahead, the gap shrinking 0.2 m a tick (10 m/s).
        let mut lifted = false;
        let mut braked = false;
        for tick in 0..60 {
            let (out, _) = t.apply(&c, &one_car(18, 20.0 - 0.2 * tick as f32), [0.0, 1.0, 0.0]);
            lifted |= out[1] == 0.0;
            braked |= out[2] > 0.0;
            if 20.0 - 0.2 * tick as f32 - c.car_length_m > 11.0 {
                assert_eq!(out, [0.0, 1.0, 0.0], "far enough at tick {tick}");
            }
        }
        assert!(lifted && braked);
        // Keeping station (the gap steady): full throttle again.
        let mut t = Traffic::default();
        for _ in 0..5 {
            assert_eq!(t.apply(&c, &one_car(18, 12.0), [0.0, 1.0, 0.0]).0, [0.0, 1.0, 0.0]);
        }
    }

    #[test]
    fn a_car_alongside_is_not_steered_into() {
        let c = TrafficConfig::default();
        // A car 2.5 m to the left (sector 9 is 80..90 degrees left): the
        // policy turning further left is held and eased to the right.
        let mut t = Traffic::default();
        t.apply(&c, &one_car(9, 2.5), [0.1, 1.0, 0.0]);
        let ([steer, accel, brake], acted) = t.apply(&c, &one_car(9, 2.5), [0.3, 1.0, 0.0]);
        assert!(acted && steer < 0.1, "{steer}");
        assert_eq!((accel, brake), (1.0, 0.0));
        // The same car on the right: steering left, away from it, is free.
        let mut t = Traffic::default();
        t.apply(&c, &one_car(26, 2.5), [0.1, 1.0, 0.0]);
        let ([steer, ..], _) = t.apply(&c, &one_car(26, 2.5), [0.3, 1.0, 0.0]);
        assert!(steer >= 0.3);
        // At the right edge, the car on the left is not dodged into the wall.
        let mut t = Traffic::default();
        let edge = Sensors { track_pos: -0.9, ..one_car(9, 2.5) };
        t.apply(&c, &edge, [0.1, 1.0, 0.0]);
        assert_eq!(t.apply(&c, &edge, [0.3, 1.0, 0.0]).0[0], 0.1);
    }

    #[test]
    fn disabled_or_bad_readings_change_nothing() {
        let c = TrafficConfig { enabled: false, ..TrafficConfig::default() };
        let mut t = Traffic::default();
        assert_eq!(t.apply(&c, &one_car(9, 2.5), [0.3, 1.0, 0.0]), ([0.3, 1.0, 0.0], false));
        let mut t = Traffic::default();
        let mut s = one_car(9, f32::NAN);
        s.opponents[18] = -1.0;
        assert_eq!(t.apply(&TrafficConfig::default(), &s, [0.3, 1.0, 0.0]), ([0.3, 1.0, 0.0], false));
    }
}
