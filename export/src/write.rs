//! Writing model files (`std` feature): owned networks in, checked bytes out.

use std::{fmt, vec::Vec};

use serde::{ser::SerializeTuple, Serialize, Serializer};

use crate::{Header, LayerShape, Role, CRC, FORMAT_VERSION, MAGIC, PREFIX_LEN};

/// One dense layer with its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Shape and activation.
    pub shape: LayerShape,
    /// `outputs x inputs`, row-major (torch's `Linear.weight` layout).
    pub weights: Vec<f32>,
    /// `outputs` values.
    pub bias: Vec<f32>,
}

/// One named network.
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    /// Which network of the agent.
    pub role: Role,
    /// Layers, input to output.
    pub layers: Vec<Layer>,
}

/// A whole model file before encoding.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelFile<'a> {
    /// Header fields (strings borrowed from the caller).
    pub header: Header<'a>,
    /// Networks; `policy` is required, `q` and `grad` optional.
    pub networks: Vec<Network>,
}

/// Why [`encode`] refused a model: the same checks as loading, so a file that
/// encodes always loads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteError {
    /// The model breaks a rule the reader enforces.
    Invalid(crate::LoadError),
    /// postcard failed to serialize (out of memory).
    Serialize,
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::Invalid(e) => write!(f, "model cannot be written: {e}"),
            WriteError::Serialize => f.write_str("model serialization failed"),
        }
    }
}

impl std::error::Error for WriteError {}

/// Encodes a model file. The result is checked by loading it back, so a file
/// this returns is one the runtime accepts.
pub fn encode(model: &ModelFile<'_>) -> Result<Vec<u8>, WriteError> {
    let bytes = encode_unchecked(model)?;
    crate::weights_needed(&bytes).map_err(WriteError::Invalid)?;
    Ok(bytes)
}

/// Encodes without validating (tests use it to build bad files whose CRC is
/// right).
#[doc(hidden)]
pub fn encode_unchecked(model: &ModelFile<'_>) -> Result<Vec<u8>, WriteError> {
    let mut wire = Wire { file_len: [0; 4], model };
    // The length field has a fixed size, so a first pass gives the final length.
    let len = postcard::to_stdvec_crc32(&wire, CRC.digest())
        .map_err(|_| WriteError::Serialize)?
        .len();
    debug_assert!(len >= PREFIX_LEN);
    wire.file_len = (len as u32).to_le_bytes();
    postcard::to_stdvec_crc32(&wire, CRC.digest()).map_err(|_| WriteError::Serialize)
}

struct Wire<'m, 'a> {
    file_len: [u8; 4],
    model: &'m ModelFile<'a>,
}

impl Serialize for Wire<'_, '_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(5)?;
        t.serialize_element(&MAGIC)?;
        t.serialize_element(&self.file_len)?;
        t.serialize_element(&FORMAT_VERSION)?;
        t.serialize_element(&self.model.header)?;
        t.serialize_element(&self.model.networks)?;
        t.end()
    }
}

impl Serialize for Network {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (&self.role, &self.layers).serialize(s)
    }
}

impl Serialize for Layer {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (&self.shape, &self.weights, &self.bias).serialize(s)
    }
}

impl Network {
    /// A network with deterministic pseudo-random weights (uniform in
    /// `+-1/sqrt(inputs)`, torch's `Linear` default range), for tests,
    /// benchmarks and fuzz seeds. `widths` runs input to output; hidden layers
    /// get `hidden`, the last layer `head`.
    pub fn random(
        role: Role,
        widths: &[u32],
        hidden: crate::Activation,
        head: crate::Activation,
        seed: u64,
    ) -> Network {
        // splitmix64: tiny, seedable, and the same on every platform.
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let layers = widths
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let scale = 1.0 / (w[0] as f32).sqrt();
                let activation = if i + 2 == widths.len() { head } else { hidden };
                Layer {
                    shape: LayerShape { inputs: w[0], outputs: w[1], activation },
                    weights: (0..w[0] * w[1]).map(|_| next() * scale).collect(),
                    bias: (0..w[1]).map(|_| next() * scale).collect(),
                }
            })
            .collect();
        Network { role, layers }
    }
}

/// The model file of a policy of the paper's size (29-300-600-3, ReLU,
/// steer/pedals head) with seeded [`Network::random`] weights: the same
/// bytes on every machine, for firmware and parity tests that need a
/// full-size model without training one.
pub fn sample_policy(seed: u64) -> Vec<u8> {
    let policy = Network::random(Role::Policy, &[29, 300, 600, 3], crate::Activation::Relu, crate::Activation::SteerPedals, seed);
    let file = ModelFile { header: Header::default(), networks: std::vec![policy] };
    encode(&file).expect("a well-formed network encodes")
}
