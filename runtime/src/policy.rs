//! Dense MLPs over weights in a caller-owned buffer, with no allocation.
//!
//! A network is a chain of layers `y = act(W x + b)` with `W` row-major
//! `outputs x inputs` (torch's `Linear.weight`), as the model file stores
//! them. The affine map has interchangeable backends:
//!
//! * [`Backend::Faer`] (feature `faer`, the default): faer's SIMD matrix-vector
//!   product with `Par::Seq`, which allocates nothing;
//! * [`Backend::Nalgebra`] (feature `nalgebra`): `gemv_tr` over slice views;
//! * [`Backend::Reference`]: plain nested loops, always there; the baseline
//!   of the benchmark and the backend of a build with neither feature.
//!
//! Backends agree within 1e-5 (their sums run in different orders); each is
//! bit-identical from run to run.

use export::{Activation, LayerShape, LoadedNetwork, MAX_WIDTH};

/// How the affine map `W x + b` is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// Nested loops in plain Rust.
    Reference,
    /// faer `matmul` with `Par::Seq`.
    #[cfg(feature = "faer")]
    Faer,
    /// nalgebra `gemv_tr` on slice views.
    #[cfg(feature = "nalgebra")]
    Nalgebra,
}

impl Backend {
    /// The fastest backend this build has: faer, else nalgebra, else loops.
    pub const DEFAULT: Backend = {
        #[cfg(feature = "faer")]
        {
            Backend::Faer
        }
        #[cfg(all(not(feature = "faer"), feature = "nalgebra"))]
        {
            Backend::Nalgebra
        }
        #[cfg(not(any(feature = "faer", feature = "nalgebra")))]
        {
            Backend::Reference
        }
    };

    /// Every backend compiled in.
    pub const ALL: &'static [Backend] = &[
        Backend::Reference,
        #[cfg(feature = "faer")]
        Backend::Faer,
        #[cfg(feature = "nalgebra")]
        Backend::Nalgebra,
    ];

    /// `y = W x + b`; the caller guarantees `W.len() == y.len() * x.len()`
    /// and `b.len() == y.len()`.
    fn affine(self, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
        match self {
            Backend::Reference => {
                for (o, yo) in y.iter_mut().enumerate() {
                    let row = &w[o * x.len()..(o + 1) * x.len()];
                    let mut sum = b[o];
                    for (wi, xi) in row.iter().zip(x) {
                        sum += wi * xi;
                    }
                    *yo = sum;
                }
            }
            #[cfg(feature = "faer")]
            Backend::Faer => {
                use faer::{linalg::matmul::matmul, Accum, ColMut, ColRef, MatRef, Par};
                y.copy_from_slice(b);
                let lhs = MatRef::from_row_major_slice(w, y.len(), x.len());
                let rhs = ColRef::from_slice(x);
                matmul(ColMut::from_slice_mut(y).as_mat_mut(), Accum::Add, lhs, rhs.as_mat(), 1.0f32, Par::Seq);
            }
            #[cfg(feature = "nalgebra")]
            Backend::Nalgebra => {
                use nalgebra::{DMatrixView, DVectorView, DVectorViewMut};
                y.copy_from_slice(b);
                // Row-major W (out x in) is column-major W^T (in x out).
                let wt = DMatrixView::from_slice(w, x.len(), y.len());
                let xv = DVectorView::from_slice(x, x.len());
                let n = y.len();
                DVectorViewMut::from_slice(y, n).gemv_tr(1.0, &wt, &xv, 1.0);
            }
        }
    }
}

/// Ping-pong activations for one forward pass; own one per thread of use.
#[derive(Clone, Debug)]
pub struct Scratch {
    a: [f32; MAX_WIDTH],
    b: [f32; MAX_WIDTH],
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch { a: [0.0; MAX_WIDTH], b: [0.0; MAX_WIDTH] }
    }
}

/// The input or output slice does not match the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WidthMismatch;

impl core::fmt::Display for WidthMismatch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("input or output width does not match the network")
    }
}

impl core::error::Error for WidthMismatch {}

/// A network whose weights are borrowed from a loaded model's buffer.
#[derive(Clone, Copy, Debug)]
pub struct Mlp<'w> {
    net: LoadedNetwork,
    weights: &'w [f32],
}

impl<'w> Mlp<'w> {
    /// Wraps a network loaded by `export::load` over the same buffer.
    /// `None` when the buffer does not hold the network's weights.
    pub fn new(net: &LoadedNetwork, buffer: &'w [f32]) -> Option<Mlp<'w>> {
        let weights = buffer.get(net.offset..net.offset + net.len)?;
        let params: usize = net.layers().iter().map(LayerShape::param_count).sum();
        (params == weights.len()).then_some(Mlp { net: *net, weights })
    }

    /// Layer shapes, input to output.
    pub fn layers(&self) -> &[LayerShape] {
        self.net.layers()
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.net.inputs()
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.net.outputs()
    }

    /// Runs the network on `input` into `output` with the given backend.
    pub fn forward_with(
        &self,
        backend: Backend,
        input: &[f32],
        output: &mut [f32],
        scratch: &mut Scratch,
    ) -> Result<(), WidthMismatch> {
        if input.len() != self.inputs() || output.len() != self.outputs() {
            return Err(WidthMismatch);
        }
        let Scratch { a, b } = scratch;
        let (mut src, mut dst) = (a, b);
        src[..input.len()].copy_from_slice(input);
        let mut offset = 0;
        for shape in self.layers() {
            let (n_in, n_out) = (shape.inputs as usize, shape.outputs as usize);
            let w = &self.weights[offset..offset + n_in * n_out];
            let bias = &self.weights[offset + n_in * n_out..offset + n_in * n_out + n_out];
            offset += shape.param_count();
            let y = &mut dst[..n_out];
            backend.affine(w, bias, &src[..n_in], y);
            activate(shape.activation, y);
            core::mem::swap(&mut src, &mut dst);
        }
        output.copy_from_slice(&src[..output.len()]);
        Ok(())
    }

    /// [`Mlp::forward_with`] the default backend.
    pub fn forward(&self, input: &[f32], output: &mut [f32], scratch: &mut Scratch) -> Result<(), WidthMismatch> {
        self.forward_with(Backend::DEFAULT, input, output, scratch)
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + libm::expf(-x))
}

fn activate(act: Activation, y: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Relu => y.iter_mut().for_each(|v| *v = v.max(0.0)),
        Activation::Tanh => y.iter_mut().for_each(|v| *v = libm::tanhf(*v)),
        Activation::Sigmoid => y.iter_mut().for_each(|v| *v = sigmoid(*v)),
        Activation::SteerPedals => {
            if let Some((steer, pedals)) = y.split_first_mut() {
                *steer = libm::tanhf(*steer);
                pedals.iter_mut().for_each(|v| *v = sigmoid(*v));
            }
        }
    }
}
