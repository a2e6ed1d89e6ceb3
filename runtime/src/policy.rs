//! Dense MLPs over weights in a caller-owned buffer, with no allocation.
//!
//! A network is a chain of layers `y = act(W x + b)`, `W` being
//! `outputs x inputs` and stored column-major ([`LAYOUT`]: the weights of
//! one input are contiguous), as `export::load_with` writes them. The affine
//! map has interchangeable backends:
//!
//! * [`Backend::ActiveColumns`] (feature `pulp`, the default): streams only
//!   the columns of `W` whose input is nonzero. A ReLU zeroes a third to a
//!   half of a hidden layer, and the 300 x 600 layer's weights are most of
//!   the time a forward takes, so skipping their columns is the speed-up;
//!   with finite weights the result is the dense product's. SIMD through
//!   pulp (faer's SIMD layer), picked at run time: AVX2 + FMA where the CPU
//!   has it, scalar code elsewhere;
//! * [`Backend::Faer`] (feature `faer`): faer's matrix-vector product with
//!   `Par::Seq`, which allocates nothing;
//! * [`Backend::Nalgebra`] (feature `nalgebra`): `gemv` over slice views;
//! * [`Backend::Reference`]: plain nested loops, always there; the baseline
//!   of the benchmark and the backend of a build with no feature.
//!
//! Backends agree within 1e-5 (their sums run in different orders); each is
//! bit-identical from run to run on one machine.

use export::{Activation, LayerShape, LoadedNetwork, WeightLayout, MAX_WIDTH};

/// The layout of `W` every backend reads; load with
/// `export::load_with(bytes, buffer, LAYOUT)`.
pub const LAYOUT: WeightLayout = WeightLayout::ColumnMajor;

/// How the affine map `W x + b` is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// Nested loops in plain Rust.
    Reference,
    /// Only the columns of nonzero inputs, pulp SIMD.
    #[cfg(feature = "pulp")]
    ActiveColumns,
    /// faer `matmul` with `Par::Seq`.
    #[cfg(feature = "faer")]
    Faer,
    /// nalgebra `gemv` on slice views.
    #[cfg(feature = "nalgebra")]
    Nalgebra,
}

impl Backend {
    /// The fastest backend this build has: active columns, else faer, else
    /// nalgebra, else loops.
    pub const DEFAULT: Backend = {
        #[cfg(feature = "pulp")]
        {
            Backend::ActiveColumns
        }
        #[cfg(all(not(feature = "pulp"), feature = "faer"))]
        {
            Backend::Faer
        }
        #[cfg(all(not(feature = "pulp"), not(feature = "faer"), feature = "nalgebra"))]
        {
            Backend::Nalgebra
        }
        #[cfg(not(any(feature = "pulp", feature = "faer", feature = "nalgebra")))]
        {
            Backend::Reference
        }
    };

    /// Every backend compiled in.
    pub const ALL: &'static [Backend] = &[
        Backend::Reference,
        #[cfg(feature = "pulp")]
        Backend::ActiveColumns,
        #[cfg(feature = "faer")]
        Backend::Faer,
        #[cfg(feature = "nalgebra")]
        Backend::Nalgebra,
    ];

    /// `y = W x + b` with `W` column-major; the caller guarantees
    /// `W.len() == y.len() * x.len()` and `b.len() == y.len()`.
    fn affine(self, w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], active: &mut [u16; MAX_WIDTH]) {
        y.copy_from_slice(b);
        match self {
            Backend::Reference => {
                for (column, xi) in w.chunks_exact(y.len()).zip(x) {
                    for (yo, wo) in y.iter_mut().zip(column) {
                        *yo += wo * xi;
                    }
                }
            }
            #[cfg(feature = "pulp")]
            Backend::ActiveColumns => {
                // Branch-free: which inputs a ReLU zeroed is unpredictable.
                // NaN is nonzero: it is multiplied in, as by a dense product.
                let mut n = 0;
                for (i, xi) in x.iter().enumerate() {
                    active[n] = i as u16;
                    n += (*xi != 0.0) as usize;
                }
                pulp::Arch::new().dispatch(active_columns::AddColumns { w, x, active: &active[..n], y });
            }
            #[cfg(feature = "faer")]
            Backend::Faer => {
                use faer::{linalg::matmul::matmul, Accum, MatMut, MatRef, Par};
                // y^T = x^T W^T, W^T being the buffer read row-major.
                let (n_in, n_out) = (x.len(), y.len());
                let wt = MatRef::from_row_major_slice(w, n_in, n_out);
                let xt = MatRef::from_row_major_slice(x, 1, n_in);
                matmul(MatMut::from_row_major_slice_mut(y, 1, n_out), Accum::Add, xt, wt, 1.0f32, Par::Seq);
            }
            #[cfg(feature = "nalgebra")]
            Backend::Nalgebra => {
                use nalgebra::{DMatrixView, DVectorView, DVectorViewMut};
                let n = y.len();
                let wv = DMatrixView::from_slice(w, n, x.len());
                let xv = DVectorView::from_slice(x, x.len());
                DVectorViewMut::from_slice(y, n).gemv(1.0, &wv, &xv, 1.0);
            }
        }
        #[cfg(not(feature = "pulp"))]
        let _ = active;
    }
}

#[cfg(feature = "pulp")]
mod active_columns {
    use pulp::{Simd, WithSimd};

    /// `y += sum over j in active of x[j] * W[:, j]`, four columns at a time
    /// so that each pass over `y` reads four weight streams.
    pub(super) struct AddColumns<'a> {
        pub w: &'a [f32],
        pub x: &'a [f32],
        pub active: &'a [u16],
        pub y: &'a mut [f32],
    }

    impl WithSimd for AddColumns<'_> {
        type Output = ();

        #[inline(always)]
        fn with_simd<S: Simd>(self, simd: S) {
            let Self { w, x, active, y } = self;
            let rows = y.len();
            let column = |j: u16| &w[j as usize * rows..][..rows];
            let mut quads = active.chunks_exact(4);
            for quad in &mut quads {
                let [ja, jb, jc, jd] = [quad[0], quad[1], quad[2], quad[3]];
                let [xa, xb, xc, xd] = [x[ja as usize], x[jb as usize], x[jc as usize], x[jd as usize]];
                let (ah, at) = S::as_simd_f32s(column(ja));
                let (bh, bt) = S::as_simd_f32s(column(jb));
                let (ch, ct) = S::as_simd_f32s(column(jc));
                let (dh, dt) = S::as_simd_f32s(column(jd));
                let (yh, yt) = S::as_mut_simd_f32s(y);
                let [va, vb, vc, vd] = [xa, xb, xc, xd].map(|v| simd.splat_f32s(v));
                for (k, yk) in yh.iter_mut().enumerate() {
                    let acc = simd.mul_add_f32s(va, ah[k], *yk);
                    let acc = simd.mul_add_f32s(vb, bh[k], acc);
                    let acc = simd.mul_add_f32s(vc, ch[k], acc);
                    *yk = simd.mul_add_f32s(vd, dh[k], acc);
                }
                // Narrow layers (the 3 actions) live here: a sum tree keeps
                // the dependency chain on `y` one add long per quad.
                for (k, yk) in yt.iter_mut().enumerate() {
                    *yk += (xa * at[k] + xb * bt[k]) + (xc * ct[k] + xd * dt[k]);
                }
            }
            for &j in quads.remainder() {
                let xj = x[j as usize];
                for (yk, wk) in y.iter_mut().zip(column(j)) {
                    *yk += xj * wk;
                }
            }
        }
    }
}

/// Ping-pong activations for one forward pass; own one per thread of use.
#[derive(Clone, Debug)]
pub struct Scratch {
    a: [f32; MAX_WIDTH],
    b: [f32; MAX_WIDTH],
    /// Indices of a layer's nonzero inputs ([`Backend::ActiveColumns`]).
    active: [u16; MAX_WIDTH],
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch { a: [0.0; MAX_WIDTH], b: [0.0; MAX_WIDTH], active: [0; MAX_WIDTH] }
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
    /// Wraps a network loaded by `export::load_with(.., LAYOUT)` over the
    /// same buffer. `None` when the buffer does not hold the network's
    /// weights, or holds them in another layout.
    pub fn new(net: &LoadedNetwork, buffer: &'w [f32]) -> Option<Mlp<'w>> {
        if net.layout != LAYOUT {
            return None;
        }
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
        let Scratch { a, b, active } = scratch;
        let (mut src, mut dst) = (a, b);
        src[..input.len()].copy_from_slice(input);
        let mut offset = 0;
        for shape in self.layers() {
            let (n_in, n_out) = (shape.inputs as usize, shape.outputs as usize);
            let w = &self.weights[offset..offset + n_in * n_out];
            let bias = &self.weights[offset + n_in * n_out..offset + n_in * n_out + n_out];
            offset += shape.param_count();
            let y = &mut dst[..n_out];
            backend.affine(w, bias, &src[..n_in], y, active);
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
