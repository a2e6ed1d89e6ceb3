//! The simulator's rangefinders against real TORCS: for every on-track sensor
//! message of the g-track-1 capture, the beams computed from the message's
//! own pose (distFromStart, trackPos, angle) match the `track` values TORCS
//! sent. Needs torcs-data (`make test` installs it).

use runtime::scr::{self, Init};
use sim::Track;

const SCR_FAN: [f32; 19] =
    [-90., -75., -60., -45., -30., -20., -15., -10., -5., 0., 5., 10., 15., 20., 30., 45., 60., 75., 90.];

fn g_track_1() -> Track {
    Track::load("g-track-1").unwrap_or_else(|e| {
        panic!("g-track-1 from torcs-data is needed (apt-get install torcs-data, or `make test`): {e}")
    })
}

fn errors(trace: &str, angles: &[f32; 19]) -> (Vec<f64>, usize) {
    let track = g_track_1();
    let mut errors = Vec::new();
    let mut off_track = 0;
    for line in tests::torcs_trace(trace) {
        let Some(body) = line.strip_prefix("S ") else { continue };
        let Ok(s) = scr::parse_sensors(body.as_bytes()) else { continue };
        let beams = track.rangefinders_at(s.dist_from_start, s.track_pos, s.angle, angles);
        if s.track_pos.abs() > 1.0 {
            assert_eq!(beams, [-1.0; 19]);
            off_track += 1;
            continue;
        }
        for (ours, torcs) in beams.iter().zip(s.track) {
            if torcs < 200.0 {
                errors.push((ours - torcs).abs() as f64);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    (errors, off_track)
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p) as usize]
}

#[test]
fn g_track_1_beams_match_torcs() {
    let (e, _) = errors("g-track-1.scr-trace.gz", &SCR_FAN);
    let (median, p95) = (pct(&e, 0.5), pct(&e, 0.95));
    eprintln!("rangefinders vs TORCS: {} beams, median {median:.4} m, p95 {p95:.4} m, max {:.3} m", e.len(), e[e.len() - 1]);
    assert!(median <= 0.1, "median {median}");
    assert!(p95 <= 1.0, "p95 {p95}");
}

#[test]
fn off_track_capture_reads_minus_one_where_torcs_did() {
    // That capture used its own fan; take it from its rangefinder layout.
    let angles = Init::scr(runtime::scr::DEFAULT_ANGLES).angles;
    let (_, off) = errors("g-track-1-offtrack.scr-trace.gz", &angles);
    assert!(off > 100, "the capture leaves the track ({off} ticks off)");
}

#[test]
fn every_torcs_track_loads() {
    let data = sim::track::torcs_data_dir();
    let files = Track::all_in(&data);
    assert!(files.len() >= 30, "torcs-data has {} tracks under {}", files.len(), data.display());
    for file in files {
        let track = Track::from_file(&file).unwrap_or_else(|e| panic!("{e}"));
        // The ring closes: the last segment ends where the first starts.
        let last = track.segments.last().unwrap();
        let end = last.world(last.length, 0.0);
        let gap = (end[0] - track.segments[0].start[0]).hypot(end[1] - track.segments[0].start[1]);
        assert!(gap < 1.0, "{}: ring does not close ({gap:.2} m)", file.display());
        assert!(track.length > 100.0);
    }
}
