//! A loaded model file: the policy, and f^Q and f^grad when present, with the
//! paper's action refinement (its Figure 3).

use export::{Header, LoadError, Refinement, Role};

use crate::{
    obs::{clip_action, ObsSpec, ACTION_DIM, OBS_DIM, OBS_DIM_MAX},
    policy::{Backend, Mlp, Scratch},
};

/// Width of the input of f^Q and f^grad under ObsSpec v1: state then action.
pub const STATE_ACTION_DIM: usize = OBS_DIM + ACTION_DIM;
/// The widest input of f^Q and f^grad of any spec.
pub const STATE_ACTION_DIM_MAX: usize = OBS_DIM_MAX + ACTION_DIM;

/// Why a model file cannot drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelError {
    /// The file itself is bad.
    Load(LoadError),
    /// The file was written for an observation encoding this runtime
    /// does not have.
    ObsSpec(u16),
    /// A network's input or output width does not fit its role and the
    /// file's ObsSpec (v1: policy 29 -> 3, q 32 -> 1, grad 32 -> 3; v2: 39,
    /// 42, 42).
    Shape(Role),
}

impl From<LoadError> for ModelError {
    fn from(e: LoadError) -> Self {
        ModelError::Load(e)
    }
}

impl core::fmt::Display for ModelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ModelError::Load(e) => e.fmt(f),
            ModelError::ObsSpec(v) => {
                write!(f, "model expects ObsSpec v{v}, this runtime encodes v1, v2 and v3 only")
            }
            ModelError::Shape(role) => write!(f, "network `{}` has the wrong input or output width", role.name()),
        }
    }
}

impl core::error::Error for ModelError {}

/// A model ready to act; borrows the file bytes and the weight buffer.
#[derive(Clone, Copy, Debug)]
pub struct Model<'a> {
    /// Header of the file (algorithm, provenance).
    pub header: Header<'a>,
    policy: Mlp<'a>,
    q: Option<Mlp<'a>>,
    grad: Option<Mlp<'a>>,
    refinement: Refinement,
    backend: Backend,
    obs_spec: ObsSpec,
}

impl<'a> Model<'a> {
    /// Loads `bytes` into `weights` (see `export::weights_needed` for its
    /// size) and checks the networks fit the file's ObsSpec.
    pub fn load(bytes: &'a [u8], weights: &'a mut [f32]) -> Result<Model<'a>, ModelError> {
        let loaded = export::load_with(bytes, weights, crate::policy::LAYOUT)?;
        let obs_spec =
            ObsSpec::from_version(loaded.header.obs_spec_version).ok_or(ModelError::ObsSpec(loaded.header.obs_spec_version))?;
        let obs_dim = obs_spec.dim();
        let weights: &'a [f32] = weights;
        let net = |role: Role, inputs: usize, outputs: usize| -> Result<Option<Mlp<'a>>, ModelError> {
            let Some(n) = loaded.network(role) else { return Ok(None) };
            let mlp = Mlp::new(n, weights).ok_or(ModelError::Shape(role))?;
            if mlp.inputs() != inputs || mlp.outputs() != outputs {
                return Err(ModelError::Shape(role));
            }
            Ok(Some(mlp))
        };
        let policy = net(Role::Policy, obs_dim, ACTION_DIM)?.ok_or(ModelError::Load(LoadError::MissingPolicy))?;
        Ok(Model {
            header: loaded.header,
            policy,
            q: net(Role::Q, obs_dim + ACTION_DIM, 1)?,
            grad: net(Role::Grad, obs_dim + ACTION_DIM, ACTION_DIM)?,
            refinement: loaded.header.refinement,
            backend: Backend::DEFAULT,
            obs_spec,
        })
    }

    /// Chooses the backend of every forward pass.
    pub fn with_backend(mut self, backend: Backend) -> Self {
        self.backend = backend;
        self
    }

    /// Overrides the file's refinement (the CLI's `--refine-steps`).
    /// Steps are capped at `export::MAX_REFINE_STEPS`.
    pub fn with_refinement(mut self, refinement: Refinement) -> Self {
        self.refinement = Refinement { steps: refinement.steps.min(export::MAX_REFINE_STEPS), ..refinement };
        self
    }

    /// The refinement in force (K = 0 when the file has no f^grad).
    pub fn refinement(&self) -> Refinement {
        match self.grad {
            Some(_) => self.refinement,
            None => Refinement { steps: 0, ..self.refinement },
        }
    }

    /// The observation encoding the networks read.
    pub fn obs_spec(&self) -> ObsSpec {
        self.obs_spec
    }

    /// The policy network.
    pub fn policy(&self) -> &Mlp<'a> {
        &self.policy
    }

    /// f^Q, if the file has it.
    pub fn q(&self) -> Option<&Mlp<'a>> {
        self.q.as_ref()
    }

    /// f^grad, if the file has it.
    pub fn grad(&self) -> Option<&Mlp<'a>> {
        self.grad.as_ref()
    }

    /// The policy's action `pi(s)`, clipped to the action bounds. `obs`
    /// holds [`Model::obs_spec`]'s width (a wrong width acts 0: no steer,
    /// no pedal).
    pub fn policy_action(&self, obs: &[f32], scratch: &mut Scratch) -> [f32; ACTION_DIM] {
        let mut a = [0.0; ACTION_DIM];
        // The networks' widths were checked at load; only a wrong `obs`
        // width fails, and leaves `a` at 0.
        let _ = self.policy.forward_with(self.backend, obs, &mut a, scratch);
        clip_action(a)
    }

    /// The action to drive with: `pi(s)`, then K refinement steps
    /// `a <- clip(a + alpha * f_grad(s, a))`; with f^Q present a step is kept
    /// only if `f_Q(s, a_new) >= f_Q(s, a)`. The work is the same every tick
    /// (K is fixed), so the tick's latency does not depend on the state.
    pub fn act(&self, obs: &[f32], scratch: &mut Scratch) -> [f32; ACTION_DIM] {
        let mut a = self.policy_action(obs, scratch);
        let Some(grad) = &self.grad else { return a };
        let Refinement { steps, alpha } = self.refinement;
        let n = self.obs_spec.dim();
        if obs.len() != n {
            return a;
        }
        let mut buffer = [0.0; STATE_ACTION_DIM_MAX];
        let input = &mut buffer[..n + ACTION_DIM];
        input[..n].copy_from_slice(obs);
        let mut q_current = None;
        for _ in 0..steps {
            input[n..].copy_from_slice(&a);
            let mut g = [0.0; ACTION_DIM];
            let _ = grad.forward_with(self.backend, input, &mut g, scratch);
            let mut step = a;
            for i in 0..ACTION_DIM {
                step[i] += alpha * g[i];
            }
            let step = clip_action(step);
            match &self.q {
                None => a = step,
                Some(q) => {
                    let q_here = match q_current {
                        Some(v) => v,
                        None => self.q_value(q, input, scratch),
                    };
                    input[n..].copy_from_slice(&step);
                    let q_step = self.q_value(q, input, scratch);
                    // `>=` so a flat critic does not freeze the step; NaN never wins.
                    if q_step >= q_here {
                        a = step;
                        q_current = Some(q_step);
                    } else {
                        q_current = Some(q_here);
                    }
                }
            }
        }
        a
    }

    fn q_value(&self, q: &Mlp<'_>, input: &[f32], scratch: &mut Scratch) -> f32 {
        let mut v = [0.0];
        let _ = q.forward_with(self.backend, input, &mut v, scratch);
        v[0]
    }
}
