//! Soak client for `torcs/race --serve` (or `sim serve`): drives with the
//! built-in driver, asks for a restart (`meta 1`) every TICKS answered
//! ticks, and re-identifies, RESTARTS times. Prints one line per restart
//! with the wall time it took to answer; exits non-zero if one never does.
//!
//!   cargo run -p tests --example restart_soak -- PORT RESTARTS TICKS
use std::{process::ExitCode, time::{Duration, Instant}};

use bot::Client;
use runtime::{scr::ServerMessage, Action, Driver, DriverConfig};
use sim::session::SCR_FAN;
use tests::race::loopback_client;

fn main() -> ExitCode {
    let args: Vec<u64> = std::env::args().skip(1).map(|a| a.parse().expect("PORT RESTARTS TICKS")).collect();
    let [port, restarts, ticks] = args[..] else {
        eprintln!("usage: restart_soak PORT RESTARTS TICKS");
        return ExitCode::from(2);
    };
    let config = loopback_client(port as u16, Duration::from_secs(60), Duration::from_secs(30));
    let mut client = Client::connect(config).expect("a socket");
    let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
    let soak = Instant::now();
    client.identify().expect("the server identifies us");
    for restart in 1..=restarts {
        let mut answered = 0;
        while answered < ticks {
            if let Err(e) = client.receive_newest() {
                eprintln!("restart {restart}: {e}");
                return ExitCode::FAILURE;
            }
            match ServerMessage::parse(client.newest()) {
                Ok(ServerMessage::Sensors(s)) => {
                    client.send_action(&driver.tick(&s)).expect("send");
                    answered += 1;
                }
                Ok(ServerMessage::Shutdown) => {
                    eprintln!("restart {restart}: the server shut down");
                    return ExitCode::FAILURE;
                }
                _ => {}
            }
        }
        let asked = Instant::now();
        client.send_action(&Action { meta: 1, ..Action::default() }).expect("send");
        // Until `***restart***`; sensors already on their way are ignored.
        loop {
            if let Err(e) = client.receive_newest() {
                eprintln!("restart {restart}: no answer to the restart: {e}");
                return ExitCode::FAILURE;
            }
            if let Ok(ServerMessage::Restart) = ServerMessage::parse(client.newest()) {
                break;
            }
        }
        driver.reset();
        client.identify().expect("the server identifies us again");
        println!("restart {restart} answered in {:.3} s ({:.0} s in)", asked.elapsed().as_secs_f64(), soak.elapsed().as_secs_f64());
    }
    ExitCode::SUCCESS
}
