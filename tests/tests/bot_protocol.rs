//! The bot's client loop against a scripted SCR server replaying real TORCS
//! sensor messages over loopback.

use std::{thread, time::Duration};

use bot::{Client, ClientConfig, ClientError, EndReason};
use runtime::{scr::Init, Driver, DriverConfig};
use tests::replay::{sensor_datagrams, ReplayLog, ReplayServer, Step};

fn config(server: std::net::SocketAddr) -> ClientConfig {
    ClientConfig {
        server,
        init: Init::scr(runtime::scr::DEFAULT_ANGLES),
        max_ticks: None,
        budget_us: 1000,
        strict: false,
        connect_timeout: Some(Duration::from_secs(20)),
        idle_timeout: Duration::from_secs(20),
    }
}

/// Serves `script` from a replay server waiting `timeout` for each answer.
fn serve(script: Vec<Step>, timeout: Duration) -> (std::net::SocketAddr, thread::JoinHandle<ReplayLog>) {
    let server = ReplayServer::bind(timeout).unwrap();
    let addr = server.addr();
    (addr, thread::spawn(move || server.serve(&script)))
}

#[test]
fn answers_every_tick_counts_laps_and_exits_on_shutdown() {
    let datagrams = sensor_datagrams("g-track-1.scr-trace.gz");
    let script: Vec<Step> = datagrams.iter().cloned().map(Step::Tick).collect();
    let (addr, serving) = serve(script, Duration::from_secs(2));
    let mut driver = Driver::new(None, DriverConfig::default());
    let summary = Client::connect(config(addr)).unwrap().run(&mut driver).unwrap();
    let log = serving.join().unwrap();

    assert_eq!(summary.ended_by, Some(EndReason::Shutdown));
    assert_eq!(summary.ticks as usize, datagrams.len());
    assert_eq!((log.actions.len(), log.timeouts), (datagrams.len(), 0));
    // The capture's two laps, as TORCS timed them.
    assert_eq!(summary.laps, 2);
    let laps: Vec<f64> = summary.lap_times.iter().map(|t| (t * 1000.0).round() / 1000.0).collect();
    assert_eq!(laps, vec![75.146, 71.492]);
    assert_eq!(summary.best_lap.map(|b| (b * 1000.0).round() / 1000.0), Some(71.492));
    assert_eq!(summary.server_timeouts, 0);
    assert!(summary.max_abs_track_pos < 1.0);
    assert!(summary.compute.p50_us > 0.0 && summary.compute.p50_us <= summary.compute.max_us);
}

#[test]
fn a_stall_never_leaves_the_client_behind() {
    // A server that caught up after a stall has queued several ticks; the
    // client must answer the newest and drop the rest.
    let datagrams = sensor_datagrams("g-track-1.scr-trace.gz");
    let server = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut client = Client::connect(config(server.local_addr().unwrap())).unwrap();
    let serving = thread::spawn(move || {
        let mut buf = [0u8; 1024];
        let (_, from) = server.recv_from(&mut buf).unwrap();
        server.send_to(b"***identified***\0", from).unwrap();
        (server, from)
    });
    client.identify().unwrap();
    let (server, client_addr) = serving.join().unwrap();
    for d in &datagrams[200..205] {
        server.send_to(d, client_addr).unwrap();
    }
    thread::sleep(Duration::from_millis(100));
    assert_eq!(client.receive_newest().unwrap(), 4, "four stale datagrams dropped");
    assert_eq!(client.newest(), &datagrams[204][..], "the newest is kept");
    server.send_to(&datagrams[205], client_addr).unwrap();
    assert_eq!(client.receive_newest().unwrap(), 0);
    assert_eq!(client.newest(), &datagrams[205][..]);
}

#[test]
fn restart_re_identifies() {
    let datagrams = sensor_datagrams("g-track-1.scr-trace.gz");
    let mut script: Vec<Step> = datagrams[..50].iter().cloned().map(Step::Tick).collect();
    script.push(Step::Restart);
    script.extend(datagrams[..50].iter().cloned().map(Step::Tick));
    let (addr, serving) = serve(script, Duration::from_secs(2));
    let mut driver = Driver::new(None, DriverConfig::default());
    let summary = Client::connect(config(addr)).unwrap().run(&mut driver).unwrap();
    let log = serving.join().unwrap();
    assert_eq!(log.inits, 2);
    assert_eq!((summary.restarts, summary.ticks), (1, 100));
    assert_eq!(summary.ended_by, Some(EndReason::Shutdown));
}

#[test]
fn max_ticks_stops_early() {
    let datagrams = sensor_datagrams("g-track-1.scr-trace.gz");
    let script: Vec<Step> = datagrams[..40].iter().cloned().map(Step::Tick).collect();
    let (addr, serving) = serve(script, Duration::from_millis(300));
    let mut driver = Driver::new(None, DriverConfig::default());
    let summary = Client::connect(ClientConfig { max_ticks: Some(25), ..config(addr) })
        .unwrap()
        .run(&mut driver)
        .unwrap();
    assert_eq!((summary.ticks, summary.ended_by), (25, Some(EndReason::MaxTicks)));
    let log = serving.join().unwrap();
    assert_eq!(log.actions.len(), 25);
    assert_eq!(log.timeouts, 15);
}

#[test]
fn a_server_gone_silent_mid_race_still_gives_the_summary() {
    let datagrams = sensor_datagrams("g-track-1.scr-trace.gz");
    let mut script: Vec<Step> = datagrams[..30].iter().cloned().map(Step::Tick).collect();
    script.push(Step::Vanish);
    let (addr, serving) = serve(script, Duration::from_millis(300));
    let mut driver = Driver::new(None, DriverConfig::default());
    let idle = Duration::from_millis(500);
    let result = Client::connect(ClientConfig { idle_timeout: idle, ..config(addr) }).unwrap().run(&mut driver);
    serving.join().unwrap();
    match result {
        Err(ClientError::SilentMidRace { waited, summary }) => {
            assert_eq!((waited, summary.ticks, summary.ended_by), (idle, 30, None));
            assert!(summary.compute.p50_us > 0.0, "the compute times are in: {summary}");
        }
        other => panic!("expected SilentMidRace, got {other:?}"),
    }
}
