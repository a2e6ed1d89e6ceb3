//! The whole tick path allocates nothing: 10,000 ticks of parse -> encode ->
//! forward (29-300-600-3 policy, with f^Q and f^grad refinement) -> driver ->
//! emit under a global allocator that counts.

use std::{
    cell::Cell,
    alloc::{GlobalAlloc, Layout, System},
    sync::atomic::{AtomicUsize, Ordering},
};

use export::{Activation, Header, ModelFile, Network, Refinement, Role};
use runtime::{
    obs::{ObsSpec, TrackProfile},
    scr, Driver, DriverConfig, Model,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this test's thread counts: the harness may allocate on its own
    // threads (its "running for over 60 seconds" note does).
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ten_thousand_ticks_allocate_nothing() {
    ticks_allocate_nothing(ObsSpec::V1);
}

#[test]
fn ten_thousand_ticks_reading_the_road_ahead_allocate_nothing() {
    ticks_allocate_nothing(ObsSpec::V2);
}

#[test]
fn ten_thousand_ticks_reading_the_rangefinders_rates_allocate_nothing() {
    ticks_allocate_nothing(ObsSpec::V3);
}

/// A refining OPGD model of `spec` (with g-track-1's curvature for v2)
/// loads and drives 10,000 recorded ticks without one allocation.
fn ticks_allocate_nothing(spec: ObsSpec) {
    let datagrams: Vec<Vec<u8>> = tests::torcs_trace("g-track-1.scr-trace.gz")
        .iter()
        .filter_map(|l| l.strip_prefix("S (").map(|rest| format!("({rest}\0").into_bytes()))
        .collect();
    let header = Header { obs_spec_version: spec.version(), refinement: Refinement { steps: 3, alpha: 0.05 }, ..Header::default() };
    let (state, state_action) = (spec.dim() as u32, spec.dim() as u32 + 3);
    let networks = vec![
        Network::random(Role::Policy, &[state, 300, 600, 3], Activation::Relu, Activation::SteerPedals, 1),
        Network::random(Role::Q, &[state_action, 300, 600, 1], Activation::Relu, Activation::Identity, 2),
        Network::random(Role::Grad, &[state_action, 300, 600, 3], Activation::Relu, Activation::Identity, 3),
    ];
    let bytes = export::encode(&ModelFile { header, networks }).unwrap();
    let mut weights = vec![0.0f32; export::weights_needed(&bytes).unwrap()];
    let curvature = sim::Track::load("g-track-1").unwrap().curvature_profile();
    let mut out = [0u8; 256];

    COUNTING.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let model = Model::load(&bytes, &mut weights).unwrap();
    let mut driver = Driver::new(Some(model), DriverConfig::default()).with_track(TrackProfile::new(&curvature).unwrap());
    let mut checksum = 0usize;
    for datagram in datagrams.iter().cycle().take(10_000) {
        let sensors = scr::parse_sensors(datagram).unwrap();
        let action = driver.tick(&sensors);
        checksum += scr::emit_action(&action, &mut out).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(false));
    assert!(checksum > 10_000 * 40, "every tick emitted an action");
    assert_eq!(after - before, 0, "allocations on the tick path (load included)");
}
