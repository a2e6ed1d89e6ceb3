//! The policy MLP: hand-computed values, backend agreement, determinism.

use export::{Activation, Header, LayerShape, ModelFile, Network, Role};
use runtime::policy::{Backend, Mlp, Scratch, WidthMismatch, LAYOUT};

fn load(widths: &[u32], head: Activation) -> (Vec<u8>, Vec<f32>) {
    let net = Network::random(Role::Policy, widths, Activation::Relu, head, 42);
    let bytes = export::encode(&ModelFile { header: Header::default(), networks: vec![net] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&bytes).unwrap()];
    export::load_with(&bytes, &mut buf, LAYOUT).unwrap();
    (bytes, buf)
}

#[test]
fn hand_computed_layer() {
    let layer = export::Layer {
        shape: LayerShape { inputs: 2, outputs: 2, activation: Activation::Relu },
        weights: vec![1.0, 2.0, -3.0, 4.0],
        bias: vec![0.5, -10.0],
    };
    let file = ModelFile { header: Header::default(), networks: vec![Network { role: Role::Policy, layers: vec![layer] }] };
    let bytes = export::encode(&file).unwrap();
    let mut buf = [0.0; 6];
    let m = export::load_with(&bytes, &mut buf, LAYOUT).unwrap();
    let mlp = Mlp::new(m.policy(), &buf).unwrap();
    for &backend in Backend::ALL {
        let mut out = [0.0; 2];
        mlp.forward_with(backend, &[1.0, 1.0], &mut out, &mut Scratch::default()).unwrap();
        assert_eq!(out, [3.5, 0.0], "{backend:?}");
    }
}

#[test]
fn backends_agree_and_repeat_bit_for_bit() {
    let (bytes, buf) = load(&[29, 300, 600, 3], Activation::SteerPedals);
    let m = export::load_with(&bytes, &mut vec![0.0; buf.len()], LAYOUT).unwrap();
    let mlp = Mlp::new(m.policy(), &buf).unwrap();
    let mut scratch = Scratch::default();
    for k in 0..50 {
        let x: Vec<f32> = (0..29).map(|i| ((i * 7 + k * 13) % 17) as f32 / 8.5 - 1.0).collect();
        let mut reference = [0.0; 3];
        mlp.forward_with(Backend::Reference, &x, &mut reference, &mut scratch).unwrap();
        assert!(reference[0].abs() <= 1.0 && (0.0..=1.0).contains(&reference[1]));
        for &backend in Backend::ALL {
            let mut first = [0.0; 3];
            let mut second = [0.0; 3];
            mlp.forward_with(backend, &x, &mut first, &mut scratch).unwrap();
            mlp.forward_with(backend, &x, &mut second, &mut Scratch::default()).unwrap();
            assert_eq!(first.map(f32::to_bits), second.map(f32::to_bits), "{backend:?}");
            for (a, b) in first.iter().zip(reference) {
                assert!((a - b).abs() < 1e-5, "{backend:?}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn skipped_zero_inputs_change_nothing_nan_included() {
    let (bytes, buf) = load(&[29, 300, 600, 3], Activation::Identity);
    let m = export::load_with(&bytes, &mut vec![0.0; buf.len()], LAYOUT).unwrap();
    let mlp = Mlp::new(m.policy(), &buf).unwrap();
    // Inputs zero from none to all of them, in changing places.
    for zeros in [0, 1, 5, 13, 28, 29] {
        let x: Vec<f32> = (0..29).map(|i| if (i * 11 + zeros) % 29 < zeros { 0.0 } else { i as f32 / 10.0 - 1.45 }).collect();
        assert_backends_agree(&mlp, &x, &format!("{zeros} zero inputs"));
    }
    // NaN is nonzero, so it is multiplied in as by the dense product (and
    // the hidden ReLU then maps it to 0 in every backend alike).
    let mut x = [0.0f32; 29];
    x[17] = f32::NAN;
    assert_backends_agree(&mlp, &x, "a NaN input");
}

/// Every backend's output within 1e-5 of the nested loops'.
fn assert_backends_agree(mlp: &Mlp<'_>, x: &[f32], case: &str) {
    let mut scratch = Scratch::default();
    let mut reference = [0.0; 3];
    mlp.forward_with(Backend::Reference, x, &mut reference, &mut scratch).unwrap();
    for &backend in Backend::ALL {
        let mut out = [0.0; 3];
        mlp.forward_with(backend, x, &mut out, &mut scratch).unwrap();
        for (a, b) in out.iter().zip(reference) {
            assert!((a - b).abs() < 1e-5, "{backend:?} with {case}: {a} vs {b}");
        }
    }
}

#[test]
fn row_major_weights_are_refused() {
    let (bytes, buf) = load(&[4, 3], Activation::Tanh);
    let rows = export::load(&bytes, &mut vec![0.0; buf.len()]).unwrap();
    assert!(Mlp::new(rows.policy(), &buf).is_none(), "the backends read column-major weights only");
}

#[test]
fn wrong_widths_are_errors() {
    let (bytes, buf) = load(&[4, 3], Activation::Tanh);
    let m = export::load_with(&bytes, &mut vec![0.0; buf.len()], LAYOUT).unwrap();
    let mlp = Mlp::new(m.policy(), &buf).unwrap();
    let mut s = Scratch::default();
    assert_eq!(mlp.forward(&[0.0; 3], &mut [0.0; 3], &mut s), Err(WidthMismatch));
    assert_eq!(mlp.forward(&[0.0; 4], &mut [0.0; 2], &mut s), Err(WidthMismatch));
    assert!(Mlp::new(m.policy(), &buf[..buf.len() - 1]).is_none());
}
