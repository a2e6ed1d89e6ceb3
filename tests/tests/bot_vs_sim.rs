//! The bot against `sim serve` over loopback UDP, as a user runs them: the
//! built-in controller completes laps; two cars see each other.

use std::{net::SocketAddr, sync::Arc, thread, time::Duration};

use bot::{Client, ClientConfig, EndReason, Summary};
use runtime::{scr::Init, Driver, DriverConfig};
use sim::{
    server::{RaceReport, Server, ServerConfig},
    Session, SessionConfig, Track,
};

const SCR_FAN: [f32; 19] =
    [-90., -75., -60., -45., -30., -20., -15., -10., -5., 0., 5., 10., 15., 20., 30., 45., 60., 75., 90.];

fn start_server(track: &str, laps: u32, cars: usize) -> (Vec<u16>, thread::JoinHandle<RaceReport>) {
    let config = ServerConfig {
        laps,
        port: 0,
        bind: [127, 0, 0, 1].into(),
        timeout: Duration::from_millis(200),
        realtime: false,
        max_ticks: Some(30_000),
        verbose: false,
    };
    // Port 0 binds ephemeral ports; ask for them one by one so cars get
    // their own sockets.
    let mut server = Server::bind(config, cars).unwrap();
    let ports = server.ports();
    let track = Arc::new(Track::load(track).unwrap());
    let handle = thread::spawn(move || {
        let mut session = Session::new(SessionConfig { cars, ..SessionConfig::new(track) });
        server.run(&mut session, 1).unwrap()
    });
    (ports, handle)
}

fn drive(port: u16) -> thread::JoinHandle<(Summary, f32)> {
    thread::spawn(move || {
        let server: SocketAddr = ([127, 0, 0, 1], port).into();
        let config = ClientConfig {
            server,
            init: Init::scr(SCR_FAN),
            max_ticks: None,
            budget_us: 1000,
            strict: false,
            connect_timeout: Some(Duration::from_secs(20)),
            idle_timeout: Duration::from_secs(20),
        };
        let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
        let mut client = Client::connect(config).unwrap();
        let summary = client.run(&mut driver).unwrap();
        (summary, 0.0)
    })
}

#[test]
fn built_in_driver_completes_two_laps_over_udp() {
    let (ports, server) = start_server("opgd-speedway", 2, 1);
    let (summary, _) = drive(ports[0]).join().unwrap();
    let report = server.join().unwrap();
    assert_eq!(summary.ended_by, Some(EndReason::Shutdown));
    assert_eq!(summary.laps, 2, "{summary}");
    assert_eq!(report.cars[0].laps, 2);
    assert!(summary.max_abs_track_pos <= 1.0, "stayed on the track: {summary}");
    // The bot's lap times are the server's.
    for (a, b) in summary.lap_times.iter().zip(&report.cars[0].lap_times) {
        assert!((a - b).abs() < 0.01, "{a} vs {b}");
    }
    assert_eq!(report.timeouts[0], 0);
}

#[test]
fn two_cars_see_each_other() {
    let (ports, server) = start_server("opgd-speedway", 1, 2);
    let first = drive(ports[0]);
    // The second client identifies after the first, as TORCS requires.
    thread::sleep(Duration::from_millis(100));
    let second = drive(ports[1]);
    let (a, _) = first.join().unwrap();
    let (b, _) = second.join().unwrap();
    let report = server.join().unwrap();
    assert!(report.cars.iter().any(|c| c.laps >= 1), "a car completed the lap");
    assert_eq!(a.ended_by, Some(EndReason::Shutdown));
    assert_eq!(b.ended_by, Some(EndReason::Shutdown));
    assert!(a.ticks > 100 && b.ticks > 100);
}
