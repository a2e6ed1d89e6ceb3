//! The OPGD model file: what the trainer writes and the runtime drives with.
//!
//! A model file holds named dense networks (`policy` always; `q` = f^Q and
//! `grad` = f^grad when the trainer learned them), a header with the
//! observation-spec version, the algorithm and the training provenance, and the
//! runtime's action-refinement settings. It exists so that a policy trained in
//! libtorch can be run by a `no_std`, allocation-free runtime: reading never
//! allocates, it fills a buffer the caller owns.
//!
//! # Layout
//!
//! postcard, little-endian `f32`, CRC-32 (ISO-HDLC, postcard's `use-crc`)
//! over everything before it:
//!
//! | field | postcard type | why |
//! |---|---|---|
//! | magic | `[u8; 8]` = `OPGDMDL\0` | reject other files before anything else |
//! | file length | `[u8; 4]` (u32 LE, CRC included) | tell a truncated file from a corrupted one |
//! | format version | `u16` | [`FORMAT_VERSION`] |
//! | header | [`Header`] | obs spec, algorithm, provenance, refinement, gearbox |
//! | networks | seq of (role, seq of (shape, weights, bias)) | weights row-major `outputs x inputs` |
//! | CRC-32 | 4 bytes LE | appended by postcard |
//!
//! # Reading without allocation
//!
//! ```
//! # #[cfg(feature = "std")] {
//! use export::*;
//! let layer = Layer { shape: LayerShape { inputs: 2, outputs: 1, activation: Activation::Tanh },
//!                     weights: vec![0.5, -0.5], bias: vec![0.1] };
//! let file = ModelFile { header: Header::default(),
//!                        networks: vec![Network { role: Role::Policy, layers: vec![layer] }] };
//! let bytes = encode(&file).unwrap();
//! let mut buf = [0.0f32; 16];
//! let model = load(&bytes, &mut buf).unwrap();
//! assert_eq!(model.policy().layers()[0].outputs, 1);
//! assert_eq!(&buf[..3], &[0.5, -0.5, 0.1]);
//! # }
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod read;
#[cfg(feature = "std")]
mod write;

pub use read::{load, load_with, weights_needed, LoadError, LoadedModel, LoadedNetwork};
#[cfg(feature = "std")]
pub use write::{encode, encode_unchecked, sample_policy, Layer, ModelFile, Network, WriteError};

use serde::{Deserialize, Serialize};

/// First 8 bytes of every model file.
pub const MAGIC: [u8; 8] = *b"OPGDMDL\0";
/// The layout version this crate writes. Version 3 added
/// [`Header::gearbox`], version 2 [`Provenance::command`]; older files
/// still load (with the gearbox they were trained with,
/// [`Gearbox::CurrentGearRpm`], and an empty command before version 2).
pub const FORMAT_VERSION: u16 = 3;
/// The oldest layout version this crate reads.
pub const OLDEST_FORMAT_VERSION: u16 = 1;
/// Most dense layers one network may have (the runtime's fixed capacity).
pub const MAX_LAYERS: usize = 8;
/// Widest layer input or output the runtime's scratch buffers hold.
pub const MAX_WIDTH: usize = 1024;
/// Most refinement steps a file may ask for (fixed work per tick).
pub const MAX_REFINE_STEPS: u32 = 16;
/// Bytes of the CRC-32 trailer.
pub const CRC_LEN: usize = 4;
/// Bytes before the postcard-encoded fields: magic and file length.
pub const PREFIX_LEN: usize = MAGIC.len() + 4;

/// The CRC the file carries (CRC-32/ISO-HDLC, the zlib one).
pub(crate) const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Activation applied after a dense layer.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// `y = x` (critic and gradient outputs).
    Identity,
    /// `max(x, 0)` (hidden layers).
    Relu,
    /// `tanh(x)` (steering).
    Tanh,
    /// `1 / (1 + e^-x)` (accel and brake).
    Sigmoid,
    /// Per output unit: `tanh` for unit 0, `sigmoid` for the rest: the policy
    /// head of ObsSpec v1 (steer in [-1, 1], accel and brake in [0, 1]).
    SteerPedals,
}

/// The shape of one dense layer: `y = act(W x + b)`, `W` is `outputs x inputs`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerShape {
    /// Input width.
    pub inputs: u32,
    /// Output width.
    pub outputs: u32,
    /// Activation after the affine map.
    pub activation: Activation,
}

impl LayerShape {
    /// Number of `f32` this layer stores (weights then bias).
    pub fn param_count(&self) -> usize {
        self.inputs as usize * self.outputs as usize + self.outputs as usize
    }
}

/// How [`load_with`] lays each layer's `W` (`outputs x inputs`) out in the
/// buffer. The file itself is always row-major.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WeightLayout {
    /// Row after row: torch's `Linear.weight`, the file's own order.
    #[default]
    RowMajor,
    /// Column after column: the weights of one input are contiguous, so a
    /// matrix-vector product can skip the inputs that are zero.
    ColumnMajor,
}

/// Which network of the agent a block of weights is.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// `pi(s)`: the policy mean, the network the runtime always runs.
    Policy,
    /// `f_Q(s, a)`: the critic, one output.
    Q,
    /// `f_grad(s, a)`: OPGD's gradient network, an estimate of dQ/da.
    Grad,
}

impl Role {
    /// All roles, in the order a file stores them.
    pub const ALL: [Role; 3] = [Role::Policy, Role::Q, Role::Grad];

    /// The name of the network in the docs and the CLI.
    pub fn name(self) -> &'static str {
        match self {
            Role::Policy => "policy",
            Role::Q => "q",
            Role::Grad => "grad",
        }
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

/// Which algorithm trained the weights.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Orthogonal Policy Gradient Descent (Luo, Tong, Liu 2018).
    Opgd,
    /// DDPG actor-critic (Lillicrap et al.), the paper's baseline.
    Ddpg,
    /// TD3 (Fujimoto et al.).
    Td3,
    /// Not trained: written by a test or a tool.
    #[default]
    Synthetic,
}

/// Where the weights come from, so a result can be traced to its run.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Provenance<'a> {
    /// Track trained on.
    pub track: &'a str,
    /// Training seed.
    pub seed: u64,
    /// Environment steps trained.
    pub steps: u64,
    /// `git describe` of the trainer.
    pub git_revision: &'a str,
    /// The command that trained it (format version 2; empty in older files).
    pub command: &'a str,
}

/// The runtime's action refinement (the paper's Figure 3):
/// `steps` times `a <- clip(a + alpha * f_grad(s, a))`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Refinement {
    /// K, the number of steps; 0 turns refinement off.
    pub steps: u32,
    /// Step size alpha.
    pub alpha: f32,
}

/// When the runtime shifts down: part of how a policy drives, so it trains
/// and races with the same rule (`runtime::DriverConfig`). Both shift up
/// at the same rpm.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Gearbox {
    /// When the engine falls under a set rpm in the current gear (5,000
    /// SCR rpm): every file before format version 3.
    #[default]
    CurrentGearRpm,
    /// When the gear below would still turn the engine under a set rpm
    /// (8,000, by car1-trb1's ratios): the engine stays near its torque
    /// peak through corners, and no corner sits on the downshift point.
    PowerBand,
}

/// Everything but the weights.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Header<'a> {
    /// Observation encoding the policy expects (`runtime::obs`).
    pub obs_spec_version: u16,
    /// The algorithm that trained it.
    pub algorithm: Algorithm,
    /// Training provenance.
    #[serde(borrow)]
    pub provenance: Provenance<'a>,
    /// Action refinement settings.
    pub refinement: Refinement,
    /// The downshift rule it was trained with (format version 3).
    pub gearbox: Gearbox,
}

impl Default for Header<'_> {
    fn default() -> Self {
        Header {
            obs_spec_version: 1,
            algorithm: Algorithm::Synthetic,
            provenance: Provenance::default(),
            refinement: Refinement::default(),
            gearbox: Gearbox::default(),
        }
    }
}
