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
