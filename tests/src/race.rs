//! `sim serve` and bots in threads over loopback UDP: what a user runs, in
//! one process, for the tests and the UDP benchmark.

use std::{net::SocketAddr, sync::Arc, thread, time::Duration};

use bot::{Client, ClientConfig, Summary};
use runtime::{scr::Init, Driver, DriverConfig};
use sim::{
    server::{RaceReport, Server, ServerConfig},
    session::SCR_FAN,
    Session, SessionConfig, Track,
};

/// Starts a server for `cars` cars on ephemeral loopback ports; returns the
/// ports and the thread that returns the race report. It waits 200 ms for
/// each answer, so that a loaded machine never times out.
pub fn start_server(track: &str, laps: u32, cars: usize) -> (Vec<u16>, thread::JoinHandle<RaceReport>) {
    start_server_with(track, laps, cars, Duration::from_millis(200))
}

/// [`start_server`] waiting `timeout` for each answer (TORCS: 10 ms).
pub fn start_server_with(track: &str, laps: u32, cars: usize, timeout: Duration) -> (Vec<u16>, thread::JoinHandle<RaceReport>) {
    let config = ServerConfig {
        laps,
        port: 0,
        bind: [127, 0, 0, 1].into(),
        timeout,
        realtime: false,
        max_ticks: Some(30_000),
        verbose: false,
        progress_every: None,
    };
    let mut server = Server::bind(config, cars).expect("bind loopback ports");
    let ports = server.ports();
    let track = Arc::new(Track::load(track).expect("track loads"));
    let handle = thread::spawn(move || {
        let mut session = Session::new(SessionConfig { cars, ..SessionConfig::new(track) });
        server.run(&mut session, 1).expect("race runs")
    });
    (ports, handle)
}

/// A client of a server on a loopback port, with the default fan; it waits
/// up to `connect` to identify and `idle` for each message.
pub fn loopback_client(port: u16, connect: Duration, idle: Duration) -> ClientConfig {
    ClientConfig {
        server: SocketAddr::from(([127, 0, 0, 1], port)),
        init: Init::scr(SCR_FAN),
        max_ticks: None,
        budget_us: 1000,
        strict: false,
        connect_timeout: Some(connect),
        idle_timeout: idle,
    }
}

/// A bot with the built-in controller on a loopback port.
pub fn drive(port: u16) -> thread::JoinHandle<Summary> {
    thread::spawn(move || {
        let config = loopback_client(port, Duration::from_secs(20), Duration::from_secs(20));
        let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
        Client::connect(config).expect("socket").run(&mut driver).expect("bot runs")
    })
}
