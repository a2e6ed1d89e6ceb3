//! The episode rules every algorithm trains under: action repeat, the crash
//! penalty and the stall rule do what their docs say, and the
//! DDPG-Keras-Torcs form stays available unchanged.

use std::sync::Arc;

use runtime::obs::{BeamHistory, ObsSpec, TrackProfile, CURVATURE_FROM_M, CURVATURE_WINDOW_M, OBS_DIM};
use trainer::env::{centre_weighted_reward, reward, Env, Reward, Rules, SimEnv};

fn env(rules: Rules) -> SimEnv {
    let track = Arc::new(sim::Track::load("opgd-oval").unwrap());
    let mut env = SimEnv::new(track, rules);
    env.reset(3).unwrap();
    env
}

#[test]
fn a_repeated_action_is_the_same_ticks_with_their_rewards_summed() {
    let rules = Rules { action_repeat: 4, ..Rules::DDPG_KERAS_TORCS };
    let (mut repeated, mut ticked) = (env(rules), env(rules));
    let action = [0.05, 0.8, 0.0];
    for _ in 0..50 {
        let step = repeated.step_for(action, 4).unwrap();
        let mut sum = 0.0;
        let mut last = None;
        for _ in 0..4 {
            let s = ticked.step(action).unwrap();
            sum += s.reward;
            last = Some(s);
        }
        let last = last.unwrap();
        assert_eq!(step.obs, last.obs);
        assert_eq!(step.reward, sum);
        assert_eq!((step.terminated, step.truncated), (last.terminated, last.truncated));
    }
    assert_eq!(repeated.ticks(), 200);
}

#[test]
fn a_repeated_action_stops_at_the_end_of_the_episode() {
    let mut env = env(Rules { max_ticks: 10, action_repeat: 4, ..Rules::DDPG_KERAS_TORCS });
    let steps: Vec<bool> = (0..3).map(|_| env.step_for([0.0, 0.5, 0.0], 4).unwrap().truncated).collect();
    assert_eq!(steps, [false, false, true]);
    assert_eq!(env.ticks(), 10, "the last decision held its action for 2 ticks, not 4");
}

#[test]
fn leaving_the_track_costs_the_crash_penalty() {
    for penalty in [0.0, 500.0] {
        let mut env = env(Rules { crash_penalty: penalty, ..Rules::DDPG_KERAS_TORCS });
        let mut last = None;
        for _ in 0..2000 {
            let s = env.step([1.0, 1.0, 0.0]).unwrap();
            if s.terminated {
                last = Some(s);
                break;
            }
            assert_eq!(s.reward, reward(&s.sensors), "no penalty before the end");
        }
        let last = last.expect("full left lock leaves the track");
        assert!(last.sensors.track_pos.abs() > 1.0);
        assert_eq!(last.reward, reward(&last.sensors) - penalty);
    }
}

#[test]
fn a_narrower_edge_ends_the_episode_inside_the_track() {
    let first_off_track = |edge| {
        let mut env = env(Rules { edge, ..Rules::DDPG_KERAS_TORCS });
        (1..2000u32)
            .find_map(|tick| {
                let s = env.step([1.0, 1.0, 0.0]).unwrap();
                s.terminated.then_some((tick, s.sensors.track_pos.abs()))
            })
            .expect("full left lock leaves the track")
    };
    let (edge_tick, edge_pos) = first_off_track(1.0);
    let (margin_tick, margin_pos) = first_off_track(0.8);
    assert!(edge_pos > 1.0 && (0.8..=1.0).contains(&margin_pos), "{edge_pos} {margin_pos}");
    assert!(margin_tick < edge_tick, "{margin_tick} {edge_tick}");
}

#[test]
fn a_car_on_the_brakes_stalls_after_the_rule_s_ticks() {
    let ticks_to_stall = |stall_ticks| {
        let mut env = env(Rules { stall_ticks, ..Rules::DDPG_KERAS_TORCS });
        (1..=1000).find(|_| env.step([0.0, 0.0, 1.0]).unwrap().terminated)
    };
    assert_eq!(ticks_to_stall(0), Some(101), "DDPG-Keras-Torcs: slow at any tick after the first 100");
    assert_eq!(ticks_to_stall(250), Some(250), "250 consecutive slow ticks");
}

#[test]
fn exploring_starts_put_the_car_anywhere_at_speed_by_the_seed_alone() {
    let starts = |fraction: f64| -> Vec<(f32, f32)> {
        let mut env = env(Rules { random_starts: fraction, ..Rules::DDPG_KERAS_TORCS });
        (0..40)
            .map(|seed| {
                env.reset(seed).unwrap();
                let s = env.sensors();
                (s.dist_from_start, s.speed_x)
            })
            .collect()
    };
    let grid = starts(0.0);
    assert!(grid.iter().all(|&(_, v)| v.abs() < 1.0), "on the grid, standing: {grid:?}");
    let half = starts(0.5);
    let rolling = half.iter().filter(|&&(_, v)| v > 1.0).count();
    assert!((10..=30).contains(&rolling), "about half the episodes start rolling: {rolling} of 40");
    let all = starts(1.0);
    let length = sim::Track::load("opgd-oval").unwrap().length as f32;
    let (min, max) = all.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &(d, _)| (lo.min(d), hi.max(d)));
    assert!(min < 0.2 * length && max > 0.8 * length, "spread over the lap: {min}..{max} of {length} m");
    assert!(all.iter().all(|&(_, v)| (0.0..=201.0).contains(&v)), "{all:?}");
    assert!(all.iter().any(|&(_, v)| v > 150.0), "{all:?}");
    // The same seed, the same start (so resuming a run replays it exactly).
    assert_eq!(all, starts(1.0));
    // The trainer's schedule lowers the fraction between episodes: the
    // same environment then starts on the grid.
    let mut env = env(Rules { random_starts: 1.0, ..Rules::DDPG_KERAS_TORCS });
    env.set_random_starts(0.0);
    env.reset(3).unwrap();
    assert!(env.sensors().speed_x.abs() < 1.0, "on the grid once the fraction is 0");
}

#[test]
fn exploring_starts_draw_their_speed_from_the_range_asked_for() {
    let mut env = env(Rules { random_starts: 1.0, start_speed: [220.0, 300.0], ..Rules::DDPG_KERAS_TORCS });
    let speeds: Vec<f32> = (0..40)
        .map(|seed| {
            env.reset(seed).unwrap();
            env.sensors().speed_x
        })
        .collect();
    assert!(speeds.iter().all(|v| (218.0..=301.0).contains(v)), "{speeds:?}");
    assert!(speeds.iter().any(|&v| v < 240.0) && speeds.iter().any(|&v| v > 280.0), "spread over the range: {speeds:?}");
}

#[test]
fn exploring_starts_are_refused_on_an_scr_server() {
    let rules = Rules { random_starts: 0.5, ..Rules::DDPG_KERAS_TORCS };
    let err = trainer::env::ScrEnv::connect("127.0.0.1:9", None, rules).err().expect("refused");
    assert!(err.to_string().contains("embedded simulator"), "{err}");
}

#[test]
fn an_observation_of_the_road_ahead_needs_the_servers_track() {
    let rules = Rules { obs_spec: ObsSpec::V2, ..Rules::DDPG_KERAS_TORCS };
    let err = trainer::env::ScrEnv::connect("127.0.0.1:9", None, rules).err().expect("refused");
    assert!(err.to_string().contains("--track"), "{err}");
}

#[test]
fn the_simulator_observes_the_curvature_ahead_of_the_car() {
    // opgd-oval from the grid, the built-in controller driving: every
    // observation is v1's, then the track's curvature ahead of that tick.
    let mut v2 = env(Rules { obs_spec: ObsSpec::V2, ..Rules::DDPG_KERAS_TORCS });
    let mut obs = v2.reset(0).unwrap();
    let track = sim::Track::load("opgd-oval").unwrap();
    let profile = track.curvature_profile();
    let profile = TrackProfile::new(&profile).unwrap();
    let controller = runtime::Driver::new(None, runtime::DriverConfig::default());
    let mut turns = 0;
    for _ in 0..1000 {
        let s = v2.sensors();
        assert_eq!(&obs[..OBS_DIM], &runtime::obs::encode(&s));
        let curvature = &obs[OBS_DIM..ObsSpec::V2.dim()];
        assert_eq!(curvature, &profile.curvature_ahead(s.dist_from_start));
        assert!(obs[ObsSpec::V2.dim()..].iter().all(|&x| x == 0.0), "v2 leaves the rest of the array 0");
        turns += curvature.iter().any(|&k| k != 0.0) as u32;
        obs = v2.step(runtime::obs::clip_action(controller.built_in(&s))).unwrap().obs;
    }
    assert!(turns > 100, "a turn 100-400 m ahead on {turns} ticks");
    // v1 leaves the rest of the array 0.
    assert!(env(Rules::DDPG_KERAS_TORCS).reset(0).unwrap()[OBS_DIM..].iter().all(|&x| x == 0.0));
}

#[test]
fn the_progress_reward_pays_the_distance_raced_and_nothing_for_the_centre() {
    // From a rolling start, so that every tick (the grid is behind the line)
    // counts in distRaced.
    let mut env = env(Rules { reward: Reward::Progress, random_starts: 1.0, ..Rules::DDPG_KERAS_TORCS });
    env.reset(5).unwrap();
    let start = env.sensors().dist_raced;
    let (mut earned, mut gym) = (0.0f64, 0.0f64);
    for _ in 0..400 {
        // Half-way to the left edge: gym_torcs's reward docks speed times
        // |trackPos| for it, progress does not.
        let now = env.sensors();
        let steer = (now.angle - (now.track_pos - 0.5) * 0.5) / 0.366;
        let s = env.step([steer.clamp(-1.0, 1.0), 0.3, 0.0]).unwrap();
        assert!(!s.terminated, "still on the track at {}", s.sensors.track_pos);
        earned += s.reward as f64;
        gym += reward(&s.sensors) as f64;
    }
    let raced = (env.sensors().dist_raced - start) as f64;
    assert!(raced > 100.0, "{raced} m");
    // The rewards add up to the distance: km/h times 0.02 s / 3.6 is metres.
    let paid = earned * 0.02 / 3.6;
    assert!((paid - raced).abs() < 0.01 * raced, "paid {paid:.2} m for {raced:.2} m");
    assert!(env.sensors().track_pos > 0.3, "the drive left the centre line: {}", env.sensors().track_pos);
    assert!(gym < 0.97 * earned, "gym_torcs {gym:.0} against progress {earned:.0}");
}

#[test]
fn a_lighter_centre_weight_docks_less_for_driving_off_the_centre_line() {
    let half = Rules { centre_weight: 0.5, random_starts: 1.0, ..Rules::DDPG_KERAS_TORCS };
    let (mut weighted, mut design) = (env(half), env(Rules { random_starts: 1.0, ..Rules::DDPG_KERAS_TORCS }));
    weighted.reset(5).unwrap();
    design.reset(5).unwrap();
    let mut off_centre_ticks = 0;
    for _ in 0..300 {
        // The same drive in both (the weight changes only what is paid),
        // towards the left edge.
        let now = weighted.sensors();
        let steer = ((now.angle - (now.track_pos - 0.5) * 0.5) / 0.366).clamp(-1.0, 1.0);
        let (w, d) = (weighted.step([steer, 0.3, 0.0]).unwrap(), design.step([steer, 0.3, 0.0]).unwrap());
        assert_eq!(w.sensors, d.sensors);
        assert_eq!(d.reward, reward(&d.sensors));
        assert_eq!(w.reward, centre_weighted_reward(&w.sensors, 0.5));
        // Half the centre term: the difference is half of speed times |trackPos|.
        let docked = w.sensors.speed_x * w.sensors.track_pos.abs();
        assert!((w.reward - d.reward - 0.5 * docked).abs() <= 1e-3 * docked.max(1.0), "{} {} {docked}", w.reward, d.reward);
        if w.sensors.track_pos.abs() > 0.2 && w.sensors.speed_x > 10.0 {
            assert!(w.reward > d.reward);
            off_centre_ticks += 1;
        }
    }
    assert!(off_centre_ticks > 100, "{off_centre_ticks} ticks off the centre at speed");
    assert_eq!(centre_weighted_reward(&design.sensors(), 1.0), reward(&design.sensors()));
}

#[test]
fn a_set_of_tracks_gives_each_episode_one_by_its_seed() {
    let load = |name| Arc::new(sim::Track::load(name).unwrap());
    let names = |env: &mut SimEnv| -> Vec<String> {
        (0..30)
            .map(|seed| {
                env.reset(seed).unwrap();
                env.step([0.0, 0.5, 0.0]).unwrap();
                env.track().name.clone()
            })
            .collect()
    };
    let tracks = || vec![load("opgd-oval"), load("opgd-speedway")];
    let mut both = SimEnv::on_tracks(tracks(), Rules::DDPG_KERAS_TORCS);
    let drawn = names(&mut both);
    let ovals = drawn.iter().filter(|n| n.as_str() == "OPGD Oval").count();
    assert!((8..=22).contains(&ovals), "about half on each: {ovals} of 30 on opgd-oval, {drawn:?}");
    assert_eq!(drawn, names(&mut SimEnv::on_tracks(tracks(), Rules::DDPG_KERAS_TORCS)), "the seed decides");
    // One track: the same episodes as a plain SimEnv.
    let mut one = SimEnv::on_tracks(vec![load("opgd-oval")], Rules::DDPG_KERAS_TORCS);
    let mut plain = SimEnv::new(load("opgd-oval"), Rules::DDPG_KERAS_TORCS);
    for seed in 0..5 {
        assert_eq!(one.reset(seed).unwrap(), plain.reset(seed).unwrap());
        assert_eq!(one.step([0.1, 0.7, 0.0]).unwrap(), plain.step([0.1, 0.7, 0.0]).unwrap());
    }
}

#[test]
fn the_simulator_observes_the_rangefinders_rates_as_the_driver_keeps_them() {
    // opgd-oval from the grid, the built-in controller driving: each
    // observation is v1's, then the rates of a history fed every tick, as
    // the bot's driver feeds its own; the wall at the end of a straight
    // reads as one the car closes on.
    let mut v3 = env(Rules { obs_spec: ObsSpec::V3, ..Rules::DDPG_KERAS_TORCS });
    let mut obs = v3.reset(0).unwrap();
    let mut beams = BeamHistory::default();
    let controller = runtime::Driver::new(None, runtime::DriverConfig::default());
    let (mut closing, mut steady) = (0, 0);
    for _ in 0..1500 {
        let s = v3.sensors();
        let rates = beams.next_rates(&s.track);
        assert_eq!(&obs[..OBS_DIM], &runtime::obs::encode(&s));
        assert_eq!(&obs[OBS_DIM..ObsSpec::V3.dim()], &rates);
        let ahead = rates[9] * runtime::obs::BEAM_RATE_SCALE;
        closing += (ahead < -0.5 * s.speed_x / 3.6 && s.track[9] < 190.0) as u32;
        steady += (ahead.abs() < 1.0 && s.speed_x > 50.0) as u32;
        obs = v3.step(runtime::obs::clip_action(controller.built_in(&s))).unwrap().obs;
    }
    assert!(closing > 100 && steady > 100, "closing on {closing} ticks, steady on {steady}");
}

#[test]
fn the_curvature_ahead_leads_the_steering_through_the_corners() {
    // The built-in controller steers along the track's axis: where the road
    // ahead turns left (curvature > 0) it steers left (steer > 0) once there.
    let track = Arc::new(sim::Track::load("g-track-2").unwrap());
    let mut env = SimEnv::new(track, Rules { obs_spec: ObsSpec::V2, max_ticks: 3000, ..Rules::DDPG_KERAS_TORCS });
    let controller = runtime::Driver::new(None, runtime::DriverConfig::default());
    let mut obs = env.reset(0).unwrap();
    let (mut ahead, mut steer, mut raced) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3000 {
        let a = runtime::obs::clip_action(controller.built_in(&env.sensors()));
        ahead.push(obs[OBS_DIM] as f64);
        steer.push(a[0] as f64);
        raced.push(env.sensors().dist_raced);
        let step = env.step(a).unwrap();
        obs = step.obs;
        if step.terminated || step.truncated {
            break;
        }
    }
    assert!(ahead.len() > 2000, "drove {} ticks", ahead.len());
    // The first window's curvature against the steering where the car is
    // in the middle of that window.
    let mid = (CURVATURE_FROM_M + CURVATURE_WINDOW_M / 2) as f32;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for i in 0..ahead.len() {
        if let Some(j) = (i..raced.len()).find(|&j| raced[j] >= raced[i] + mid) {
            x.push(ahead[i]);
            y.push(steer[j]);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mx, my) = (mean(&x), mean(&y));
    let cov: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let (vx, vy): (f64, f64) = (x.iter().map(|a| (a - mx).powi(2)).sum(), y.iter().map(|b| (b - my).powi(2)).sum());
    let r = cov / (vx * vy).sqrt();
    assert!(r > 0.5, "curvature ahead and steering there correlate by {r:.3}");
}

#[test]
fn damage_ends_the_episode_only_when_the_rules_say_so() {
    // Nothing ends the drive but damage: the car, steered off the oval at
    // full throttle, meets the barrier beyond its edge.
    let drive = |damage_ends| {
        let mut env = env(Rules { edge: 1e6, stall_ticks: 100_000, crash_penalty: 500.0, damage_ends, ..Rules::DDPG_KERAS_TORCS });
        (1..3000u32)
            .find_map(|tick| {
                let s = env.step([0.3, 1.0, 0.0]).unwrap();
                (s.terminated || s.sensors.damage > 0.0).then_some((tick, s))
            })
            .expect("the barrier damages the car")
    };
    let (tick, ended) = drive(true);
    assert!(ended.terminated && ended.sensors.damage > 0.0, "tick {tick}: {:?}", ended.sensors.damage);
    assert_eq!(ended.reward, reward(&ended.sensors) - 500.0);
    let (same_tick, first_damage) = drive(false);
    assert_eq!(same_tick, tick, "the same drive");
    assert!(!first_damage.terminated && first_damage.reward == reward(&first_damage.sensors), "without the rule damage goes on");
}

#[test]
fn the_track_index_names_the_track_each_episode_drives() {
    let tracks: Vec<_> = ["opgd-oval", "opgd-speedway", "g-track-1"].iter().map(|t| Arc::new(sim::Track::load(t).unwrap())).collect();
    let names: Vec<String> = tracks.iter().map(|t| t.name.clone()).collect();
    let mut env = SimEnv::on_tracks(tracks, Rules::DDPG_KERAS_TORCS);
    let mut seen = [false; 3];
    for seed in 0..30 {
        env.reset(seed).unwrap();
        assert_eq!(env.track().name, names[env.track_index()], "seed {seed}");
        seen[env.track_index()] = true;
    }
    assert_eq!(seen, [true; 3], "every track drawn in 30 episodes");
}
