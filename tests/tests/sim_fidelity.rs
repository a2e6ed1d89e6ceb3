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

/// Measured: -0.05 and -0.09 % (-0.06 / -0.02 % with every tick 10 physics
/// steps and first gear taken without a release; -0.25 / -0.32 % before the
/// bumps' loads averaged out, with the cornering stiffness at 0.9 of
/// wheel.cpp's).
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
/// 1-2-1-2 shifts, which rpm spikes time) 2.8 % off on average, 10.7 % at
/// worst; during 4-15 s 0.6 % on average, 1.5 % at worst. (With every tick
/// 10 physics steps and first gear taken without a release: 3.7 / 9.1 %
/// and 0.6 / 1.5 %; with the bumps'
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
/// -0.2 and +1.8 % (-1.4 and +1.4 % with every tick 10 physics steps; locked to the wheels, as the simulator was before: 44 %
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

/// TORCS calls its robots when its clock, counted in physics steps of
/// 0.002 s in double precision, has moved on by 0.02 s; at some clock values
/// that takes 11 steps, so the capture's ticks are 0.020 or 0.022 s apart
/// (40-70 % of them 0.022 in a race's first 150 s). The simulator's race
/// clock gives every tick of the capture its time: measured, all of them to
/// the millisecond. (Lap times restart at the line, which the two cars need
/// not cross on the same tick: the gaps between ticks are compared.)
#[test]
fn every_tick_comes_when_torcs_calls_its_robots() {
    let torcs = captured_sensors();
    let (_, ours) = run(torcs.len() - 1, u32::MAX);
    let gaps = |stream: &[runtime::Sensors]| stream.windows(2).map(|w| w[1].cur_lap_time - w[0].cur_lap_time).collect::<Vec<_>>();
    let (theirs, mine) = (gaps(&torcs), gaps(&ours));
    assert_eq!(theirs.len(), mine.len(), "as many ticks as the capture");
    let mut long = 0;
    for (i, (t, m)) in theirs.iter().zip(&mine).enumerate().filter(|(_, (t, m))| **t > 0.0 && **m > 0.0) {
        assert!((t - m).abs() < 5e-4, "tick {i}: {m:.4} s after the one before, TORCS {t:.4} s");
        long += usize::from(*t > 0.021);
    }
    eprintln!("{} ticks, {long} of them 0.022 s", theirs.len());
    assert!(long > 1000, "the capture has its 11-step ticks ({long})");
}

/// The green light: TORCS writes neutral over the robot's gear while the
/// car waits, so the first tick of the race still reads neutral, and first
/// gear then comes with the clutch's 0.15 s release like any other change
/// (transmission.cpp): the car stands still for about 0.2 s. The first
/// 0.5 s after the light against the capture, gear and speed.
#[test]
fn the_launch_waits_for_first_gear_as_in_torcs() {
    let torcs = captured_sensors();
    let (_, ours) = run(100, 1);
    let after_green = |stream: &[runtime::Sensors]| stream.iter().filter(|s| s.cur_lap_time > 0.0).take(25).map(|s| (s.gear, s.speed_x)).collect::<Vec<_>>();
    let (theirs, mine) = (after_green(&torcs), after_green(&ours));
    eprintln!("TORCS {theirs:?}\nsimulator {mine:?}");
    for (k, ((tg, tv), (mg, mv))) in theirs.iter().zip(&mine).enumerate() {
        assert_eq!(tg, mg, "tick {k} after the green light: gear");
        assert!((tv - mv).abs() <= 1.5, "tick {k} after the green light: {mv:.2} km/h against TORCS's {tv:.2}");
    }
}
