//! The pieces every algorithm shares: dense MLPs on plain tch tensors (so
//! their layout is the model file's: `W` is `outputs x inputs`), Adam whose
//! moments can be checkpointed, soft target updates, export.

use export::{Activation, Layer, LayerShape, Network, Role};
use tch::{Device, Kind, Tensor};

/// A dense MLP: `y = act(W x + b)` per layer.
///
/// Weights are stored transposed, `W^T` as `[in, out]` row-major, so that
/// the forward is `b + x W^T` on a contiguous right-hand matrix: MKL's
/// small-batch product is faster that way round than through a transposed
/// view (what `linear` runs). Checkpoints and the model file keep `W` as
/// `[out, in]`.
#[derive(Debug)]
pub struct Mlp {
    /// `(W^T, b)` per layer, `W^T` as `[in, out]`.
    transposed: Vec<(Tensor, Tensor)>,
    /// Activation per layer.
    pub activations: Vec<Activation>,
    /// Each hidden layer's pre-activations are normalised to zero mean and
    /// unit variance across its units before the ReLU (a layer norm with
    /// no gain or bias of its own, Ba et al. 2016): [`Mlp::layer_normed`].
    layer_norm: bool,
}

/// The layer norm's epsilon (torch's default).
const LAYER_NORM_EPS: f64 = 1e-5;

impl Mlp {
    /// Widths input to output; hidden layers ReLU, the last `head`. Weights
    /// uniform in +-1/sqrt(in) (torch's `Linear`), the last layer in
    /// +-3e-3 (Lillicrap et al.: outputs start near zero).
    pub fn new(widths: &[i64], head: Activation, device: Device) -> Mlp {
        let n = widths.len() - 1;
        let mut transposed = Vec::new();
        let mut activations = Vec::new();
        for (i, w) in widths.windows(2).enumerate() {
            let bound = if i + 1 == n { 3e-3 } else { 1.0 / (w[0] as f64).sqrt() };
            let weight = (Tensor::rand([w[0], w[1]], (Kind::Float, device)) * 2.0 - 1.0) * bound;
            let bias = (Tensor::rand([w[1]], (Kind::Float, device)) * 2.0 - 1.0) * bound;
            transposed.push((weight.set_requires_grad(true), bias.set_requires_grad(true)));
            activations.push(if i + 1 == n { head } else { Activation::Relu });
        }
        Mlp { transposed, activations, layer_norm: false }
    }

    /// This network with its hidden layers layer-normed (or not): the
    /// same parameters, so checkpoints, targets and optimizers are
    /// unchanged; the runtime has no layer norm, so such a network is
    /// never exported.
    pub fn layer_normed(mut self, on: bool) -> Mlp {
        self.layer_norm = on;
        self
    }

    /// Whether its hidden layers are layer-normed.
    pub fn is_layer_normed(&self) -> bool {
        self.layer_norm
    }

    /// `(W, b)` per layer, `W` as `[out, in]` (a transposed view).
    pub fn layers(&self) -> Vec<(Tensor, Tensor)> {
        self.transposed.iter().map(|(wt, b)| (wt.tr(), b.shallow_clone())).collect()
    }

    /// Forward on a batch `[B, in]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        let last = self.transposed.len() - 1;
        for (i, ((wt, b), act)) in self.transposed.iter().zip(&self.activations).enumerate() {
            // One fused addmm per layer: b + h W^T.
            let z = b.addmm(&h, wt);
            let z = if self.layer_norm && i < last { normalise_units(&z) } else { z };
            h = activate(&z, *act);
        }
        h
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.transposed[0].0.size()[0] as usize
    }

    /// Forward on one input (batch 1), no gradient: what an agent acts with.
    pub fn forward_one(&self, x: &[f32], device: Device) -> Vec<f32> {
        tch::no_grad(|| {
            let x = Tensor::from_slice(x).view([1, x.len() as i64]).to_device(device);
            let y = self.forward(&x).to_device(Device::Cpu).view([-1]);
            Vec::<f32>::try_from(y).expect("f32 output")
        })
    }

    /// Sets output `index`'s bias in the last layer.
    pub fn set_output_bias(&self, index: i64, value: f64) {
        tch::no_grad(|| {
            let (_, b) = self.transposed.last().expect("at least one layer");
            let _ = b.shallow_clone().get(index).fill_(value);
        });
    }

    /// Multiplies the last layer's weights and bias by `factor`, in place:
    /// every output scales by it (the head must be linear).
    pub fn scale_output(&self, factor: f64) {
        tch::no_grad(|| {
            let (wt, b) = self.transposed.last().expect("at least one layer");
            let _ = wt.shallow_clone().g_mul_scalar_(factor);
            let _ = b.shallow_clone().g_mul_scalar_(factor);
        });
    }

    /// The device the weights live on.
    pub fn device(&self) -> Device {
        self.transposed[0].0.device()
    }

    /// Every parameter, in order.
    pub fn parameters(&self) -> Vec<&Tensor> {
        self.transposed.iter().flat_map(|(w, b)| [w, b]).collect()
    }

    /// A detached copy (a target network).
    pub fn copy(&self) -> Mlp {
        let transposed = self
            .transposed
            .iter()
            .map(|(w, b)| (w.detach().copy().set_requires_grad(false), b.detach().copy().set_requires_grad(false)))
            .collect();
        Mlp { transposed, activations: self.activations.clone(), layer_norm: self.layer_norm }
    }

    /// `target <- tau * self + (1 - tau) * target`, in place (`lerp_`).
    pub fn soft_update_into(&self, target: &mut Mlp, tau: f64) {
        tch::no_grad(|| {
            for ((w, b), (tw, tb)) in self.transposed.iter().zip(target.transposed.iter_mut()) {
                let _ = tw.lerp_(w, tau);
                let _ = tb.lerp_(b, tau);
            }
        });
    }

    /// Runs `f` with this network's parameters frozen (no gradient kept for
    /// them), then thaws them: an actor's loss through a critic needs
    /// dQ/da, not dQ/dtheta_Q, whose weight gradients cost as much as the
    /// critic's own backward pass.
    pub fn frozen<T>(&self, f: impl FnOnce() -> T) -> T {
        for p in self.parameters() {
            let _ = p.set_requires_grad(false);
        }
        let out = f();
        for p in self.parameters() {
            let _ = p.set_requires_grad(true);
        }
        out
    }

    /// Named tensors for a checkpoint (per layer, as the model file has them).
    pub fn named(&self, prefix: &str) -> Vec<(String, Tensor)> {
        self.layers()
            .iter()
            .enumerate()
            .flat_map(|(i, (w, b))| [(format!("{prefix}.{i}.w"), w.detach().copy().contiguous()), (format!("{prefix}.{i}.b"), b.detach().copy())])
            .collect()
    }

    /// Loads values saved by [`Mlp::named`].
    pub fn load(&mut self, prefix: &str, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        tch::no_grad(|| {
            for (i, (mut w, mut b)) in self.layers().into_iter().enumerate() {
                let (sw, sb) = (find(saved, &format!("{prefix}.{i}.w"))?, find(saved, &format!("{prefix}.{i}.b"))?);
                anyhow::ensure!(sw.size() == w.size() && sb.size() == b.size(), "checkpoint tensor `{prefix}.{i}` has another shape");
                w.copy_(sw);
                b.copy_(sb);
            }
            Ok(())
        })
    }

    /// As a model-file network.
    pub fn to_export(&self, role: Role) -> Network {
        let layers = self
            .layers()
            .iter()
            .zip(&self.activations)
            .map(|((w, b), act)| {
                let (out, inp) = w.size2().expect("2-D weight");
                Layer {
                    shape: LayerShape { inputs: inp as u32, outputs: out as u32, activation: *act },
                    weights: to_vec(w),
                    bias: to_vec(b),
                }
            })
            .collect();
        Network { role, layers }
    }

    /// Loads weights from a model-file network of the same shapes (a
    /// pre-trained f^grad, `--grad-net`).
    pub fn load_export(&mut self, net: &export::LoadedNetwork, buffer: &[f32]) -> anyhow::Result<()> {
        anyhow::ensure!(net.layout == export::WeightLayout::RowMajor, "weights must be loaded row-major (export::load)");
        let shapes = net.layers();
        anyhow::ensure!(shapes.len() == self.transposed.len(), "layer count differs");
        let mut at = net.offset;
        tch::no_grad(|| {
            for ((mut w, mut b), shape) in self.layers().into_iter().zip(shapes) {
                let (out, inp) = (shape.outputs as i64, shape.inputs as i64);
                anyhow::ensure!(w.size() == [out, inp], "layer shape differs: file {out}x{inp}, net {:?}", w.size());
                let n = (out * inp) as usize;
                w.copy_(&Tensor::from_slice(&buffer[at..at + n]).view([out, inp]).to_device(w.device()));
                // (`w` is a transposed view: copy_ writes through it.)
                at += n;
                b.copy_(&Tensor::from_slice(&buffer[at..at + out as usize]).to_device(b.device()));
                at += out as usize;
            }
            Ok(())
        })
    }
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(t.detach().to_device(Device::Cpu).flatten(0, -1)).expect("f32 tensor")
}

/// A saved tensor by name.
pub fn find<'a>(saved: &'a [(String, Tensor)], name: &str) -> anyhow::Result<&'a Tensor> {
    saved
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, t)| t)
        .ok_or_else(|| anyhow::anyhow!("checkpoint has no tensor `{name}`"))
}

/// Each row of `z` (`[B, units]`) less its mean, over its standard
/// deviation.
fn normalise_units(z: &Tensor) -> Tensor {
    let units = z.size()[1];
    z.layer_norm([units], None::<&Tensor>, None::<&Tensor>, LAYER_NORM_EPS, false)
}

/// The model file's activations, in tch.
pub fn activate(x: &Tensor, act: Activation) -> Tensor {
    match act {
        Activation::Identity => x.shallow_clone(),
        Activation::Relu => x.relu(),
        Activation::Tanh => x.tanh(),
        Activation::Sigmoid => x.sigmoid(),
        Activation::SteerPedals => {
            let steer = x.narrow(1, 0, 1).tanh();
            let pedals = x.narrow(1, 1, x.size()[1] - 1).sigmoid();
            Tensor::cat(&[steer, pedals], 1)
        }
    }
}

/// Adam (Kingma and Ba), written out so its moments live in plain tensors
/// and go into checkpoints: resuming continues the same trajectory.
#[derive(Debug)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Steps taken.
    pub t: i64,
}

impl Adam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    /// Moments for these parameters, zeroed.
    pub fn new(params: &[&Tensor], lr: f64) -> Adam {
        let zeros = || params.iter().map(|p| p.zeros_like()).collect::<Vec<_>>();
        Adam { lr, m: zeros(), v: zeros(), t: 0 }
    }

    /// Zeroes the gradients, runs `loss.backward()`, and steps.
    ///
    /// On the CPU the step is one fused pass over each parameter tensor
    /// ([`adam_fused`]): profiled, torch's per-parameter Adam (about ten
    /// element-wise kernels, `sqrt` the slowest) was 40 % of a batch-32
    /// DDPG update in PyTorch. Elsewhere (CUDA) it runs as in-place tensor
    /// operations.
    pub fn minimize(&mut self, params: &[&Tensor], loss: &Tensor) {
        // The fused pass leaves each gradient zeroed after reading it; only
        // the others need zeroing before the backward pass.
        for p in params {
            let mut g = p.grad();
            if g.defined() && !fusable(p, &g) {
                let _ = g.zero_();
            }
        }
        loss.backward();
        self.t += 1;
        let (c1, c2) = (1.0 - Self::BETA1.powi(self.t as i32), 1.0 - Self::BETA2.powi(self.t as i32));
        tch::no_grad(|| {
            for ((p, m), v) in params.iter().zip(&mut self.m).zip(&mut self.v) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                if fusable(p, &g) && fusable(p, m) && fusable(p, v) {
                    // SAFETY: four distinct contiguous f32 CPU tensors of
                    // the same length (a parameter, its gradient and its
                    // two moments never share storage); no other reference
                    // reads or writes them during the call (no backward
                    // pass runs inside no_grad).
                    unsafe {
                        let n = p.numel();
                        adam_fused(
                            std::slice::from_raw_parts_mut(p.data_ptr() as *mut f32, n),
                            std::slice::from_raw_parts_mut(g.data_ptr() as *mut f32, n),
                            std::slice::from_raw_parts_mut(m.data_ptr() as *mut f32, n),
                            std::slice::from_raw_parts_mut(v.data_ptr() as *mut f32, n),
                            AdamStep { lr: self.lr, c1, c2 },
                        );
                    }
                    continue;
                }
                // m <- b1 m + (1 - b1) g;  v <- b2 v + (1 - b2) g^2.
                let _ = m.lerp_(&g, 1.0 - Self::BETA1);
                let _ = v.lerp_(&g.square(), 1.0 - Self::BETA2);
                // p <- p - lr m_hat / (sqrt(v_hat) + eps), with the bias
                // corrections and -1/lr folded into the denominator.
                let mut denom = v.sqrt();
                let _ = denom.g_mul_scalar_(1.0 / c2.sqrt());
                let _ = denom.g_add_scalar_(Self::EPS);
                let _ = denom.g_mul_scalar_(-c1 / self.lr);
                let _ = p.shallow_clone().addcdiv_(m, &denom);
            }
        });
    }

    /// Named tensors for a checkpoint.
    pub fn named(&self, prefix: &str) -> Vec<(String, Tensor)> {
        let mut out: Vec<(String, Tensor)> = Vec::new();
        for (i, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            out.push((format!("{prefix}.m{i}"), m.copy()));
            out.push((format!("{prefix}.v{i}"), v.copy()));
        }
        out.push((format!("{prefix}.t"), Tensor::from_slice(&[self.t])));
        out
    }

    /// Loads what [`Adam::named`] saved.
    pub fn load(&mut self, prefix: &str, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        for (i, (m, v)) in self.m.iter_mut().zip(&mut self.v).enumerate() {
            m.copy_(find(saved, &format!("{prefix}.m{i}"))?);
            v.copy_(find(saved, &format!("{prefix}.v{i}"))?);
        }
        self.t = find(saved, &format!("{prefix}.t"))?.int64_value(&[0]);
        Ok(())
    }
}

/// Whether `t` can take part in [`adam_fused`] for parameter `p`: a
/// contiguous f32 CPU tensor of the same length.
fn fusable(p: &Tensor, t: &Tensor) -> bool {
    [p, t].iter().all(|t| t.device() == Device::Cpu && t.kind() == Kind::Float && t.is_contiguous()) && t.numel() == p.numel()
}

/// One Adam step's scalars: the learning rate and the bias corrections
/// `1 - beta1^t`, `1 - beta2^t`.
#[derive(Clone, Copy, Debug)]
pub struct AdamStep {
    /// Learning rate.
    pub lr: f64,
    /// `1 - beta1^t`.
    pub c1: f64,
    /// `1 - beta2^t`.
    pub c2: f64,
}

/// Adam in one pass (torch's formula, in f32): `m <- b1 m + (1 - b1) g`,
/// `v <- b2 v + (1 - b2) g^2`, `p <- p - (lr / c1) m / (sqrt(v) / sqrt(c2) + eps)`;
/// then `g <- 0`, ready for the next backward pass to accumulate into.
pub fn adam_fused(p: &mut [f32], g: &mut [f32], m: &mut [f32], v: &mut [f32], step: AdamStep) {
    let (b1, b2, eps) = (Adam::BETA1 as f32, Adam::BETA2 as f32, Adam::EPS as f32);
    let step_size = (step.lr / step.c1) as f32;
    let inv_sqrt_c2 = (1.0 / step.c2.sqrt()) as f32;
    for (((p, g), m), v) in p.iter_mut().zip(g.iter_mut()).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m = b1 * *m + (1.0 - b1) * *g;
        *v = b2 * *v + (1.0 - b2) * *g * *g;
        *p -= step_size * *m / (v.sqrt() * inv_sqrt_c2 + eps);
        *g = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_layer_normed_network_reads_its_hidden_layers_up_to_their_scale() {
        tch::manual_seed(7);
        let plain = Mlp::new(&[4, 8, 8, 1], Activation::Identity, Device::Cpu);
        let normed = plain.copy().layer_normed(true);
        assert!(normed.is_layer_normed() && normed.copy().is_layer_normed() && !plain.is_layer_normed());
        let x = Tensor::rand([5, 4], (Kind::Float, Device::Cpu));
        let before = (plain.forward(&x), normed.forward(&x));
        // Ten times the first layer: a plain network's output moves, a
        // layer-normed one's does not (its hidden units are renormalised).
        for net in [&plain, &normed] {
            tch::no_grad(|| {
                let (wt, b) = &net.transposed[0];
                let _ = wt.shallow_clone().g_mul_scalar_(10.0);
                let _ = b.shallow_clone().g_mul_scalar_(10.0);
            });
        }
        let after = (plain.forward(&x), normed.forward(&x));
        let moved = |a: &Tensor, b: &Tensor| (a - b).abs().max().double_value(&[]);
        assert!(moved(&before.0, &after.0) > 1e-3, "the plain network's output moves");
        assert!(moved(&before.1, &after.1) < 1e-5, "the layer-normed one's does not");
        // The same parameters either way: what checkpoints and the export read.
        assert_eq!(plain.parameters().len(), normed.parameters().len());
    }
}
