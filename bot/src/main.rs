//! `bot`: drive a TORCS car (or the embedded simulator's) over SCR UDP.

use std::{net::ToSocketAddrs, path::PathBuf, process::ExitCode, time::Duration};

use anyhow::{bail, Context, Result};
use bot::{Client, ClientConfig, ClientError, Summary};
use clap::{Parser, ValueEnum};
use export::Refinement;
use runtime::{obs::TrackProfile, policy::Backend, scr::Init, Driver, DriverConfig, Model};

/// The SCR client's standard rangefinder fan, degrees.
const SCR_CLIENT_ANGLES: [f32; 19] =
    [-90., -75., -60., -45., -30., -20., -15., -10., -5., 0., 5., 10., 15., 20., 30., 45., 60., 75., 90.];

/// Drives a car through the SCR protocol with a learned policy (or the
/// built-in controller when no model is given).
///
/// Identifies with the server (retrying until it answers), then answers every
/// sensor message, always the newest: a stall never makes it fall behind.
/// `***restart***` re-identifies; `***shutdown***` ends the run with exit
/// code 0 and a summary.
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Args {
    /// Server address: TORCS's SCR robot or `sim serve` (car i on port 3001+i).
    #[arg(long, default_value = "127.0.0.1:3001")]
    server: String,
    /// Model file from `trainer` (postcard + CRC); none: built-in controller.
    #[arg(long)]
    model: Option<PathBuf>,
    /// The race's track (a torcs-data name or a track XML): models of
    /// ObsSpec v2 read the road's curvature ahead from it, and need it
    /// (v1 models ignore it).
    #[arg(long)]
    track: Option<String>,
    /// Client id sent in the init message (the SCR server wants `SCR...`).
    #[arg(long, default_value = "SCR")]
    id: String,
    /// 19 rangefinder angles in degrees, comma-separated
    /// [default: -90,-75,-60,-45,-30,-20,-15,-10,-5,0,5,10,15,20,30,45,60,75,90].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 19)]
    angles: Option<Vec<f32>>,
    /// Stop after answering this many sensor messages.
    #[arg(long)]
    max_ticks: Option<u64>,
    /// Per-tick compute budget in microseconds; ticks over it are counted.
    #[arg(long, default_value_t = 1000)]
    budget_us: u64,
    /// Exit with an error at the first tick over the budget.
    #[arg(long)]
    strict: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Seconds to keep trying to identify (0: forever).
    #[arg(long, default_value_t = 30.0)]
    connect_timeout_s: f64,
    /// Seconds of server silence mid-race before giving up.
    #[arg(long, default_value_t = 30.0)]
    idle_timeout_s: f64,
    /// Override the model file's action-refinement steps K (0 = off).
    #[arg(long)]
    refine_steps: Option<u32>,
    /// Override the model file's refinement step size alpha.
    #[arg(long)]
    refine_alpha: Option<f32>,
    /// Which matrix-vector code runs the networks (all agree within 1e-5):
    /// active-columns skips the weights of inputs a ReLU zeroed (fastest);
    /// faer and nalgebra compute the dense product; reference is plain loops.
    #[arg(long, value_enum, default_value_t = BackendArg::ActiveColumns)]
    backend: BackendArg,
    /// Send the policy's action unchanged near other cars. By default the
    /// driver lifts, brakes and steers a little to leave room for a car it
    /// closes on or has alongside (the policy cannot see them: its
    /// observation has no opponents).
    #[arg(long)]
    no_traffic_guard: bool,
    /// A policy's brake under this is sent as no brake (0: the policy's
    /// own). The policies trained here hold a little brake with the
    /// throttle down, which costs pace on the straights (docs/RESULTS.md
    /// section 12).
    #[arg(long, default_value_t = DriverConfig::default().brake_floor, value_parser = bot::parse_pedal)]
    brake_floor: f32,
}

/// The runtime's backends, as the command line names them.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum BackendArg {
    ActiveColumns,
    Faer,
    Nalgebra,
    Reference,
}

impl From<BackendArg> for Backend {
    fn from(b: BackendArg) -> Backend {
        match b {
            BackendArg::ActiveColumns => Backend::ActiveColumns,
            BackendArg::Faer => Backend::Faer,
            BackendArg::Nalgebra => Backend::Nalgebra,
            BackendArg::Reference => Backend::Reference,
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bot: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn print(summary: &Summary, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(summary)?);
    } else {
        println!("{summary}");
    }
    Ok(())
}

fn run() -> Result<()> {
    let args = Args::parse();
    let server = args
        .server
        .to_socket_addrs()
        .with_context(|| format!("cannot resolve server address `{}`", args.server))?
        .next()
        .with_context(|| format!("`{}` resolves to no address", args.server))?;
    let angles: [f32; 19] = match &args.angles {
        Some(a) => a.as_slice().try_into().context("--angles needs exactly 19 values")?,
        None => SCR_CLIENT_ANGLES,
    };
    let mut init = Init::scr(angles);
    init.id = args.id.as_str().try_into().ok().filter(|_| !args.id.is_empty() && args.id.is_ascii()).with_context(|| {
        format!("--id must be 1..={} ASCII characters", runtime::scr::MAX_ID_LEN)
    })?;

    let bytes = match &args.model {
        Some(path) => Some(std::fs::read(path).with_context(|| format!("cannot read model {}", path.display()))?),
        None => None,
    };
    let mut weights = Vec::new();
    let model = match &bytes {
        Some(bytes) => {
            let path = args.model.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
            let needed = export::weights_needed(bytes).with_context(|| format!("bad model file {path}"))?;
            weights.resize(needed, 0.0);
            let mut model =
                Model::load(bytes, &mut weights).with_context(|| format!("bad model file {path}"))?.with_backend(args.backend.into());
            if args.refine_steps.is_some() || args.refine_alpha.is_some() {
                let r = model.refinement();
                model = model.with_refinement(Refinement {
                    steps: args.refine_steps.unwrap_or(r.steps),
                    alpha: args.refine_alpha.unwrap_or(r.alpha),
                });
            }
            Some(model)
        }
        None => None,
    };
    let traffic = runtime::traffic::TrafficConfig { enabled: !args.no_traffic_guard, ..Default::default() };
    let driving = DriverConfig { angles, traffic, brake_floor: args.brake_floor, ..DriverConfig::default() };
    // Only a model that reads the road ahead loads the track: a v1 race
    // never fails on a track file the simulator cannot read.
    let needs_track = model.as_ref().is_some_and(|m| m.obs_spec().needs_track());
    let curvature = match &args.track {
        Some(name) if needs_track => {
            sim::Track::load(name).with_context(|| format!("cannot load --track {name}"))?.curvature_profile()
        }
        None if needs_track => bail!("the model observes the road ahead (ObsSpec v2): name the race's track with --track"),
        _ => Vec::new(),
    };
    let mut driver = Driver::new(model, driving);
    if let Some(profile) = TrackProfile::new(&curvature) {
        driver = driver.with_track(profile);
    }

    let seconds = |s: f64| Duration::from_secs_f64(s.max(0.001));
    let config = ClientConfig {
        server,
        init,
        max_ticks: args.max_ticks,
        budget_us: args.budget_us,
        strict: args.strict,
        connect_timeout: (args.connect_timeout_s > 0.0).then(|| seconds(args.connect_timeout_s)),
        idle_timeout: seconds(args.idle_timeout_s),
    };
    let mut client = Client::connect(config)?;
    match client.run(&mut driver) {
        Ok(summary) => print(&summary, args.json),
        Err(ClientError::OverBudget { tick, micros, summary }) => {
            print(&summary, args.json)?;
            bail!("tick {tick} took {micros} us, over the {} us budget (--strict)", args.budget_us)
        }
        Err(ClientError::SilentMidRace { waited, summary }) => {
            print(&summary, args.json)?;
            Err(ClientError::SilentMidRace { waited, summary }.into())
        }
        Err(e) => Err(e.into()),
    }
}
