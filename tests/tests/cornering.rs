//! The steady-speed client (`tests::cornering`) in real TORCS and in the
//! simulator: how far each corner of g-track-1 pushes it off the centre
//! line at 100 km/h measures the car's understeer in both. Needs TORCS
//! (`make torcs`).

use tests::{
    cornering::{stretches, SteadySpeedDriver},
    drive, torcs,
};

/// Where the standing start is over at these speeds, m.
const LAUNCH_M: f32 = 100.0;

/// The drift off the centre line, stretch by stretch (50 m), against
/// TORCS's: at 100 km/h over the lap, at 120 km/h, where both cars leave
/// the track in turn 3 (the radius-60 m left at 1,100-1,250 m), over the
/// stretches both stay on it. Measured: 100 km/h 0.008 apart on average,
/// 0.042 at worst (1,200 m); 120 km/h 0.013 and 0.071 (1,450 m, just after
/// turn 3). The simulator before its bumps' loads averaged out (RESULTS
/// section 10): 0.054 and 0.348 at 120 km/h, and 0.008 / 0.042 at 100 km/h
/// only with its cornering stiffness lowered to 0.9 of wheel.cpp's. The
/// bars fail at a change of half those gaps.
#[test]
fn cornering_drifts_as_in_torcs_up_to_the_limit() {
    if !torcs::available("cornering_drifts_as_in_torcs_up_to_the_limit") {
        return;
    }
    // (speed, only the stretches both cars stay on the track through, bars)
    let cases = [(100.0, false, 0.02, 0.08), (120.0, true, 0.03, 0.15)];
    for (k, (kmh, on_track_only, mean_bar, worst_bar)) in cases.into_iter().enumerate() {
        let driver = SteadySpeedDriver { target_kmh: kmh };
        let real = stretches(&drive::in_torcs("g-track-1", 1, 3661 + k as u16, |s| driver.act(s)), 50.0);
        let ours = stretches(&drive::in_sim("g-track-1", 1, |s| driver.act(s)), 50.0);
        assert!(real.len() > 40 && real.len() == ours.len(), "stretches: TORCS {}, simulator {}", real.len(), ours.len());
        let compared: Vec<(f32, f32)> = real
            .iter()
            .zip(&ours)
            .filter(|(t, s)| !on_track_only || t.max_abs_track_pos.max(s.max_abs_track_pos) <= 1.0)
            .map(|(t, s)| ((s.mean_track_pos - t.mean_track_pos).abs(), t.from_m))
            .collect();
        assert!(compared.len() > 30, "{kmh} km/h: {} stretches on the track", compared.len());
        let mean = compared.iter().map(|c| c.0).sum::<f32>() / compared.len() as f32;
        let (worst, at) = compared.iter().fold((0.0, 0.0), |a, &b| if b.0 > a.0 { b } else { a });
        eprintln!("{kmh} km/h: trackPos apart over {} stretches: mean {mean:.3}, worst {worst:.3} at {at} m", compared.len());
        assert!(mean <= mean_bar, "{kmh} km/h: mean {mean:.3} apart");
        assert!(worst <= worst_bar, "{kmh} km/h: {worst:.3} apart at {at} m");
        // The launch is not this test's (sim_fidelity and traction_control
        // measure it): the client's gear by a speed threshold can hunt
        // between 3rd and 4th at 110 km/h there for a second or not, by
        // which tick first reads over 110 (measured at 120 km/h: the 50 m
        // stretch 4.5 km/h apart, every other within 1).
        for (t, s) in real.iter().zip(&ours).filter(|(t, _)| t.from_m >= LAUNCH_M) {
            assert!((s.mean_kmh - t.mean_kmh).abs() <= 3.0, "{kmh} km/h at {} m: {:.1} km/h against TORCS's {:.1}", t.from_m, s.mean_kmh, t.mean_kmh);
        }
    }
}
