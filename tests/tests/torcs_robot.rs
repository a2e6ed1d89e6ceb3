//! The project's SCR robot in real TORCS 1.3.7 (`make torcs`): its messages
//! have the real server's structure and number style, the reference
//! controller of the capture drives the same race through it, and two cars
//! of the bot's built-in driver complete a lap of g-track-1.

use runtime::scr;
use sim::reference::ReferenceDriver;
use tests::torcs;

/// `(name v v ...)` groups of a sensor message: names and value counts.
fn structure(message: &str) -> Vec<(String, usize)> {
    message
        .split('(')
        .filter(|g| !g.is_empty())
        .map(|g| {
            let mut words = g.trim_end_matches(')').split(' ');
            (words.next().unwrap().to_string(), words.count())
        })
        .collect()
}

#[test]
fn reference_controller_through_the_robot_matches_the_capture() {
    if !torcs::available("reference_controller_through_the_robot_matches_the_capture") {
        return;
    }
    let port = 3101;
    let race = torcs::race_for_client("g-track-1", 2, port);
    let mut driver = ReferenceDriver::default();
    let ours = torcs::record(port, |s| driver.act(s));
    let out = race.join().unwrap();
    assert!(out.status.success(), "torcs/race: {}", String::from_utf8_lossy(&out.stderr));

    let capture: Vec<String> =
        tests::torcs_trace("g-track-1.scr-trace.gz").into_iter().filter_map(|l| l.strip_prefix("S ").map(str::to_string)).collect();
    // The capture's last line in the sensor slot is `***shutdown***`.
    let want = structure(&capture[0]);
    let mut buf = [0u8; scr::MAX_MESSAGE_LEN];
    for (n, m) in ours.iter().enumerate() {
        assert_eq!(m.last(), Some(&0), "message {n} is NUL-terminated");
        let text = std::str::from_utf8(&m[..m.len() - 1]).unwrap();
        assert_eq!(structure(text), want, "message {n}: groups and value counts as TORCS's");
        // The number style: the runtime's emit writes TORCS's %g exactly.
        let s = scr::parse_sensors(m).unwrap_or_else(|e| panic!("message {n}: {e}"));
        let len = scr::emit_sensors(&s, &mut buf).unwrap();
        assert_eq!(&buf[..len], &m[..], "message {n}: number style");
    }
    // Before the green light the car stands where the capture's stood: the
    // rangefinders agree to the centimetre. Focus readings come at the same
    // ticks all race long (the previous tick's request, the cooldown).
    let theirs_s: Vec<runtime::Sensors> = capture.iter().filter_map(|l| scr::parse_sensors(l.as_bytes()).ok()).collect();
    let ours_s: Vec<runtime::Sensors> = ours.iter().map(|m| scr::parse_sensors(m).unwrap()).collect();
    for (n, (o, t)) in ours_s.iter().zip(&theirs_s).take_while(|(_, t)| t.cur_lap_time < 0.0).enumerate() {
        for (k, (a, b)) in o.track.iter().zip(&t.track).enumerate() {
            assert!((a - b).abs() <= 0.01, "prestart message {n} beam {k}: {a} vs TORCS {b}");
        }
    }
    let focus_ticks = |s: &[runtime::Sensors]| -> Vec<usize> { s.iter().enumerate().filter(|(_, s)| s.focus[0] >= 0.0).map(|(i, _)| i).collect() };
    let (mine_f, theirs_f) = (focus_ticks(&ours_s), focus_ticks(&theirs_s));
    let common = mine_f.len().min(theirs_f.len());
    assert!(common > 100, "focus readings: {} and {}", mine_f.len(), theirs_f.len());
    // The cooldown is 1 s of race time; exactly where a reading falls when
    // the gap is 1.000 s depends on the original's rounding, so a reading
    // may come a tick later there: allow that, never a drift.
    let worst = (0..common).map(|k| mine_f[k].abs_diff(theirs_f[k])).max().unwrap();
    eprintln!("focus: {} readings here, {} in the capture, worst offset {worst} ticks", mine_f.len(), theirs_f.len());
    assert!(worst <= 1, "focus readings here {mine_f:?}, in the capture {theirs_f:?}");

    // The same controller in the same TORCS: the same race as the capture.
    let laps = |stream: Vec<runtime::Sensors>| {
        let mut laps: Vec<f32> = stream.iter().map(|s| s.last_lap_time).filter(|&t| t > 0.0).collect();
        laps.dedup();
        laps
    };
    let theirs = laps(capture.iter().filter_map(|l| scr::parse_sensors(l.as_bytes()).ok()).collect());
    let mine = laps(ours.iter().map(|m| scr::parse_sensors(m).unwrap()).collect());
    eprintln!("laps: robot {mine:?} s, capture {theirs:?} s; {} messages (capture {})", ours.len(), capture.len());
    assert_eq!(mine.len(), 2, "two laps through the robot: {mine:?}");
    for (lap, (m, t)) in mine.iter().zip(&theirs).enumerate() {
        assert!((m - t).abs() <= 0.005 * t, "lap {}: {m} s vs the capture's {t} s", lap + 1);
    }
}

#[test]
fn built_in_driver_laps_g_track_1() {
    if !torcs::available("built_in_driver_laps_g_track_1") {
        return;
    }
    // Two SCR cars of the one module, each on its own port and bot.
    let out = torcs::race(&["--track", "g-track-1", "--laps", "1", "--port", "3111", "--scr-cars", "2", "--json"]);
    assert!(out.status.success(), "torcs/race: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}");
    for car in ["scr 0", "scr 1"] {
        let row = text.split(&format!("\"name\": \"{car}\"")).nth(1).unwrap_or_else(|| panic!("{car} in the results: {text}"));
        let row = &row[..row.find('}').unwrap()];
        assert!(row.contains("\"laps\": 1,"), "{car} completes the lap: {row}");
    }
}

#[test]
fn grid_back_starts_the_scr_car_behind_the_robots() {
    if !torcs::available("grid_back_starts_the_scr_car_behind_the_robots") {
        return;
    }
    // Also every car's telemetry (scripts/lap_compare.py reads it).
    let cars = std::env::temp_dir().join(format!("scr-cars-{}.txt", std::process::id()));
    let out = std::process::Command::new(torcs::root().join("torcs/race"))
        .env("SCR_TELEMETRY_CARS", &cars)
        .args(["--track", "g-track-1", "--laps", "2", "--port", "3121", "--opponents", "berniw", "--grid", "back"])
        .args(["--keep", "--json"])
        .current_dir(torcs::root())
        .output()
        .expect("torcs/race runs");
    assert!(out.status.success(), "torcs/race: {}", String::from_utf8_lossy(&out.stderr));
    let telemetry = std::fs::read_to_string(&cars).expect("SCR_TELEMETRY_CARS written");
    // scripts/lap_compare.py puts the two cars' fastest laps side by side.
    let compare = std::process::Command::new("python3")
        .arg(torcs::root().join("scripts/lap_compare.py"))
        .arg(&cars)
        .output()
        .expect("python3 runs");
    let _ = std::fs::remove_file(&cars);
    let text = String::from_utf8_lossy(&compare.stdout);
    assert!(compare.status.success(), "lap_compare: {}", String::from_utf8_lossy(&compare.stderr));
    assert!(text.starts_with("berniw: ") && text.contains("| 0-100 |") && text.contains("sectors that cost scr the most"), "{text}");
    let names: Vec<&str> = telemetry.lines().filter(|l| l.starts_with('#')).collect();
    assert!(names.len() == 2 && names[0].starts_with("# 0 berniw ") && names[1].starts_with("# 1 scr "), "the grid, named once: {names:?}");
    for car in ["0", "1"] {
        let rows: Vec<Vec<f64>> = telemetry
            .lines()
            .filter(|l| !l.starts_with('#') && l.split(' ').nth(1) == Some(car))
            .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert!(rows.len() > 2000, "car {car}: a tick per row for a lap: {}", rows.len());
        assert!(rows.windows(2).all(|w| w[1][0] > w[0][0]), "car {car}: in time order");
        assert!(rows.iter().any(|r| r[2] >= 1.0 && r[4] > 30.0), "car {car}: laps and speed (m/s) move");
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    let home = stderr.lines().find_map(|l| l.strip_prefix("kept ")).unwrap_or_else(|| panic!("kept HOME in {stderr}"));
    let xml = std::fs::read_to_string(std::path::Path::new(home).join("race.xml")).unwrap();
    let _ = std::fs::remove_dir_all(home);
    // The drivers list is the grid: berniw first (pole), the SCR car second.
    let (berniw, scr) = (xml.find("val=\"berniw\"").expect("berniw"), xml.find("val=\"scr\"").expect("scr"));
    assert!(berniw < scr, "{xml}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("\"module\": \"scr\"") && text.contains("\"module\": \"berniw\""), "{text}");
}
