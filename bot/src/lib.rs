//! The SCR client: identifies with a server (TORCS's SCR robot or `sim
//! serve`), then answers every sensor message with the runtime's
//! [`Driver`], always the newest one.
//!
//! The loop is the whole point of this crate: a server waits only about
//! 10 ms for an answer and then reuses the last action, while late answers
//! stay queued in the socket. A client that answers messages in order falls
//! behind for good after one stall. So after every receive the socket is
//! drained and only the freshest datagram is answered; the others are
//! counted as stale. Freshest goes by the message's own clock (curLapTime,
//! lastLapTime and distRaced, see [`is_later`]), not by arrival: a network that reorders or duplicates
//! datagrams can then neither make the bot answer an older tick nor answer
//! one tick twice (a second answer would be taken as the next tick's).

use std::{
    fmt, io,
    net::{SocketAddr, UdpSocket},
    time::{Duration, Instant},
};

use runtime::{
    scr::{self, Init, ServerMessage, MAX_MESSAGE_LEN},
    Driver,
};
use serde::Serialize;

/// How the client runs.
#[derive(Clone, Debug)]
pub struct ClientConfig {
    /// The server's address.
    pub server: SocketAddr,
    /// The init message (id and rangefinder angles).
    pub init: Init,
    /// Stop after this many answered ticks.
    pub max_ticks: Option<u64>,
    /// Per-tick compute budget, microseconds.
    pub budget_us: u64,
    /// Any tick over the budget ends the run with [`ClientError::OverBudget`].
    pub strict: bool,
    /// Give up identifying after this long (`None`: never).
    pub connect_timeout: Option<Duration>,
    /// Give up when the server is silent this long mid-race.
    pub idle_timeout: Duration,
}

/// Why the client stopped early.
#[derive(Debug)]
pub enum ClientError {
    /// A socket call failed.
    Io(io::Error),
    /// No `***identified***` within the connect timeout.
    NoServer {
        /// The address tried.
        server: SocketAddr,
        /// How long it tried.
        waited: Duration,
        /// The server refused the datagrams (nothing listens on the port).
        refused: bool,
    },
    /// The server stopped sending (from [`Client::receive_newest`]).
    ServerSilent(Duration),
    /// The server went silent after the race had started: it stopped, or
    /// its `***shutdown***` was lost on the way (UDP).
    SilentMidRace {
        /// How long it waited.
        waited: Duration,
        /// What the run had done up to then.
        summary: Box<Summary>,
    },
    /// A tick took longer than the budget under `--strict`.
    OverBudget {
        /// The tick (1-based).
        tick: u64,
        /// Its compute time, microseconds.
        micros: u64,
        /// What the run had done up to then.
        summary: Box<Summary>,
    },
}

impl fmt::Display for ClientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClientError::Io(e) => write!(f, "socket error: {e}"),
            ClientError::NoServer { server, waited, refused } => {
                write!(f, "no SCR server answered at {server} within {:.0} s", waited.as_secs_f64())?;
                if *refused {
                    f.write_str(" (connection refused: is TORCS or `sim serve` running on that port?)")?;
                }
                Ok(())
            }
            ClientError::ServerSilent(d) => {
                write!(f, "the server sent nothing for {:.0} s", d.as_secs_f64())
            }
            ClientError::SilentMidRace { waited, summary } => write!(
                f,
                "the server sent nothing for {:.0} s after {} ticks (stopped, or its ***shutdown*** was lost)",
                waited.as_secs_f64(),
                summary.ticks
            ),
            ClientError::OverBudget { tick, micros, .. } => {
                write!(f, "tick {tick} took {micros} us, over the budget (--strict)")
            }
        }
    }
}

impl std::error::Error for ClientError {}

impl From<io::Error> for ClientError {
    fn from(e: io::Error) -> Self {
        ClientError::Io(e)
    }
}

/// Why the run ended normally.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndReason {
    /// The server sent `***shutdown***`.
    Shutdown,
    /// `--max-ticks` reached.
    MaxTicks,
}

/// Percentiles of the per-tick compute time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ComputeTime {
    /// Median, microseconds.
    pub p50_us: f64,
    /// 99th percentile, microseconds.
    pub p99_us: f64,
    /// Maximum, microseconds.
    pub max_us: f64,
}

/// A place on the track: which lap (1 = the first) and how far into it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Place {
    /// The lap, counted from 1.
    pub lap: usize,
    /// distFromStart, m.
    pub dist_from_start_m: f64,
}

/// What the run did, printed at exit.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Sensor messages answered.
    pub ticks: u64,
    /// Laps completed.
    pub laps: usize,
    /// Each completed lap's time, s.
    pub lap_times: Vec<f64>,
    /// The fastest lap, s.
    pub best_lap: Option<f64>,
    /// Damage at the end.
    pub damage: f64,
    /// Largest |trackPos| seen (over 1 means off the track).
    pub max_abs_track_pos: f64,
    /// Where it was seen.
    pub max_abs_track_pos_at: Option<Place>,
    /// Ticks whose action the driver changed to leave room for another car
    /// (`runtime::traffic`).
    pub traffic_ticks: u64,
    /// Ticks the server ran without our answer (gaps in curLapTime).
    pub server_timeouts: u64,
    /// Datagrams dropped because a newer one was already queued.
    pub stale_dropped: u64,
    /// Races restarted by the server.
    pub restarts: u64,
    /// Ticks whose compute time exceeded the budget.
    pub over_budget: u64,
    /// The budget, microseconds.
    pub budget_us: u64,
    /// parse + driver + emit time per tick.
    pub compute: ComputeTime,
    /// Why the run ended.
    pub ended_by: Option<EndReason>,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "ticks            {}", self.ticks)?;
        let laps: Vec<String> = self.lap_times.iter().map(|t| format!("{t:.3}")).collect();
        writeln!(f, "laps             {} [{}]", self.laps, laps.join(", "))?;
        match self.best_lap {
            Some(b) => writeln!(f, "best lap         {b:.3} s")?,
            None => writeln!(f, "best lap         -")?,
        }
        writeln!(f, "damage           {}", self.damage)?;
        match self.max_abs_track_pos_at {
            Some(at) => writeln!(f, "max |trackPos|   {:.3} (lap {}, {:.0} m)", self.max_abs_track_pos, at.lap, at.dist_from_start_m)?,
            None => writeln!(f, "max |trackPos|   {:.3}", self.max_abs_track_pos)?,
        }
        writeln!(f, "traffic ticks    {}", self.traffic_ticks)?;
        writeln!(f, "server timeouts  {}", self.server_timeouts)?;
        writeln!(f, "stale dropped    {}", self.stale_dropped)?;
        writeln!(f, "restarts         {}", self.restarts)?;
        let c = &self.compute;
        writeln!(
            f,
            "compute us       p50 {:.1}  p99 {:.1}  max {:.1}  ({} ticks over {} us)",
            c.p50_us, c.p99_us, c.max_us, self.over_budget, self.budget_us
        )?;
        if let Some(end) = self.ended_by {
            write!(f, "ended by         {end:?}")?;
        }
        Ok(())
    }
}

/// Per-tick latencies in 0.1 us buckets up to 100 ms, so a run of any length
/// keeps a fixed-size record and exact-enough percentiles.
struct Latencies {
    buckets: Vec<u32>,
    count: u64,
    max: Duration,
}

impl Latencies {
    const BUCKET_NS: u128 = 100;
    const BUCKETS: usize = 1_000_000;

    fn new() -> Self {
        Latencies { buckets: vec![0; Self::BUCKETS], count: 0, max: Duration::ZERO }
    }

    fn record(&mut self, d: Duration) {
        let i = ((d.as_nanos() / Self::BUCKET_NS) as usize).min(Self::BUCKETS - 1);
        self.buckets[i] += 1;
        self.count += 1;
        self.max = self.max.max(d);
    }

    fn percentile_us(&self, p: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((p * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.buckets.iter().enumerate() {
            seen += n as u64;
            if seen >= rank {
                return (i as u128 * Self::BUCKET_NS) as f64 / 1000.0;
            }
        }
        self.max.as_secs_f64() * 1e6
    }

    fn summary(&self) -> ComputeTime {
        ComputeTime {
            p50_us: self.percentile_us(0.50),
            p99_us: self.percentile_us(0.99),
            max_us: self.max.as_secs_f64() * 1e6,
        }
    }
}

/// Follows laps, damage and gaps from the sensor stream.
#[derive(Default)]
struct RaceLog {
    summary: Summary,
    last_lap_clock: Option<f32>,
}

impl RaceLog {
    fn observe(&mut self, s: &scr::Sensors) {
        let sum = &mut self.summary;
        if let Some(prev) = self.last_lap_clock {
            let delta = s.cur_lap_time - prev;
            if s.cur_lap_time < prev - 1.0 {
                // The lap clock restarted: a lap is complete.
                sum.lap_times.push(s.last_lap_time as f64);
                sum.laps += 1;
                sum.best_lap = sum.lap_times.iter().copied().reduce(f64::min);
            } else if prev >= 0.0 && delta > 1.5 * scr::TICK_S {
                // TORCS skips one period when the clock crosses 0 at the
                // start; elsewhere a gap is ticks the server ran without us.
                sum.server_timeouts += ((delta / scr::TICK_S).round() as u64).saturating_sub(1);
            }
        }
        self.last_lap_clock = Some(s.cur_lap_time);
        sum.damage = s.damage as f64;
        if s.track_pos.is_finite() && (s.track_pos.abs() as f64 > sum.max_abs_track_pos || sum.max_abs_track_pos_at.is_none()) {
            sum.max_abs_track_pos = s.track_pos.abs() as f64;
            sum.max_abs_track_pos_at = Some(Place { lap: sum.laps + 1, dist_from_start_m: s.dist_from_start as f64 });
        }
    }
}

/// A command-line number in [0, 1] (a pedal's value, a rate), as a clap
/// value parser: the bot's and the trainer's options share it.
pub fn parse_unit_interval(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Ok(v) => Err(format!("{v} is not in [0, 1]")),
        Err(e) => Err(e.to_string()),
    }
}

/// A pedal's value ([`parse_unit_interval`] as the controls' `f32`): the
/// bot's and `trainer eval`'s `--brake-floor`.
pub fn parse_pedal(s: &str) -> Result<f32, String> {
    parse_unit_interval(s).map(|v| v as f32)
}

/// How long the lap clock may run backwards between two messages of one
/// lap, s: further back is the next lap's clock (it restarts at the line),
/// nearer is an older message arriving late. A reordering of 50 ticks is
/// far beyond any network's; a lap takes far longer.
pub const REORDER_WINDOW_S: f32 = 1.0;

/// When a sensor message was sent, by its own fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamp {
    /// curLapTime, s.
    pub clock: f32,
    /// distRaced, m.
    pub dist: f32,
    /// lastLapTime, s: changes at the line.
    pub last_lap: f32,
}

impl Stamp {
    pub fn of(s: &scr::Sensors) -> Stamp {
        Stamp { clock: s.cur_lap_time, dist: s.dist_raced, last_lap: s.last_lap_time }
    }
}

/// Whether a sensor message stamped `new` is from a later tick than one
/// stamped `last`. TORCS's curLapTime advances 0.02 s every tick (strictly,
/// in both captures) and restarts from about 0 at each lap line, so a clock
/// far back is the next lap's. A clock far ahead is a gap the server ran
/// without us, unless it is the previous lap's tail arriving after the
/// line: another lastLapTime and less distance raced.
pub fn is_later(new: Stamp, last: Stamp) -> bool {
    let back = last.clock - new.clock;
    if back > REORDER_WINDOW_S {
        return true;
    }
    let previous_lap = new.last_lap != last.last_lap && new.dist < last.dist;
    back < 0.0 && !(-back > REORDER_WINDOW_S && previous_lap)
}

/// What a received datagram is worth keeping for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kept {
    /// Nothing to answer (unreadable, or a late `***identified***`).
    Nothing,
    /// Sensors with this stamp.
    Sensors(Stamp),
    /// `***restart***` or `***shutdown***`: acted on whatever else came.
    Control,
}

impl Kept {
    fn of(datagram: &[u8]) -> Kept {
        match ServerMessage::parse(datagram) {
            Ok(ServerMessage::Sensors(s)) => Kept::Sensors(Stamp::of(&s)),
            Ok(ServerMessage::Restart | ServerMessage::Shutdown) => Kept::Control,
            Ok(ServerMessage::Identified) | Err(_) => Kept::Nothing,
        }
    }

    /// Whether `self` should replace `kept`.
    fn beats(self, kept: Kept) -> bool {
        match (self, kept) {
            (_, Kept::Control) => false,
            (Kept::Control, _) => true,
            (Kept::Sensors(new), Kept::Sensors(old)) => is_later(new, old),
            (Kept::Sensors(_), Kept::Nothing) => true,
            (Kept::Nothing, _) => false,
        }
    }
}

/// The client: a connected socket plus the run's records.
pub struct Client {
    socket: UdpSocket,
    config: ClientConfig,
    buf: Vec<u8>,
    newest: Vec<u8>,
    /// The freshest sensors a restart or shutdown won over in the last
    /// drain: not answered, but the race log still counts the lap it ends.
    passed_over: Vec<u8>,
    /// The stamp of the last sensor message answered since identifying.
    answered: Option<Stamp>,
}

impl Client {
    /// Opens a socket connected to the server.
    pub fn connect(config: ClientConfig) -> Result<Client, ClientError> {
        let local: SocketAddr = if config.server.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(local)?;
        socket.connect(config.server)?;
        Ok(Client {
            socket,
            config,
            buf: vec![0; MAX_MESSAGE_LEN + 1],
            newest: Vec::with_capacity(MAX_MESSAGE_LEN + 1),
            passed_over: Vec::with_capacity(MAX_MESSAGE_LEN + 1),
            answered: None,
        })
    }

    /// Sends the init once a second until the server says `***identified***`.
    pub fn identify(&mut self) -> Result<(), ClientError> {
        self.answered = None;
        let mut init = [0u8; 512];
        let n = self.config.init.emit(&mut init).map_err(|e| io::Error::other(e.to_string()))?;
        let started = Instant::now();
        let mut refused = false;
        self.socket.set_read_timeout(Some(Duration::from_millis(1000)))?;
        loop {
            if let Some(limit) = self.config.connect_timeout {
                if started.elapsed() >= limit {
                    return Err(ClientError::NoServer { server: self.config.server, waited: limit, refused });
                }
            }
            match self.socket.send(&init[..n]) {
                Ok(_) => {}
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => refused = true,
                Err(e) => return Err(e.into()),
            }
            let deadline = Instant::now() + Duration::from_millis(1000);
            while Instant::now() < deadline {
                match self.socket.recv(&mut self.buf) {
                    Ok(len) => {
                        if let Ok(ServerMessage::Identified) = ServerMessage::parse(&self.buf[..len]) {
                            return Ok(());
                        }
                    }
                    Err(e) if is_timeout(&e) => break,
                    Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {
                        refused = true;
                        // Nobody listens yet; wait out the second before resending.
                        std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
                        break;
                    }
                    Err(e) => return Err(e.into()),
                }
            }
        }
    }

    /// Blocks for the next datagram, then drains the socket and keeps only
    /// the freshest (see [`Client::newest`]): a restart or shutdown over
    /// anything, else the sensors of the latest tick by their lap clock.
    /// Returns how many others it dropped.
    pub fn receive_newest(&mut self) -> Result<u64, ClientError> {
        self.socket.set_read_timeout(Some(self.config.idle_timeout))?;
        let len = match self.socket.recv(&mut self.buf) {
            Ok(len) => len,
            Err(e) if is_timeout(&e) => return Err(ClientError::ServerSilent(self.config.idle_timeout)),
            Err(e) => return Err(e.into()),
        };
        self.newest.clear();
        self.newest.extend_from_slice(&self.buf[..len]);
        self.passed_over.clear();
        let mut kept = Kept::of(&self.newest);
        let mut passed_over = Kept::Nothing;
        self.socket.set_nonblocking(true)?;
        let mut dropped = 0;
        let drained = loop {
            match self.socket.recv(&mut self.buf) {
                Ok(len) => {
                    dropped += 1;
                    let candidate = Kept::of(&self.buf[..len]);
                    if candidate.beats(kept) {
                        if candidate == Kept::Control && kept.beats(passed_over) {
                            // The sensors the control message wins over.
                            passed_over = kept;
                            std::mem::swap(&mut self.passed_over, &mut self.newest);
                        }
                        kept = candidate;
                        self.newest.clear();
                        self.newest.extend_from_slice(&self.buf[..len]);
                    } else if kept == Kept::Control && matches!(candidate, Kept::Sensors(_)) && candidate.beats(passed_over) {
                        passed_over = candidate;
                        self.passed_over.clear();
                        self.passed_over.extend_from_slice(&self.buf[..len]);
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break Ok(()),
                Err(e) => break Err(e),
            }
        };
        self.socket.set_nonblocking(false)?;
        drained?;
        Ok(dropped)
    }

    /// Sends one action to the server.
    pub fn send_action(&mut self, action: &runtime::Action) -> Result<(), ClientError> {
        let mut out = [0u8; 256];
        let len = action.emit(&mut out).map_err(|e| io::Error::other(e.to_string()))?;
        self.socket.send(&out[..len])?;
        Ok(())
    }

    /// The datagram [`Client::receive_newest`] kept.
    pub fn newest(&self) -> &[u8] {
        &self.newest
    }

    /// Identifies, then drives until `***shutdown***` or `max_ticks`.
    pub fn run(&mut self, driver: &mut Driver<'_>) -> Result<Summary, ClientError> {
        self.identify()?;
        let mut log = RaceLog::default();
        log.summary.budget_us = self.config.budget_us;
        let mut latencies = Latencies::new();
        let budget = Duration::from_micros(self.config.budget_us);
        let mut out = [0u8; 256];
        loop {
            if self.config.max_ticks.is_some_and(|m| log.summary.ticks >= m) {
                log.summary.ended_by = Some(EndReason::MaxTicks);
                break;
            }
            log.summary.stale_dropped += match self.receive_newest() {
                Err(ClientError::ServerSilent(waited)) if log.summary.ticks > 0 => {
                    log.summary.compute = latencies.summary();
                    return Err(ClientError::SilentMidRace { waited, summary: Box::new(log.summary) });
                }
                other => other?,
            };
            let started = Instant::now();
            let sensors = match ServerMessage::parse(&self.newest) {
                // A tick already answered (a duplicate) or older than it
                // (reordered): answering would be taken as the next tick's.
                Ok(ServerMessage::Sensors(s)) if self.answered.is_some_and(|last| !is_later(Stamp::of(&s), last)) => {
                    log.summary.stale_dropped += 1;
                    continue;
                }
                Ok(ServerMessage::Sensors(s)) => s,
                Ok(ServerMessage::Shutdown) => {
                    // The race's last tick may have come in with the shutdown.
                    if let Ok(ServerMessage::Sensors(s)) = ServerMessage::parse(&self.passed_over) {
                        if self.answered.is_none_or(|last| is_later(Stamp::of(&s), last)) {
                            log.observe(&s);
                        }
                    }
                    log.summary.ended_by = Some(EndReason::Shutdown);
                    break;
                }
                Ok(ServerMessage::Restart) => {
                    log.summary.restarts += 1;
                    log.last_lap_clock = None;
                    driver.reset();
                    self.identify()?;
                    continue;
                }
                // A late `***identified***` or a datagram we cannot read:
                // nothing to answer.
                Ok(ServerMessage::Identified) | Err(_) => continue,
            };
            let action = driver.tick(&sensors);
            log.summary.traffic_ticks += u64::from(driver.last_source() == runtime::Source::Traffic);
            let len = action.emit(&mut out).map_err(|e| io::Error::other(e.to_string()))?;
            let elapsed = started.elapsed();
            self.socket.send(&out[..len])?;
            self.answered = Some(Stamp::of(&sensors));
            log.summary.ticks += 1;
            log.observe(&sensors);
            latencies.record(elapsed);
            if elapsed > budget {
                log.summary.over_budget += 1;
                if self.config.strict {
                    log.summary.compute = latencies.summary();
                    return Err(ClientError::OverBudget {
                        tick: log.summary.ticks,
                        micros: elapsed.as_micros() as u64,
                        summary: Box::new(log.summary),
                    });
                }
            }
        }
        log.summary.compute = latencies.summary();
        Ok(log.summary)
    }
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_unit_interval_option_names_what_is_wrong_with_a_value() {
        assert_eq!(parse_unit_interval("0.15"), Ok(0.15));
        assert_eq!(parse_unit_interval("1"), Ok(1.0));
        assert_eq!(parse_pedal("0.15"), Ok(0.15_f32));
        assert_eq!(parse_unit_interval("1.5").unwrap_err(), "1.5 is not in [0, 1]");
        assert_eq!(parse_unit_interval("-0").map(f64::abs), Ok(0.0));
        assert!(parse_unit_interval("NaN").is_err(), "NaN is in no interval");
        assert!(parse_unit_interval("a lot").unwrap_err().contains("invalid float"));
    }

    #[test]
    fn the_lap_clock_orders_messages_across_the_line() {
        let at = |clock, dist| Stamp { clock, dist, last_lap: 71.48 };
        assert!(is_later(at(10.02, 500.8), at(10.0, 500.0)));
        assert!(!is_later(at(10.0, 500.0), at(10.0, 500.0)), "a duplicate is not later");
        assert!(!is_later(at(9.96, 498.4), at(10.0, 500.0)), "a reordered older message is not later");
        let tail = Stamp { clock: 71.47, dist: 2000.0, last_lap: 0.0 };
        let next_lap = Stamp { clock: 0.01, dist: 2000.3, last_lap: 71.48 };
        assert!(is_later(next_lap, tail), "the clock restarted at the line");
        assert!(!is_later(tail, next_lap), "the last lap's tail, late");
        assert!(is_later(at(3.0, 99.0), at(1.0, 100.0)), "reversing through a long gap");
        assert!(is_later(at(-0.96, 0.0), at(-0.98, 0.0)), "the prestart counts up too");
    }

    #[test]
    fn control_messages_beat_sensors_and_later_sensors_beat_earlier() {
        let (early, late) = (Kept::Sensors(Stamp { clock: 5.0, dist: 50.0, last_lap: 0.0 }), Kept::Sensors(Stamp { clock: 5.02, dist: 50.5, last_lap: 0.0 }));
        assert!(late.beats(early) && !early.beats(late) && !early.beats(early));
        assert!(Kept::Control.beats(late) && !late.beats(Kept::Control));
        assert!(early.beats(Kept::Nothing) && !Kept::Nothing.beats(early));
    }

    #[test]
    fn percentiles() {
        let mut l = Latencies::new();
        for us in 1..=100 {
            l.record(Duration::from_micros(us));
        }
        let s = l.summary();
        assert_eq!((s.p50_us, s.p99_us, s.max_us), (50.0, 99.0, 100.0));
    }

    #[test]
    fn laps_and_gaps_from_the_lap_clock() {
        let mut log = RaceLog::default();
        let mut s = scr::Sensors::IDLE;
        for t in [-0.042, -0.022, 0.018, 0.038, 0.058, 0.138] {
            s.cur_lap_time = t;
            log.observe(&s);
        }
        log.last_lap_clock = Some(75.12);
        for (t, last) in [(75.14, 0.0), (0.016, 75.146)] {
            s.cur_lap_time = t;
            s.last_lap_time = last;
            log.observe(&s);
        }
        assert_eq!(log.summary.server_timeouts, 3, "0.058 -> 0.138 skips 3 ticks; the start gap is TORCS's");
        assert_eq!(log.summary.lap_times, vec![75.146f32 as f64]);
        assert_eq!(log.summary.best_lap, Some(75.146f32 as f64));
    }

    #[test]
    fn max_track_pos_says_where_it_was() {
        let mut log = RaceLog::default();
        let mut s = scr::Sensors { cur_lap_time: 5.0, ..scr::Sensors::IDLE };
        for (clock, dist, pos) in [(5.0, 100.0, 0.2), (6.0, 130.0, -0.9), (7.0, 160.0, f32::NAN), (8.0, 190.0, 0.5)] {
            (s.cur_lap_time, s.dist_from_start, s.track_pos) = (clock, dist, pos);
            log.observe(&s);
        }
        assert_eq!(log.summary.max_abs_track_pos, 0.9f32 as f64);
        assert_eq!(log.summary.max_abs_track_pos_at, Some(Place { lap: 1, dist_from_start_m: 130.0 }));
    }
}
