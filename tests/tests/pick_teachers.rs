//! `scripts/pick_teachers.py`: from a tour of candidate policies, each
//! track's teacher is its fastest clean driver, and a track nobody drives
//! cleanly gets the fallback.

use std::path::Path;

#[test]
fn each_track_gets_its_fastest_clean_driver_or_the_fallback() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::temp_dir().join(format!("pick-teachers-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let candidates = dir.join("cands");
    std::fs::create_dir_all(&candidates).unwrap();
    for name in ["fast", "safe", "fallback"] {
        std::fs::write(candidates.join(format!("{name}.model")), name).unwrap();
    }
    // sim_tour.py's table: `*` is not clean; the fastest lap here is not clean.
    let tour = "\
| policy | clean of 14 | summed best laps (clean) | a-track | b-track | c-track |
|---|---|---|---|---|---|
| cands/fast | 1 | 60.00 | 59.00* | 60.00 | no lap |
| cands/safe | 2 | 130.00 | 61.00 | 70.00 | 75.00* |
";
    std::fs::write(dir.join("tour.md"), tour).unwrap();
    let teachers = dir.join("teachers");
    let out = std::process::Command::new("python3")
        .arg(root.join("scripts/pick_teachers.py"))
        .arg("--tour")
        .arg(dir.join("tour.md"))
        .arg("--models-from")
        .arg(&candidates)
        .arg("--fallback")
        .arg(candidates.join("fallback.model"))
        .arg("--out")
        .arg(&teachers)
        .output()
        .expect("python3 runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let teacher = |track: &str| std::fs::read_to_string(teachers.join(format!("{track}.model"))).unwrap();
    assert_eq!(teacher("a-track"), "safe", "fast's lap there is not clean");
    assert_eq!(teacher("b-track"), "fast");
    assert_eq!(teacher("c-track"), "fallback");
    let _ = std::fs::remove_dir_all(&dir);
}
