//! The sensor message the server sends every tick (SCR manual, section 6,
//! table 1; group order and counts from the 2013 server's `SensorModel`).

use super::{number::Writer, EmitError, Group, Message, ParseError};

/// Every SCR sensor of one tick, in SCR units (see the crate docs of the
/// server behaviour each follows).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors {
    /// Track tangent minus car yaw, radians in [-pi, pi].
    pub angle: f32,
    /// Time into the current lap, s; negative before the start.
    pub cur_lap_time: f32,
    /// Damage points (0 = intact).
    pub damage: f32,
    /// Distance from the start line along the track, m.
    pub dist_from_start: f32,
    /// Distance covered since the start, m.
    pub dist_raced: f32,
    /// Fuel, litres.
    pub fuel: f32,
    /// Gear: -1 reverse, 0 neutral, 1..6.
    pub gear: i32,
    /// Time of the previous lap, s (0 before the first is complete).
    pub last_lap_time: f32,
    /// Nearest opponent per 10-degree sector around the car, m (200 = none).
    pub opponents: [f32; 36],
    /// Position in the race, 1-based.
    pub race_pos: i32,
    /// Engine speed: rad/s times 10, as the SCR server reports it.
    pub rpm: f32,
    /// Longitudinal speed in the car frame, km/h.
    pub speed_x: f32,
    /// Lateral speed in the car frame, km/h.
    pub speed_y: f32,
    /// Vertical speed, km/h.
    pub speed_z: f32,
    /// Rangefinders at the client's 19 angles, m (200 max; all -1 off track).
    pub track: [f32; 19],
    /// Distance from the track axis over half the width: +1 left edge, -1 right.
    pub track_pos: f32,
    /// Wheel spin velocities, rad/s, order FR, FL, RR, RL.
    pub wheel_spin_vel: [f32; 4],
    /// Height of the car's centre of mass above the track, m.
    pub z: f32,
    /// Focus rangefinders at requested angle -2..+2 degrees, m (-1 if none).
    pub focus: [f32; 5],
}

/// The sensor groups in the order the server writes them, with their counts.
pub const GROUPS: [(&str, usize); 19] = [
    ("angle", 1),
    ("curLapTime", 1),
    ("damage", 1),
    ("distFromStart", 1),
    ("distRaced", 1),
    ("fuel", 1),
    ("gear", 1),
    ("lastLapTime", 1),
    ("opponents", 36),
    ("racePos", 1),
    ("rpm", 1),
    ("speedX", 1),
    ("speedY", 1),
    ("speedZ", 1),
    ("track", 19),
    ("trackPos", 1),
    ("wheelSpinVel", 4),
    ("z", 1),
    ("focus", 5),
];

/// One field of [`Sensors`], so parse and emit walk the same table.
enum Field<'s> {
    Float(&'s mut f32),
    Int(&'s mut i32),
    Floats(&'s mut [f32]),
}

impl Sensors {
    /// All zeros, no opponents, all rangefinders at range: a neutral value to
    /// start from.
    pub const IDLE: Sensors = Sensors {
        angle: 0.0,
        cur_lap_time: 0.0,
        damage: 0.0,
        dist_from_start: 0.0,
        dist_raced: 0.0,
        fuel: 0.0,
        gear: 0,
        last_lap_time: 0.0,
        opponents: [200.0; 36],
        race_pos: 1,
        rpm: 0.0,
        speed_x: 0.0,
        speed_y: 0.0,
        speed_z: 0.0,
        track: [200.0; 19],
        track_pos: 0.0,
        wheel_spin_vel: [0.0; 4],
        z: 0.0,
        focus: [-1.0; 5],
    };

    /// The fields in [`GROUPS`] order.
    fn fields(&mut self) -> [Field<'_>; 19] {
        [
            Field::Float(&mut self.angle),
            Field::Float(&mut self.cur_lap_time),
            Field::Float(&mut self.damage),
            Field::Float(&mut self.dist_from_start),
            Field::Float(&mut self.dist_raced),
            Field::Float(&mut self.fuel),
            Field::Int(&mut self.gear),
            Field::Float(&mut self.last_lap_time),
            Field::Floats(&mut self.opponents),
            Field::Int(&mut self.race_pos),
            Field::Float(&mut self.rpm),
            Field::Float(&mut self.speed_x),
            Field::Float(&mut self.speed_y),
            Field::Float(&mut self.speed_z),
            Field::Floats(&mut self.track),
            Field::Float(&mut self.track_pos),
            Field::Floats(&mut self.wheel_spin_vel),
            Field::Float(&mut self.z),
            Field::Floats(&mut self.focus),
        ]
    }

    /// Reads every group from a checked message. All 19 groups are required
    /// with exactly their counts; unknown groups are ignored.
    pub fn parse(message: &Message<'_>) -> Result<Sensors, ParseError> {
        // One pass over the message finds the first group of each name (a
        // lookup per name would rescan it 19 times); the fields are then
        // read in table order, so the first error is the table's.
        let mut groups: [Option<Group<'_>>; GROUPS.len()] = [None; GROUPS.len()];
        let mut expected = 0;
        for group in message.groups().flatten() {
            let is = |i: &usize| GROUPS.get(*i).is_some_and(|(name, _)| name.as_bytes() == group.name);
            // The server writes the table's order: try the next entry first.
            let Some(i) = Some(expected).filter(is).or_else(|| (0..GROUPS.len()).find(is)) else { continue };
            groups[i].get_or_insert(group);
            expected = i + 1;
        }
        let mut s = Sensors::IDLE;
        for (((name, _), field), group) in GROUPS.iter().zip(s.fields()).zip(groups) {
            let group = group.ok_or(ParseError::MissingGroup(name))?;
            match field {
                Field::Float(v) => group.read_f32s(name, core::slice::from_mut(v))?,
                Field::Floats(v) => group.read_f32s(name, v)?,
                Field::Int(v) => {
                    let mut count = 0;
                    for _ in group.tokens() {
                        count += 1;
                    }
                    if count != 1 {
                        return Err(ParseError::WrongCount { group: name, expected: 1, found: count });
                    }
                    *v = group.first_i32().ok_or(ParseError::NotANumber { group: name, index: 0 })?;
                }
            }
        }
        Ok(s)
    }

    /// Writes the message as the SCR server does, byte for byte: groups in
    /// [`GROUPS`] order, `%g` numbers, then one NUL. Returns the length, NUL
    /// included (the datagram's size).
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, EmitError> {
        let mut copy = *self;
        let mut w = Writer::new(buf);
        for ((name, _), field) in GROUPS.iter().zip(copy.fields()) {
            w.bytes(b"(")?;
            w.bytes(name.as_bytes())?;
            match field {
                Field::Float(v) => {
                    w.bytes(b" ")?;
                    w.float(*v)?;
                }
                Field::Int(v) => {
                    w.bytes(b" ")?;
                    w.int(*v)?;
                }
                Field::Floats(vs) => {
                    for v in vs.iter() {
                        w.bytes(b" ")?;
                        w.float(*v)?;
                    }
                }
            }
            w.bytes(b")")?;
        }
        w.bytes(b"\0")?;
        Ok(w.len())
    }
}

/// Parses a sensor datagram (a trailing NUL is allowed).
pub fn parse_sensors(datagram: &[u8]) -> Result<Sensors, ParseError> {
    Sensors::parse(&Message::new_checked(datagram)?)
}

/// Writes a sensor datagram as the server sends it; see [`Sensors::emit`].
pub fn emit_sensors(sensors: &Sensors, buf: &mut [u8]) -> Result<usize, EmitError> {
    sensors.emit(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first sensor message of the real g-track-1 capture.
    const FIRST: &[u8] = b"(angle 0.0039584)(curLapTime -0.982)(damage 0)(distFromStart 2032.56)(distRaced 0)(fuel 94)(gear 0)(lastLapTime 0)(opponents 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200 200)(racePos 1)(rpm 942.478)(speedX -0.0080799)(speedY -0.0253393)(speedZ -0.000117793)(track 4.9986 5.19586 5.86588 7.41217 11.7542 200 143.899 76.8966 52.7408 40.3672 32.8992 27.9423 24.2788 21.3271 17.0578 13.2895 11.2886 10.2974 10.0015)(trackPos 0.333526)(wheelSpinVel 0 0 2.39885 -2.32175)(z 0.345636)(focus -1 -1 -1 -1 -1)";

    #[test]
    fn deconstruct_real_message() {
        let s = parse_sensors(FIRST).unwrap();
        assert_eq!(s.angle, 0.0039584);
        assert_eq!(s.cur_lap_time, -0.982);
        assert_eq!(s.dist_from_start, 2032.56);
        assert_eq!(s.gear, 0);
        assert_eq!(s.race_pos, 1);
        assert_eq!(s.speed_z, -0.000117793);
        assert_eq!(s.track[5], 200.0);
        assert_eq!(s.track[18], 10.0015);
        assert_eq!(s.wheel_spin_vel, [0.0, 0.0, 2.39885, -2.32175]);
        assert_eq!(s.focus, [-1.0; 5]);
    }

    #[test]
    fn emit_is_byte_identical() {
        let s = parse_sensors(FIRST).unwrap();
        let mut buf = [0u8; 2048];
        let n = emit_sensors(&s, &mut buf).unwrap();
        assert_eq!(&buf[..n - 1], FIRST);
        assert_eq!(buf[n - 1], 0);
    }

    #[test]
    fn any_order_unknown_groups_and_nul() {
        let mut shuffled = [0u8; 1024];
        let mut w = Writer::new(&mut shuffled);
        w.bytes(b"(futureSensor 1 2 3)").unwrap();
        // Reverse the real groups.
        let mut groups = [&b""[..]; 19];
        let msg = Message::new_checked(FIRST).unwrap();
        let mut i = 0;
        let text = msg.text();
        let mut start = 0;
        for (pos, &b) in text.iter().enumerate() {
            if b == b')' {
                groups[i] = &text[start..=pos];
                i += 1;
                start = pos + 1;
            }
        }
        for g in groups.iter().rev() {
            w.bytes(g).unwrap();
        }
        w.bytes(b"\0garbage after the NUL").unwrap();
        let n = w.len();
        assert_eq!(parse_sensors(&shuffled[..n]).unwrap(), parse_sensors(FIRST).unwrap());
    }

    fn replace(from: &[u8], to: &[u8]) -> heapless::Vec<u8, 2048> {
        let at = FIRST.windows(from.len()).position(|w| w == from).unwrap();
        let mut out = heapless::Vec::new();
        out.extend_from_slice(&FIRST[..at]).unwrap();
        out.extend_from_slice(to).unwrap();
        out.extend_from_slice(&FIRST[at + from.len()..]).unwrap();
        out
    }

    #[test]
    fn typed_errors_name_the_group() {
        let missing = replace(b"(fuel 94)", b"");
        assert_eq!(parse_sensors(&missing), Err(ParseError::MissingGroup("fuel")));
        let short = replace(b"(wheelSpinVel 0 0 2.39885 -2.32175)", b"(wheelSpinVel 0 0 2.39885)");
        assert_eq!(
            parse_sensors(&short),
            Err(ParseError::WrongCount { group: "wheelSpinVel", expected: 4, found: 3 })
        );
        let long = replace(b"(gear 0)", b"(gear 0 1)");
        assert_eq!(
            parse_sensors(&long),
            Err(ParseError::WrongCount { group: "gear", expected: 1, found: 2 })
        );
        let nan = replace(b"(rpm 942.478)", b"(rpm fast)");
        assert_eq!(parse_sensors(&nan), Err(ParseError::NotANumber { group: "rpm", index: 0 }));
        let bad = replace(b"(z 0.345636)", b"(z 0.3-4)");
        assert_eq!(parse_sensors(&bad), Err(ParseError::NotANumber { group: "z", index: 0 }));
        let open = replace(b"(focus -1 -1 -1 -1 -1)", b"(focus -1 -1 -1 -1 -1");
        assert_eq!(parse_sensors(&open), Err(ParseError::Unterminated));
    }

    #[test]
    fn over_long_message() {
        let big = [b' '; super::super::MAX_MESSAGE_LEN + 1];
        assert_eq!(parse_sensors(&big), Err(ParseError::TooLong { len: big.len() }));
    }

    #[test]
    fn first_occurrence_wins_and_negative_zero() {
        let twice = replace(b"(angle 0.0039584)", b"(angle -0)(angle 3)");
        let s = parse_sensors(&twice).unwrap();
        assert!(s.angle == 0.0 && s.angle.is_sign_negative());
        let mut buf = [0u8; 2048];
        let n = s.emit(&mut buf).unwrap();
        assert!(buf[..n].starts_with(b"(angle -0)"));
    }

    #[test]
    fn emit_into_small_buffer_fails_cleanly() {
        let s = parse_sensors(FIRST).unwrap();
        for len in [0, 1, 10, 500, FIRST.len()] {
            let mut buf = [0u8; 1024];
            assert_eq!(s.emit(&mut buf[..len]), Err(EmitError));
        }
    }
}
