//! Cross-crate integration tests live in `tests/tests/`; their data (real
//! TORCS captures) in `tests/data/`. This library holds what they share.

use std::io::{BufRead, BufReader};

/// The lines of a gzipped capture in `tests/data/torcs/`.
pub fn torcs_trace(name: &str) -> Vec<String> {
    let path = format!("{}/data/torcs/{name}", env!("CARGO_MANIFEST_DIR"));
    let file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    BufReader::new(flate2::read::GzDecoder::new(file)).lines().map(Result::unwrap).collect()
}

pub mod replay;

pub mod race;

pub mod torcs;
