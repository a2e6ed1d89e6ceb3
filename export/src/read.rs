//! Allocation-free reading: a serde `DeserializeSeed` that streams every
//! weight straight into the caller's `&mut [f32]` and keeps only shapes.

use core::fmt;

use serde::de::{self, DeserializeSeed, SeqAccess, Visitor};

use crate::{
    Header, LayerShape, Role, CRC, CRC_LEN, FORMAT_VERSION, MAGIC, MAX_LAYERS, MAX_REFINE_STEPS, OLDEST_FORMAT_VERSION,
    MAX_WIDTH, PREFIX_LEN, WeightLayout,
};

/// Why a model file could not be loaded. Checked in this order, so a cut-off
/// file says `Truncated` and a flipped bit says `Corrupted`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LoadError {
    /// Shorter than the length its prefix announces (or than the prefix).
    Truncated {
        /// Bytes the file says it has (0 when even the prefix is cut).
        expected: usize,
        /// Bytes present.
        actual: usize,
    },
    /// More bytes than the prefix announces.
    TrailingBytes {
        /// Bytes the file says it has.
        expected: usize,
        /// Bytes present.
        actual: usize,
    },
    /// Not a model file: the first 8 bytes are not [`MAGIC`].
    BadMagic,
    /// The CRC-32 does not match the contents.
    Corrupted,
    /// A layout version this reader does not know.
    UnsupportedVersion(u16),
    /// postcard could not decode the fields (with a valid CRC: a writer bug).
    Malformed,
    /// A network has no layers or more than [`MAX_LAYERS`].
    TooManyLayers {
        /// The network.
        role: Role,
        /// Its layer count.
        layers: usize,
    },
    /// A layer is wider than [`MAX_WIDTH`] or has a zero width.
    WidthOutOfRange {
        /// The network.
        role: Role,
        /// 0-based layer index.
        layer: usize,
    },
    /// A layer's input width is not the previous layer's output width.
    ShapeMismatch {
        /// The network.
        role: Role,
        /// 0-based layer index.
        layer: usize,
    },
    /// A weight or bias vector does not have the length its shape needs.
    LengthMismatch {
        /// The network.
        role: Role,
        /// 0-based layer index.
        layer: usize,
        /// `f32` the shape needs.
        expected: usize,
        /// `f32` the file holds.
        actual: usize,
    },
    /// The same network appears twice.
    DuplicateNetwork(Role),
    /// No `policy` network.
    MissingPolicy,
    /// More refinement steps than [`MAX_REFINE_STEPS`], or a non-finite alpha.
    BadRefinement,
    /// The caller's weight buffer is too small.
    BufferTooSmall {
        /// `f32` the file needs ([`weights_needed`]).
        needed: usize,
    },
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use LoadError::*;
        match *self {
            Truncated { expected, actual } => {
                write!(f, "model file truncated: {actual} bytes, header says {expected}")
            }
            TrailingBytes { expected, actual } => {
                write!(f, "model file has {actual} bytes, header says {expected}")
            }
            BadMagic => f.write_str("not an OPGD model file (bad magic)"),
            Corrupted => f.write_str("model file corrupted (CRC-32 mismatch)"),
            UnsupportedVersion(v) => write!(
                f,
                "model file format version {v}, this build reads {OLDEST_FORMAT_VERSION} to {FORMAT_VERSION}"
            ),
            Malformed => f.write_str("model file fields cannot be decoded"),
            TooManyLayers { role, layers } => write!(
                f,
                "network `{}` has {layers} layers (1..={MAX_LAYERS} allowed)",
                role.name()
            ),
            WidthOutOfRange { role, layer } => write!(
                f,
                "network `{}` layer {layer}: width 0 or over {MAX_WIDTH}",
                role.name()
            ),
            ShapeMismatch { role, layer } => write!(
                f,
                "network `{}` layer {layer}: inputs differ from the previous outputs",
                role.name()
            ),
            LengthMismatch { role, layer, expected, actual } => write!(
                f,
                "network `{}` layer {layer}: {actual} values where the shape needs {expected}",
                role.name()
            ),
            DuplicateNetwork(role) => write!(f, "network `{}` appears twice", role.name()),
            MissingPolicy => f.write_str("model file has no `policy` network"),
            BadRefinement => write!(
                f,
                "refinement needs at most {MAX_REFINE_STEPS} steps and a finite alpha"
            ),
            BufferTooSmall { needed } => {
                write!(f, "weight buffer too small: the model needs {needed} f32")
            }
        }
    }
}

impl core::error::Error for LoadError {}

/// One network as loaded: its shapes, and where its weights sit in the buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadedNetwork {
    /// Which network.
    pub role: Role,
    layers: [LayerShape; MAX_LAYERS],
    n_layers: usize,
    /// Index of its first `f32` in the weight buffer.
    pub offset: usize,
    /// Number of `f32` (all layers: weights then bias, layer after layer).
    pub len: usize,
    /// How each `W` lies in the buffer.
    pub layout: WeightLayout,
}

impl LoadedNetwork {
    /// Layer shapes, input to output.
    pub fn layers(&self) -> &[LayerShape] {
        &self.layers[..self.n_layers]
    }
    /// Input width of the first layer.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs as usize
    }
    /// Output width of the last layer.
    pub fn outputs(&self) -> usize {
        self.layers[self.n_layers - 1].outputs as usize
    }
}

/// A loaded model: the header (borrowing its strings from the file bytes) and
/// the networks' shapes; the weights are in the buffer passed to [`load`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadedModel<'a> {
    /// Header fields.
    pub header: Header<'a>,
    networks: [Option<LoadedNetwork>; 3],
    /// `f32` of the buffer in use.
    pub weights_used: usize,
}

impl LoadedModel<'_> {
    /// The policy network (always present).
    pub fn policy(&self) -> &LoadedNetwork {
        // `load` refuses files without a policy, so this slot is filled.
        self.networks[Role::Policy.index()]
            .as_ref()
            .unwrap_or_else(|| unreachable!("load checks MissingPolicy"))
    }
    /// A network by role, if the file holds it.
    pub fn network(&self, role: Role) -> Option<&LoadedNetwork> {
        self.networks[role.index()].as_ref()
    }
}

/// How many `f32` the weight buffer must hold for this file. Checks the file as
/// [`load`] does, writing nothing.
pub fn weights_needed(bytes: &[u8]) -> Result<usize, LoadError> {
    decode(bytes, Sink::Count).map(|m| m.weights_used)
}

/// Checks and loads a model file, writing all weights into `weights`
/// (network after network, layer after layer, `W` row-major then `b`).
/// Allocates nothing; every bad file is a [`LoadError`].
pub fn load<'a>(bytes: &'a [u8], weights: &mut [f32]) -> Result<LoadedModel<'a>, LoadError> {
    load_with(bytes, weights, WeightLayout::RowMajor)
}

/// [`load`] with each layer's `W` written in the given layout (`b` follows
/// it as before; offsets and lengths are the same in both layouts).
pub fn load_with<'a>(bytes: &'a [u8], weights: &mut [f32], layout: WeightLayout) -> Result<LoadedModel<'a>, LoadError> {
    // A counting pass first, so a short buffer is refused before any write and
    // the error says exactly how much is needed.
    let needed = weights_needed(bytes)?;
    if weights.len() < needed {
        return Err(LoadError::BufferTooSmall { needed });
    }
    decode(bytes, Sink::Buffer(weights, layout))
}

enum Sink<'w> {
    Count,
    Buffer(&'w mut [f32], WeightLayout),
}

fn decode<'a>(bytes: &'a [u8], mut sink: Sink<'_>) -> Result<LoadedModel<'a>, LoadError> {
    if bytes.len() < PREFIX_LEN + CRC_LEN {
        let expected = if bytes.len() >= PREFIX_LEN { announced_len(bytes) } else { 0 };
        return Err(LoadError::Truncated { expected, actual: bytes.len() });
    }
    if bytes[..MAGIC.len()] != MAGIC {
        return Err(LoadError::BadMagic);
    }
    let expected = announced_len(bytes);
    if bytes.len() < expected {
        return Err(LoadError::Truncated { expected, actual: bytes.len() });
    }
    if bytes.len() > expected {
        return Err(LoadError::TrailingBytes { expected, actual: bytes.len() });
    }
    let (body, trailer) = bytes.split_at(bytes.len() - CRC_LEN);
    let stored = u32::from_le_bytes([trailer[0], trailer[1], trailer[2], trailer[3]]);
    if CRC.checksum(body) != stored {
        return Err(LoadError::Corrupted);
    }

    let mut state = State { sink: &mut sink, cursor: 0, error: None };
    let mut de = postcard::Deserializer::from_bytes(body);
    let parsed = FileSeed { state: &mut state }.deserialize(&mut de);
    let rest = de.finalize();
    let error = state.error;
    let weights_used = state.cursor;
    match (parsed, rest) {
        (Ok((header, networks)), Ok([])) => {
            if networks[Role::Policy.index()].is_none() {
                return Err(LoadError::MissingPolicy);
            }
            Ok(LoadedModel { header, networks, weights_used })
        }
        _ => Err(error.unwrap_or(LoadError::Malformed)),
    }
}

fn announced_len(bytes: &[u8]) -> usize {
    let l = &bytes[MAGIC.len()..PREFIX_LEN];
    u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize
}

/// Shared by the nested seeds: where the next weight goes, and the typed
/// error behind a serde failure (serde's own errors carry no payload here).
struct State<'s, 'w> {
    sink: &'s mut Sink<'w>,
    cursor: usize,
    error: Option<LoadError>,
}

impl State<'_, '_> {
    fn fail<E: de::Error>(&mut self, e: LoadError) -> E {
        self.error = Some(e);
        E::custom("invalid model file")
    }
}

type Networks = [Option<LoadedNetwork>; 3];

/// The header of format version 2: no gearbox.
#[derive(serde::Deserialize)]
struct HeaderV2<'a> {
    obs_spec_version: u16,
    algorithm: crate::Algorithm,
    #[serde(borrow)]
    provenance: crate::Provenance<'a>,
    refinement: crate::Refinement,
}

impl<'a> From<HeaderV2<'a>> for Header<'a> {
    fn from(h: HeaderV2<'a>) -> Header<'a> {
        Header {
            obs_spec_version: h.obs_spec_version,
            algorithm: h.algorithm,
            provenance: h.provenance,
            refinement: h.refinement,
            gearbox: crate::Gearbox::CurrentGearRpm,
        }
    }
}

/// The header of format version 1: a provenance without the command.
#[derive(serde::Deserialize)]
struct HeaderV1<'a> {
    obs_spec_version: u16,
    algorithm: crate::Algorithm,
    #[serde(borrow)]
    provenance: ProvenanceV1<'a>,
    refinement: crate::Refinement,
}

#[derive(serde::Deserialize)]
struct ProvenanceV1<'a> {
    track: &'a str,
    seed: u64,
    steps: u64,
    git_revision: &'a str,
}

impl<'a> From<HeaderV1<'a>> for Header<'a> {
    fn from(h: HeaderV1<'a>) -> Header<'a> {
        let p = h.provenance;
        HeaderV2 {
            obs_spec_version: h.obs_spec_version,
            algorithm: h.algorithm,
            provenance: crate::Provenance { track: p.track, seed: p.seed, steps: p.steps, git_revision: p.git_revision, command: "" },
            refinement: h.refinement,
        }
        .into()
    }
}

struct FileSeed<'x, 's, 'w> {
    state: &'x mut State<'s, 'w>,
}

impl<'de> DeserializeSeed<'de> for FileSeed<'_, '_, '_> {
    type Value = (Header<'de>, Networks);
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_tuple(5, self)
    }
}

impl<'de> Visitor<'de> for FileSeed<'_, '_, '_> {
    type Value = (Header<'de>, Networks);
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an OPGD model file")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let malformed = |s: &mut State| s.fail::<A::Error>(LoadError::Malformed);
        // Magic and length were checked on the raw bytes; skip them here.
        seq.next_element::<[u8; 8]>()?.ok_or_else(|| malformed(self.state))?;
        seq.next_element::<[u8; 4]>()?.ok_or_else(|| malformed(self.state))?;
        let version: u16 = seq.next_element()?.ok_or_else(|| malformed(self.state))?;
        let header: Header<'de> = match version {
            FORMAT_VERSION => seq.next_element()?.ok_or_else(|| malformed(self.state))?,
            2 => seq.next_element::<HeaderV2<'de>>()?.ok_or_else(|| malformed(self.state))?.into(),
            OLDEST_FORMAT_VERSION => seq.next_element::<HeaderV1<'de>>()?.ok_or_else(|| malformed(self.state))?.into(),
            _ => return Err(self.state.fail(LoadError::UnsupportedVersion(version))),
        };
        let r = header.refinement;
        if r.steps > MAX_REFINE_STEPS || !r.alpha.is_finite() {
            return Err(self.state.fail(LoadError::BadRefinement));
        }
        let networks = seq
            .next_element_seed(NetworksSeed { state: self.state })?
            .ok_or_else(|| malformed(self.state))?;
        Ok((header, networks))
    }
}

struct NetworksSeed<'x, 's, 'w> {
    state: &'x mut State<'s, 'w>,
}

impl<'de> DeserializeSeed<'de> for NetworksSeed<'_, '_, '_> {
    type Value = Networks;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Networks, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for NetworksSeed<'_, '_, '_> {
    type Value = Networks;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a sequence of networks")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Networks, A::Error> {
        let mut networks: Networks = [None; 3];
        while let Some(net) = seq.next_element_seed(NetworkSeed { state: self.state })? {
            let slot = &mut networks[net.role.index()];
            if slot.is_some() {
                return Err(self.state.fail(LoadError::DuplicateNetwork(net.role)));
            }
            *slot = Some(net);
        }
        Ok(networks)
    }
}

struct NetworkSeed<'x, 's, 'w> {
    state: &'x mut State<'s, 'w>,
}

impl<'de> DeserializeSeed<'de> for NetworkSeed<'_, '_, '_> {
    type Value = LoadedNetwork;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<LoadedNetwork, D::Error> {
        d.deserialize_tuple(2, self)
    }
}

impl<'de> Visitor<'de> for NetworkSeed<'_, '_, '_> {
    type Value = LoadedNetwork;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a network: role and layers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<LoadedNetwork, A::Error> {
        let state = self.state;
        let role: Role = match seq.next_element()? {
            Some(r) => r,
            None => return Err(state.fail(LoadError::Malformed)),
        };
        let offset = state.cursor;
        let mut net = LoadedNetwork {
            role,
            layers: [LayerShape { inputs: 0, outputs: 0, activation: crate::Activation::Identity };
                MAX_LAYERS],
            n_layers: 0,
            offset,
            len: 0,
            layout: match state.sink {
                Sink::Buffer(_, layout) => *layout,
                Sink::Count => WeightLayout::RowMajor,
            },
        };
        match seq.next_element_seed(LayersSeed { state, net: &mut net })? {
            Some(()) => {}
            None => return Err(state.fail(LoadError::Malformed)),
        }
        if net.n_layers == 0 {
            return Err(state.fail(LoadError::TooManyLayers { role, layers: 0 }));
        }
        net.len = state.cursor - offset;
        Ok(net)
    }
}

struct LayersSeed<'x, 's, 'w, 'n> {
    state: &'x mut State<'s, 'w>,
    net: &'n mut LoadedNetwork,
}

impl<'de> DeserializeSeed<'de> for LayersSeed<'_, '_, '_, '_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for LayersSeed<'_, '_, '_, '_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a sequence of layers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let (state, net) = (self.state, self.net);
        let role = net.role;
        loop {
            let layer = net.n_layers;
            let previous_outputs = layer.checked_sub(1).map(|p| net.layers[p].outputs);
            let seed = LayerSeed { state: &mut *state, role, layer, previous_outputs };
            match seq.next_element_seed(seed)? {
                None => return Ok(()),
                Some(shape) => {
                    if layer == MAX_LAYERS {
                        return Err(state.fail(LoadError::TooManyLayers {
                            role,
                            layers: MAX_LAYERS + 1,
                        }));
                    }
                    net.layers[layer] = shape;
                    net.n_layers += 1;
                }
            }
        }
    }
}

struct LayerSeed<'x, 's, 'w> {
    state: &'x mut State<'s, 'w>,
    role: Role,
    layer: usize,
    previous_outputs: Option<u32>,
}

impl<'de> DeserializeSeed<'de> for LayerSeed<'_, '_, '_> {
    type Value = LayerShape;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<LayerShape, D::Error> {
        d.deserialize_tuple(3, self)
    }
}

impl<'de> Visitor<'de> for LayerSeed<'_, '_, '_> {
    type Value = LayerShape;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a layer: shape, weights, bias")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<LayerShape, A::Error> {
        let (state, role, layer) = (self.state, self.role, self.layer);
        let shape: LayerShape = match seq.next_element()? {
            Some(s) => s,
            None => return Err(state.fail(LoadError::Malformed)),
        };
        let width_ok = |w: u32| w > 0 && w as usize <= MAX_WIDTH;
        if !width_ok(shape.inputs) || !width_ok(shape.outputs) {
            return Err(state.fail(LoadError::WidthOutOfRange { role, layer }));
        }
        if self.previous_outputs.is_some_and(|p| p != shape.inputs) {
            return Err(state.fail(LoadError::ShapeMismatch { role, layer }));
        }
        let (inputs, outputs) = (shape.inputs as usize, shape.outputs as usize);
        for (expected, matrix) in [(inputs * outputs, Some((outputs, inputs))), (outputs, None)] {
            let values = ValuesSeed { state: &mut *state, role, layer, expected, matrix };
            match seq.next_element_seed(values)? {
                Some(()) => {}
                None => return Err(state.fail(LoadError::Malformed)),
            }
        }
        Ok(shape)
    }
}

/// A `seq<f32>` of known length, written at the cursor; a weight matrix
/// (`Some((rows, columns))`, row-major in the file) in the sink's layout.
struct ValuesSeed<'x, 's, 'w> {
    state: &'x mut State<'s, 'w>,
    role: Role,
    layer: usize,
    expected: usize,
    matrix: Option<(usize, usize)>,
}

impl<'de> DeserializeSeed<'de> for ValuesSeed<'_, '_, '_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ValuesSeed<'_, '_, '_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a sequence of f32")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let Self { state, role, layer, expected, matrix } = self;
        let actual = seq.size_hint().unwrap_or(0);
        if actual != expected {
            return Err(state.fail(LoadError::LengthMismatch { role, layer, expected, actual }));
        }
        let start = state.cursor;
        let end = start + expected;
        if let Sink::Buffer(buf, _) = state.sink {
            if buf.len() < end {
                // `load` sized the buffer already; this only guards the index.
                return Err(state.fail(LoadError::BufferTooSmall { needed: end }));
            }
        }
        // Where the k-th value of the file goes, relative to `start`.
        let transpose = matrix.filter(|_| matches!(state.sink, Sink::Buffer(_, WeightLayout::ColumnMajor)));
        for k in 0..expected {
            let v: f32 = match seq.next_element()? {
                Some(v) => v,
                None => return Err(state.fail(LoadError::Malformed)),
            };
            if let Sink::Buffer(buf, _) = state.sink {
                let at = match transpose {
                    Some((rows, columns)) => (k % columns) * rows + k / columns,
                    None => k,
                };
                buf[start + at] = v;
            }
        }
        state.cursor = end;
        Ok(())
    }
}
