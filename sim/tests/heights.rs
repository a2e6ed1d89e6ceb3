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

/// Holds a car on the centre line at about `kmh`, in `gear`.
fn held_on_centre_line(sensors: &runtime::Sensors, kmh: f64, gear: i32) -> runtime::Action {
    let steer = (sensors.angle - 0.5 * sensors.track_pos) / 0.37;
    let accel = if (sensors.speed_x as f64) < kmh { 0.6 } else { 0.2 };
    runtime::Action { steer, accel, gear, ..runtime::Action::default() }
}

/// Drives over `from`..`to` m of `track` at about `kmh` on the centre
/// line, set down 40 m before: each tick's summed wheel loads (the last
/// physics step's), front and rear, and SCR `z`.
fn over(track: &Arc<Track>, from: f64, to: f64, kmh: f64) -> Vec<([f64; 2], f32)> {
    let mut s = Session::new(SessionConfig::new(track.clone()));
    let mut sensors = s.reset_rolling(0, from - 40.0, 0.0, kmh / 3.6);
    let mut ticks = Vec::new();
    while (sensors.dist_from_start as f64) < to {
        sensors = s.step(&held_on_centre_line(&sensors, kmh, if kmh > 100.0 { 4 } else { 1 }));
        if sensors.dist_from_start as f64 >= from {
            let w = &s.cars()[0].wheels;
            ticks.push(([w[0].load + w[1].load, w[2].load + w[3].load], sensors.z));
        }
    }
    ticks
}

fn mean_load(ticks: &[([f64; 2], f32)]) -> f64 {
    ticks.iter().map(|(l, _)| l[0] + l[1]).sum::<f64>() / ticks.len() as f64
}

#[test]
fn a_crest_lightens_the_car() {
    // e-track-2 climbs at 10 % to a crest at 1,885 m and falls at 10 %
    // after it: over 1,865-1,895 m its grade falls by 0.12, which at
    // 150 km/h asks m v^2 0.0041 /m, 0.7 g, of the car to stay on the
    // road. The profile is TORCS's, planar sub-segments, so the curve
    // comes at their joints: the body's springs take the kicks, and the
    // body rising on them loses ground effect too.
    let hilly = Arc::new(Track::load("e-track-2").unwrap());
    let flat = Arc::new(Track::load("opgd-speedway").unwrap());
    let rise = |d: f64| hilly.segments[hilly.segment_at(d)].rise();
    let curve = (rise(1895.0) - rise(1865.0)) / 30.0;
    assert!(curve < -0.003, "the crest's curvature {curve}");
    // Crawling, the crest weighs what the slope before it does.
    let (crawl, slope) = (mean_load(&over(&hilly, 1865.0, 1895.0, 10.0)), mean_load(&over(&hilly, 1800.0, 1830.0, 10.0)));
    assert!((crawl / slope - 1.0).abs() < 0.015, "crawling over the crest {crawl:.0} N, up the slope {slope:.0} N");
    // At speed it takes off at least m v^2 |curve|, less the speed's
    // downforce, which the level road measures.
    let kmh = 150.0;
    let downforce = mean_load(&over(&flat, 300.0, 330.0, kmh)) - mean_load(&over(&flat, 300.0, 330.0, 10.0));
    let fast = mean_load(&over(&hilly, 1865.0, 1895.0, kmh));
    let m = 1150.0;
    let lost = crawl + downforce - fast;
    assert!(lost > 0.8 * m * (kmh / 3.6f64).powi(2) * -curve, "over the crest at {kmh} km/h {fast:.0} N, crawling {crawl:.0} N, downforce {downforce:.0} N");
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
fn the_body_rides_its_springs_over_a_crest_and_its_wheels_leave_the_road() {
    // TORCS's car rises on its springs over e-track-2's crest at 145 km/h
    // (SCR `z` 0.33 to 0.38 m), and at the joints of the crest's profile
    // its wheels leave the road for a few physics steps (wheel.cpp's
    // SIM_WH_ONAIR: no load, no grip). Crawling, they follow the road.
    let hilly = Arc::new(Track::load("e-track-2").unwrap());
    let off_the_road = |ticks: &[([f64; 2], f32)]| ticks.iter().filter(|(l, _)| l[0] == 0.0 || l[1] == 0.0).count();
    let fast = over(&hilly, 1860.0, 1900.0, 150.0);
    let (lowest, highest) = fast.iter().fold((f32::MAX, f32::MIN), |(lo, hi), (_, z)| (lo.min(*z), hi.max(*z)));
    assert!(highest - lowest > 0.03, "the body rose from {lowest:.3} to {highest:.3} m over the crest");
    assert!(off_the_road(&fast) >= 5, "{} ticks of {} ended with an axle off the road", off_the_road(&fast), fast.len());
    let crawl = over(&hilly, 1860.0, 1900.0, 10.0);
    assert_eq!(off_the_road(&crawl), 0, "crawling");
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
            sensors = s.step(&held_on_centre_line(&sensors, kmh, if kmh > 100.0 { 4 } else { 2 }));
            airborne |= sensors.z > 0.45;
        }
        (sensors.damage, airborne)
    };
    let (fast, flew) = damage_over_the_crest(150.0);
    assert!(flew && (10.0..=60.0).contains(&fast), "at 150 km/h: damage {fast}, in the air {flew}");
    assert_eq!(damage_over_the_crest(60.0), (0.0, false), "at 60 km/h");
}

#[test]
fn the_sub_segment_under_an_axle_is_found_round_the_lap() {
    // Each axle finds the joint it crosses from the centre of gravity's
    // position: the sub-segment an offset ahead or behind, over the line.
    let t = g_track_1();
    for d in (0..t.length as usize).step_by(7).map(|d| d as f64 + 0.3) {
        for offset in [-1.4, 1.3, 5.0] {
            let at = t.pos_at(d, 0.0);
            assert_eq!(t.segment_ahead(&at, offset), t.segment_at(d + offset), "{d} m {offset:+} m");
        }
    }
    // A position off the numbers stays where it is (no walk for ever).
    let mut nonsense = t.pos_at(100.0, 0.0);
    for along in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300] {
        nonsense.along = along;
        assert_eq!(t.segment_ahead(&nonsense, 1.3), nonsense.segment, "{along}");
    }
}
