//! Every line of the real TORCS 1.3.7 captures (tests/data/torcs/) parses,
//! and the server-side emit reproduces each sensor message byte for byte.

use runtime::scr::{self, ServerMessage};
use tests::torcs_trace as trace;

fn check(name: &str, expected_sensor_lines: usize) {
    let mut counts = [0usize; 3];
    let mut buf = [0u8; scr::MAX_MESSAGE_LEN];
    for (n, line) in trace(name).iter().enumerate() {
        let (kind, body) = line.split_at(2);
        match kind {
            "S " => {
                let message = ServerMessage::parse(body.as_bytes());
                let s = match message.unwrap_or_else(|e| panic!("line {n}: {e}")) {
                    ServerMessage::Sensors(s) => s,
                    // The race's end: TORCS sends these in the sensor slot.
                    ServerMessage::Shutdown | ServerMessage::Restart => continue,
                    ServerMessage::Identified => panic!("line {n}: identified mid-race"),
                };
                let len = scr::emit_sensors(&s, &mut buf).unwrap();
                assert_eq!(buf[len - 1], 0, "NUL-terminated");
                assert_eq!(
                    std::str::from_utf8(&buf[..len - 1]).unwrap(),
                    body,
                    "line {n}: emit differs from TORCS"
                );
                let again = scr::parse_sensors(&buf[..len]).unwrap();
                // Compare bit patterns: -0 and 0 must stay apart.
                assert_eq!(format!("{again:?}"), format!("{s:?}"), "line {n}");
                assert_eq!(ServerMessage::parse(&buf[..len]), Ok(ServerMessage::Sensors(s)));
                counts[0] += 1;
            }
            "A " => {
                let a = scr::parse_action(body.as_bytes()).unwrap_or_else(|e| panic!("line {n}: {e}"));
                assert!((-1..=6).contains(&a.gear) && (-90..=90).contains(&a.focus), "line {n}");
                counts[1] += 1;
            }
            "R " => {
                assert_eq!(ServerMessage::parse(body.as_bytes()), Ok(ServerMessage::Identified));
                counts[2] += 1;
            }
            _ => panic!("line {n}: unknown kind {kind:?}"),
        }
    }
    assert_eq!(counts[0], expected_sensor_lines, "sensor lines in {name}");
    assert!(counts[1] + 1 >= counts[0], "an action answers each sensor message");
}

#[test]
fn g_track_1_two_laps() {
    check("g-track-1.scr-trace.gz", 7061);
}

#[test]
fn g_track_1_off_track() {
    check("g-track-1-offtrack.scr-trace.gz", 900);
    // Off the track every rangefinder reads -1, as the design says.
    let off = trace("g-track-1-offtrack.scr-trace.gz")
        .iter()
        .filter_map(|l| l.strip_prefix("S "))
        .filter_map(|b| scr::parse_sensors(b.as_bytes()).ok())
        .filter(|s| s.track_pos.abs() > 1.0)
        .inspect(|s| assert_eq!(s.track, [-1.0; 19]))
        .count();
    assert!(off > 0, "the capture leaves the track");
}
