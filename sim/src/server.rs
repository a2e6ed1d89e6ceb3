//! The SCR server over UDP, behaving as TORCS's SCR robots do: car `i`
//! listens on `port + i`; a client identifies with `SCR(init ...)` and gets
//! `***identified***`; every tick each car is sent its sensor message and the
//! server waits up to the timeout for the answer, reusing the last action
//! when none comes; `(meta 1)` restarts the race (`***restart***`, then a
//! new init); the end of the race is `***shutdown***`.
//!
//! One departure from TORCS: before each sensor message goes out, the
//! answers already queued from the client are discarded (a restart request
//! among them is still honoured). They answer older messages: TORCS takes
//! the first datagram it finds as the answer to the message it just sent,
//! so a late or duplicated answer steers the car one tick late, and every
//! further duplicate adds a tick of delay (measured: 10 % duplicated
//! datagrams crash a car that drives cleanly without them).

use std::{
    io,
    net::{SocketAddr, UdpSocket},
    time::{Duration, Instant},
};

use runtime::{
    scr::{self, ServerMessage, MAX_MESSAGE_LEN},
    Action,
};

use crate::session::{CarResult, Session, TICK};

/// How the server runs.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Laps to race: when the leader completes them, every other car
    /// finishes as it next crosses the line (as in TORCS).
    pub laps: u32,
    /// Port of car 0; car `i` uses `port + i`.
    pub port: u16,
    /// Address to bind.
    pub bind: std::net::IpAddr,
    /// How long to wait for each answer.
    pub timeout: Duration,
    /// Pace ticks at 50 Hz of wall time.
    pub realtime: bool,
    /// Give up on the race after this many ticks (None: no limit).
    pub max_ticks: Option<u64>,
    /// Print progress lines (identification, timeouts) to stderr.
    pub verbose: bool,
    /// Also print the ticks so far and the rate every this often.
    pub progress_every: Option<Duration>,
}

/// What the race did.
#[derive(Clone, Debug, PartialEq)]
pub struct RaceReport {
    /// Per car, in grid order.
    pub cars: Vec<CarResult>,
    /// Control ticks run.
    pub ticks: u64,
    /// Answers that did not come within the timeout, per car.
    pub timeouts: Vec<u64>,
    /// Restarts asked by clients.
    pub restarts: u64,
    /// Wall time of the race, s.
    pub wall_s: f64,
}

impl RaceReport {
    /// Control ticks per second of wall time.
    pub fn ticks_per_second(&self) -> f64 {
        self.ticks as f64 / self.wall_s.max(1e-9)
    }
}

struct Client {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
}

/// Binds one socket per car (`port + i`); call [`Server::run`] to race.
pub struct Server {
    clients: Vec<Client>,
    config: ServerConfig,
}

impl Server {
    /// Binds the ports. A port in use is an error naming it.
    pub fn bind(config: ServerConfig, cars: usize) -> io::Result<Server> {
        let mut clients = Vec::new();
        for i in 0..cars {
            let port = config.port + i as u16;
            let socket = UdpSocket::bind((config.bind, port))
                .map_err(|e| io::Error::new(e.kind(), format!("cannot bind UDP port {port} for car {i}: {e}")))?;
            clients.push(Client { socket, peer: None });
        }
        Ok(Server { clients, config })
    }

    /// The port each car listens on.
    pub fn ports(&self) -> Vec<u16> {
        self.clients.iter().map(|c| c.socket.local_addr().map(|a| a.port()).unwrap_or(0)).collect()
    }

    /// Waits (without limit, as TORCS does) for car `i`'s init; returns the
    /// rangefinder angles it asked for.
    fn identify(&mut self, i: usize) -> io::Result<[f32; 19]> {
        let mut buf = [0u8; MAX_MESSAGE_LEN];
        let client = &mut self.clients[i];
        client.socket.set_read_timeout(None)?;
        loop {
            let (n, from) = client.socket.recv_from(&mut buf)?;
            let Ok(init) = scr::parse_init(&buf[..n]) else { continue };
            if !init.is_scr() {
                continue;
            }
            client.socket.send_to(b"***identified***\0", from)?;
            client.peer = Some(from);
            if self.config.verbose {
                eprintln!("car {i}: client {from} identified");
            }
            return Ok(init.angles);
        }
    }

    fn send(&self, i: usize, datagram: &[u8]) -> io::Result<()> {
        let c = &self.clients[i];
        if let Some(peer) = c.peer {
            c.socket.send_to(datagram, peer)?;
        }
        Ok(())
    }

    /// Discards what car `i`'s client sent before this tick's message: late
    /// answers and duplicates of answers already taken. Returns whether one
    /// of them asked for a restart.
    fn discard_queued(&self, i: usize, buf: &mut [u8]) -> io::Result<bool> {
        let c = &self.clients[i];
        c.socket.set_nonblocking(true)?;
        let mut restart = false;
        let drained = loop {
            match c.socket.recv_from(buf) {
                Ok((n, from)) if Some(from) == c.peer => {
                    restart |= scr::parse_action(&buf[..n]).is_ok_and(|a| a.meta == 1);
                }
                Ok(_) => {}
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break Ok(restart),
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {}
                Err(e) => break Err(e),
            }
        };
        c.socket.set_nonblocking(false)?;
        drained
    }

    /// Waits up to the timeout for car `i`'s answer.
    fn answer(&self, i: usize, buf: &mut [u8]) -> io::Result<Option<Action>> {
        let c = &self.clients[i];
        c.socket.set_read_timeout(Some(self.config.timeout.max(Duration::from_micros(1))))?;
        let deadline = Instant::now() + self.config.timeout;
        loop {
            match c.socket.recv_from(buf) {
                Ok((n, from)) if Some(from) == c.peer => {
                    return Ok(scr::parse_action(&buf[..n]).ok());
                }
                Ok(_) => {} // another sender: ignore
                Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => return Ok(None),
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => return Ok(None),
                Err(e) => return Err(e),
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
        }
    }

    /// Identifies every car, races, and shuts the clients down.
    pub fn run(&mut self, session: &mut Session, seed: u64) -> io::Result<RaceReport> {
        let cars = self.clients.len();
        for i in 0..cars {
            let angles = self.identify(i)?;
            session.set_angles(i, angles);
        }
        session.reset(seed);
        let started = Instant::now();
        let mut timeouts = vec![0u64; cars];
        let mut actions = vec![Action::default(); cars];
        let mut restarts = 0;
        let mut ticks = 0u64;
        let mut out = [0u8; MAX_MESSAGE_LEN];
        let mut buf = [0u8; MAX_MESSAGE_LEN];
        // Each car's result, frozen when it finishes (TORCS keeps simulating
        // finished cars until the last one is in).
        let mut finish = FinishLine::new(cars);
        let mut last_report = (Instant::now(), 0u64);
        'race: loop {
            // Decided before this tick's messages go out, so every client sees
            // the tick that finished the race (its lap clock restarting).
            finish.update(session, self.config.laps);
            let finished = finish.all() || self.config.max_ticks.is_some_and(|m| ticks >= m);
            for i in 0..cars {
                let restart_queued = self.discard_queued(i, &mut buf)?;
                let answer = if restart_queued {
                    Some(Action { meta: 1, ..Action::default() })
                } else {
                    let sensors = session.sensors(i);
                    let n = ServerMessage::Sensors(sensors).emit(&mut out).map_err(io::Error::other)?;
                    self.send(i, &out[..n])?;
                    self.answer(i, &mut buf)?
                };
                match answer {
                    Some(a) if a.meta == 1 => {
                        restarts += 1;
                        self.send(i, b"***restart***\0")?;
                        let angles = self.identify(i)?;
                        session.set_angles(i, angles);
                        session.reset(seed);
                        finish = FinishLine::new(cars);
                        actions.iter_mut().for_each(|a| *a = Action::default());
                        continue 'race;
                    }
                    Some(a) => actions[i] = a,
                    None => {
                        timeouts[i] += 1;
                        if self.config.verbose && timeouts[i] <= 3 {
                            eprintln!("car {i}: Timeout for client answer");
                        }
                    }
                }
            }
            if finished {
                break;
            }
            session.step_all(&actions);
            ticks += 1;
            if let Some(every) = self.config.progress_every {
                if last_report.0.elapsed() >= every {
                    let rate = (ticks - last_report.1) as f64 / last_report.0.elapsed().as_secs_f64();
                    eprintln!("tick {ticks}: {rate:.0} ticks/s");
                    last_report = (Instant::now(), ticks);
                }
            }
            if self.config.realtime {
                let due = started + Duration::from_secs_f64(ticks as f64 * TICK);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
        }
        for i in 0..cars {
            self.send(i, b"***shutdown***\0")?;
        }
        Ok(RaceReport { cars: finish.results(session), ticks, timeouts, restarts, wall_s: started.elapsed().as_secs_f64() })
    }
}

/// TORCS's end of a race: the leader finishes after the race's laps; every
/// other car when it next crosses the line after that, or when it spends
/// longer on a lap than TORCS allows (84.5 s + track length / 10 m/s).
struct FinishLine {
    /// Laps of each car when the leader finished.
    at_leader_finish: Option<Vec<u32>>,
    results: Vec<Option<CarResult>>,
}

impl FinishLine {
    fn new(cars: usize) -> FinishLine {
        FinishLine { at_leader_finish: None, results: vec![None; cars] }
    }

    /// Called every tick: allocates only at the leader's finish and at each
    /// car's own.
    fn update(&mut self, session: &Session, laps: u32) {
        let cars = 0..self.results.len();
        if self.at_leader_finish.is_none() && cars.clone().any(|i| session.laps(i) >= laps) {
            self.at_leader_finish = Some(cars.clone().map(|i| session.laps(i)).collect());
        }
        let Some(at_finish) = &self.at_leader_finish else { return };
        let lap_limit = 84.5 + session.track().length / 10.0;
        for (i, slot) in self.results.iter_mut().enumerate() {
            let now = session.laps(i);
            if slot.is_none() && (now >= laps || now > at_finish[i] || session.cur_lap_time(i) > lap_limit) {
                *slot = Some(session.results()[i].clone());
            }
        }
    }

    fn all(&self) -> bool {
        self.results.iter().all(Option::is_some)
    }

    /// Frozen results, the current ones for cars still out.
    fn results(self, session: &Session) -> Vec<CarResult> {
        let now = session.results();
        self.results.into_iter().zip(now).map(|(frozen, now)| frozen.unwrap_or(now)).collect()
    }
}
