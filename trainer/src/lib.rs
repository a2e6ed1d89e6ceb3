//! The trainer: OPGD (the paper's method), DDPG (its baseline) and TD3 in
//! tch (libtorch), on the embedded simulator or any SCR server, exporting the
//! model file the runtime drives with.
//!
//! * [`env`]: Gymnasium-style environments over the SCR sensor stream;
//! * [`agent`]: what the algorithms share (config, networks, interface);
//! * [`opgd`], [`ddpg`], [`td3`]: one algorithm per file, readable top to
//!   bottom;
//! * [`nets`], [`replay`], [`noise`]: the shared pieces;
//! * [`train`]: the loop, metrics, checkpoints, export;
//! * [`eval`]: driving an exported model with the runtime;
//! * [`compare`]: algorithms x seeds on one budget, `summary.md`;
//! * [`metrics`], [`plot`]: `metrics.csv` read back, drawn as PNGs.
pub mod agent;
pub mod compare;
pub mod ddpg;
pub mod env;
pub mod eval;
pub mod metrics;
pub mod nets;
pub mod noise;
pub mod opgd;
pub mod plot;
pub mod replay;
pub mod td3;
pub mod train;
