//! Any bytes as a TORCS track XML: a typed error, or a track that makes
//! sense: a finite lap, segments that close into a ring, and finite
//! rangefinders for a car on each of the first grid slots.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use sim::{session::SCR_FAN, track::{Track, MAX_RING_GAP}};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    // No folder of entities to read: the track stands alone.
    let Ok(track) = Track::parse(&text, Path::new("/nonexistent/fuzz.xml")) else { return };
    assert!(track.length.is_finite() && track.length > 0.0, "lap length {}", track.length);
    let (first, last) = (&track.segments[0], track.segments.last().unwrap());
    let end = last.world(last.length, 0.0);
    let gap = (end[0] - first.start[0]).hypot(end[1] - first.start[1]);
    assert!(gap <= MAX_RING_GAP, "the ring is open by {gap} m");
    for slot in 0..4 {
        let (p, yaw) = track.grid_slot(slot);
        assert!(p.iter().chain([&yaw]).all(|v| v.is_finite()), "grid slot {slot} at {p:?} {yaw}");
        let pos = track.locate(p, 0);
        let half = track.segments[pos.segment].width / 2.0;
        let dist = track.dist(&pos) as f32;
        let ranges = track.rangefinders_at(dist, (pos.to_middle / half) as f32, 0.0, &SCR_FAN);
        assert!(ranges.iter().all(|r| r.is_finite()), "grid slot {slot}: {ranges:?}");
    }
});
