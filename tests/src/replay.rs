//! A stand-in SCR server that replays a real TORCS capture over loopback UDP,
//! the way the SCR server talks: wait for an init, `***identified***`, then
//! one sensor message per tick, waiting up to a timeout for each answer.

use std::{
    net::{SocketAddr, UdpSocket},
    time::Duration,
};

/// What the replay saw of the client.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ReplayLog {
    /// Init messages received.
    pub inits: usize,
    /// Actions received, in order.
    pub actions: Vec<runtime::Action>,
    /// Ticks whose answer did not come within the timeout.
    pub timeouts: usize,
}

/// One step of a scripted server.
#[derive(Clone, Debug)]
pub enum Step {
    /// Send a sensor datagram and wait up to the timeout for one answer.
    Tick(Vec<u8>),
    /// Send `***restart***` and wait for a new init.
    Restart,
    /// Stop here without a `***shutdown***` (a crashed server, or the
    /// shutdown lost on the way).
    Vanish,
}

/// A scripted server on a loopback port.
pub struct ReplayServer {
    socket: UdpSocket,
    timeout: Duration,
}

impl ReplayServer {
    /// Binds an ephemeral loopback port.
    pub fn bind(timeout: Duration) -> std::io::Result<Self> {
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        Ok(ReplayServer { socket, timeout })
    }

    /// The address to give the client.
    pub fn addr(&self) -> SocketAddr {
        self.socket.local_addr().expect("bound socket has an address")
    }

    fn wait_init(&self, log: &mut ReplayLog) -> SocketAddr {
        let mut buf = [0u8; 4096];
        self.socket.set_read_timeout(None).unwrap();
        loop {
            let (n, from) = self.socket.recv_from(&mut buf).unwrap();
            if buf[..n].starts_with(b"SCR") {
                runtime::scr::parse_init(&buf[..n]).expect("client init parses");
                log.inits += 1;
                self.socket.send_to(b"***identified***\0", from).unwrap();
                return from;
            }
        }
    }

    /// Waits up to the timeout for one answer; false when none came.
    fn answer(&self, log: &mut ReplayLog) -> bool {
        let mut buf = [0u8; 4096];
        self.socket.set_read_timeout(Some(self.timeout)).unwrap();
        while let Ok(n) = self.socket.recv(&mut buf) {
            let text = &buf[..n];
            if text.starts_with(b"SCR") {
                continue; // a repeated init
            }
            log.actions.push(runtime::scr::parse_action(text).expect("client action parses"));
            return true;
        }
        false
    }

    /// Runs the script, then sends `***shutdown***` (unless it vanished).
    pub fn serve(&self, script: &[Step]) -> ReplayLog {
        let mut log = ReplayLog::default();
        let mut client = self.wait_init(&mut log);
        for step in script {
            match step {
                Step::Tick(datagram) => {
                    self.socket.send_to(datagram, client).unwrap();
                    if !self.answer(&mut log) {
                        log.timeouts += 1;
                    }
                }
                Step::Restart => {
                    self.socket.send_to(b"***restart***\0", client).unwrap();
                    client = self.wait_init(&mut log);
                }
                Step::Vanish => return log,
            }
        }
        self.socket.send_to(b"***shutdown***\0", client).unwrap();
        log
    }
}

/// The sensor messages of a capture as datagrams (NUL-terminated).
pub fn sensor_datagrams(trace: &str) -> Vec<Vec<u8>> {
    crate::torcs_trace(trace)
        .iter()
        .filter_map(|l| l.strip_prefix("S ("))
        .map(|rest| format!("({rest}\0").into_bytes())
        .collect()
}
