//! What lies beyond the track's edge: borders, sides that taper, and
//! barriers that the car's corners meet (TORCS's track4.cpp, collide.cpp).

use sim::{
    car::{Car, CarParams, Controls},
    track::{Kind, Surface, Track},
};

#[test]
fn borders_and_tapering_sides_come_from_the_track_file() {
    let track = Track::load("alpine-1").unwrap();
    // Main Track: a 1 m border each side ("Left Border", "Right Border").
    let s1 = track.segments.iter().find(|s| &*s.name == "s1").unwrap();
    assert_eq!([s1.borders[0].width, s1.borders[1].width], [1.0, 1.0]);
    // "pit-exit": its right side narrows from 15 m to nothing.
    let exit: Vec<f64> = track.segments.iter().filter(|s| &*s.name == "pit-exit").map(|s| s.sides[1].width).collect();
    assert!(exit.len() > 2 && exit.windows(2).all(|w| w[1] < w[0]), "{exit:?}");
    assert!(exit[0] > 12.0 && exit[exit.len() - 1] < 3.0, "{exit:?}");
}

/// A car at 30 m/s on a straight, 0.3 m from the left barrier and pointed
/// 10 degrees into it, coasting for a second: its speed then, its damage,
/// how far its centre ever got past where the barrier stops it, and how far
/// it turned (rad, + left).
fn into_the_barrier(barrier: Surface) -> (f64, f64, f64, f64) {
    let mut track = Track::load("alpine-1").unwrap();
    // "s1": an 86 m straight.
    let i = track.segments.iter().position(|s| &*s.name == "s1").unwrap();
    assert_eq!(track.segments[i].kind, Kind::Straight);
    track.segments.iter_mut().for_each(|s| s.barriers = [barrier; 2]);
    let seg = &track.segments[i];
    let params = CarParams::car1_trb1();
    let reach = seg.width / 2.0 + seg.borders[0].width + seg.sides[0].width - params.body[1] / 2.0;
    let yaw = seg.heading + 10f64.to_radians();
    let mut car = Car::new(params, &track, seg.world(5.0, reach - 0.3), yaw);
    car.vel = [30.0 * yaw.cos(), 30.0 * yaw.sin()];
    let coast = Controls { steer: 0.0, accel: 0.0, brake: 0.0, clutch: 1.0, gear: 0 };
    let mut past: f64 = 0.0;
    for _ in 0..500 {
        let contacts = car.contacts(&track);
        car.step(&coast, &track, &contacts);
        past = past.max(car.track_pos.to_middle - reach);
    }
    (car.vel[0].hypot(car.vel[1]), car.damage, past, car.yaw - yaw)
}

#[test]
fn a_car_meets_the_barrier_with_its_corners_and_slides_along_it() {
    // torcs-data's concrete: no friction, rebound 0.5, damage 10.
    let concrete = Surface { friction: 0.0, rebound: 0.5, damage: 10.0, ..Surface::DEFAULT };
    let (speed, damage, past, turned) = into_the_barrier(concrete);
    assert!(damage > 0.0, "the hit does damage");
    assert!(past < 0.05, "the centre stays inside: {past} m past");
    assert!(speed > 20.0, "slides along a frictionless barrier: {speed} m/s");
    // A tyre wall grips the corner that hits it, which swings the car
    // round, away from the barrier on its left.
    let tyres = Surface { friction: 1.0, rebound: 0.1, damage: 10.0, ..Surface::DEFAULT };
    let (_, _, past, swung) = into_the_barrier(tyres);
    assert!(past < 0.05, "{past} m past");
    assert!(swung < turned - 0.05, "turned {swung} rad against {turned} on concrete");
}
