//! `sim`: the embedded TORCS-compatible simulator's command line.

use std::{path::PathBuf, process::ExitCode, sync::Arc, time::Duration};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use sim::{
    car::{CarParams, CarSpec},
    params::ParamsError,
    planner::{Plan, PlannerConfig},
    server::{RaceReport, Server, ServerConfig},
    track::{torcs_data_dir, BUNDLED_TRACKS},
    Session, SessionConfig, Track,
};

/// The embedded TORCS-compatible simulator: TORCS tracks and car1-trb1,
/// every SCR sensor, and an SCR UDP server that clients cannot tell from
/// TORCS's.
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Serve a race over the SCR protocol (car i on UDP port PORT+i).
    Serve(ServeArgs),
    /// Plan each track from its geometry, learn its speeds by driving it,
    /// and print the learned plan's laps (sim::planner: a teacher that
    /// knows the track).
    Plan(PlanArgs),
    /// Write generated road courses (`gen2-SEED`: any track option takes
    /// that name) as TORCS track XML, with an SVG map of each.
    Generate {
        /// Seeds, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        seeds: Vec<u64>,
        /// The family: `gen` (flat corners, gentle hills), `gen2` (banked
        /// corners, steeper hills, narrower grass) or `gen3` (drawn to the
        /// 14 training tracks' figures: short sharp hills, some corners off
        /// camber).
        #[arg(long, default_value = "gen2")]
        family: String,
        /// Folder for gen-SEED.xml and gen-SEED.svg (made if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// List the tracks this simulator can load.
    Tracks {
        /// TORCS data folder [default: $TORCS_DATA or /usr/share/games/torcs].
        #[arg(long)]
        torcs_data: Option<PathBuf>,
    },
}

#[derive(clap::Args, Debug)]
struct ServeArgs {
    /// Track name (bundled, or from torcs-data) or path to a TORCS track XML.
    #[arg(long, default_value = "opgd-speedway")]
    track: String,
    /// Laps to race; the race ends when the leader completes them.
    #[arg(long, default_value_t = 2)]
    laps: u32,
    /// UDP port of car 0.
    #[arg(long, default_value_t = 3001)]
    port: u16,
    /// Number of cars (each needs its own client).
    #[arg(long, default_value_t = 1)]
    cars: usize,
    /// How long to wait for each answer before reusing the last action, us.
    #[arg(long, default_value_t = 10_000)]
    timeout_us: u64,
    /// Add SCR's sensor noise (track x N(1,0.1), opponents x N(1,0.02), focus x N(1,0.01)).
    #[arg(long)]
    noisy: bool,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Pace the race at 50 ticks per second of wall time (default: as fast as the clients answer).
    #[arg(long)]
    realtime: bool,
    /// Stop after this many ticks even if the race is not over.
    #[arg(long)]
    max_ticks: Option<u64>,
    /// Print the ticks so far and ticks/s to stderr every this many seconds.
    #[arg(long)]
    progress_s: Option<f64>,
    /// TORCS data folder [default: $TORCS_DATA or /usr/share/games/torcs].
    #[arg(long)]
    torcs_data: Option<PathBuf>,
    /// Car from the TORCS data folder (cars/NAME/NAME.xml); car1-trb1's
    /// built-in values when that car is not installed.
    #[arg(long, default_value = "car1-trb1")]
    car: String,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct PlanArgs {
    /// Tracks, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    tracks: Vec<String>,
    /// The tyres' friction coefficient (lateral grip GRIP x g at low speed).
    #[arg(long, default_value_t = PlannerConfig::default().grip)]
    grip: f64,
    /// The downforce's grip per (m/s)^2, over g.
    #[arg(long, default_value_t = PlannerConfig::default().aero)]
    aero: f64,
    /// The planned deceleration without downforce, m/s^2.
    #[arg(long, default_value_t = PlannerConfig::default().brake)]
    brake: f64,
    /// Metres the line keeps from each edge.
    #[arg(long, default_value_t = PlannerConfig::default().margin)]
    margin: f64,
    /// Learning rounds at most (0: the plan as computed).
    #[arg(long, default_value_t = PlannerConfig::default().rounds)]
    rounds: u32,
    /// Laps of each drive.
    #[arg(long, default_value_t = PlannerConfig::default().laps)]
    laps: u32,
    /// The |trackPos| from which learning counts the car as off (1: the
    /// road's edge; less leaves a student room for its errors).
    #[arg(long, default_value_t = PlannerConfig::default().edge)]
    edge: f64,
    /// Print JSON: the settings and each track's learned drive
    /// (`scripts/pick_teachers.py --plans` reads it).
    #[arg(long)]
    json: bool,
}

/// `sim plan --json`: the settings and each track's learned drive.
#[derive(serde::Serialize)]
struct PlanReport {
    settings: PlannerConfig,
    tracks: Vec<PlanRow>,
}

#[derive(serde::Serialize)]
struct PlanRow {
    track: String,
    clean: bool,
    rounds: u32,
    lap_times: Vec<f64>,
    best_lap: Option<f64>,
    damage: f64,
    max_abs_track_pos: f64,
}

/// To the millisecond (or thousandth), as the text output prints it.
fn thousandths(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

fn plan(args: PlanArgs) -> Result<()> {
    let config = PlannerConfig { grip: args.grip, aero: args.aero, brake: args.brake, margin: args.margin, rounds: args.rounds, laps: args.laps, edge: args.edge };
    config.check().map_err(anyhow::Error::msg)?;
    let (mut clean, mut summed, mut rows) = (0, 0.0, Vec::new());
    for name in &args.tracks {
        let track = Arc::new(Track::load(name).with_context(|| format!("cannot load track `{name}`"))?);
        let (_, d) = Plan::learn(&track, &config);
        if args.json {
            rows.push(PlanRow {
                track: name.clone(),
                clean: d.clean,
                rounds: d.rounds,
                lap_times: d.lap_times.iter().copied().map(thousandths).collect(),
                best_lap: d.best_lap.map(thousandths),
                damage: d.damage.round(),
                max_abs_track_pos: thousandths(d.max_abs_track_pos as f64),
            });
            continue;
        }
        let laps: Vec<String> = d.lap_times.iter().map(|t| format!("{t:.3}")).collect();
        let trouble = d.first_trouble.map_or(String::new(), |t| {
            format!(", first off or damaged at {:.0} m ({:.0} km/h, trackPos {:+.2}, damage {:.0})", t.dist_from_start, t.speed_kmh, t.track_pos, t.damage)
        });
        println!(
            "{name:<14} {} after {} rounds: laps [{}], max |trackPos| {:.2}, damage {:.0}{trouble}",
            if d.clean { "clean" } else { "NOT CLEAN" },
            d.rounds,
            laps.join(", "),
            d.max_abs_track_pos,
            d.damage
        );
        if d.clean {
            clean += 1;
            summed += d.best_lap.unwrap_or(0.0);
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&PlanReport { settings: config, tracks: rows })?);
    } else {
        println!("clean on {clean} of {}, summed best laps of the clean {summed:.3} s", args.tracks.len());
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sim: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    match Cli::parse().command {
        Command::Serve(args) => serve(args),
        Command::Plan(args) => plan(args),
        Command::Generate { seeds, family, out } => {
            use sim::track::generate;
            let Some(family) = generate::FAMILIES.into_iter().find(|f| f.name() == family) else {
                let known: Vec<&str> = generate::FAMILIES.iter().map(|f| f.name()).collect();
                anyhow::bail!("no family `{family}` of generated courses (known: {})", known.join(", "));
            };
            std::fs::create_dir_all(&out).with_context(|| format!("cannot make {}", out.display()))?;
            for seed in seeds {
                let name = format!("{}{seed}", family.prefix);
                let (text, track) = generate::course(family, seed)?;
                let xml = out.join(format!("{name}.xml"));
                std::fs::write(&xml, text).with_context(|| format!("cannot write {}", xml.display()))?;
                let svg = out.join(format!("{name}.svg"));
                std::fs::write(&svg, map_svg(&track)).with_context(|| format!("cannot write {}", svg.display()))?;
                let corners = track.segments.windows(2).filter(|w| w[0].kind != w[1].kind && w[1].kind != sim::track::Kind::Straight).count();
                let (low, high) = track.segments.iter().flat_map(|s| s.z).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), z| (l.min(z), h.max(z)));
                println!("{name:<10} {:>7.1} m  width {:>4.1} m  {corners:>2} corners  {:>5.1} m of climb  {}", track.length, track.segments[0].width, high - low, xml.display());
            }
            Ok(())
        }
        Command::Tracks { torcs_data } => {
            let data = torcs_data.unwrap_or_else(torcs_data_dir);
            for (name, _) in BUNDLED_TRACKS {
                let t = Track::load(name)?;
                println!("{:<20} {:>8.1} m  {:<6} {} (bundled)", name, t.length, t.category, t.name);
            }
            for f in Track::all_in(&data) {
                match Track::from_file(&f) {
                    Ok(t) => println!("{:<20} {:>8.1} m  {:<6} {}", stem(&f), t.length, t.category, t.name),
                    Err(e) => println!("{:<20} error: {e}", stem(&f)),
                }
            }
            Ok(())
        }
    }
}

/// A plan view of a track: its road's edges, and the start line.
fn map_svg(track: &Track) -> String {
    // A straight needs its ends only; an arc a point every tenth of a radian.
    let edge = |side: f64| -> Vec<[f64; 2]> {
        let mut points = Vec::new();
        for (i, seg) in track.segments.iter().enumerate() {
            let offset = side * seg.width / 2.0;
            let straight_before = i > 0 && track.segments[i - 1].kind == sim::track::Kind::Straight;
            match seg.kind {
                sim::track::Kind::Straight if straight_before => {}
                sim::track::Kind::Straight => points.push(seg.world(0.0, offset)),
                _ => {
                    let n = (seg.arc / 0.1).ceil().max(1.0) as usize;
                    points.extend((0..n).map(|k| seg.world(seg.length * k as f64 / n as f64, offset)));
                }
            }
        }
        points.push(points[0]);
        points
    };
    let (left, right) = (edge(1.0), edge(-1.0));
    let all = left.iter().chain(&right);
    let (x0, x1) = all.clone().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    let (y0, y1) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[1]), b.max(p[1])));
    let pad = 20.0;
    let w = x1 - x0 + 2.0 * pad;
    // Room under the map for its caption.
    let font = (w.max(y1 - y0) / 20.0).max(12.0);
    let h = y1 - y0 + 2.0 * pad + 2.0 * font;
    // SVG's y grows downwards; the track's to the left of +x.
    let path = |pts: &[[f64; 2]]| pts.iter().map(|p| format!("{:.0},{:.0}", p[0] - x0 + pad, y1 - p[1] + pad)).collect::<Vec<_>>().join(" ");
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {w:.0} {h:.0}\" width=\"600\" height=\"{:.0}\">\n\
<title>{name}, {len:.0} m</title>\n\
<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"2\"/>\n\
<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"2\"/>\n\
<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"8\" fill=\"red\"/>\n\
<text x=\"{pad}\" y=\"{:.0}\" font-size=\"{:.0}\" font-family=\"sans-serif\">{name}, {len:.0} m (start: the dot)</text>\n</svg>\n",
        600.0 * h / w.max(1.0),
        path(&left),
        path(&right),
        -x0 + pad,
        y1 + pad,
        h - font / 2.0,
        font,
        name = track.name,
        len = track.length,
    )
}

fn stem(p: &std::path::Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

fn serve(args: ServeArgs) -> Result<()> {
    let data = args.torcs_data.clone().unwrap_or_else(torcs_data_dir);
    let track = Track::load_from(&args.track, &data).with_context(|| format!("cannot load track `{}`", args.track))?;
    anyhow::ensure!(args.cars >= 1 && args.cars <= 10, "--cars must be 1..=10");
    let spec = match CarSpec::load(&args.car, &data) {
        Ok(spec) => spec,
        // Not installed: its built-in values. A file that is there but
        // wrong is an error like any other car's.
        Err(ParamsError::Io { source, .. }) if args.car == "car1-trb1" && source.kind() == std::io::ErrorKind::NotFound => {
            CarSpec::car1_trb1()
        }
        Err(e) => return Err(e).with_context(|| format!("cannot load car `{}`", args.car)),
    };
    let car = CarParams::from_spec(&spec);

    let config = ServerConfig {
        laps: args.laps,
        port: args.port,
        bind: [0, 0, 0, 0].into(),
        timeout: Duration::from_micros(args.timeout_us),
        realtime: args.realtime,
        max_ticks: args.max_ticks,
        verbose: true,
        progress_every: args.progress_s.map(Duration::from_secs_f64),
    };
    let mut server = Server::bind(config, args.cars)?;
    eprintln!(
        "sim: {} ({:.1} m), {} lap(s), {} car(s) on UDP port(s) {:?}; waiting for SCR clients",
        track.name, track.length, args.laps, args.cars, server.ports()
    );
    let mut session =
        Session::new(SessionConfig { cars: args.cars, noisy: args.noisy, car, ..SessionConfig::new(Arc::new(track)) });
    let report = server.run(&mut session, args.seed)?;
    print_report(&report, args.json)
}

/// `sim serve --json`: the race's result.
#[derive(serde::Serialize)]
struct RaceJson {
    ticks: u64,
    wall_s: f64,
    ticks_per_second: f64,
    restarts: u64,
    cars: Vec<CarJson>,
}

#[derive(serde::Serialize)]
struct CarJson {
    car: usize,
    laps: u32,
    lap_times: Vec<f64>,
    best_lap: Option<f64>,
    damage: f64,
    timeouts: u64,
}

fn print_report(r: &RaceReport, json: bool) -> Result<()> {
    if json {
        let cars = r
            .cars
            .iter()
            .enumerate()
            .map(|(i, c)| CarJson {
                car: i,
                laps: c.laps,
                lap_times: c.lap_times.iter().copied().map(thousandths).collect(),
                best_lap: c.best_lap.map(thousandths),
                damage: c.damage.round(),
                timeouts: r.timeouts[i],
            })
            .collect();
        let race = RaceJson { ticks: r.ticks, wall_s: thousandths(r.wall_s), ticks_per_second: r.ticks_per_second().round(), restarts: r.restarts, cars };
        println!("{}", serde_json::to_string(&race)?);
        return Ok(());
    }
    println!("race over: {} ticks in {:.2} s ({:.0} ticks/s)", r.ticks, r.wall_s, r.ticks_per_second());
    println!("{:<5} {:>5} {:>10} {:>8} {:>9}  lap times", "car", "laps", "best lap", "damage", "timeouts");
    for (i, c) in r.cars.iter().enumerate() {
        let laps: Vec<String> = c.lap_times.iter().map(|t| format!("{t:.3}")).collect();
        let best = c.best_lap.map_or("-".into(), |b| format!("{b:.3}"));
        println!("{:<5} {:>5} {:>10} {:>8.0} {:>9}  {}", i, c.laps, best, c.damage, r.timeouts[i], laps.join(" "));
    }
    Ok(())
}
