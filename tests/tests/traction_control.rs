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
/// (2 laps): g-track-1 +0.44 / +0.83 %, e-track-4 -0.14 / -0.04 %, forza
/// +0.30 / +0.45 % (with wheel.cpp's cornering stiffness as it reads:
/// -0.47 / +0.36, -0.17 / -0.08, +0.13 / +0.33 %; before the clutch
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
