//! A fault-injecting UDP proxy on loopback: between an SCR client and its
//! server it drops, duplicates, delays (with jitter, hence reorders) and
//! periodically stalls datagrams, each direction on its own, from a seed.
//! Bounded: it stops when told, after `limit` of wall time, or after
//! `max_datagrams` received, whichever comes first.

use std::{
    cmp::Reverse,
    collections::BinaryHeap,
    io,
    net::{SocketAddr, UdpSocket},
    sync::{
        atomic::{AtomicBool, Ordering},
        Arc,
    },
    thread,
    time::{Duration, Instant},
};

use sim::rng::Rng;

/// What happens to the datagrams of one direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Faults {
    /// Probability that a datagram is lost.
    pub drop: f64,
    /// Probability that a datagram that is not lost arrives twice.
    pub duplicate: f64,
    /// Delay of every datagram (each copy drawn on its own).
    pub delay: Duration,
    /// Uniform jitter around `delay`, +-: datagrams overtake each other.
    pub jitter: Duration,
    /// Every `stall_every`, hold everything for `stall_for` (a stalled link
    /// or process), then release it at once.
    pub stall_every: Option<Duration>,
    /// Length of each stall.
    pub stall_for: Duration,
}

/// Where the proxy stands: per direction, `[to server, to client]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProxyStats {
    /// Datagrams received.
    pub received: [u64; 2],
    /// Datagrams lost on purpose.
    pub dropped: [u64; 2],
    /// Extra copies sent.
    pub duplicated: [u64; 2],
    /// Datagrams sent on (copies included).
    pub sent: [u64; 2],
}

/// How the proxy runs.
#[derive(Clone, Copy, Debug)]
pub struct ProxyConfig {
    /// The server's address.
    pub server: SocketAddr,
    /// Faults on the client's datagrams to the server.
    pub to_server: Faults,
    /// Faults on the server's datagrams to the client.
    pub to_client: Faults,
    /// Seed of every random choice.
    pub seed: u64,
    /// The proxy stops after this much wall time.
    pub limit: Duration,
    /// ... or after receiving this many datagrams.
    pub max_datagrams: u64,
}

impl ProxyConfig {
    /// The same faults both ways, bounded at 10 minutes and 10 million datagrams.
    pub fn both_ways(server: SocketAddr, faults: Faults, seed: u64) -> ProxyConfig {
        ProxyConfig { server, to_server: faults, to_client: faults, seed, limit: Duration::from_secs(600), max_datagrams: 10_000_000 }
    }
}

/// A running proxy: clients send to [`Proxy::addr`].
pub struct Proxy {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    handle: thread::JoinHandle<io::Result<ProxyStats>>,
}

/// A datagram waiting for its time: (due, order of scheduling, direction, bytes).
type Pending = Reverse<(Instant, u64, usize, Vec<u8>)>;

const TO_SERVER: usize = 0;
const TO_CLIENT: usize = 1;

impl Proxy {
    /// Binds a loopback port for clients and starts forwarding.
    pub fn start(config: ProxyConfig) -> io::Result<Proxy> {
        let front = UdpSocket::bind("127.0.0.1:0")?;
        let back = UdpSocket::bind("127.0.0.1:0")?;
        back.connect(config.server)?;
        front.set_nonblocking(true)?;
        back.set_nonblocking(true)?;
        let addr = front.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = Arc::clone(&stop);
        let handle = thread::spawn(move || forward(&front, &back, &config, &stopped));
        Ok(Proxy { addr, stop, handle })
    }

    /// The address clients send to.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops forwarding; returns what the proxy did.
    pub fn stop(self) -> io::Result<ProxyStats> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().map_err(|_| io::Error::other("the proxy thread panicked"))?
    }
}

fn forward(front: &UdpSocket, back: &UdpSocket, config: &ProxyConfig, stop: &AtomicBool) -> io::Result<ProxyStats> {
    let started = Instant::now();
    let mut rng = Rng::new(config.seed);
    let mut stats = ProxyStats::default();
    let mut pending: BinaryHeap<Pending> = BinaryHeap::new();
    let mut order = 0u64;
    let mut client: Option<SocketAddr> = None;
    let mut buf = [0u8; 65_536];
    let faults = [config.to_server, config.to_client];
    while !stop.load(Ordering::Relaxed) && started.elapsed() < config.limit && stats.received.iter().sum::<u64>() < config.max_datagrams {
        let mut busy = false;
        for direction in [TO_SERVER, TO_CLIENT] {
            loop {
                let received = if direction == TO_SERVER {
                    front.recv_from(&mut buf).map(|(n, from)| {
                        client = Some(from);
                        n
                    })
                } else {
                    back.recv(&mut buf)
                };
                let n = match received {
                    Ok(n) => n,
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                    // The server is not up yet (an ICMP error on loopback).
                    Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => continue,
                    Err(e) => return Err(e),
                };
                busy = true;
                stats.received[direction] += 1;
                let f = &faults[direction];
                if rng.next_f64() < f.drop {
                    stats.dropped[direction] += 1;
                    continue;
                }
                let copies = if rng.next_f64() < f.duplicate { 2 } else { 1 };
                stats.duplicated[direction] += copies - 1;
                for _ in 0..copies {
                    let due = release_time(Instant::now(), started, f, &mut rng);
                    pending.push(Reverse((due, order, direction, buf[..n].to_vec())));
                    order += 1;
                }
            }
        }
        let now = Instant::now();
        while pending.peek().is_some_and(|Reverse((due, ..))| *due <= now) {
            let Some(Reverse((_, _, direction, bytes))) = pending.pop() else { break };
            let sent = match (direction, client) {
                (TO_SERVER, _) => back.send(&bytes),
                (_, Some(to)) => front.send_to(&bytes, to),
                (_, None) => continue,
            };
            match sent {
                Ok(_) => stats.sent[direction] += 1,
                Err(e) if matches!(e.kind(), io::ErrorKind::ConnectionRefused | io::ErrorKind::WouldBlock) => {}
                Err(e) => return Err(e),
            }
            busy = true;
        }
        if !busy {
            thread::sleep(Duration::from_micros(50));
        }
    }
    Ok(stats)
}

/// When a datagram received at `now` goes on: after its delay and jitter,
/// and not before the end of a stall it falls into.
fn release_time(now: Instant, started: Instant, f: &Faults, rng: &mut Rng) -> Instant {
    let jitter = f.jitter.as_secs_f64() * (2.0 * rng.next_f64() - 1.0);
    let delay = (f.delay.as_secs_f64() + jitter).max(0.0);
    let mut due = now + Duration::from_secs_f64(delay);
    if let Some(every) = f.stall_every.filter(|e| !e.is_zero()) {
        let since = due.duration_since(started).as_secs_f64();
        let into = since % every.as_secs_f64();
        if into < f.stall_for.as_secs_f64() {
            due += Duration::from_secs_f64(f.stall_for.as_secs_f64() - into);
        }
    }
    due
}
