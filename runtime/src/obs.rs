//! The observation the policy sees, and the action space it answers in.
//! The scales follow DDPG-Keras-Torcs so results compare with it.
//!
//! ObsSpec v1, 29 floats:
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
//! ObsSpec v2, 39 floats: v1's 29, then the road's curvature ahead: the
//! centre line's mean curvature (1/m, + left) over [`CURVATURE_WINDOWS`]
//! windows of [`CURVATURE_WINDOW_M`] m from [`CURVATURE_FROM_M`] m beyond
//! `distFromStart` (100-400 m ahead), times [`CURVATURE_SCALE`] and held
//! to +-[`CURVATURE_CLIP`] (a 350 m sweeper reads 0.14, a 25 m hairpin 2).
//! The rangefinders end at 200 m and read a fast sweeper and a corner
//! alike; a car at 80 m/s needs about 190 m to brake for a hairpin. The
//! first 100 m are left to the rangefinders, which see where the car is
//! on the road (with the curvature from 0 m on, two seeds learned to steer
//! by the map and left the track: docs/RESULTS.md section 16). SCR sends
//! no curvature: the client reads it from the track's file
//! ([`TrackProfile`]), as TORCS's own robots do.
//!
//! ObsSpec v3, 48 floats: v1's 29, then each rangefinder's rate: how
//! fast its reading changed over the last [`BEAM_RATE_TICKS`] ticks (m/s,
//! / [`BEAM_RATE_SCALE`], held to +-[`BEAM_RATE_CLIP`]; 0 while either
//! reading is off the track or the driver has not yet seen that many
//! ticks). One reading cannot tell a wall that stays 150 m ahead (a fast
//! sweeper) from one the car closes on (a corner): the rate can, from the
//! SCR sensors alone ([`BeamHistory`] keeps the readings it needs).
//!
//! A non-finite sensor value encodes as 0, so a NaN from a broken server
//! can never reach the network.

use crate::scr::{Sensors, TICK_S};

/// ObsSpec v1's width (the first [`OBS_DIM`] floats of every spec).
pub const OBS_DIM: usize = 29;
/// The widest observation of any spec (v3's).
pub const OBS_DIM_MAX: usize = OBS_DIM + BEAMS;
/// How many rangefinders SCR has.
pub const BEAMS: usize = 19;
/// ObsSpec v3: a rangefinder's rate is taken over this many ticks (0.1 s).
pub const BEAM_RATE_TICKS: usize = 5;
/// ObsSpec v3: a rate in m/s divided by this is the input (a car closing
/// at 80 m/s on a wall ahead reads -0.8).
pub const BEAM_RATE_SCALE: f32 = 100.0;
/// ObsSpec v3: the input's bound (a beam that slides past a corner's edge
/// jumps by tens of metres in a tick).
pub const BEAM_RATE_CLIP: f32 = 1.5;
/// ObsSpec v2: how many windows of curvature ahead.
pub const CURVATURE_WINDOWS: usize = 10;
/// ObsSpec v2: each window's length, m (10 of them: 300 m).
pub const CURVATURE_WINDOW_M: usize = 30;
/// ObsSpec v2: where the first window starts, m ahead of the car.
pub const CURVATURE_FROM_M: usize = 100;
/// ObsSpec v2: curvature (1/m) times this is the input.
pub const CURVATURE_SCALE: f32 = 50.0;
/// ObsSpec v2: the input's bound (a 25 m radius and tighter read the same).
pub const CURVATURE_CLIP: f32 = 2.0;
/// Action width: steer, accel, brake.
pub const ACTION_DIM: usize = 3;
/// Lower action bounds: steer -1, accel 0, brake 0.
pub const ACTION_LOW: [f32; ACTION_DIM] = [-1.0, 0.0, 0.0];
/// Upper action bounds: steer 1, accel 1, brake 1.
pub const ACTION_HIGH: [f32; ACTION_DIM] = [1.0, 1.0, 1.0];

/// An observation encoding, as a model file names it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ObsSpec {
    /// The SCR sensors (29 floats).
    #[default]
    V1,
    /// The SCR sensors and the curvature ahead (39 floats).
    V2,
    /// The SCR sensors and the rangefinders' rates (48 floats).
    V3,
}

impl ObsSpec {
    /// The spec a file's `obs_spec_version` names, if this runtime has it.
    pub fn from_version(version: u16) -> Option<ObsSpec> {
        match version {
            1 => Some(ObsSpec::V1),
            2 => Some(ObsSpec::V2),
            3 => Some(ObsSpec::V3),
            _ => None,
        }
    }

    /// Its number in model files.
    pub const fn version(self) -> u16 {
        match self {
            ObsSpec::V1 => 1,
            ObsSpec::V2 => 2,
            ObsSpec::V3 => 3,
        }
    }

    /// How many floats it has.
    pub const fn dim(self) -> usize {
        match self {
            ObsSpec::V1 => OBS_DIM,
            ObsSpec::V2 => OBS_DIM + CURVATURE_WINDOWS,
            ObsSpec::V3 => OBS_DIM + BEAMS,
        }
    }

    /// Whether it needs the track's [`TrackProfile`].
    pub fn needs_track(self) -> bool {
        self == ObsSpec::V2
    }

    /// Whether it reads the rangefinders' rates (a [`BeamHistory`]).
    pub fn reads_beam_rates(self) -> bool {
        self == ObsSpec::V3
    }

    /// The observation `o` of the same state with left and right exchanged,
    /// as on the track's mirror image: angle, trackPos, speedY and the
    /// curvature change sign, the rangefinders (SCR's default fan, which is
    /// symmetric about 0) and their rates run the other way, and each
    /// axle's two wheels swap. Distillation's data augmentation: a teacher
    /// that drives a track and its mirror alike labels both.
    pub fn mirror(self, o: &[f32; OBS_DIM_MAX]) -> [f32; OBS_DIM_MAX] {
        let mut m = *o;
        for i in [0, 20, 22] {
            m[i] = -m[i];
        }
        m[1..1 + BEAMS].reverse();
        m.swap(24, 25);
        m.swap(26, 27);
        match self {
            ObsSpec::V1 => {}
            ObsSpec::V2 => m[OBS_DIM..OBS_DIM + CURVATURE_WINDOWS].iter_mut().for_each(|c| *c = -*c),
            ObsSpec::V3 => m[OBS_DIM..OBS_DIM + BEAMS].reverse(),
        }
        m
    }

    /// Encodes one tick's sensors, with the rangefinders' rates that
    /// [`BeamHistory::next_rates`] gave for this tick (read by v3 only);
    /// the first [`ObsSpec::dim`] floats are the observation. Without a
    /// track, v2's curvature reads 0 (a straight road): the caller is to
    /// refuse that before the race.
    pub fn encode(self, s: &Sensors, track: Option<&TrackProfile<'_>>, beam_rates: &[f32; BEAMS]) -> [f32; OBS_DIM_MAX] {
        let mut o = [0.0; OBS_DIM_MAX];
        o[..OBS_DIM].copy_from_slice(&encode(s));
        match (self, track) {
            (ObsSpec::V2, Some(track)) => {
                o[OBS_DIM..OBS_DIM + CURVATURE_WINDOWS].copy_from_slice(&track.curvature_ahead(s.dist_from_start))
            }
            (ObsSpec::V3, _) => o[OBS_DIM..OBS_DIM + BEAMS].copy_from_slice(beam_rates),
            _ => {}
        }
        o
    }
}

/// The rangefinders' last [`BEAM_RATE_TICKS`] readings, for ObsSpec v3's
/// rates. A driver feeds it every tick, whoever drives that tick, so a
/// rate always spans the same time.
#[derive(Clone, Copy, Debug, Default)]
pub struct BeamHistory {
    ring: [[f32; BEAMS]; BEAM_RATE_TICKS],
    /// Readings held (up to [`BEAM_RATE_TICKS`]).
    held: usize,
    /// The slot of the oldest reading, which the next one replaces.
    oldest: usize,
}

impl BeamHistory {
    /// Forgets every reading (a new race or episode).
    pub fn reset(&mut self) {
        *self = BeamHistory::default();
    }

    /// This tick's rates from its readings `track` (0 for a beam off the
    /// track, non-finite, or without a reading [`BEAM_RATE_TICKS`] ticks
    /// back), then keeps `track`.
    pub fn next_rates(&mut self, track: &[f32; BEAMS]) -> [f32; BEAMS] {
        let mut rates = [0.0; BEAMS];
        if self.held == BEAM_RATE_TICKS {
            let span_s = BEAM_RATE_TICKS as f32 * TICK_S;
            for ((rate, now), then) in rates.iter_mut().zip(track).zip(&self.ring[self.oldest]) {
                let readable = now.is_finite() && then.is_finite() && *now >= 0.0 && *then >= 0.0;
                if readable {
                    *rate = ((now - then) / span_s / BEAM_RATE_SCALE).clamp(-BEAM_RATE_CLIP, BEAM_RATE_CLIP);
                }
            }
        }
        self.ring[self.oldest] = *track;
        self.oldest = (self.oldest + 1) % BEAM_RATE_TICKS;
        self.held = (self.held + 1).min(BEAM_RATE_TICKS);
        rates
    }
}

/// A lap's centre-line curvature, one value per metre from the start line
/// (1/m, + left): what ObsSpec v2 reads ahead of the car.
#[derive(Clone, Copy, Debug)]
pub struct TrackProfile<'a> {
    curvature: &'a [f32],
}

impl<'a> TrackProfile<'a> {
    /// A profile over `curvature` (a value per metre of the lap); `None`
    /// when it is empty or holds a non-finite value.
    pub fn new(curvature: &'a [f32]) -> Option<TrackProfile<'a>> {
        if curvature.is_empty() || curvature.iter().any(|k| !k.is_finite()) {
            return None;
        }
        Some(TrackProfile { curvature })
    }

    /// ObsSpec v2's curvature inputs at `dist_from_start` (m): each
    /// window's mean, scaled and clipped; the lap wraps. A non-finite or
    /// negative distance reads from the start line.
    pub fn curvature_ahead(&self, dist_from_start: f32) -> [f32; CURVATURE_WINDOWS] {
        let n = self.curvature.len();
        // `as` saturates and sends NaN to 0: never out of range.
        let start = (dist_from_start.max(0.0) as usize) % n + CURVATURE_FROM_M;
        let mut out = [0.0; CURVATURE_WINDOWS];
        for (w, dst) in out.iter_mut().enumerate() {
            let mut sum = 0.0;
            for k in 0..CURVATURE_WINDOW_M {
                sum += self.curvature[(start + w * CURVATURE_WINDOW_M + k) % n];
            }
            let mean = sum / CURVATURE_WINDOW_M as f32;
            *dst = (mean * CURVATURE_SCALE).clamp(-CURVATURE_CLIP, CURVATURE_CLIP);
        }
        out
    }
}

/// Encodes one tick's sensors as ObsSpec v1.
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

/// An action with left and right exchanged ([`ObsSpec::mirror`]): the
/// steer changes sign, the pedals stay.
pub fn mirror_action(a: [f32; ACTION_DIM]) -> [f32; ACTION_DIM] {
    [-a[0], a[1], a[2]]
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

    /// The mirror of a state's observation is the observation of the
    /// mirrored state, for every spec; mirroring twice gives it back.
    #[test]
    fn a_mirrored_observation_is_the_mirrored_states() {
        let mut s = Sensors::IDLE;
        s.angle = 0.3;
        s.track = core::array::from_fn(|i| 10.0 + 7.0 * i as f32);
        s.track_pos = 0.4;
        s.speed_x = 150.0;
        s.speed_y = 12.0;
        s.speed_z = -3.0;
        s.wheel_spin_vel = [10.0, 20.0, 30.0, 40.0];
        s.rpm = 6000.0;
        let mut m = s;
        m.angle = -s.angle;
        m.track.reverse();
        m.track_pos = -s.track_pos;
        m.speed_y = -s.speed_y;
        m.wheel_spin_vel = [20.0, 10.0, 40.0, 30.0];
        let k: [f32; 400] = core::array::from_fn(|i| if i < 200 { 0.01 } else { -0.02 });
        let k_mirrored = k.map(|c| -c);
        let (track, track_mirrored) = (TrackProfile::new(&k).unwrap(), TrackProfile::new(&k_mirrored).unwrap());
        let rates: [f32; BEAMS] = core::array::from_fn(|i| i as f32 * 0.05 - 0.3);
        let mut rates_mirrored = rates;
        rates_mirrored.reverse();
        for spec in [ObsSpec::V1, ObsSpec::V2, ObsSpec::V3] {
            let o = spec.encode(&s, Some(&track), &rates);
            let want = spec.encode(&m, Some(&track_mirrored), &rates_mirrored);
            assert_eq!(spec.mirror(&o), want, "{spec:?}");
            assert_eq!(spec.mirror(&spec.mirror(&o)), o, "{spec:?}");
        }
        assert_eq!(mirror_action([0.25, 0.5, 0.1]), [-0.25, 0.5, 0.1]);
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
    fn curvature_ahead_averages_windows_and_wraps_the_lap() {
        // A 400 m lap: straight to 100 m, a 50 m left radius to 160 m,
        // then a 25 m right one.
        let mut k = [0.0f32; 400];
        k[100..160].fill(1.0 / 50.0);
        k[160..].fill(-1.0 / 25.0);
        let track = TrackProfile::new(&k).unwrap();
        // From 70 m the windows start at 170 m: all the right-hander.
        let a = track.curvature_ahead(70.0);
        assert_eq!(a[0], -2.0);
        let a = track.curvature_ahead(0.0);
        assert!((a[0] - 1.0).abs() < 1e-5 && (a[1] - 1.0).abs() < 1e-5, "{a:?}");
        assert_eq!(a[2], -2.0);
        // From 290 m: the lap's last 10 m, then the start's straight.
        let b = track.curvature_ahead(290.0);
        assert!((b[0] - (-2.0 / 3.0)).abs() < 1e-5, "{b:?}");
        assert_eq!(b[1], 0.0);
        assert_eq!(track.curvature_ahead(f32::NAN), track.curvature_ahead(0.0));
        assert_eq!(track.curvature_ahead(-5.0), track.curvature_ahead(0.0));
        assert_eq!(track.curvature_ahead(1e30), track.curvature_ahead(1e30));
    }

    #[test]
    fn a_profile_refuses_empty_or_non_finite_curvature() {
        assert!(TrackProfile::new(&[]).is_none());
        assert!(TrackProfile::new(&[0.0, f32::NAN]).is_none());
    }

    #[test]
    fn v2_is_v1_then_the_curvature_ahead() {
        let mut s = Sensors::IDLE;
        s.speed_x = 150.0;
        s.dist_from_start = 100.0;
        let k = [1.0f32 / 100.0; 500];
        let track = TrackProfile::new(&k).unwrap();
        let rates = [0.5; BEAMS];
        let v2 = ObsSpec::V2.encode(&s, Some(&track), &rates);
        assert_eq!(&v2[..OBS_DIM], &encode(&s));
        assert!(v2[OBS_DIM..ObsSpec::V2.dim()].iter().all(|&x| (x - 0.5).abs() < 1e-5));
        assert!(v2[ObsSpec::V2.dim()..].iter().all(|&x| x == 0.0));
        let v1 = ObsSpec::V1.encode(&s, Some(&track), &rates);
        assert!(v1[OBS_DIM..].iter().all(|&x| x == 0.0));
        for spec in [ObsSpec::V1, ObsSpec::V2, ObsSpec::V3] {
            assert_eq!(ObsSpec::from_version(spec.version()), Some(spec));
            assert!(spec.dim() <= OBS_DIM_MAX);
        }
        assert_eq!(ObsSpec::from_version(4), None);
    }

    #[test]
    fn v3_is_v1_then_the_rates() {
        let mut s = Sensors::IDLE;
        s.speed_x = 150.0;
        let k = [1.0f32 / 100.0; 500];
        let track = TrackProfile::new(&k).unwrap();
        let mut rates = [0.0; BEAMS];
        rates[9] = -0.8;
        let v3 = ObsSpec::V3.encode(&s, Some(&track), &rates);
        assert_eq!(&v3[..OBS_DIM], &encode(&s));
        assert_eq!(&v3[OBS_DIM..ObsSpec::V3.dim()], &rates);
        assert_eq!(ObsSpec::V3.dim(), OBS_DIM_MAX);
    }

    /// The rangefinders of a car 150 m from a wall straight ahead.
    fn beams(ahead: f32) -> [f32; BEAMS] {
        let mut b = [20.0; BEAMS];
        b[9] = ahead;
        b
    }

    #[test]
    fn a_beam_the_car_closes_on_reads_its_closing_speed() {
        let mut h = BeamHistory::default();
        // 80 m/s toward the wall: 1.6 m a tick. No rate until 5 ticks back exist.
        for tick in 0..BEAM_RATE_TICKS {
            assert_eq!(h.next_rates(&beams(150.0 - 1.6 * tick as f32)), [0.0; BEAMS], "tick {tick}");
        }
        let r = h.next_rates(&beams(150.0 - 1.6 * BEAM_RATE_TICKS as f32));
        assert!((r[9] + 0.8).abs() < 1e-4, "{r:?}");
        assert!(r.iter().enumerate().all(|(i, &x)| i == 9 || x == 0.0));
        // A wall that stays ahead (a steady sweeper) reads 0.
        let mut steady = BeamHistory::default();
        let r = (0..20).map(|_| steady.next_rates(&beams(150.0))).last().unwrap();
        assert_eq!(r, [0.0; BEAMS]);
        // After a reset the rates wait for 5 ticks again.
        h.reset();
        assert_eq!(h.next_rates(&beams(0.0)), [0.0; BEAMS]);
    }

    #[test]
    fn beam_rates_are_bounded_and_ignore_unreadable_beams() {
        let mut h = BeamHistory::default();
        let mut then = beams(200.0);
        then[0] = -1.0;
        then[1] = f32::NAN;
        for _ in 0..BEAM_RATE_TICKS {
            h.next_rates(&then);
        }
        // A beam past a corner's edge: 200 m to 5 m within the span.
        let mut now = beams(5.0);
        now[2] = f32::INFINITY;
        let r = h.next_rates(&now);
        assert_eq!(r[9], -BEAM_RATE_CLIP);
        assert_eq!((r[0], r[1], r[2]), (0.0, 0.0, 0.0));
        assert!(r.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn clipping() {
        assert_eq!(clip_action([2.0, -1.0, f32::NAN]), [1.0, 0.0, 0.0]);
        assert_eq!(clip_action([-0.5, 0.5, 1.5]), [-0.5, 0.5, 1.0]);
    }
}
