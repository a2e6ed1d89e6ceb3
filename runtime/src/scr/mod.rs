//! The SCR (Simulated Car Racing) UDP protocol, both sides, in the smoltcp
//! style: a checked view over the bytes ([`Message`]) and one `Repr`-like type
//! per message kind with `parse` and `emit` ([`Sensors`], [`Action`],
//! [`Init`], [`ServerMessage`]).
//!
//! Every message is ASCII text made of groups `(name v0 v1 ...)`, optionally
//! followed by a NUL (the server sends C strings). The rules here follow the
//! SCR 2013 server (`SimpleParser`) and the captures of real TORCS 1.3.7 in
//! `tests/data/torcs/`:
//!
//! * groups come in any order; bytes between groups are ignored, so are
//!   groups with unknown names; the first occurrence of a name wins;
//! * the server writes numbers as C++ `operator<<` with precision 6 (`%g`):
//!   exponents such as `-1.14492e-06` and negative zero occur, and
//!   [`emit_sensors`] writes them the same way, byte for byte; clients
//!   ([`emit_action`], [`emit_init`]) write the shortest exact form instead,
//!   so nothing the driver computes is rounded away;
//! * a message ends at its first NUL or at the end of the datagram.
//!
//! # Panic and allocation contract
//!
//! No function in this module panics or allocates, whatever the input bytes:
//! a bad message is a [`ParseError`], a buffer too small for an emit is an
//! [`EmitError`]. The fuzz targets in `fuzz/` hold the parsers to this.

mod action;
mod init;
mod number;
mod sensors;

pub use action::{emit_action, parse_action, Action};
pub use init::{emit_init, parse_init, ClientId, Init, DEFAULT_ANGLES, MAX_ID_LEN};
pub use sensors::{emit_sensors, parse_sensors, Sensors, GROUPS};

use core::fmt;

/// Longest message accepted, NUL excluded. The server's worst case is about
/// 1000 bytes; clients are told to use a 4 KiB receive buffer.
pub const MAX_MESSAGE_LEN: usize = 4096;

/// One control tick of race time (the server's 50 Hz), s.
pub const TICK_S: f32 = 0.02;

/// Why a message could not be parsed. Groups are named by their SCR names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ParseError {
    /// Longer than [`MAX_MESSAGE_LEN`] before its NUL.
    TooLong {
        /// Bytes before the NUL.
        len: usize,
    },
    /// A `(` with no matching `)` before the end.
    Unterminated,
    /// A group the message must carry is absent.
    MissingGroup(&'static str),
    /// A group carries the wrong number of values.
    WrongCount {
        /// The group.
        group: &'static str,
        /// Values the protocol defines.
        expected: usize,
        /// Values present.
        found: usize,
    },
    /// A value is not a number.
    NotANumber {
        /// The group.
        group: &'static str,
        /// 0-based index of the value in the group.
        index: usize,
    },
    /// The client id before `(init` is empty, too long or not ASCII.
    BadClientId,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ParseError::TooLong { len } => {
                write!(f, "message of {len} bytes is over the {MAX_MESSAGE_LEN}-byte limit")
            }
            ParseError::Unterminated => f.write_str("a `(` group is not closed"),
            ParseError::MissingGroup(g) => write!(f, "group `{g}` is missing"),
            ParseError::WrongCount { group, expected, found } => {
                write!(f, "group `{group}` has {found} values, expected {expected}")
            }
            ParseError::NotANumber { group, index } => {
                write!(f, "group `{group}` value {index} is not a number")
            }
            ParseError::BadClientId => f.write_str("client id is empty, too long or not ASCII"),
        }
    }
}

impl core::error::Error for ParseError {}

/// The output buffer cannot hold the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmitError;

impl fmt::Display for EmitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("buffer too small for the SCR message")
    }
}

impl core::error::Error for EmitError {}

/// A checked view over one datagram: the text before its NUL, known to be
/// within [`MAX_MESSAGE_LEN`] with every `(` closed. After
/// [`Message::new_checked`] succeeds no method of it panics.
#[derive(Clone, Copy, Debug)]
pub struct Message<'a> {
    text: &'a [u8],
}

impl<'a> Message<'a> {
    /// Checks a datagram and wraps the text before its first NUL.
    pub fn new_checked(datagram: &'a [u8]) -> Result<Self, ParseError> {
        let end = datagram.iter().position(|&b| b == 0).unwrap_or(datagram.len());
        let text = &datagram[..end];
        if text.len() > MAX_MESSAGE_LEN {
            return Err(ParseError::TooLong { len: text.len() });
        }
        let message = Message { text };
        for group in message.groups() {
            group?;
        }
        Ok(message)
    }

    /// The text, NUL excluded.
    pub fn text(&self) -> &'a [u8] {
        self.text
    }

    /// The groups in message order.
    pub fn groups(&self) -> Groups<'a> {
        Groups { rest: self.text }
    }

    /// The first group called `name`.
    pub fn group(&self, name: &str) -> Option<Group<'a>> {
        self.groups().flatten().find(|g| g.name == name.as_bytes())
    }
}

/// One `(name values...)` group.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Group<'a> {
    /// The name, the bytes after `(` up to the first space.
    pub name: &'a [u8],
    /// The rest up to `)`.
    pub values: &'a [u8],
}

impl<'a> Group<'a> {
    /// The values split on ASCII whitespace.
    pub fn tokens(&self) -> impl Iterator<Item = &'a [u8]> + 'a {
        self.values.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty())
    }

    /// Parses exactly `out.len()` numbers into `out`.
    pub(crate) fn read_f32s(&self, group: &'static str, out: &mut [f32]) -> Result<(), ParseError> {
        let mut found = 0;
        for token in self.tokens() {
            if found < out.len() {
                out[found] = number::parse_f32(token).ok_or(ParseError::NotANumber { group, index: found })?;
            }
            found += 1;
        }
        if found != out.len() {
            return Err(ParseError::WrongCount { group, expected: out.len(), found });
        }
        Ok(())
    }

    /// Parses the first value; `None` when absent or not a number.
    pub(crate) fn first_f32(&self) -> Option<f32> {
        self.tokens().next().and_then(number::parse_f32)
    }

    /// Parses the first value as an integer (C++ `>> int` reads `2.7` as 2).
    pub(crate) fn first_i32(&self) -> Option<i32> {
        self.tokens().next().and_then(number::parse_i32)
    }
}

/// Iterator over the groups of a message; an unclosed `(` ends it with
/// [`ParseError::Unterminated`].
#[derive(Clone, Debug)]
pub struct Groups<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Groups<'a> {
    type Item = Result<Group<'a>, ParseError>;

    fn next(&mut self) -> Option<Self::Item> {
        let open = self.rest.iter().position(|&b| b == b'(')?;
        let body = &self.rest[open + 1..];
        let Some(close) = body.iter().position(|&b| b == b')') else {
            self.rest = &[];
            return Some(Err(ParseError::Unterminated));
        };
        let inner = &body[..close];
        self.rest = &body[close + 1..];
        let inner = trim_start(inner);
        let name_end = inner.iter().position(|b| b.is_ascii_whitespace()).unwrap_or(inner.len());
        Some(Ok(Group { name: &inner[..name_end], values: &inner[name_end..] }))
    }
}

fn trim_start(bytes: &[u8]) -> &[u8] {
    let start = bytes.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(bytes.len());
    &bytes[start..]
}

/// What the server sends a client: a special word or a sensor message.
#[derive(Clone, Copy, Debug, PartialEq)]
// No allocator to box into: the sensors travel by value, 320 bytes on the stack.
#[allow(clippy::large_enum_variant)]
pub enum ServerMessage {
    /// `***identified***`: the init was accepted.
    Identified,
    /// `***restart***`: the race restarts; send a new init.
    Restart,
    /// `***shutdown***`: the race is over.
    Shutdown,
    /// One tick's sensors.
    Sensors(Sensors),
}

impl ServerMessage {
    const IDENTIFIED: &'static [u8] = b"***identified***";
    const RESTART: &'static [u8] = b"***restart***";
    const SHUTDOWN: &'static [u8] = b"***shutdown***";

    /// Parses any datagram a server sends.
    pub fn parse(datagram: &[u8]) -> Result<Self, ParseError> {
        let text = Message::new_checked(datagram)?.text();
        let text = trim_start(text);
        if text.starts_with(Self::IDENTIFIED) {
            Ok(ServerMessage::Identified)
        } else if text.starts_with(Self::RESTART) {
            Ok(ServerMessage::Restart)
        } else if text.starts_with(Self::SHUTDOWN) {
            Ok(ServerMessage::Shutdown)
        } else {
            parse_sensors(datagram).map(ServerMessage::Sensors)
        }
    }

    /// Writes the datagram as the server sends it, NUL included; returns its
    /// length.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, EmitError> {
        let word = match self {
            ServerMessage::Identified => Self::IDENTIFIED,
            ServerMessage::Restart => Self::RESTART,
            ServerMessage::Shutdown => Self::SHUTDOWN,
            ServerMessage::Sensors(s) => return emit_sensors(s, buf),
        };
        let mut w = number::Writer::new(buf);
        w.bytes(word)?;
        w.bytes(b"\0")?;
        Ok(w.len())
    }
}
