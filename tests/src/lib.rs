//! Cross-crate integration tests live in `tests/tests/`; their data (real
//! TORCS captures) in `tests/data/`. This library holds what they share.

use std::io::{BufRead, BufReader};

/// The lines of a gzipped capture in `tests/data/torcs/`.
pub fn torcs_trace(name: &str) -> Vec<String> {
    let path = format!("{}/data/torcs/{name}", env!("CARGO_MANIFEST_DIR"));
    let file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    BufReader::new(flate2::read::GzDecoder::new(file)).lines().map(Result::unwrap).collect()
}

/// 1,000 observations (ObsSpec v1) of the g-track-1 capture, every 7th
/// sensor message: the recorded inputs of the parity test and the forward
/// benchmark.
pub fn recorded_observations() -> Vec<[f32; runtime::obs::OBS_DIM]> {
    torcs_trace("g-track-1.scr-trace.gz")
        .iter()
        .filter_map(|l| l.strip_prefix("S "))
        .filter_map(|b| runtime::scr::parse_sensors(b.as_bytes()).ok())
        .step_by(7)
        .take(1000)
        .map(|s| runtime::obs::encode(&s))
        .collect()
}

pub mod cornering;

pub mod drive;

pub mod replay;

pub mod race;

pub mod procs;

pub mod proxy;

pub mod torcs;

pub mod traction;
