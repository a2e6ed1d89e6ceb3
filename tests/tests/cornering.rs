//! The steady-speed client (`tests::cornering`) in real TORCS and in the
//! simulator: how far each corner of g-track-1 pushes it off the centre
//! line at 100 km/h measures the car's understeer in both. Needs TORCS
//! (`make torcs`).

use tests::{
    cornering::{stretches, SteadySpeedDriver},
    drive, torcs,
};

/// The drift off the centre line, stretch by stretch (50 m), against
/// TORCS's. Measured: 0.008 apart on average over the lap, 0.042 at worst
/// (turn 3's radius-60 m left at 1,250 m); with wheel.cpp's cornering
/// stiffness as it reads, 0.026 and 0.126 (TORCS's car drifting to -0.98
/// at 1,200 m, the simulator's to -0.85: RESULTS section 9). The bars
/// fail at a change of half that gap.
#[test]
fn cornering_at_100_kmh_drifts_as_in_torcs() {
    if !torcs::available("cornering_at_100_kmh_drifts_as_in_torcs") {
        return;
    }
    let driver = SteadySpeedDriver { target_kmh: 100.0 };
    let real = stretches(&drive::in_torcs("g-track-1", 1, 3661, |s| driver.act(s)), 50.0);
    let ours = stretches(&drive::in_sim("g-track-1", 1, |s| driver.act(s)), 50.0);
    assert!(real.len() > 40 && real.len() == ours.len(), "stretches: TORCS {}, simulator {}", real.len(), ours.len());
    let gaps: Vec<f32> = real.iter().zip(&ours).map(|(t, s)| (s.mean_track_pos - t.mean_track_pos).abs()).collect();
    let mean = gaps.iter().sum::<f32>() / gaps.len() as f32;
    let (worst, at) = gaps.iter().zip(&real).map(|(g, t)| (*g, t.from_m)).fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    eprintln!("trackPos apart: mean {mean:.3}, worst {worst:.3} at {at} m");
    assert!(mean <= 0.02, "mean {mean:.3} apart");
    assert!(worst <= 0.08, "{worst:.3} apart at {at} m");
    for (t, s) in real.iter().zip(&ours) {
        assert!((s.mean_kmh - t.mean_kmh).abs() <= 3.0, "at {} m: {:.1} km/h against TORCS's {:.1}", t.from_m, s.mean_kmh, t.mean_kmh);
    }
}
