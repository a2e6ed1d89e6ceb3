//! ObsSpec v1: the 29 floats the policy sees, and the action space it
//! answers in. The scales follow DDPG-Keras-Torcs so results compare with it.
//!
//! | index | value | scale |
//! |---|---|---|
//! | 0 | angle | / pi |
//! | 1..20 | track\[0..19\] | / 200 (off track: -1 / 200, kept as SCR sends it) |
//! | 20 | trackPos | 1 |
//! | 21..24 | speedX, speedY, speedZ (km/h) | / 300 |
//! | 24..28 | wheelSpinVel\[0..4\] (rad/s) | / 100 |
//! | 28 | rpm | / 10000 |
//!
//! A non-finite sensor value encodes as 0, so a NaN from a broken server
//! can never reach the network.

use crate::scr::Sensors;

/// The observation encoding this module implements (stored in model files).
pub const OBS_SPEC_VERSION: u16 = 1;
/// Observation width.
pub const OBS_DIM: usize = 29;
/// Action width: steer, accel, brake.
pub const ACTION_DIM: usize = 3;
/// Lower action bounds: steer -1, accel 0, brake 0.
pub const ACTION_LOW: [f32; ACTION_DIM] = [-1.0, 0.0, 0.0];
/// Upper action bounds: steer 1, accel 1, brake 1.
pub const ACTION_HIGH: [f32; ACTION_DIM] = [1.0, 1.0, 1.0];

/// Encodes one tick's sensors.
pub fn encode(s: &Sensors) -> [f32; OBS_DIM] {
    let mut o = [0.0; OBS_DIM];
    o[0] = s.angle / core::f32::consts::PI;
    for (dst, t) in o[1..20].iter_mut().zip(s.track) {
        *dst = t / 200.0;
    }
    o[20] = s.track_pos;
    o[21] = s.speed_x / 300.0;
    o[22] = s.speed_y / 300.0;
    o[23] = s.speed_z / 300.0;
    for (dst, w) in o[24..28].iter_mut().zip(s.wheel_spin_vel) {
        *dst = w / 100.0;
    }
    o[28] = s.rpm / 10000.0;
    for v in &mut o {
        if !v.is_finite() {
            *v = 0.0;
        }
    }
    o
}

/// Clamps an action into [`ACTION_LOW`]..[`ACTION_HIGH`]; NaN becomes the
/// lower bound's neighbour 0 (no steer, no pedal).
pub fn clip_action(a: [f32; ACTION_DIM]) -> [f32; ACTION_DIM] {
    let mut out = [0.0; ACTION_DIM];
    for i in 0..ACTION_DIM {
        out[i] = if a[i].is_nan() { 0.0 } else { a[i].clamp(ACTION_LOW[i], ACTION_HIGH[i]) };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_and_scales() {
        let mut s = Sensors::IDLE;
        s.angle = core::f32::consts::FRAC_PI_2;
        s.track[0] = 100.0;
        s.track[18] = -1.0;
        s.track_pos = -0.5;
        s.speed_x = 150.0;
        s.speed_z = -30.0;
        s.wheel_spin_vel = [10.0, 20.0, 30.0, 40.0];
        s.rpm = 5000.0;
        let o = encode(&s);
        assert_eq!(o[0], 0.5);
        assert_eq!((o[1], o[2], o[19]), (0.5, 1.0, -0.005));
        assert_eq!(o[20], -0.5);
        assert_eq!((o[21], o[22], o[23]), (0.5, 0.0, -0.1));
        assert_eq!(&o[24..28], &[0.1, 0.2, 0.3, 0.4]);
        assert_eq!(o[28], 0.5);
    }

    #[test]
    fn non_finite_sensors_encode_as_zero() {
        let mut s = Sensors::IDLE;
        s.angle = f32::NAN;
        s.speed_x = f32::INFINITY;
        s.track[3] = f32::NEG_INFINITY;
        let o = encode(&s);
        assert!(o.iter().all(|v| v.is_finite()));
        assert_eq!((o[0], o[21], o[4]), (0.0, 0.0, 0.0));
    }

    #[test]
    fn clipping() {
        assert_eq!(clip_action([2.0, -1.0, f32::NAN]), [1.0, 0.0, 0.0]);
        assert_eq!(clip_action([-0.5, 0.5, 1.5]), [-0.5, 0.5, 1.0]);
    }
}
