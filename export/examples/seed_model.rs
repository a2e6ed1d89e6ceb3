//! Writes small valid model files (policy only; policy + q + grad with
//! refinement) into a folder: the seed corpus of the `model_load` fuzz target.
//!
//! `cargo run -p export --features std --example seed_model -- DIR`

use export::{Activation, Algorithm, Header, ModelFile, Network, Provenance, Refinement, Role};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: seed_model DIR")?;
    std::fs::create_dir_all(&dir)?;
    let policy = Network::random(Role::Policy, &[29, 8, 3], Activation::Relu, Activation::SteerPedals, 1);
    let q = Network::random(Role::Q, &[32, 8, 1], Activation::Relu, Activation::Identity, 2);
    let grad = Network::random(Role::Grad, &[32, 8, 3], Activation::Tanh, Activation::Identity, 3);
    let plain = ModelFile { header: Header::default(), networks: vec![policy.clone()] };
    let header = Header {
        algorithm: Algorithm::Opgd,
        provenance: Provenance { track: "fuzz", seed: 1, steps: 2, git_revision: "seed", command: "seed_model" },
        refinement: Refinement { steps: 2, alpha: 0.1 },
        ..Header::default()
    };
    let full = ModelFile { header, networks: vec![policy, q, grad] };
    std::fs::write(format!("{dir}/policy-only.model"), export::encode(&plain)?)?;
    std::fs::write(format!("{dir}/opgd-refine.model"), export::encode(&full)?)?;
    Ok(())
}
