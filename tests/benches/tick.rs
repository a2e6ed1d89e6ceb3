//! The per-tick latency budget: one full tick (parse -> encode -> forward ->
//! driver -> emit) and the forward pass alone, for a 29-300-600-3 policy, on
//! each backend next to plain nested loops, measured in the same run.
//!
//! criterion measures the means; a second pass times 20,000 single calls
//! per case and prints median and p99, the numbers a deadline cares about,
//! and the same for a policy whose hidden layer is never zero (the worst
//! case of the backend that skips zero inputs), the tick of an ObsSpec v2
//! policy (39 inputs: the curvature ahead), and the tick with a car in
//! every opponents sector, the traffic guard on against off (its worst
//! case).

use std::{hint::black_box, time::Instant};

use criterion::{criterion_group, Criterion};
use export::{Activation, Header, ModelFile, Network, Role};
use runtime::{
    obs::{self, ObsSpec, TrackProfile, OBS_DIM},
    policy::{Backend, Scratch},
    scr, Driver, DriverConfig, Model,
};

struct Fixture {
    bytes: Vec<u8>,
    datagrams: Vec<Vec<u8>>,
}

impl Fixture {
    fn new() -> Fixture {
        let policy = Network::random(Role::Policy, &[29, 300, 600, 3], Activation::Relu, Activation::SteerPedals, 7);
        let bytes = export::encode(&ModelFile { header: Header::default(), networks: vec![policy] }).unwrap();
        let datagrams = tests::replay::sensor_datagrams("g-track-1.scr-trace.gz");
        Fixture { bytes, datagrams }
    }

    fn observations(&self) -> Vec<[f32; OBS_DIM]> {
        self.datagrams.iter().take(256).map(|d| obs::encode(&scr::parse_sensors(d).unwrap())).collect()
    }

    fn weights(&self) -> Vec<f32> {
        vec![0.0; export::weights_needed(&self.bytes).unwrap()]
    }
}

fn full_tick(driver: &mut Driver<'_>, datagram: &[u8], out: &mut [u8]) -> usize {
    let sensors = scr::parse_sensors(datagram).unwrap();
    let action = driver.tick(&sensors);
    scr::emit_action(&action, out).unwrap()
}

fn benches(c: &mut Criterion) {
    let f = Fixture::new();
    let obs = f.observations();
    for &backend in Backend::ALL {
        let mut weights = f.weights();
        let model = Model::load(&f.bytes, &mut weights).unwrap().with_backend(backend);
        let mut scratch = Scratch::default();
        let mut i = 0;
        c.bench_function(&format!("forward/{backend:?}"), |b| {
            b.iter(|| {
                i = (i + 1) % obs.len();
                black_box(model.policy_action(black_box(&obs[i]), &mut scratch))
            })
        });
        let mut driver = Driver::new(Some(model), DriverConfig::default());
        let mut out = [0u8; 256];
        let mut k = 0;
        c.bench_function(&format!("tick/{backend:?}"), |b| {
            b.iter(|| {
                k = (k + 1) % f.datagrams.len();
                black_box(full_tick(&mut driver, black_box(&f.datagrams[k]), &mut out))
            })
        });
    }
}

/// Times `n` single calls; returns (median, p99) in microseconds.
fn percentiles(n: usize, mut call: impl FnMut(usize)) -> (f64, f64) {
    for i in 0..n / 10 {
        call(i); // warm caches and branch predictors
    }
    let mut samples: Vec<f64> = (0..n)
        .map(|i| {
            let t = Instant::now();
            call(i);
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    (samples[n / 2], samples[n * 99 / 100])
}

/// (median, p99) of `n` single policy forwards over the observations.
fn forward_percentiles(model: &Model<'_>, obs: &[[f32; OBS_DIM]], n: usize) -> (f64, f64) {
    let mut scratch = Scratch::default();
    percentiles(n, |i| {
        black_box(model.policy_action(black_box(&obs[i % obs.len()]), &mut scratch));
    })
}

fn report() {
    let f = Fixture::new();
    let n = 20_000;
    let obs = f.observations();
    println!("\nper-call latency, {n} samples each (29-300-600-3 policy)");
    println!("{:<34} {:>10} {:>10}", "case", "median us", "p99 us");
    let mut medians = Vec::new();
    for &backend in Backend::ALL {
        let mut weights = f.weights();
        let model = Model::load(&f.bytes, &mut weights).unwrap().with_backend(backend);
        let (m, p) = forward_percentiles(&model, &obs, n);
        println!("{:<34} {:>10.2} {:>10.2}", format!("forward/{backend:?}"), m, p);
        medians.push((backend, m));
        let mut driver = Driver::new(Some(model), DriverConfig::default());
        let mut out = [0u8; 256];
        let (m, p) = percentiles(n, |i| {
            black_box(full_tick(&mut driver, black_box(&f.datagrams[i % f.datagrams.len()]), &mut out));
        });
        println!("{:<34} {:>10.2} {:>10.2}", format!("tick/{backend:?}"), m, p);
    }
    // The active-columns backend's worst case: a first-layer bias so large
    // that no hidden unit is ever zero, so the 300x600 layer is read whole.
    let mut dense = Network::random(Role::Policy, &[29, 300, 600, 3], Activation::Relu, Activation::SteerPedals, 7);
    dense.layers[0].bias.iter_mut().for_each(|b| *b = 100.0);
    let bytes = export::encode(&ModelFile { header: Header::default(), networks: vec![dense] }).unwrap();
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = Model::load(&bytes, &mut weights).unwrap();
    for &backend in Backend::ALL.iter().filter(|b| **b != Backend::Reference) {
        let (m, p) = forward_percentiles(&model.with_backend(backend), &obs, n);
        println!("{:<34} {:>10.2} {:>10.2}", format!("no-zero forward/{backend:?}"), m, p);
    }
    // ObsSpec v2: the same policy widened to the curvature ahead, with
    // g-track-1's profile (10 windows of 30 m summed every tick); v3:
    // widened to the rangefinders' rates (a history fed every tick).
    let curvature = sim::Track::load("g-track-1").unwrap().curvature_profile();
    for spec in [ObsSpec::V2, ObsSpec::V3] {
        let wide = Network::random(Role::Policy, &[spec.dim() as u32, 300, 600, 3], Activation::Relu, Activation::SteerPedals, 7);
        let header = Header { obs_spec_version: spec.version(), ..Header::default() };
        let bytes = export::encode(&ModelFile { header, networks: vec![wide] }).unwrap();
        let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
        let model = Model::load(&bytes, &mut weights).unwrap();
        let mut driver = Driver::new(Some(model), DriverConfig::default());
        if spec.needs_track() {
            driver = driver.with_track(TrackProfile::new(&curvature).unwrap());
        }
        let mut out = [0u8; 256];
        let (m, p) = percentiles(n, |i| {
            black_box(full_tick(&mut driver, black_box(&f.datagrams[i % f.datagrams.len()]), &mut out));
        });
        println!("{:<34} {:>10.2} {:>10.2}", format!("tick/ObsSpec v{} (ActiveColumns)", spec.version()), m, p);
    }
    // The traffic guard's worst case: a car in each of the 36 sectors.
    let crowded: Vec<Vec<u8>> = f
        .datagrams
        .iter()
        .map(|d| {
            let mut s = scr::parse_sensors(d).unwrap();
            s.opponents = core::array::from_fn(|k| 3.0 + (k % 7) as f32 * 2.5);
            let mut buf = [0u8; 4096];
            let len = scr::emit_sensors(&s, &mut buf).unwrap();
            buf[..len].to_vec()
        })
        .collect();
    let mut guard_medians = Vec::new();
    for enabled in [false, true] {
        let mut weights = f.weights();
        let model = Model::load(&f.bytes, &mut weights).unwrap();
        let traffic = runtime::traffic::TrafficConfig { enabled, ..Default::default() };
        let mut driver = Driver::new(Some(model), DriverConfig { traffic, ..DriverConfig::default() });
        let mut out = [0u8; 256];
        let (m, p) = percentiles(n, |i| {
            black_box(full_tick(&mut driver, black_box(&crowded[i % crowded.len()]), &mut out));
        });
        println!("{:<34} {:>10.2} {:>10.2}", format!("crowded tick, guard {}", if enabled { "on" } else { "off" }), m, p);
        guard_medians.push(m);
    }
    println!("crowded tick, guard on over off: {:.2}x", guard_medians[1] / guard_medians[0]);
    let reference = medians.iter().find(|(b, _)| *b == Backend::Reference).map(|m| m.1).unwrap();
    for (backend, m) in &medians {
        if *backend != Backend::Reference {
            println!("forward speed-up of {backend:?} over nested loops: {:.1}x", reference / m);
        }
    }
}

criterion_group!(tick_benches, benches);

fn main() {
    tick_benches();
    Criterion::default().configure_from_args().final_summary();
    report();
}
