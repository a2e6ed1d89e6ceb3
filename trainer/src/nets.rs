//! The pieces every algorithm shares: dense MLPs on plain tch tensors (so
//! their layout is the model file's: `W` is `outputs x inputs`), Adam whose
//! moments can be checkpointed, soft target updates, export.

use export::{Activation, Layer, LayerShape, Network, Role};
use tch::{Device, Kind, Tensor};

/// A dense MLP: `y = act(W x + b)` per layer.
///
/// Every weight and bias lives in one flat leaf tensor, and the layers are
/// views into it: backward fills one flat gradient, and an Adam step or a
/// soft target update is a handful of operations on one tensor instead of
/// a handful per layer.
///
/// Weights are stored transposed, `W^T` as `[in, out]` row-major, so that
/// the forward is `b + x W^T` on a contiguous right-hand matrix: MKL's
/// small-batch product is up to twice as fast that way round than
/// `x W^T` through a transposed view (what `linear` runs). Checkpoints and
/// the model file keep `W` as `[out, in]`.
#[derive(Debug)]
pub struct Mlp {
    /// All parameters: layer by layer, `W^T` (`[in, out]`, row-major) then `b`.
    pub flat: Tensor,
    /// `(outputs, inputs)` per layer.
    shapes: Vec<(i64, i64)>,
    /// Activation per layer.
    pub activations: Vec<Activation>,
}

impl Mlp {
    /// Widths input to output; hidden layers ReLU, the last `head`. Weights
    /// uniform in +-1/sqrt(in) (torch's `Linear`), the last layer in
    /// +-3e-3 (Lillicrap et al.: outputs start near zero).
    pub fn new(widths: &[i64], head: Activation, device: Device) -> Mlp {
        let n = widths.len() - 1;
        let mut parts = Vec::new();
        let mut shapes = Vec::new();
        let mut activations = Vec::new();
        for (i, w) in widths.windows(2).enumerate() {
            let bound = if i + 1 == n { 3e-3 } else { 1.0 / (w[0] as f64).sqrt() };
            parts.push((Tensor::rand([w[1] * w[0]], (Kind::Float, device)) * 2.0 - 1.0) * bound);
            parts.push((Tensor::rand([w[1]], (Kind::Float, device)) * 2.0 - 1.0) * bound);
            shapes.push((w[1], w[0]));
            activations.push(if i + 1 == n { head } else { Activation::Relu });
        }
        Mlp { flat: Tensor::cat(&parts, 0).set_requires_grad(true), shapes, activations }
    }

    /// `(W^T, b)` per layer, `W^T` as `[in, out]`: views into
    /// [`Mlp::flat`] (gradients flow to it).
    pub fn transposed_layers(&self) -> Vec<(Tensor, Tensor)> {
        let mut at = 0;
        self.shapes
            .iter()
            .map(|&(out, inp)| {
                let wt = self.flat.narrow(0, at, out * inp).view([inp, out]);
                let b = self.flat.narrow(0, at + out * inp, out);
                at += out * inp + out;
                (wt, b)
            })
            .collect()
    }

    /// `(W, b)` per layer, `W` as `[out, in]` (a transposed view).
    pub fn layers(&self) -> Vec<(Tensor, Tensor)> {
        self.transposed_layers().into_iter().map(|(wt, b)| (wt.tr(), b)).collect()
    }

    /// Forward on a batch `[B, in]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for ((wt, b), act) in self.transposed_layers().iter().zip(&self.activations) {
            // One fused addmm per layer: b + h W^T.
            h = activate(&b.addmm(&h, wt), *act);
        }
        h
    }

    /// Forward on one input (batch 1), no gradient: what an agent acts with.
    pub fn forward_one(&self, x: &[f32], device: Device) -> Vec<f32> {
        tch::no_grad(|| {
            let x = Tensor::from_slice(x).view([1, x.len() as i64]).to_device(device);
            let y = self.forward(&x).to_device(Device::Cpu).view([-1]);
            Vec::<f32>::try_from(y).expect("f32 output")
        })
    }

    /// The parameters an optimizer steps: the one flat tensor.
    pub fn parameters(&self) -> Vec<&Tensor> {
        vec![&self.flat]
    }

    /// A detached copy (a target network).
    pub fn copy(&self) -> Mlp {
        Mlp { flat: self.flat.detach().copy(), shapes: self.shapes.clone(), activations: self.activations.clone() }
    }

    /// `target <- tau * self + (1 - tau) * target`, in place (one `lerp_`).
    pub fn soft_update_into(&self, target: &mut Mlp, tau: f64) {
        tch::no_grad(|| {
            let _ = target.flat.lerp_(&self.flat, tau);
        });
    }

    /// Runs `f` with this network's parameters frozen (no gradient kept for
    /// them), then thaws them: an actor's loss through a critic needs
    /// dQ/da, not dQ/dtheta_Q, whose weight gradients cost as much as the
    /// critic's own backward pass.
    pub fn frozen<T>(&self, f: impl FnOnce() -> T) -> T {
        let _ = self.flat.set_requires_grad(false);
        let out = f();
        let _ = self.flat.set_requires_grad(true);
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
        anyhow::ensure!(shapes.len() == self.shapes.len(), "layer count differs");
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
    /// Every moment and parameter is updated in place; per parameter the
    /// step builds two temporaries (g^2 and the denominator), where the
    /// textbook expression builds about ten full-size tensors.
    pub fn minimize(&mut self, params: &[&Tensor], loss: &Tensor) {
        for p in params {
            let mut g = p.grad();
            if g.defined() {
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
