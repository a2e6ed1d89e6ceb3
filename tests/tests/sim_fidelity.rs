//! The reference controller closed-loop in the simulator against real TORCS
//! (g-track-1, car1-trb1): lap times and the speed trace of the capture.

use std::sync::Arc;

use runtime::scr;
use sim::{reference::ReferenceDriver, Session, SessionConfig, Track};

/// Runs the reference controller for `ticks` ticks, or until `laps` laps.
fn run(ticks: usize, laps: u32) -> (Session, Vec<runtime::Sensors>) {
    let track = Arc::new(Track::load("g-track-1").expect("g-track-1 from torcs-data (make test installs it)"));
    let mut session = Session::new(SessionConfig::new(track));
    let mut driver = ReferenceDriver::default();
    let mut s = session.reset(1);
    let mut stream = vec![s];
    for _ in 0..ticks {
        let a = driver.act(&s);
        s = session.step(&a);
        stream.push(s);
        if session.laps(0) >= laps {
            break;
        }
    }
    (session, stream)
}

/// The sensor messages of the g-track-1 capture, in order.
fn captured_sensors() -> Vec<runtime::Sensors> {
    tests::torcs_trace("g-track-1.scr-trace.gz")
        .iter()
        .filter_map(|l| l.strip_prefix("S "))
        .filter_map(|b| scr::parse_sensors(b.as_bytes()).ok())
        .collect()
}

/// Measured: -0.06 and -0.02 % (-0.25 / -0.32 % before the bumps' loads
/// averaged out, with the cornering stiffness at 0.9 of wheel.cpp's).
#[test]
fn reference_laps_within_one_percent_of_torcs() {
    // TORCS ticks are 10 or 11 physics steps, so its 7061 ticks are longer
    // than 7061 of ours: run to the end of lap 2 instead.
    let (session, _) = run(10_000, 2);
    let laps = session.results()[0].lap_times.clone();
    eprintln!("sim laps {laps:?} vs TORCS [75.146, 71.492]");
    assert!(laps.len() >= 2, "two laps in the capture's tick count: {laps:?}");
    assert!((laps[0] / 75.146 - 1.0).abs() <= 0.01, "lap 1 {:.3}", laps[0]);
    assert!((laps[1] / 71.492 - 1.0).abs() <= 0.01, "lap 2 {:.3}", laps[1]);
}

/// The speed from the first second on, against the capture at equal race
/// time. Measured: during 1-4 s (the wheel-spin moments around the
/// 1-2-1-2 shifts, which rpm spikes time) 3.7 % off on average, 9.1 % at
/// worst; during 4-15 s 0.6 % on average, 1.5 % at worst. (With the bumps'
/// mean load left on the wheels and the cornering stiffness at 0.9 of
/// wheel.cpp's: 4.3 / 12.7 % and 0.8 / 2.3 %; with the engine
/// locked to the wheels through each clutch release: 7.1 / 13.8 % and
/// 1.7 / 6.5 %; before the road's bumps were modelled: 4.4 / 8.0 % and
/// 1.5 / 4.4 %, the bumps bringing the traction-control client's g-track-1
/// lap from 5.9 % to 0.7 % off.)
#[test]
fn speed_over_the_first_15_s_tracks_torcs() {
    let torcs = captured_sensors();
    let (_, ours) = run(800, 1);
    // Compare at equal race time (TORCS's ticks are not all 0.02 s long).
    let ours_at = |t: f32| {
        let k = ours.partition_point(|o| o.cur_lap_time < t).clamp(1, ours.len() - 1);
        let (a, b) = (&ours[k - 1], &ours[k]);
        let w = ((t - a.cur_lap_time) / (b.cur_lap_time - a.cur_lap_time)).clamp(0.0, 1.0);
        a.speed_x + w * (b.speed_x - a.speed_x)
    };
    // (worst, sum, count) of the relative error in each window.
    let (mut launch, mut cruise) = ((0.0f32, 0.0f32, 0), (0.0f32, 0.0f32, 0));
    for t in torcs.iter().filter(|t| t.last_lap_time == 0.0 && t.dist_raced < 1000.0) {
        let err = (ours_at(t.cur_lap_time) - t.speed_x).abs() / t.speed_x.max(1.0);
        let window = match t.cur_lap_time {
            x if (1.0..4.0).contains(&x) => &mut launch,
            x if (4.0..15.0).contains(&x) => &mut cruise,
            _ => continue,
        };
        *window = (window.0.max(err), window.1 + err, window.2 + 1);
    }
    let mean = |w: (f32, f32, i32)| w.1 / w.2.max(1) as f32;
    eprintln!(
        "speedX error: 1-4 s mean {:.1} % worst {:.1} %, 4-15 s mean {:.1} % worst {:.1} %",
        mean(launch) * 100.0,
        launch.0 * 100.0,
        mean(cruise) * 100.0,
        cruise.0 * 100.0
    );
    assert!(launch.2 > 100 && cruise.2 > 400, "the capture covers both windows");
    assert!(mean(launch) <= 0.05 && launch.0 <= 0.15, "during 1-4 s: mean {} worst {}", mean(launch), launch.0);
    assert!(mean(cruise) <= 0.01 && cruise.0 <= 0.03, "during 4-15 s: mean {} worst {}", mean(cruise), cruise.0);
}

/// The ticks of `stream` whose gear is one above the tick before's, from
/// second gear up: where the clutch releases after an upshift.
fn upshifts(stream: &[runtime::Sensors]) -> Vec<usize> {
    (1..stream.len()).filter(|&i| stream[i - 1].gear >= 1 && stream[i].gear == stream[i - 1].gear + 1).collect()
}

/// What the engine reads while the clutch releases after an upshift
/// (0.15 s): TORCS opens the clutch from the second physics step of the
/// release, so the engine runs free of the wheels, slowing from where the
/// change left it (transmission.cpp, engine.cpp); locked to the wheels it
/// would read their speed in the new gear. For the capture's upshifts into
/// 2nd and 3rd, the rpm 3 ticks after each change against TORCS's: measured
/// -1.4 and +1.4 % (locked to the wheels, as the simulator was before: 44 %
/// under in 2nd, where the launch's wheel spin has just stopped). The
/// capture's one upshift into 4th (lap 2, 1,513 m) came from a single tick
/// over the controller's 8,500 rpm at its 150 km/h cap, where TORCS reads
/// 8,096 rpm on average and 8,540 at most; the simulator reads 8,064 there,
/// 8,450 at most over 8 laps, so it need not shift at all.
#[test]
fn the_engine_runs_free_while_the_clutch_releases_after_an_upshift() {
    let torcs = captured_sensors();
    let (_, ours) = run(8000, 2);
    let rpm_after = |stream: &[runtime::Sensors], gear: i32| {
        let i = *upshifts(stream).iter().find(|&&i| stream[i].gear == gear).expect("an upshift into that gear");
        (stream[i + 3].rpm, stream[i + 3].gear)
    };
    for gear in 2..=3 {
        let ((theirs, tg), (mine, mg)) = (rpm_after(&torcs, gear), rpm_after(&ours, gear));
        eprintln!("3 ticks into {gear}: TORCS {theirs:.0} rpm (gear {tg}), simulator {mine:.0} rpm (gear {mg})");
        assert!((mine / theirs - 1.0).abs() <= 0.05, "3 ticks into gear {gear}: {mine:.0} rpm against TORCS's {theirs:.0}");
    }
}
