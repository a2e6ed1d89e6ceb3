//! The action a client sends back every tick:
//! `(accel f)(brake f)(gear i)(steer f)(clutch f)(focus i)(meta i)`.

use super::{number::Writer, EmitError, Message, ParseError};

/// Effectors of one tick (SCR manual, section 6, table 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Action {
    /// Throttle, 0..1.
    pub accel: f32,
    /// Brake, 0..1.
    pub brake: f32,
    /// Gear, -1..6 (0 neutral).
    pub gear: i32,
    /// Steering, -1..1; +1 = full left = 21 degrees of wheel.
    pub steer: f32,
    /// Clutch, 0..1 (1 = disengaged).
    pub clutch: f32,
    /// Focus direction, degrees in -90..90.
    pub focus: i32,
    /// 1 asks the server to restart the race.
    pub meta: i32,
}

impl Default for Action {
    /// The server's defaults for missing fields: everything 0 but gear 1.
    fn default() -> Self {
        Action { accel: 0.0, brake: 0.0, gear: 1, steer: 0.0, clutch: 0.0, focus: 0, meta: 0 }
    }
}

impl Action {
    /// Reads an action with the server's semantics: groups in any order,
    /// unknown tags ignored, the first occurrence wins, a missing or unreadable
    /// value keeps its default ([`Action::default`]), NaN and infinities
    /// become 0. Only an over-long or unclosed message is an error.
    pub fn parse(message: &Message<'_>) -> Action {
        let d = Action::default();
        let float = |name: &str, default: f32| {
            message.group(name).and_then(|g| g.first_f32()).map_or(default, finite_or_zero)
        };
        let int = |name: &str, default: i32| {
            message.group(name).and_then(|g| g.first_i32()).unwrap_or(default)
        };
        Action {
            accel: float("accel", d.accel),
            brake: float("brake", d.brake),
            gear: int("gear", d.gear),
            steer: float("steer", d.steer),
            clutch: float("clutch", d.clutch),
            focus: int("focus", d.focus),
            meta: int("meta", d.meta),
        }
    }

    /// Writes the action in the canonical order (no NUL; the server reads up
    /// to the datagram's end). Floats are written in the shortest form that
    /// reads back exactly, so the server gets the bits the driver chose.
    /// Returns the length.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, EmitError> {
        let mut w = Writer::new(buf);
        for (name, value) in [("accel", self.accel), ("brake", self.brake)] {
            float_group(&mut w, name, value)?;
        }
        int_group(&mut w, "gear", self.gear)?;
        float_group(&mut w, "steer", self.steer)?;
        float_group(&mut w, "clutch", self.clutch)?;
        int_group(&mut w, "focus", self.focus)?;
        int_group(&mut w, "meta", self.meta)?;
        Ok(w.len())
    }
}

fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// `(name value)`, the value written by `value`.
fn group<'b>(
    w: &mut Writer<'b>,
    name: &str,
    value: impl FnOnce(&mut Writer<'b>) -> Result<(), EmitError>,
) -> Result<(), EmitError> {
    w.bytes(b"(")?;
    w.bytes(name.as_bytes())?;
    w.bytes(b" ")?;
    value(w)?;
    w.bytes(b")")
}

fn float_group(w: &mut Writer<'_>, name: &str, v: f32) -> Result<(), EmitError> {
    group(w, name, |w| w.float_exact(v))
}

fn int_group(w: &mut Writer<'_>, name: &str, v: i32) -> Result<(), EmitError> {
    group(w, name, |w| w.int(v))
}

/// Parses an action datagram; see [`Action::parse`].
pub fn parse_action(datagram: &[u8]) -> Result<Action, ParseError> {
    Ok(Action::parse(&Message::new_checked(datagram)?))
}

/// Writes an action datagram; see [`Action::emit`].
pub fn emit_action(action: &Action, buf: &mut [u8]) -> Result<usize, EmitError> {
    action.emit(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_controller_line() {
        let a = parse_action(b"(accel 1.000)(brake 0.000)(gear 1)(steer -0.4442)(clutch 0)(focus -83)(meta 0)")
            .unwrap();
        let want = Action { accel: 1.0, brake: 0.0, gear: 1, steer: -0.4442, clutch: 0.0, focus: -83, meta: 0 };
        assert_eq!(a, want);
    }

    #[test]
    fn server_semantics() {
        // Missing fields default (gear 1), unknown tags ignored, first wins.
        let a = parse_action(b"(steer 0.5)(foo 9)(steer -1)(accel 0.8)").unwrap();
        assert_eq!(a, Action { steer: 0.5, accel: 0.8, ..Action::default() });
        assert_eq!(parse_action(b"").unwrap(), Action::default());
        // NaN and infinities become 0; unreadable values keep the default.
        let a = parse_action(b"(accel nan)(brake inf)(steer -inf)(gear x)(clutch 0.2)\0").unwrap();
        assert_eq!(a, Action { clutch: 0.2, ..Action::default() });
        // Float gears truncate like C++ `>> int`.
        assert_eq!(parse_action(b"(gear 2.9)").unwrap().gear, 2);
        assert_eq!(parse_action(b"(meta 1"), Err(ParseError::Unterminated));
    }

    #[test]
    fn emit_parse_round_trip() {
        let a = Action { accel: 0.25, brake: 0.0, gear: -1, steer: -0.123456, clutch: 0.5, focus: 45, meta: 1 };
        let mut buf = [0u8; 128];
        let n = emit_action(&a, &mut buf).unwrap();
        assert_eq!(
            &buf[..n],
            b"(accel 0.25)(brake 0)(gear -1)(steer -0.123456)(clutch 0.5)(focus 45)(meta 1)"
        );
        assert_eq!(parse_action(&buf[..n]).unwrap(), a);
        assert_eq!(emit_action(&a, &mut buf[..20]), Err(EmitError));
    }
}
