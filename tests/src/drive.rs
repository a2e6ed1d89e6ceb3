//! A test's own client, driven lap by lap in real TORCS and in the
//! simulator: what both saw and did, tick by tick, to compare the two.

use std::sync::Arc;

use runtime::{Action, Sensors};
use sim::{Session, SessionConfig, Track};

use crate::torcs;

/// What a drive saw and did, tick by tick.
pub type Stream = Vec<(Sensors, Action)>;

/// `act` drives `laps` laps of `track` in real TORCS, through the project's
/// robot on `port` (`make torcs` first), in lockstep.
pub fn in_torcs(track: &str, laps: u32, port: u16, mut act: impl FnMut(&Sensors) -> Action) -> Stream {
    let race = torcs::race_in_lockstep(track, laps, port);
    let mut stream = Vec::new();
    torcs::record(port, |s| {
        let a = act(s);
        stream.push((*s, a));
        a
    });
    let out = race.join().expect("race thread");
    assert!(out.status.success(), "torcs/race: {}", String::from_utf8_lossy(&out.stderr));
    stream
}

/// `act` drives `laps` laps of `track` in the simulator, in process.
pub fn in_sim(track: &str, laps: u32, act: impl FnMut(&Sensors) -> Action) -> Stream {
    in_sim_watching(track, laps, act, |_, _| {})
}

/// [`in_sim`], with `watch` shown the session and its sensors after every
/// step (what the simulator knows and SCR does not carry).
pub fn in_sim_watching(
    track: &str,
    laps: u32,
    mut act: impl FnMut(&Sensors) -> Action,
    mut watch: impl FnMut(&Session, &Sensors),
) -> Stream {
    let track = Arc::new(Track::load(track).unwrap_or_else(|e| panic!("{track}: {e}")));
    let mut session = Session::new(SessionConfig::new(track));
    let mut s = session.reset(1);
    let mut stream = Vec::new();
    for _ in 0..60_000 {
        let a = act(&s);
        stream.push((s, a));
        s = session.step(&a);
        watch(&session, &s);
        if session.laps(0) >= laps {
            break;
        }
    }
    // The sensors after the last step carry the last lap's time.
    stream.push((s, Action::default()));
    stream
}

/// Lap times read off a stream: each change of `lastLapTime`.
pub fn lap_times(stream: &[(Sensors, Action)]) -> Vec<f32> {
    let mut laps = Vec::new();
    let mut last = 0.0;
    for (s, _) in stream {
        if s.last_lap_time != last && s.last_lap_time > 0.0 {
            laps.push(s.last_lap_time);
        }
        last = s.last_lap_time;
    }
    laps
}
