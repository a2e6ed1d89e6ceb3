//! Loading a model into the runtime and the paper's action refinement.

use export::{Activation, Header, Layer, LayerShape, ModelFile, Network, Refinement, Role};
use runtime::{
    model::STATE_ACTION_DIM,
    obs::{ObsSpec, OBS_DIM},
    policy::Scratch,
    Driver, DriverConfig, Model, ModelError, Sensors,
};

fn affine(role: Role, inputs: u32, weights: Vec<f32>, bias: Vec<f32>) -> Network {
    let outputs = bias.len() as u32;
    let shape = LayerShape { inputs, outputs, activation: Activation::Identity };
    Network { role, layers: vec![Layer { shape, weights, bias }] }
}

/// A policy whose action is a constant (0, 0.5, 0): zero weights, bias
/// through SteerPedals (tanh 0 = 0, sigmoid 0 = 0.5, sigmoid -inf ~ 0).
fn constant_policy() -> Network {
    let mut p = affine(Role::Policy, OBS_DIM as u32, vec![0.0; OBS_DIM * 3], vec![0.0, 0.0, -30.0]);
    p.layers[0].shape.activation = Activation::SteerPedals;
    p
}

/// f^grad = (1, 0, 0) everywhere: "more steer is better".
fn grad_toward_left() -> Network {
    affine(Role::Grad, STATE_ACTION_DIM as u32, vec![0.0; STATE_ACTION_DIM * 3], vec![1.0, 0.0, 0.0])
}

/// f^Q = sign * steer.
fn q_of_steer(sign: f32) -> Network {
    let mut w = vec![0.0; STATE_ACTION_DIM];
    w[OBS_DIM] = sign;
    affine(Role::Q, STATE_ACTION_DIM as u32, w, vec![0.0])
}

fn bytes(networks: Vec<Network>, steps: u32) -> Vec<u8> {
    let header = Header { refinement: Refinement { steps, alpha: 0.1 }, ..Header::default() };
    export::encode(&ModelFile { header, networks }).unwrap()
}

fn act(file: &[u8]) -> [f32; 3] {
    let mut buf = vec![0.0; export::weights_needed(file).unwrap()];
    let model = Model::load(file, &mut buf).unwrap();
    model.act(&[0.3; OBS_DIM], &mut Scratch::default())
}

#[test]
fn no_grad_means_the_policy_action() {
    let a = act(&bytes(vec![constant_policy()], 3));
    assert_eq!(a[0], 0.0);
    assert_eq!(a[1], 0.5);
}

#[test]
fn k_steps_follow_f_grad_and_clip() {
    let a = act(&bytes(vec![constant_policy(), grad_toward_left()], 3));
    assert!((a[0] - 0.3).abs() < 1e-6, "{a:?}");
    let a = act(&bytes(vec![constant_policy(), grad_toward_left()], 16));
    assert_eq!(a[0], 1.0, "clipped at the bound");
    let a = act(&bytes(vec![constant_policy(), grad_toward_left()], 0));
    assert_eq!(a[0], 0.0, "K = 0 is off");
}

#[test]
fn f_q_vetoes_steps_that_do_not_help() {
    let agree = act(&bytes(vec![constant_policy(), grad_toward_left(), q_of_steer(1.0)], 2));
    assert!((agree[0] - 0.2).abs() < 1e-6, "{agree:?}");
    let veto = act(&bytes(vec![constant_policy(), grad_toward_left(), q_of_steer(-1.0)], 2));
    assert_eq!(veto[0], 0.0);
}

#[test]
fn wrong_shapes_for_a_role() {
    let bad_grad = affine(Role::Grad, STATE_ACTION_DIM as u32, vec![0.0; STATE_ACTION_DIM * 2], vec![0.0; 2]);
    let file = bytes(vec![constant_policy(), bad_grad], 1);
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    assert_eq!(Model::load(&file, &mut buf).unwrap_err(), ModelError::Shape(Role::Grad));
    let small = Network::random(Role::Policy, &[10, 3], Activation::Relu, Activation::SteerPedals, 1);
    let file = bytes(vec![small], 0);
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    assert_eq!(Model::load(&file, &mut buf).unwrap_err(), ModelError::Shape(Role::Policy));
}

#[test]
fn other_obs_spec_is_refused() {
    let header = Header { obs_spec_version: 4, ..Header::default() };
    let file = export::encode(&ModelFile { header, networks: vec![constant_policy()] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    let err = Model::load(&file, &mut buf).unwrap_err();
    assert_eq!(err, ModelError::ObsSpec(4));
    assert!(err.to_string().contains("ObsSpec v4"), "{err}");
}

#[test]
fn a_file_whose_networks_do_not_fit_its_obs_spec_is_refused() {
    // v1's 29-wide policy in a v2 file, a v2 policy in a v1 or a v3 file.
    let v2 = Header { obs_spec_version: 2, ..Header::default() };
    let file = export::encode(&ModelFile { header: v2, networks: vec![constant_policy()] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    assert_eq!(Model::load(&file, &mut buf).unwrap_err(), ModelError::Shape(Role::Policy));
    let wide = affine(Role::Policy, ObsSpec::V2.dim() as u32, vec![0.0; ObsSpec::V2.dim() * 3], vec![0.5, 0.5, 0.5]);
    let file = export::encode(&ModelFile { header: Header::default(), networks: vec![wide.clone()] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    assert_eq!(Model::load(&file, &mut buf).unwrap_err(), ModelError::Shape(Role::Policy));
    // A v2 policy in a v3 file (v3 is wider).
    let v3 = Header { obs_spec_version: 3, ..Header::default() };
    let file = export::encode(&ModelFile { header: v3, networks: vec![wide.clone()] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    assert_eq!(Model::load(&file, &mut buf).unwrap_err(), ModelError::Shape(Role::Policy));
    let file = export::encode(&ModelFile { header: v2, networks: vec![wide] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    let model = Model::load(&file, &mut buf).unwrap();
    assert_eq!(model.obs_spec(), ObsSpec::V2);
    assert_eq!(model.act(&[0.3; ObsSpec::V2.dim()], &mut Scratch::default()), [0.5, 0.5, 0.5]);
    // An observation of the wrong width acts nothing rather than misread.
    assert_eq!(model.act(&[0.3; OBS_DIM], &mut Scratch::default()), [0.0, 0.0, 0.0]);
}

#[test]
fn a_model_drives_with_the_gearbox_it_was_trained_with() {
    use runtime::{driver::Gearbox, Driver, DriverConfig};
    for gearbox in [Gearbox::CurrentGearRpm, Gearbox::PowerBand] {
        let header = Header { gearbox, ..Header::default() };
        let file = export::encode(&ModelFile { header, networks: vec![constant_policy()] }).unwrap();
        let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
        let model = Model::load(&file, &mut buf).unwrap();
        // Whatever the caller's config says, the file's rule drives.
        let config = DriverConfig { gearbox: Gearbox::PowerBand, ..DriverConfig::default() };
        assert_eq!(Driver::new(Some(model), config).config().gearbox, gearbox);
    }
    // A shipped model from before the field keeps the rule it was trained
    // with; the power-band specialist says so in its header.
    let shipped = [
        ("models/g-track-1.model", Gearbox::PowerBand),
        ("models/generalist.model", Gearbox::CurrentGearRpm),
    ];
    for (path, gearbox) in shipped {
        let file = std::fs::read(tests::torcs::root().join(path)).unwrap();
        let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
        assert_eq!(Model::load(&file, &mut buf).unwrap().header.gearbox, gearbox, "{path}");
    }
}

/// A policy whose action is (0, 1, `brake`) everywhere.
fn throttle_and_brake_policy(brake: f32) -> Network {
    let logit = (brake / (1.0 - brake)).ln();
    let mut p = affine(Role::Policy, OBS_DIM as u32, vec![0.0; OBS_DIM * 3], vec![0.0, 30.0, logit]);
    p.layers[0].shape.activation = Activation::SteerPedals;
    p
}

#[test]
fn a_light_brake_under_the_throttle_is_dropped_as_the_bot_drives_not_in_training() {
    use runtime::{Driver, DriverConfig, Sensors};
    let flat_out = Sensors { speed_x: 250.0, rpm: 8800.0, gear: 5, cur_lap_time: 10.0, ..Sensors::IDLE };
    // (the bot's tick, the trainer's complete) for a policy braking `brake`.
    let drive = |brake: f32, brake_floor: f32| {
        let file = bytes(vec![throttle_and_brake_policy(brake)], 0);
        let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
        let model = Model::load(&file, &mut buf).unwrap();
        let mut d = Driver::new(Some(model), DriverConfig { brake_floor, ..DriverConfig::default() });
        (d.tick(&flat_out).brake, d.complete(&flat_out, [0.0, 1.0, brake]).brake)
    };
    let floor = DriverConfig::default().brake_floor;
    assert!(floor > 0.05, "on by default: {floor}");
    let (raced, trained) = drive(0.05, floor);
    assert_eq!(raced, 0.0, "under the floor: no brake");
    assert!((trained - 0.05).abs() < 1e-4, "the trainer's episodes keep the policy's brake: {trained}");
    let (raced, _) = drive(0.05, 0.0);
    assert!((raced - 0.05).abs() < 1e-4, "floor 0: the policy's own: {raced}");
    let (raced, _) = drive(0.6, floor);
    assert!((raced - 0.6).abs() < 1e-4, "over the floor: unchanged: {raced}");
}

#[test]
fn a_decision_held_over_ticks_keeps_the_rangefinders_rates_as_ticking_every_tick_does() {
    // A v3 policy that steers by the straight-ahead beam's rate: steer =
    // tanh(rate). One driver decides every tick; the other every second
    // tick and holds its pedals in between (the trainer's evaluations of a
    // run with --action-repeat 2). Their decisions must read the same rates.
    let dim = ObsSpec::V3.dim();
    let mut weights = vec![0.0; dim * 3];
    weights[OBS_DIM + 9] = 1.0;
    let mut policy = affine(Role::Policy, dim as u32, weights, vec![0.0, 0.0, -30.0]);
    policy.layers[0].shape.activation = Activation::SteerPedals;
    let header = Header { obs_spec_version: ObsSpec::V3.version(), ..Header::default() };
    let file = export::encode(&ModelFile { header, networks: vec![policy] }).unwrap();
    let mut buf = vec![0.0; export::weights_needed(&file).unwrap()];
    let model = Model::load(&file, &mut buf).unwrap();
    let mut every = Driver::new(Some(model), DriverConfig::default());
    let mut held = Driver::new(Some(model), DriverConfig::default());
    let mut s = Sensors::IDLE;
    (s.speed_x, s.rpm, s.cur_lap_time, s.track) = (288.0, 8000.0, 1.0, [20.0; 19]);
    let mut steered = 0;
    for tick in 0..40 {
        // 80 m/s toward a wall straight ahead.
        s.track[9] = 180.0 - 1.6 * tick as f32;
        let a = every.tick(&s);
        if tick % 2 == 0 {
            assert_eq!(held.tick(&s).steer, a.steer, "tick {tick}");
            steered += (a.steer < -0.5) as u32;
        } else {
            held.hold(&s, [0.0, 0.0, 0.0]);
        }
    }
    // tanh(-0.8) once five ticks are held.
    assert!(steered >= 15, "{steered} decisions read the closing rate");
}
