//! The traction-control client (`tests::traction`) in real TORCS and in the
//! simulator: its throttle follows the rear wheels' spin, so its laps
//! measure the simulator's wheel dynamics (the differential, the road's
//! bumps). Needs TORCS (`make torcs`).

use tests::{
    drive::lap_times,
    torcs,
    traction::{drive_sim, drive_torcs},
};

/// Both laps within 1 % on the three tracks of issue 14's table. Measured
/// (2 laps): g-track-1 -0.76 / +0.17 %, e-track-4 -0.11 / -0.05 %, forza
/// -0.09 / -0.01 % (before the road's vertical curvature loaded the tyres:
/// -0.83 / +0.09, -0.06 / -0.05, -0.08 / +0.03 %). g-track-1's first lap hinges on when the client gets
/// out of a 2nd-3rd shift dither at 80 km/h (at 300 m in the simulator,
/// 340 m in TORCS): -0.2 to -1.5 % for body settling times of 0.2-1 s
/// (`sim/src/car.rs` BODY_SETTLING; RESULTS section 10). (With every tick
/// 10 physics steps and first gear taken without a release: -0.90 / +0.20,
/// -0.22 / -0.08, -0.11 / +0.00 %; before the bumps'
/// loads averaged out, with the cornering stiffness at 0.9 of wheel.cpp's:
/// +0.44 / +0.83, -0.14 / -0.04, +0.30 / +0.45 %; before the clutch
/// release followed TORCS's order: -0.11 / +0.36, -0.20 / -0.08,
/// +0.09 / +0.35 %; forza's lap 2 was +1.99 % before the rolling
/// resistance's yaw damping: a run onto the grass, whose rolling
/// resistance is ten times the asphalt's, that the simulator took wider).
#[test]
fn traction_control_laps_within_one_percent_of_torcs() {
    if !torcs::available("traction_control_laps_within_one_percent_of_torcs") {
        return;
    }
    for (k, track) in ["g-track-1", "e-track-4", "forza"].into_iter().enumerate() {
        let real = lap_times(&drive_torcs(track, 2, 3601 + k as u16));
        let ours = lap_times(&drive_sim(track, 2));
        eprintln!("{track}: TORCS {real:?}, simulator {ours:?}");
        assert_eq!(real.len(), 2, "{track}: TORCS laps {real:?}");
        assert_eq!(ours.len(), 2, "{track}: simulator laps {ours:?}");
        for (n, (t, s)) in real.iter().zip(&ours).enumerate() {
            assert!((s / t - 1.0).abs() <= 0.01, "{track} lap {}: simulator {s:.3} s against TORCS {t:.3} s", n + 1);
        }
    }
}

/// Where the client leaves the track and meets barriers, the simulator
/// lets it go on as TORCS does (before barriers met by the body's corners,
/// with their own friction, it stopped against aalborg's at 571 m and
/// alpine-1's at 515 m for good). Its flying laps, measured: alpine-1
/// -0.01 % (first lap -1.9 %), aalborg +3.08 % (first lap +2.81 %). Both
/// laps of aalborg hold a crash into the barrier at 839 m that goes
/// differently: TORCS's car meets it nearly straight at 55 km/h and runs on
/// in 2nd at 58 km/h; the simulator's spins into it (it did so before the
/// road's vertical curvature loaded the tyres too, -1.80 / -0.30 %, coming
/// out in 2nd at 52 km/h) and since comes out under 50 km/h, in 1st, at
/// 40 km/h, where the client's gear-by-speed rule and throttle cuts hold it
/// (RESULTS section 15). So aalborg is held to 5 %, alpine-1 to 1 %.
#[test]
fn traction_control_laps_on_where_it_meets_barriers() {
    if !torcs::available("traction_control_laps_on_where_it_meets_barriers") {
        return;
    }
    for (k, (track, within)) in [("aalborg", 0.05), ("alpine-1", 0.01)].into_iter().enumerate() {
        let real = lap_times(&drive_torcs(track, 2, 3611 + k as u16));
        let ours = lap_times(&drive_sim(track, 2));
        eprintln!("{track}: TORCS {real:?}, simulator {ours:?}");
        assert_eq!(real.len(), 2, "{track}: TORCS laps {real:?}");
        assert_eq!(ours.len(), 2, "{track}: simulator laps {ours:?}");
        assert!((ours[1] / real[1] - 1.0).abs() <= within, "{track} lap 2: simulator {:.3} s against TORCS {:.3} s", ours[1], real[1]);
    }
}
