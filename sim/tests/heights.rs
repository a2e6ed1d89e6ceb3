//! The road's heights follow TORCS's track4.cpp: elevation carried from
//! segment to segment, banking as a tilt across the width (positive: the
//! left edge higher), and a car feels the slope it stands on.

use sim::{Session, SessionConfig, Track};
use std::sync::Arc;

fn g_track_1() -> Track {
    Track::load("g-track-1").expect("g-track-1 (Debian's torcs-data)")
}

/// The slope at the middle of the first sub-segment of the XML segment `name`.
fn slope(track: &Track, name: &str) -> (f64, f64) {
    let seg = track.segments.iter().find(|s| &*s.name == name).unwrap_or_else(|| panic!("no segment {name}"));
    seg.slope_at(seg.length / 2.0)
}

#[test]
fn g_track_1_climbs_falls_and_banks_where_its_file_says() {
    let t = g_track_1();
    // "segment line1": level, banking to -10 degrees (the right edge higher) for turn 1.
    let (_, bank) = slope(&t, "turn 1");
    assert!((bank.to_degrees() + 10.0).abs() < 0.5, "turn 1 banks at {:.2} deg", bank.to_degrees());
    // "segment line6b" climbs 8 m over 150 m and "segment line6c" comes down.
    let climb = t.segments.iter().filter(|s| &*s.name == "segment line6b").map(|s| s.z[2] + s.z[3] - s.z[0] - s.z[1]).sum::<f64>() / 2.0;
    assert!((climb - 8.0).abs() < 1e-6, "{climb} m");
    let (up, _) = slope(&t, "segment line6b");
    let (down, _) = slope(&t, "segment line6c");
    assert!(up > 0.0 && down < 0.0, "{up} {down}");
    // The ring closes in height as in plan: the last segment ends at 0 m.
    let last = t.segments.last().unwrap();
    assert!(last.z[2].abs() < 1e-9 && last.z[3].abs() < 1e-9, "{:?}", last.z);
    // A segment starts at the heights the last one ended at.
    for w in t.segments.windows(2) {
        assert!((w[0].z[2] - w[1].z[0]).abs() < 1e-9 && (w[0].z[3] - w[1].z[1]).abs() < 1e-9, "{} -> {}", w[0].name, w[1].name);
    }
}

#[test]
fn the_bundled_tracks_are_flat() {
    for name in ["opgd-speedway", "opgd-oval"] {
        let t = Track::load(name).unwrap();
        assert!(t.segments.iter().all(|s| s.z == [0.0; 4]), "{name}");
    }
}

#[test]
fn a_car_rolling_uphill_slows_sooner_than_downhill() {
    // Coast (no pedals) from 100 km/h from the foot of g-track-1's hill and
    // from its top: gravity takes speed uphill and gives it downhill.
    let track = Arc::new(g_track_1());
    let start = |name: &str| track.segments.iter().find(|s| &*s.name == name).unwrap().start_dist + 1.0;
    let coast = |dist: f64| {
        let mut s = Session::new(SessionConfig::new(track.clone()));
        let mut sensors = s.reset_rolling(0, dist, 0.0, 100.0 / 3.6);
        for _ in 0..100 {
            sensors = s.step(&runtime::Action { gear: 3, ..runtime::Action::default() });
        }
        sensors.speed_x
    };
    let (uphill, downhill) = (coast(start("segment line6b")), coast(start("segment line6c")));
    assert!(uphill + 2.0 < downhill, "after 2 s: uphill {uphill:.1} km/h, downhill {downhill:.1} km/h");
}

/// A car's summed wheel loads over the last physics step of the first tick
/// after it is set down rolling at `kmh` at `dist` m of `track`, and the
/// road's vertical curvature where it was set down (its springs settled
/// on it there, and follow the road's curve with a lag).
fn loads_at(track: &Arc<Track>, dist: f64, kmh: f64) -> (f64, f64) {
    let mut s = Session::new(SessionConfig::new(track.clone()));
    s.reset_rolling(0, dist, 0.0, kmh / 3.6);
    let set_down = s.cars()[0].track_pos;
    s.step(&runtime::Action { gear: 4, ..runtime::Action::default() });
    let car = &s.cars()[0];
    (car.wheels.iter().map(|w| w.load).sum(), track.segments[set_down.segment].z_curvature_at(set_down.along))
}

#[test]
fn a_crest_lightens_the_car_and_a_dip_presses_it_down() {
    // e-track-2 climbs at 10 % to a crest at 1,885 m and falls at 10 %
    // from 1,930 m: over the crest the profile curves down by 0.0056 /m,
    // which at 150 km/h asks 0.98 g of the car to stay on the road; the
    // dip after 1,940 m curves up by about 0.002 /m.
    let hilly = Arc::new(Track::load("e-track-2").unwrap());
    let flat = Arc::new(Track::load("opgd-speedway").unwrap());
    let kmh = 150.0;
    let (level, _) = loads_at(&flat, 100.0, kmh);
    // Crawling over the crest, the car weighs what it does on the level.
    let (weight, _) = loads_at(&flat, 100.0, 10.0);
    let (crawl, _) = loads_at(&hilly, 1882.0, 10.0);
    assert!((crawl / weight - 1.0).abs() < 0.02, "crawling over the crest {crawl:.0} N, on the level {weight:.0} N");
    // At speed, on springs settled to the road's curve, the crest takes
    // m v^2 |d2z/ds2| off (here all but the downforce) and the dip adds it
    // (and a little ground effect: the body sits lower on its springs).
    let (over_the_crest, crest) = loads_at(&hilly, 1882.0, kmh);
    assert!(crest < -0.005, "the crest's curvature {crest}");
    assert!(over_the_crest < level - 0.9 * weight, "over the crest {over_the_crest:.0} N, on the level {level:.0} N (weight {weight:.0} N)");
    let (in_the_dip, dip) = loads_at(&hilly, 1953.0, kmh);
    let expected = weight * (kmh / 3.6f64).powi(2) / 9.81 * dip;
    assert!(dip > 0.001 && ((in_the_dip - level) / expected - 1.0).abs() < 0.10, "in the dip {in_the_dip:.0} N, on the level {level:.0} N: {expected:.0} N more expected");
}

#[test]
fn the_car_reports_its_speed_up_the_slope_as_torcs_does() {
    // SCR's speedZ is the car's vertical speed: TORCS's car rising up a
    // 10 % grade at 155 km/h reports about +16 km/h (e-track-2 at 1,850 m).
    let track = Arc::new(g_track_1());
    // The middle sub-segment of the XML segment (its spline is steepest there).
    let seg = |name: &str| {
        let subs: Vec<_> = track.segments.iter().filter(|s| &*s.name == name).collect();
        subs[subs.len() / 2].clone()
    };
    let vertical = |seg: &sim::track::Segment| {
        let mut s = Session::new(SessionConfig::new(track.clone()));
        s.reset_rolling(0, seg.start_dist + seg.length / 2.0, 0.0, 100.0 / 3.6);
        let sensors = s.step(&runtime::Action { gear: 3, ..runtime::Action::default() });
        (sensors.speed_z as f64, sensors.speed_x as f64 * seg.slope_at(seg.length / 2.0).0.tan())
    };
    let (up, down) = (vertical(&seg("segment line6b")), vertical(&seg("segment line6c")));
    assert!(up.1 > 4.0 && (up.0 - up.1).abs() < 0.2, "up the hill: {:.2} km/h, the grade asks {:.2}", up.0, up.1);
    assert!(down.1 < -4.0 && (down.0 - down.1).abs() < 0.2, "down the hill: {:.2} km/h, the grade asks {:.2}", down.0, down.1);
    let flat = Arc::new(Track::load("opgd-speedway").unwrap());
    let mut s = Session::new(SessionConfig::new(flat));
    s.reset_rolling(0, 100.0, 0.0, 100.0 / 3.6);
    // On the flat only the springs move it, and the pitch under engine
    // braking (each axle pushed as hard as its mass) barely does: TORCS's
    // rigid body pitches about its centre of gravity.
    for _ in 0..30 {
        let speed_z = s.step(&runtime::Action { gear: 3, ..runtime::Action::default() }).speed_z;
        assert!(speed_z.abs() < 0.01, "{speed_z} km/h on the flat");
    }
}

#[test]
fn the_body_rides_its_springs_over_a_crest() {
    // TORCS's car rises on its springs over e-track-2's crest at 145 km/h
    // (SCR `z` 0.33 to 0.38 m), and its wheels unload as the springs let
    // them, not at once: where the road's curve steps (its profile's
    // sub-segments), the load follows over the next ticks.
    let hilly = Arc::new(Track::load("e-track-2").unwrap());
    let mut s = Session::new(SessionConfig::new(hilly.clone()));
    s.reset_rolling(0, 1840.0, 0.0, 150.0 / 3.6);
    let (mut lowest, mut highest) = (f32::MAX, f32::MIN);
    let mut last: Option<(f64, f64)> = None;
    let mut steps = 0;
    for _ in 0..60 {
        let sensors = s.step(&runtime::Action { gear: 4, accel: 0.5, ..runtime::Action::default() });
        let car = &s.cars()[0];
        let load: f64 = car.wheels.iter().map(|w| w.load).sum();
        let v = sensors.speed_x as f64 / 3.6;
        let curve = (car.params.mass + car.fuel) * v * v * hilly.segments[car.track_pos.segment].z_curvature_at(car.track_pos.along);
        if let Some((last_load, last_curve)) = last {
            if (curve - last_curve).abs() > 1000.0 {
                steps += 1;
                assert!(
                    (load - last_load).abs() < 0.5 * (curve - last_curve).abs(),
                    "at {:.1} m the curve's load stepped by {:.0} N and the wheels' by {:.0} N in one tick",
                    sensors.dist_from_start,
                    curve - last_curve,
                    load - last_load
                );
            }
        }
        last = Some((load, curve));
        lowest = lowest.min(sensors.z);
        highest = highest.max(sensors.z);
    }
    assert!(steps >= 5, "the crest's curve stepped {steps} times");
    assert!(highest - lowest > 0.03, "the body rose from {lowest:.3} to {highest:.3} m over the crest");
}

#[test]
fn a_car_landing_on_its_floor_is_damaged_as_in_torcs() {
    // g-track-3 throws a car at 150 km/h into the air at 760 m; TORCS's
    // lands at 771 m with its floor on the road (collide.cpp
    // SimCarCollideZ) and takes 19 points of damage. Driven over slowly,
    // the crest does nothing.
    let track = Arc::new(Track::load("g-track-3").unwrap());
    let damage_over_the_crest = |kmh: f64| {
        let mut s = Session::new(SessionConfig::new(track.clone()));
        let mut sensors = s.reset_rolling(0, 700.0, 0.0, kmh / 3.6);
        let mut airborne = false;
        while sensors.dist_from_start < 800.0 {
            // Held on the centre line, at about the speed it started at.
            let steer = (sensors.angle - 0.5 * sensors.track_pos) / 0.37;
            let accel = if (sensors.speed_x as f64) < kmh { 0.6 } else { 0.2 };
            sensors = s.step(&runtime::Action { steer, accel, gear: if kmh > 100.0 { 4 } else { 2 }, ..runtime::Action::default() });
            airborne |= sensors.z > 0.45;
        }
        (sensors.damage, airborne)
    };
    let (fast, flew) = damage_over_the_crest(150.0);
    assert!(flew && (10.0..=60.0).contains(&fast), "at 150 km/h: damage {fast}, in the air {flew}");
    assert_eq!(damage_over_the_crest(60.0), (0.0, false), "at 60 km/h");
}
