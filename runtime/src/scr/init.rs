//! The client's identification: `<id>(init a0 ... a18)`, the 19 rangefinder
//! angles in degrees.

use super::{number::Writer, EmitError, Message, ParseError};

/// Longest client id kept (the server compares only the first 3 bytes).
pub const MAX_ID_LEN: usize = 32;

/// The client id, `SCR` for the standard server.
pub type ClientId = heapless::String<MAX_ID_LEN>;

/// The server's fan when a client gives fewer than 19 angles: -90 + 10 i.
pub const DEFAULT_ANGLES: [f32; 19] = {
    let mut a = [0.0; 19];
    let mut i = 0;
    while i < 19 {
        a[i] = -90.0 + 10.0 * i as f32;
        i += 1;
    }
    a
};

/// An init message.
#[derive(Clone, Debug, PartialEq)]
pub struct Init {
    /// The bytes before `(init`.
    pub id: ClientId,
    /// Rangefinder angles, degrees, -90..90 (the SCR client's default fan is
    /// -90 -75 -60 -45 -30 -20 -15 -10 -5 0 5 10 15 20 30 45 60 75 90).
    pub angles: [f32; 19],
}

impl Init {
    /// The standard client's init: id `SCR` and the given angles.
    pub fn scr(angles: [f32; 19]) -> Init {
        let mut id = ClientId::new();
        // "SCR" is 3 bytes, far under the capacity.
        let _ = id.push_str("SCR");
        Init { id, angles }
    }

    /// Whether the SCR server takes it: its id starts with `SCR`.
    pub fn is_scr(&self) -> bool {
        self.id.starts_with("SCR")
    }

    /// Reads an init message. Like the server, fewer than 19 readable angles
    /// give [`DEFAULT_ANGLES`]; more than 19 keep the first 19.
    pub fn parse(message: &Message<'_>) -> Result<Init, ParseError> {
        let text = message.text();
        let open = text.iter().position(|&b| b == b'(').unwrap_or(text.len());
        let raw_id = text[..open].trim_ascii();
        let id = core::str::from_utf8(raw_id).ok().filter(|s| !s.is_empty() && s.is_ascii());
        let id = id.and_then(|s| ClientId::try_from(s).ok()).ok_or(ParseError::BadClientId)?;
        let group = message.group("init").ok_or(ParseError::MissingGroup("init"))?;
        let mut angles = [0.0; 19];
        let mut read = 0;
        for token in group.tokens().take(19) {
            match super::number::parse_f32(token) {
                Some(a) if a.is_finite() => angles[read] = a,
                _ => break,
            }
            read += 1;
        }
        if read < 19 {
            angles = DEFAULT_ANGLES;
        }
        Ok(Init { id, angles })
    }

    /// Writes `<id>(init a0 ... a18)`; returns its length.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, EmitError> {
        let mut w = Writer::new(buf);
        w.bytes(self.id.as_bytes())?;
        w.bytes(b"(init")?;
        for a in self.angles {
            w.bytes(b" ")?;
            w.float_exact(a)?;
        }
        w.bytes(b")")?;
        Ok(w.len())
    }
}

/// Parses an init datagram; see [`Init::parse`].
pub fn parse_init(datagram: &[u8]) -> Result<Init, ParseError> {
    Init::parse(&Message::new_checked(datagram)?)
}

/// Writes an init datagram; see [`Init::emit`].
pub fn emit_init(init: &Init, buf: &mut [u8]) -> Result<usize, EmitError> {
    init.emit(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    const STANDARD: &[u8] = b"SCR(init -90 -75 -60 -45 -30 -20 -15 -10 -5 0 5 10 15 20 30 45 60 75 90)";

    #[test]
    fn standard_init_round_trips() {
        let init = parse_init(STANDARD).unwrap();
        assert!(init.is_scr());
        assert_eq!(init.angles[1], -75.0);
        let mut buf = [0u8; 256];
        let n = emit_init(&init, &mut buf).unwrap();
        assert_eq!(&buf[..n], STANDARD);
    }

    #[test]
    fn short_fan_gives_the_default() {
        let init = parse_init(b"SCR(init -45 0 45)").unwrap();
        assert_eq!(init.angles, DEFAULT_ANGLES);
        assert_eq!(DEFAULT_ANGLES[0], -90.0);
        assert_eq!(DEFAULT_ANGLES[18], 90.0);
        let init = parse_init(b"championship2011(init)").unwrap();
        assert!(!init.is_scr());
    }

    #[test]
    fn bad_inits() {
        assert_eq!(parse_init(b"(init 1 2)"), Err(ParseError::BadClientId));
        assert_eq!(parse_init(b"SCR"), Err(ParseError::MissingGroup("init")));
        let long = [b'S'; MAX_ID_LEN + 1];
        assert_eq!(parse_init(&long), Err(ParseError::BadClientId));
    }
}
