//! Every way a model file can be bad gets its own typed error, never a panic.

use export::*;

fn policy() -> Network {
    Network::random(Role::Policy, &[29, 16, 3], Activation::Relu, Activation::SteerPedals, 7)
}

fn file_with(networks: Vec<Network>) -> Vec<u8> {
    encode_unchecked(&ModelFile { header: Header::default(), networks }).unwrap()
}

fn good() -> Vec<u8> {
    encode(&ModelFile { header: Header::default(), networks: vec![policy()] }).unwrap()
}

fn load_err(bytes: &[u8]) -> LoadError {
    let mut buf = vec![0.0; 4096];
    load(bytes, &mut buf).unwrap_err()
}

#[test]
fn round_trip_keeps_header_shapes_and_weights() {
    let q = Network::random(Role::Q, &[32, 8, 1], Activation::Relu, Activation::Identity, 1);
    let header = Header {
        algorithm: Algorithm::Opgd,
        provenance: Provenance { track: "g-track-1", seed: 3, steps: 5000, git_revision: "abc", command: "trainer train --track g-track-1" },
        refinement: Refinement { steps: 3, alpha: 0.05 },
        gearbox: Gearbox::PowerBand,
        ..Header::default()
    };
    let bytes = encode(&ModelFile { header, networks: vec![policy(), q.clone()] }).unwrap();
    let needed = weights_needed(&bytes).unwrap();
    assert_eq!(needed, (29 * 16 + 16 + 16 * 3 + 3) + (32 * 8 + 8 + 8 + 1));
    let mut buf = vec![f32::NAN; needed];
    let model = load(&bytes, &mut buf).unwrap();
    assert_eq!(model.header, header);
    assert_eq!(model.policy().layers()[1].activation, Activation::SteerPedals);
    let qn = model.network(Role::Q).unwrap();
    assert_eq!((qn.inputs(), qn.outputs()), (32, 1));
    assert!(model.network(Role::Grad).is_none());
    let q_first = &buf[qn.offset..qn.offset + 256];
    assert_eq!(q_first, &q.layers[0].weights[..]);
    assert!(buf.iter().all(|v| v.is_finite()), "every slot written");
}

#[test]
fn column_major_load_transposes_each_weight_matrix_and_keeps_biases() {
    let net = policy();
    let bytes = encode(&ModelFile { header: Header::default(), networks: vec![net.clone()] }).unwrap();
    let needed = weights_needed(&bytes).unwrap();
    let (mut rows, mut cols) = (vec![f32::NAN; needed], vec![f32::NAN; needed]);
    let by_rows = load(&bytes, &mut rows).unwrap();
    let by_cols = load_with(&bytes, &mut cols, WeightLayout::ColumnMajor).unwrap();
    assert_eq!(by_rows.header, by_cols.header);
    let (r, c) = (by_rows.policy(), by_cols.policy());
    assert_eq!((r.layers(), r.offset, r.len), (c.layers(), c.offset, c.len), "the layout moves no offset");
    assert_eq!((r.layout, c.layout), (WeightLayout::RowMajor, WeightLayout::ColumnMajor));
    let mut offset = 0;
    for layer in &net.layers {
        let (n_in, n_out) = (layer.shape.inputs as usize, layer.shape.outputs as usize);
        for o in 0..n_out {
            for i in 0..n_in {
                assert_eq!(rows[offset + o * n_in + i], layer.weights[o * n_in + i]);
                assert_eq!(cols[offset + i * n_out + o], layer.weights[o * n_in + i]);
            }
        }
        offset += n_in * n_out;
        assert_eq!(&cols[offset..offset + n_out], &layer.bias[..]);
        offset += n_out;
    }
    assert_eq!(offset, needed);
}

#[test]
fn every_truncation_is_truncated() {
    let bytes = good();
    for cut in 0..bytes.len() {
        match load_err(&bytes[..cut]) {
            LoadError::Truncated { actual, .. } => assert_eq!(actual, cut),
            LoadError::BadMagic if cut < 8 => {}
            e => panic!("cut at {cut}: {e:?}"),
        }
    }
}

#[test]
fn trailing_bytes_are_refused() {
    let mut bytes = good();
    bytes.push(0);
    assert!(matches!(load_err(&bytes), LoadError::TrailingBytes { .. }));
}

#[test]
fn every_flipped_bit_is_caught() {
    let bytes = good();
    for i in 0..bytes.len() {
        for bit in 0..8 {
            let mut bad = bytes.clone();
            bad[i] ^= 1 << bit;
            let e = load_err(&bad);
            let expected = match i {
                0..=7 => matches!(e, LoadError::BadMagic),
                8..=11 => matches!(e, LoadError::Truncated { .. } | LoadError::TrailingBytes { .. }),
                _ => matches!(e, LoadError::Corrupted),
            };
            assert!(expected, "byte {i} bit {bit}: {e:?}");
        }
    }
}

#[test]
fn wrong_magic() {
    let mut bytes = good();
    bytes[..8].copy_from_slice(b"PNG\r\n\x1a\n\0");
    assert_eq!(load_err(&bytes), LoadError::BadMagic);
}

/// Re-seals a file after editing its body, so only the semantic check can fail.
fn reseal(mut body: Vec<u8>) -> Vec<u8> {
    let len = (body.len() + 4) as u32;
    body[8..12].copy_from_slice(&len.to_le_bytes());
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    body
}

#[test]
fn unknown_version() {
    let bytes = good();
    let mut body = bytes[..bytes.len() - 4].to_vec();
    assert_eq!(body[12], FORMAT_VERSION as u8, "version is the varint after the prefix");
    body[12] = 9;
    assert_eq!(load_err(&reseal(body)), LoadError::UnsupportedVersion(9));
}

#[test]
fn width_over_capacity() {
    let wide = Network::random(
        Role::Policy,
        &[29, MAX_WIDTH as u32 + 1, 3],
        Activation::Relu,
        Activation::SteerPedals,
        1,
    );
    let e = load_err(&file_with(vec![wide]));
    assert_eq!(e, LoadError::WidthOutOfRange { role: Role::Policy, layer: 0 });
}

#[test]
fn too_many_layers() {
    let widths = [4u32; MAX_LAYERS + 2];
    let deep = Network::random(Role::Policy, &widths, Activation::Relu, Activation::Tanh, 1);
    let e = load_err(&file_with(vec![deep]));
    assert!(matches!(e, LoadError::TooManyLayers { role: Role::Policy, .. }), "{e:?}");
}

#[test]
fn weight_length_mismatch() {
    let mut p = policy();
    p.layers[1].weights.pop();
    let e = load_err(&file_with(vec![p]));
    let expected = LoadError::LengthMismatch { role: Role::Policy, layer: 1, expected: 48, actual: 47 };
    assert_eq!(e, expected);
}

#[test]
fn bias_length_mismatch() {
    let mut p = policy();
    p.layers[0].bias.push(0.0);
    let e = load_err(&file_with(vec![p]));
    let expected = LoadError::LengthMismatch { role: Role::Policy, layer: 0, expected: 16, actual: 17 };
    assert_eq!(e, expected);
}

#[test]
fn layers_that_do_not_chain() {
    let mut p = policy();
    p.layers[1] = Network::random(Role::Policy, &[15, 3], Activation::Relu, Activation::Tanh, 2)
        .layers
        .remove(0);
    let e = load_err(&file_with(vec![p]));
    assert_eq!(e, LoadError::ShapeMismatch { role: Role::Policy, layer: 1 });
}

#[test]
fn missing_policy_and_duplicates() {
    let q = Network::random(Role::Q, &[32, 4, 1], Activation::Relu, Activation::Identity, 1);
    assert_eq!(load_err(&file_with(vec![q.clone()])), LoadError::MissingPolicy);
    let e = load_err(&file_with(vec![policy(), q.clone(), q]));
    assert_eq!(e, LoadError::DuplicateNetwork(Role::Q));
}

#[test]
fn refinement_limits() {
    for refinement in [
        Refinement { steps: MAX_REFINE_STEPS + 1, alpha: 0.1 },
        Refinement { steps: 1, alpha: f32::NAN },
    ] {
        let header = Header { refinement, ..Header::default() };
        let model = ModelFile { header, networks: vec![policy()] };
        assert_eq!(encode(&model), Err(WriteError::Invalid(LoadError::BadRefinement)));
    }
}

#[test]
fn short_buffer_says_how_much() {
    let bytes = good();
    let needed = weights_needed(&bytes).unwrap();
    let mut buf = vec![0.0; needed - 1];
    assert_eq!(load(&bytes, &mut buf).unwrap_err(), LoadError::BufferTooSmall { needed });
}

#[test]
fn encode_refuses_what_load_refuses() {
    let mut p = policy();
    p.layers[0].weights.clear();
    let model = ModelFile { header: Header::default(), networks: vec![p] };
    assert!(matches!(encode(&model), Err(WriteError::Invalid(LoadError::LengthMismatch { .. }))));
}

/// A file in the current layout with `git_revision` "rev-v1", an empty
/// command and no refinement, its body (CRC off) and where the command's
/// length byte is: the gearbox's byte follows 5 bytes later (refinement
/// steps 0, then alpha's 4 bytes).
fn file_to_age() -> (Header<'static>, Vec<u8>, Vec<u8>, usize) {
    let header = Header { provenance: Provenance { track: "t", seed: 1, steps: 2, git_revision: "rev-v1", command: "" }, ..Header::default() };
    let bytes = encode(&ModelFile { header, networks: vec![policy()] }).unwrap();
    let body = bytes[..bytes.len() - 4].to_vec();
    let at = body.windows(6).position(|w| w == b"rev-v1").unwrap() + 6;
    (header, bytes, body, at)
}

#[test]
fn a_version_2_file_loads_with_the_gearbox_it_was_trained_with() {
    // Version 2 is version 3 without the gearbox.
    let (header, bytes, mut body, at) = file_to_age();
    assert_eq!(body.remove(at + 1 + 1 + 4), 0, "the gearbox (CurrentGearRpm)");
    body[12] = 2;
    let v2 = reseal(body);
    let mut buf = vec![0.0; 4096];
    let model = load(&v2, &mut buf).unwrap();
    assert_eq!(model.header, header);
    assert_eq!(model.header.gearbox, Gearbox::CurrentGearRpm);
    assert_eq!(weights_needed(&v2).unwrap(), weights_needed(&bytes).unwrap());
}

#[test]
fn a_version_1_file_loads_with_an_empty_command() {
    // Version 1 is version 2 without the command: an empty command is one
    // zero byte (its length) right after the git revision.
    let (header, bytes, mut body, at) = file_to_age();
    assert_eq!(body.remove(at + 1 + 1 + 4), 0, "the gearbox");
    assert_eq!(body.remove(at), 0, "the command's length");
    body[12] = 1;
    let v1 = reseal(body);
    let mut buf = vec![0.0; 4096];
    let model = load(&v1, &mut buf).unwrap();
    assert_eq!(model.header, header);
    assert_eq!(weights_needed(&v1).unwrap(), weights_needed(&bytes).unwrap());
}
