//! The `sim` command line: what scripts read from it.

use std::process::Command;

fn sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sim")).args(args).output().expect("sim runs")
}

/// `sim plan --json` is what `scripts/pick_teachers.py --plans` reads: the
/// settings as given, and per track its drive with as many lap times as laps.
#[test]
fn plan_json_gives_the_settings_and_each_tracks_drive() {
    let out = sim(&["plan", "--tracks", "opgd-oval", "--rounds", "0", "--laps", "2", "--margin", "2.5", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!(report["settings"]["margin"], 2.5);
    assert_eq!(report["settings"]["laps"], 2);
    let tracks = report["tracks"].as_array().expect("a list of tracks");
    assert_eq!(tracks.len(), 1);
    let oval = &tracks[0];
    assert_eq!(oval["track"], "opgd-oval");
    assert_eq!(oval["rounds"], 0);
    let laps = oval["lap_times"].as_array().expect("lap times").len();
    assert!(laps <= 2, "{oval}");
    if oval["clean"] == true {
        assert_eq!(laps, 2, "a clean drive drives every lap: {oval}");
        assert!(oval["best_lap"].as_f64().is_some_and(|b| b > 0.0), "{oval}");
    }
}

/// Settings no planner can use are refused with what is wrong, before any
/// track is driven.
#[test]
fn plan_refuses_bad_settings_and_unknown_tracks() {
    let grip = sim(&["plan", "--tracks", "opgd-oval", "--grip=-1"]);
    assert!(!grip.status.success());
    assert!(String::from_utf8_lossy(&grip.stderr).contains("planner grip must be a positive number"), "{}", String::from_utf8_lossy(&grip.stderr));
    let track = sim(&["plan", "--tracks", "no-such-track", "--rounds", "0"]);
    assert!(!track.status.success());
    assert!(String::from_utf8_lossy(&track.stderr).contains("cannot load track `no-such-track`"), "{}", String::from_utf8_lossy(&track.stderr));
}

/// `sim generate` writes each generated course as TORCS XML that loads as
/// the same track as its name, and a map; the planner drives the name.
#[test]
fn generate_writes_the_named_courses_xml_and_map() {
    let dir = std::env::temp_dir().join(format!("sim-generate-{}", std::process::id()));
    for (family, seeds) in [("gen", "3,4"), ("gen2", "3"), ("gen3", "3")] {
        let out = sim(&["generate", "--family", family, "--seeds", seeds, "--out", dir.to_str().unwrap()]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        for seed in seeds.split(',') {
            let name = format!("{family}-{seed}");
            let from_file = sim::Track::from_file(&dir.join(format!("{name}.xml"))).expect("the XML loads");
            let by_name = sim::Track::load(&name).expect("the name loads");
            assert_eq!(from_file.segments, by_name.segments);
            let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).expect("a map");
            assert!(svg.starts_with("<svg") && svg.contains("<polyline"), "{svg}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let unknown = sim(&["generate", "--family", "gen9", "--seeds", "1", "--out", dir.to_str().unwrap()]);
    assert!(!unknown.status.success());
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("no family `gen9`"), "{}", String::from_utf8_lossy(&unknown.stderr));
    let plan = sim(&["plan", "--tracks", "gen-3", "--rounds", "0", "--laps", "1"]);
    assert!(plan.status.success(), "{}", String::from_utf8_lossy(&plan.stderr));
    assert!(String::from_utf8_lossy(&plan.stdout).starts_with("gen-3"), "{}", String::from_utf8_lossy(&plan.stdout));
}
