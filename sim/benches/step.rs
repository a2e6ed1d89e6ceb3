//! In-process speed: one SCR tick (10 physics steps and every sensor) for
//! one car driven by the reference controller, on g-track-1 (torcs-data) and
//! the bundled speedway. The bar is 100,000 ticks per second on one core.

use std::{hint::black_box, sync::Arc, time::Instant};

use criterion::{criterion_group, Criterion};
use sim::{reference::ReferenceDriver, Session, SessionConfig, Track};

fn tracks() -> Vec<(String, Arc<Track>)> {
    ["g-track-1", "opgd-speedway"]
        .iter()
        .filter_map(|name| Track::load(name).ok().map(|t| (name.to_string(), Arc::new(t))))
        .collect()
}

fn step(c: &mut Criterion) {
    for (name, track) in tracks() {
        let mut session = Session::new(SessionConfig::new(track));
        let mut driver = ReferenceDriver::default();
        let mut s = session.reset(1);
        c.bench_function(&format!("session_step/{name}"), |b| {
            b.iter(|| {
                let a = driver.act(&s);
                s = session.step(black_box(&a));
                if session.laps(0) >= 3 {
                    s = session.reset(1);
                }
            })
        });
    }
}

/// Whole laps, timed end to end: the ticks-per-second figure of the README.
fn report() {
    println!("\nticks per second, 3 laps of the reference controller, one core:");
    for (name, track) in tracks() {
        let mut session = Session::new(SessionConfig::new(track));
        let mut driver = ReferenceDriver::default();
        let mut s = session.reset(1);
        let started = Instant::now();
        let mut ticks = 0u64;
        while session.laps(0) < 3 && ticks < 50_000 {
            s = session.step(&driver.act(&s));
            ticks += 1;
        }
        let rate = ticks as f64 / started.elapsed().as_secs_f64();
        println!("{name:<16} {ticks} ticks, {rate:.0} ticks/s ({:.1} us per tick)", 1e6 / rate);
    }
}

criterion_group!(step_benches, step);

fn main() {
    step_benches();
    Criterion::default().configure_from_args().final_summary();
    report();
}
