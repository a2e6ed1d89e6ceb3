//! Driving an exported model with the runtime, the same code as the bot
//! (`runtime::Driver`), in the simulator.

use std::sync::Arc;

use anyhow::{Context, Result};
use export::Refinement;
use runtime::{Driver, DriverConfig, Model};
use sim::{session::SCR_FAN, Session, SessionConfig, Track};

/// One track's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvalResult {
    /// Track name.
    pub track: String,
    /// Laps completed.
    pub laps: u32,
    /// Lap times, s.
    pub lap_times: Vec<f64>,
    /// Fastest lap.
    pub best_lap: Option<f64>,
    /// Damage at the end.
    pub damage: f64,
    /// Ticks with |trackPos| > 1.
    pub off_track_ticks: u64,
    /// Largest |trackPos|.
    pub max_abs_track_pos: f64,
    /// Distance raced (m) when the car first left the track, if it did:
    /// where a policy fails.
    pub first_off_m: Option<f64>,
    /// Ticks driven.
    pub ticks: u64,
}

/// Drives `laps` laps (or until `max_ticks`) of `track` with the model;
/// `refine` overrides the file's refinement steps K.
pub fn evaluate(model_bytes: &[u8], track: &str, laps: u32, max_ticks: u64, refine: Option<u32>) -> Result<EvalResult> {
    let t = Arc::new(Track::load(track).with_context(|| format!("cannot load track `{track}`"))?);
    let mut weights = vec![0.0; export::weights_needed(model_bytes)?];
    let mut model = Model::load(model_bytes, &mut weights).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(k) = refine {
        let r = model.refinement();
        model = model.with_refinement(Refinement { steps: k, alpha: r.alpha });
    }
    let mut driver = Driver::new(Some(model), DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
    let mut session = Session::new(SessionConfig::new(t));
    let mut s = session.reset(0);
    let (mut off, mut worst, mut ticks, mut first_off_m) = (0u64, 0.0f64, 0u64, None);
    while session.laps(0) < laps && ticks < max_ticks {
        s = session.step(&driver.tick(&s));
        ticks += 1;
        if s.track_pos.abs() > 1.0 {
            off += 1;
            first_off_m = first_off_m.or(Some(s.dist_raced as f64));
        }
        worst = worst.max(s.track_pos.abs() as f64);
    }
    let r = &session.results()[0];
    Ok(EvalResult {
        track: track.into(),
        laps: r.laps,
        lap_times: r.lap_times.clone(),
        best_lap: r.best_lap,
        damage: r.damage,
        off_track_ticks: off,
        max_abs_track_pos: worst,
        first_off_m,
        ticks,
    })
}
