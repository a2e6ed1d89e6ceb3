//! Generated road courses: `gen-SEED`, `gen2-SEED` and `gen3-SEED` name a
//! closed road made from the seed alone, so a student can be taught on as
//! many tracks as it needs beside torcs-data's few (docs/RESULTS.md
//! sections 26 and 27). Each
//! prefix is a [`Family`] of courses; a family never changes once results
//! name it (a new kind of course is a new family), so `gen-7` is the same
//! road in every revision.
//!
//! A course is a start straight, then corners (arcs of random radius and
//! angle, left and right) with straights of random length between them; the
//! corners' angles are scaled so the loop turns once, and the loop is closed
//! by solving for two straights' lengths (a 2x2 linear system: the end
//! point is linear in the straights' lengths). A course whose road would
//! come near itself is thrown away and the next one drawn. Its height is a
//! sum of sines of the distance along the lap, periodic (the first two
//! families), or a smooth curve through stretches of random grade (the
//! third), and the ring closes in height too. Everything comes out as TORCS track XML, read by the same
//! loader as torcs-data's tracks.

use std::{f64::consts::PI, fmt::Write as _, path::Path};

use super::{Track, TrackError};
use crate::rng::Rng;

/// What a family of generated courses is drawn from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Family {
    /// The name prefix: `gen-42`.
    pub prefix: &'static str,
    /// Mixed into each seed, so one seed draws unrelated courses in two
    /// families.
    salt: u64,
    /// The road's width, m (uniform).
    width: (f64, f64),
    /// The grass beside it, each side, m (uniform).
    sides: (f64, f64),
    /// The steepest grade of the hills (tan), and the most waves a sine
    /// of them makes over a lap.
    steepest: f64,
    most_waves: usize,
    /// The share of corners banked into the turn, and their banking's
    /// range at the apex, rad (0: flat corners).
    banked: f64,
    banking: (f64, f64),
    /// How the road's height is drawn.
    relief: Relief,
    /// Of the banked corners, the share banked against the turn (off
    /// camber), and that banking's range, rad.
    off_camber: f64,
    off_camber_banking: (f64, f64),
    /// The straights between corners, m (uniform).
    straights: (f64, f64),
    /// The share of corners that are hairpins (15-35 m), and of hairpins
    /// and medium corners (35-90 m) together; the rest are fast (90-300 m).
    hairpins_and_medium: [f64; 2],
}

/// How a family's hills are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Relief {
    /// Three sines of the distance along the lap, up to `steepest`, of at
    /// most `most_waves` waves a lap.
    Sines,
    /// Stretches of 30-250 m, each of one grade (a third of them about
    /// level, the rest up to `steepest`, most of them gentle), joined by
    /// a smooth height curve (cubic between the stretches' ends): short
    /// crests and dips as sharp as real tracks', not only long swells.
    Stretches,
}

/// The first family: flat corners, long gentle hills, 3-10 m of grass.
pub const GEN1: Family = Family {
    prefix: "gen-",
    salt: 0x6765_6e2d_7472_6b73,
    width: (10.0, 15.0),
    sides: (3.0, 10.0),
    steepest: 0.08,
    most_waves: 3,
    banked: 0.0,
    banking: (0.0, 0.0),
    relief: Relief::Sines,
    off_camber: 0.0,
    off_camber_banking: (0.0, 0.0),
    straights: (20.0, 350.0),
    hairpins_and_medium: [0.25, 0.65],
};

/// The second: more like torcs-data's road tracks where the first family's
/// students left them (docs/RESULTS.md section 26; most of those places
/// were on the held-out tracks, see section 27): corners banked up to 7 %,
/// hills up to 12 % and shorter, grass as narrow as 1 m, roads from 9 m.
pub const GEN2: Family = Family {
    prefix: "gen2-",
    salt: 0x6765_6e32_2d74_726b,
    width: (9.0, 15.0),
    sides: (1.0, 10.0),
    steepest: 0.12,
    most_waves: 8,
    banked: 0.6,
    banking: (0.02, 0.07),
    relief: Relief::Sines,
    off_camber: 0.0,
    off_camber_banking: (0.0, 0.0),
    straights: (20.0, 350.0),
    hairpins_and_medium: [0.25, 0.65],
};

/// The third: drawn to match the 14 training tracks' own figures (measured
/// with `tests/examples/track_stats.rs`, never on a held-out track;
/// docs/RESULTS.md section 27): grades twice the second family's, crests
/// and dips three times sharper, corners banked up to 15 % and a few
/// against the turn, more medium corners, shorter straights.
pub const GEN3: Family = Family {
    prefix: "gen3-",
    salt: 0x6765_6e33_2d74_726b,
    width: (10.0, 16.0),
    sides: (1.0, 10.0),
    steepest: 0.11,
    most_waves: 0,
    banked: 0.6,
    banking: (0.02, 0.15),
    relief: Relief::Stretches,
    off_camber: 0.15,
    off_camber_banking: (0.01, 0.04),
    straights: (20.0, 200.0),
    hairpins_and_medium: [0.25, 0.8],
};

/// Every family, by prefix.
pub const FAMILIES: [Family; 3] = [GEN1, GEN2, GEN3];

impl Family {
    /// Its name on the command line: the prefix without its dash (`gen2`).
    pub fn name(&self) -> &'static str {
        self.prefix.trim_end_matches('-')
    }
}

/// The family and seed a generated track's name stands for (`gen2-42` ->
/// (GEN2, 42)).
pub fn family_and_seed(name: &str) -> Option<(Family, u64)> {
    FAMILIES.iter().find_map(|f| Some((*f, name.strip_prefix(f.prefix)?.parse().ok()?)))
}

/// Draws before giving up on a seed (seen, over seeds 0-99 of each family:
/// a median of 24 draws to a course that closes and keeps clear of itself,
/// at most 173).
const MAX_DRAWS: usize = 10_000;

/// One piece of the centre line, before it is written out.
#[derive(Clone, Copy, Debug)]
enum Piece {
    Straight { length: f64 },
    /// `angle` signed: + turns left.
    Arc { radius: f64, angle: f64 },
}

impl Piece {
    fn length(&self) -> f64 {
        match *self {
            Piece::Straight { length } => length,
            Piece::Arc { radius, angle } => radius * angle.abs(),
        }
    }

    /// Where the piece ends from (0, 0) at `heading`, and its end heading.
    fn displacement(&self, heading: f64) -> ([f64; 2], f64) {
        match *self {
            Piece::Straight { length } => ([length * heading.cos(), length * heading.sin()], heading),
            Piece::Arc { radius, angle } => {
                // The signed radius folds left and right into one formula.
                let rho = radius * angle.signum();
                let end = heading + angle;
                ([rho * (end.sin() - heading.sin()), rho * (heading.cos() - end.cos())], end)
            }
        }
    }
}

/// What a generated course is drawn from.
struct Layout {
    width: f64,
    /// Grass beside the road, left and right, m.
    sides: [f64; 2],
    pieces: Vec<Piece>,
    hills: Hills,
    /// Each piece's banking at its middle, rad (+: the left edge higher, as
    /// TORCS has it); rising from 0 and falling back over the piece.
    banking: Vec<f64>,
}

/// The road's height over the lap.
#[derive(Clone, Debug)]
enum Hills {
    /// (amplitude m, waves per lap, phase rad) of each sine.
    Sines(Vec<(f64, f64, f64)>),
    /// (distance along the lap m, height m, slope) at each stretch's start,
    /// the first at 0; the lap's end is the first again.
    Knots(Vec<(f64, f64, f64)>),
}

/// The generated track `name` (`gen-7`, `gen2-7`); `None` when the name
/// is not a generated track's.
pub fn named(name: &str) -> Option<Result<Track, TrackError>> {
    family_and_seed(name).map(|(family, seed)| course(family, seed).map(|(_, track)| track))
}

/// The track SEED of `family`: its TORCS track XML, and the track that XML
/// loads as (each draw is loaded to test it, so the kept one is returned
/// rather than loaded again).
pub fn course(family: Family, seed: u64) -> Result<(String, Track), TrackError> {
    let mut rng = Rng::new(seed ^ family.salt);
    let name = format!("{}{seed}", family.prefix);
    let path = format!("<generated>/{name}.xml");
    for _ in 0..MAX_DRAWS {
        let Some(layout) = draw(&family, &mut rng) else { continue };
        let text = write_xml(&name, &layout);
        let Ok(track) = Track::parse(&text, Path::new(&path)) else { continue };
        if keeps_clear(&track, clearance(&layout)) {
            return Ok((text, track));
        }
    }
    // Unreachable in practice (see MAX_DRAWS); a plain oval keeps the
    // function total.
    let oval = Layout {
        width: 12.0,
        sides: [5.0, 5.0],
        pieces: vec![
            Piece::Straight { length: 400.0 },
            Piece::Arc { radius: 100.0, angle: PI },
            Piece::Straight { length: 400.0 },
            Piece::Arc { radius: 100.0, angle: PI },
        ],
        hills: Hills::Sines(Vec::new()),
        banking: vec![0.0; 4],
    };
    let text = write_xml(&name, &oval);
    let track = Track::parse(&text, Path::new(&path))?;
    Ok((text, track))
}

/// The road and its sides, edge to edge, plus room between two passes of
/// the road that come near each other, m.
fn clearance(layout: &Layout) -> f64 {
    layout.width + layout.sides[0] + layout.sides[1] + 5.0
}

/// One draw; `None` when it cannot be closed with sane straights.
fn draw(family: &Family, rng: &mut Rng) -> Option<Layout> {
    let width = (uniform(rng, family.width) * 2.0).round() / 2.0;
    let sides = [uniform(rng, family.sides).round(), uniform(rng, family.sides).round()];
    let min_radius = (width + sides[0] + sides[1] + 5.0) / 2.0;
    // The loop turns once, left (counter-clockwise) or right.
    let turn = if rng.next_f64() < 0.5 { 1.0 } else { -1.0 };
    let corners = 6 + rng.below(9);
    let mut angles = Vec::with_capacity(corners);
    let mut radii = Vec::with_capacity(corners);
    for _ in 0..corners {
        // Hairpins, medium and fast corners, as torcs-data's road tracks have.
        let radius = match rng.next_f64() {
            p if p < family.hairpins_and_medium[0] => uniform(rng, (15.0, 35.0)),
            p if p < family.hairpins_and_medium[1] => uniform(rng, (35.0, 90.0)),
            _ => uniform(rng, (90.0, 300.0)),
        };
        radii.push(radius.max(min_radius).round());
        let sign = if rng.next_f64() < 0.65 { turn } else { -turn };
        angles.push(sign * uniform(rng, (20.0, 150.0)).to_radians());
    }
    // Scale the corners that turn the loop's way so the angles add up to
    // one turn.
    let (with, against): (f64, f64) = angles.iter().fold((0.0, 0.0), |(w, a), &x| if x * turn > 0.0 { (w + x.abs(), a) } else { (w, a + x.abs()) });
    if with == 0.0 {
        return None;
    }
    let scale = (2.0 * PI + against) / with;
    if !(0.4..=2.5).contains(&scale) {
        return None;
    }
    for a in angles.iter_mut().filter(|a| **a * turn > 0.0) {
        *a *= scale;
    }
    if angles.iter().any(|a| a.abs() > PI) {
        return None;
    }
    // Straights: one after each corner (none, for a compound corner or an
    // S, a quarter of the time), the last one the finish straight.
    let mut pieces = vec![Piece::Straight { length: 0.0 }];
    for (i, (&radius, &angle)) in radii.iter().zip(&angles).enumerate() {
        pieces.push(Piece::Arc { radius, angle });
        let length = if i + 1 == corners {
            uniform(rng, (100.0, 400.0))
        } else if rng.next_f64() < 0.25 {
            0.0
        } else {
            uniform(rng, family.straights)
        };
        pieces.push(Piece::Straight { length: length.round() });
    }
    close(&mut pieces)?;
    let lap: f64 = pieces.iter().map(Piece::length).sum();
    if !(1500.0..=6000.0).contains(&lap) {
        return None;
    }
    let hills = match family.relief {
        Relief::Sines => Hills::Sines(sines(family, rng, lap)),
        Relief::Stretches => Hills::Knots(stretches(family, rng, lap)),
    };
    // Banking, into the turn: the outside edge higher (or, off camber,
    // the inside edge).
    let banking = pieces
        .iter()
        .map(|p| match *p {
            Piece::Arc { angle, .. } if family.banked > 0.0 && rng.next_f64() < family.banked => {
                if family.off_camber > 0.0 && rng.next_f64() < family.off_camber {
                    angle.signum() * uniform(rng, family.off_camber_banking)
                } else {
                    -angle.signum() * uniform(rng, family.banking)
                }
            }
            _ => 0.0,
        })
        .collect();
    Some(Layout { width, sides, pieces, hills, banking })
}

/// A draw between `lo` and `hi`, uniform.
fn uniform(rng: &mut Rng, (lo, hi): (f64, f64)) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

/// Sine hills: a third of the courses flat, the rest up to about the
/// family's steepest grade (three sines, each a third of it at most).
fn sines(family: &Family, rng: &mut Rng, lap: f64) -> Vec<(f64, f64, f64)> {
    let mut hills = Vec::new();
    if rng.next_f64() > 1.0 / 3.0 {
        for k in 1..=3 {
            // The first family's sines make 1, 2 and 3 waves a lap.
            let waves = if family.most_waves == 3 { k } else { 1 + rng.below(family.most_waves) };
            let steepest = family.steepest / 3.0;
            let amplitude = uniform(rng, (0.0, steepest * lap / (2.0 * PI * waves as f64)));
            hills.push((amplitude, waves as f64, uniform(rng, (0.0, 2.0 * PI))));
        }
    }
    hills
}

/// Stretch hills (see [`Relief::Stretches`]): the knots where each
/// stretch starts, with the height and slope of the curve there.
fn stretches(family: &Family, rng: &mut Rng, lap: f64) -> Vec<(f64, f64, f64)> {
    let mut starts = vec![0.0];
    loop {
        let next = starts.last().unwrap() + uniform(rng, (30.0, 250.0));
        if next > lap - 30.0 {
            break;
        }
        starts.push(next);
    }
    let ends: Vec<f64> = starts.iter().skip(1).copied().chain([lap]).collect();
    // Each stretch's grade: about level a third of the time, else most of
    // them gentle (the square of a uniform draw) and a few steep.
    let grades: Vec<f64> = starts
        .iter()
        .map(|_| {
            let sign = if rng.next_f64() < 0.5 { 1.0 } else { -1.0 };
            if rng.next_f64() < 1.0 / 3.0 { sign * uniform(rng, (0.0, 0.01)) } else { sign * family.steepest * rng.next_f64().powi(2) }
        })
        .collect();
    // Heights at the knots, then the climb that is left spread evenly over
    // the lap so the ring closes in height.
    let mut z = vec![0.0];
    for (i, g) in grades.iter().enumerate() {
        z.push(z[i] + g * (ends[i] - starts[i]));
    }
    let drift = z.pop().unwrap_or(0.0);
    let z: Vec<f64> = z.iter().zip(&starts).map(|(z, s)| z - drift * s / lap).collect();
    let n = starts.len();
    let grade = |i: usize| (z[(i + 1) % n] - z[i]) / (ends[i] - starts[i]);
    // The slope at a knot: the mean of the grades on either side of it.
    (0..n).map(|i| (starts[i], z[i], (grade((i + n - 1) % n) + grade(i)) / 2.0)).collect()
}

/// Sets the start straight's length (heading +x) and one other straight's
/// so the loop ends where it starts; `None` when no straight is far enough
/// from parallel to the start, or a length would come out too short.
fn close(pieces: &mut [Piece]) -> Option<()> {
    let mut end = [0.0f64, 0.0];
    let mut heading = 0.0f64;
    let mut best: Option<(usize, f64)> = None;
    for (i, piece) in pieces.iter().enumerate() {
        if i > 0 && i + 1 < pieces.len() && matches!(piece, Piece::Straight { .. }) && best.is_none_or(|(_, h)| heading.sin().abs() > h.sin().abs()) {
            best = Some((i, heading));
        }
        let (d, h) = piece.displacement(heading);
        end = [end[0] + d[0], end[1] + d[1]];
        heading = h;
    }
    let (k, h) = best?;
    if h.sin().abs() < 0.3 {
        return None;
    }
    // The straight k already has a length: solve for what it adds.
    // start * (1, 0) + extra * (cos h, sin h) = -end.
    let extra = -end[1] / h.sin();
    let start = -end[0] - extra * h.cos();
    let Piece::Straight { length } = &mut pieces[k] else { return None };
    *length += extra;
    if start < 150.0 || *length < 20.0 {
        return None;
    }
    pieces[0] = Piece::Straight { length: start };
    Some(())
}

/// Whether every two points of the centre line more than half a turn of
/// `clearance` apart along the lap are at least `clearance` apart on the
/// ground (closer than that along the lap, a corner of radius
/// `clearance / 2` or more keeps them apart by itself).
fn keeps_clear(track: &Track, clearance: f64) -> bool {
    const STEP: f64 = 4.0;
    let n = (track.length / STEP) as usize;
    let points: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let pos = track.pos_at(i as f64 * STEP, 0.0);
            track.segments[pos.segment].world(pos.along, 0.0)
        })
        .collect();
    let near = (PI * clearance / STEP).ceil() as usize;
    (0..n).all(|i| {
        (i + near..n).filter(|j| n - j + i >= near).all(|j| {
            let (a, b) = (points[i], points[j]);
            (a[0] - b[0]).hypot(a[1] - b[1]) >= clearance
        })
    })
}

/// The height of the lap's centre line `s` m along, and its slope.
fn height(hills: &Hills, lap: f64, s: f64) -> (f64, f64) {
    match hills {
        Hills::Sines(sines) => sines.iter().fold((0.0, 0.0), |(z, dz), &(a, waves, phase)| {
            let k = 2.0 * PI * waves / lap;
            (z + a * (k * s + phase).sin(), dz + a * k * (k * s + phase).cos())
        }),
        Hills::Knots(knots) => {
            // The cubic (Hermite) between the knots around s.
            let i = knots.partition_point(|k| k.0 <= s).max(1) - 1;
            let (s0, z0, t0) = knots[i];
            let (s1, z1, t1) = knots.get(i + 1).map_or((lap, knots[0].1, knots[0].2), |&k| k);
            let h = s1 - s0;
            let u = ((s - s0) / h).clamp(0.0, 1.0);
            let (u2, u3) = (u * u, u * u * u);
            let z = (2.0 * u3 - 3.0 * u2 + 1.0) * z0 + (u3 - 2.0 * u2 + u) * h * t0 + (-2.0 * u3 + 3.0 * u2) * z1 + (u3 - u2) * h * t1;
            let dz = ((6.0 * u2 - 6.0 * u) * (z0 - z1)) / h + (3.0 * u2 - 4.0 * u + 1.0) * t0 + (3.0 * u2 - 2.0 * u) * t1;
            (z, dz)
        }
    }
}

/// One part of a piece as written to the XML.
struct Cut {
    length: f64,
    /// The piece's turn over this part's: the arc is the piece's divided
    /// by it.
    divisor: f64,
    /// Where the part starts and ends in the piece, as numerator and
    /// denominator of the share of the way (kept apart so the first two
    /// families' XML is what it always was, to the bit).
    from: (f64, f64),
    to: (f64, f64),
}

/// How a piece `length` m long from `start` m along the lap is cut for the
/// XML: in equal parts of at most 100 m (two at least when banked, so the
/// banking can rise to the apex and fall after it), and with knotted hills
/// at every knot too, so that each part's height is one cubic of the curve.
fn cuts(hills: &Hills, start: f64, length: f64, banked: bool) -> Vec<Cut> {
    let parts = (length / 100.0).ceil().max(if banked { 2.0 } else { 1.0 });
    let part = length / parts;
    let Hills::Knots(knots) = hills else {
        return (0..parts as usize).map(|k| Cut { length: part, divisor: parts, from: (k as f64, parts), to: ((k + 1) as f64, parts) }).collect();
    };
    let mut at: Vec<f64> = (0..parts as usize).map(|k| k as f64 * part).collect();
    at.extend(knots.iter().map(|k| k.0 - start).filter(|&o| o > 0.5 && o < length - 0.5));
    at.sort_by(f64::total_cmp);
    at.dedup_by(|a, b| (*a - *b).abs() < 0.5);
    let ends: Vec<f64> = at.iter().skip(1).copied().chain([length]).collect();
    at.iter().zip(&ends).map(|(&a, &b)| Cut { length: b - a, divisor: length / (b - a), from: (a, length), to: (b, length) }).collect()
}

/// Writes a layout as TORCS XML: long pieces split at 100 m so the height
/// profile's splines follow the hills, and banked corners in two at least
/// so their banking rises to the apex and falls after it.
fn write_xml(name: &str, layout: &Layout) -> String {
    let lap: f64 = layout.pieces.iter().map(Piece::length).sum();
    let mut x = String::new();
    let _ = write!(
        x,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<!-- {name}: a road course generated by opgd-torcs's simulator from its name (sim::track::generate). -->
<params name="{name}" type="trackdef" mode="mw">
  <section name="Header">
    <attstr name="name" val="{name}"/>
    <attstr name="category" val="road"/>
    <attnum name="version" val="4"/>
    <attstr name="author" val="opgd-torcs (generated)"/>
  </section>
  <section name="Main Track">
    <attnum name="width" unit="m" val="{width}"/>
    <attstr name="surface" val="asphalt"/>
    <attnum name="profil steps length" unit="m" val="10"/>
    <section name="Left Side"><attnum name="width" unit="m" val="{left}"/><attstr name="surface" val="grass"/></section>
    <section name="Right Side"><attnum name="width" unit="m" val="{right}"/><attstr name="surface" val="grass"/></section>
    <section name="Track Segments">
"#,
        width = layout.width,
        left = layout.sides[0],
        right = layout.sides[1],
    );
    let mut s = 0.0;
    let mut index = 0;
    for (piece, &bank) in layout.pieces.iter().zip(&layout.banking) {
        let length = piece.length();
        if length <= 0.0 {
            continue;
        }
        for cut in cuts(&layout.hills, s, length, bank != 0.0) {
            let part = cut.length;
            let (z0, dz0) = height(&layout.hills, lap, s);
            let (z1, dz1) = height(&layout.hills, lap, s + part);
            let _ = write!(x, "      <section name=\"s{index}\">");
            match *piece {
                Piece::Straight { .. } => {
                    let _ = write!(x, "<attstr name=\"type\" val=\"str\"/><attnum name=\"lg\" unit=\"m\" val=\"{part:.9}\"/>");
                }
                Piece::Arc { radius, angle } => {
                    let kind = if angle > 0.0 { "lft" } else { "rgt" };
                    let arc = (angle.abs() / cut.divisor).to_degrees();
                    let _ = write!(x, "<attstr name=\"type\" val=\"{kind}\"/><attnum name=\"radius\" unit=\"m\" val=\"{radius}\"/><attnum name=\"arc\" unit=\"deg\" val=\"{arc:.9}\"/>");
                }
            }
            if bank != 0.0 {
                let at = |(k, parts): (f64, f64)| (bank * (PI * k / parts).sin()).to_degrees();
                let (start, end) = (at(cut.from), at(cut.to));
                let _ = write!(x, "<attnum name=\"banking start\" unit=\"deg\" val=\"{start:.6}\"/><attnum name=\"banking end\" unit=\"deg\" val=\"{end:.6}\"/>");
            }
            let _ = writeln!(
                x,
                "<attnum name=\"z start\" unit=\"m\" val=\"{z0:.6}\"/><attnum name=\"z end\" unit=\"m\" val=\"{z1:.6}\"/>\
<attnum name=\"profil start tangent\" val=\"{dz0:.6}\"/><attnum name=\"profil end tangent\" val=\"{dz1:.6}\"/></section>"
            );
            s += part;
            index += 1;
        }
    }
    x.push_str(
        r#"    </section>
  </section>
  <section name="Surfaces">
    <section name="asphalt"><attnum name="friction" val="1.2"/><attnum name="rolling resistance" val="0.001"/></section>
    <section name="grass"><attnum name="friction" val="0.4"/><attnum name="rolling resistance" val="0.01"/><attnum name="roughness" val="0.05"/><attnum name="roughness wavelength" val="0.5"/></section>
    <section name="barrier"><attnum name="friction" val="0.0"/><attnum name="dammage" val="10"/></section>
  </section>
</params>
"#,
    );
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_generated_track_closes_and_is_the_same_for_the_same_seed() {
        let xml = |family, seed| course(family, seed).unwrap().0;
        for (family, seed) in FAMILIES.iter().flat_map(|f| (0..20).map(move |seed| (*f, seed))) {
            let (text, track) = course(family, seed).unwrap();
            assert_eq!(text, xml(family, seed), "seed {seed}");
            assert_eq!(track.segments, Track::parse(&text, Path::new("<generated>")).unwrap().segments, "seed {seed}: the track is its XML's");
            assert!((1500.0..=6100.0).contains(&track.length), "seed {seed}: {} m", track.length);
            let last = track.segments.last().unwrap();
            let end = last.world(last.length, 0.0);
            assert!(end[0].hypot(end[1]) < 1e-3, "seed {seed}: ends {end:?} from the start");
            assert!(super::super::wrap_angle(last.heading_at(last.length)).abs() < 1e-6, "seed {seed}");
            let (first, end_z) = (&track.segments[0], (last.z[2] + last.z[3]) / 2.0);
            assert!((end_z - (first.z[0] + first.z[1]) / 2.0).abs() < 1e-6, "seed {seed}: ends {end_z} m high");
        }
        assert_ne!(xml(GEN1, 1), xml(GEN1, 2));
        assert_ne!(xml(GEN1, 1), xml(GEN2, 1));
    }

    #[test]
    fn a_generated_name_stands_for_its_family_and_seed() {
        assert_eq!(family_and_seed("gen-42"), Some((GEN1, 42)));
        assert_eq!(family_and_seed("gen2-7"), Some((GEN2, 7)));
        assert_eq!(family_and_seed("gen3-0"), Some((GEN3, 0)));
        for other in ["gen-", "gen-x", "gen4-1", "g-track-1", "gen2--1"] {
            assert_eq!(family_and_seed(other), None, "{other}");
        }
        assert_eq!(named("gen2-7").unwrap().unwrap().segments, course(GEN2, 7).unwrap().1.segments);
    }

    /// The second family's corners lean into the turn: a right-hander's
    /// left edge is higher, a left-hander's right edge.
    #[test]
    fn the_second_familys_corners_bank_into_the_turn() {
        let (mut banked, mut wrong) = (0, 0);
        for seed in 0..10 {
            let (_, track) = course(GEN2, seed).unwrap();
            for s in &track.segments {
                let (_, bank) = s.slope_at(s.length / 2.0);
                match s.kind {
                    super::super::Kind::Right if bank > 0.005 => banked += 1,
                    super::super::Kind::Left if bank < -0.005 => banked += 1,
                    _ if bank.abs() > 0.005 => wrong += 1,
                    _ => {}
                }
            }
        }
        assert!(banked > 100 && wrong == 0, "{banked} banked sub-segments, {wrong} banked the wrong way");
    }

    /// The third family is drawn to the 14 training tracks' figures
    /// (docs/RESULTS.md section 27): over ten courses, grades with a median
    /// near theirs (1.8 %) and a tenth steeper than 5 %, crests and dips
    /// sharper than 1/250 m, and some corners off camber; and the height is
    /// one smooth curve (height and slope continuous at every knot, the lap's end too).
    #[test]
    fn the_third_familys_hills_are_as_steep_and_sharp_as_the_training_tracks() {
        let (mut grades, mut sharpest, mut off_camber) = (Vec::new(), 0.0f64, 0);
        for seed in 0..10 {
            let (_, track) = course(GEN3, seed).unwrap();
            for s in &track.segments {
                grades.push(s.rise().abs());
                sharpest = sharpest.max(s.z_curvature[0].abs()).max(s.z_curvature[1].abs());
                let (_, bank) = s.slope_at(s.length / 2.0);
                off_camber += usize::from(matches!(s.kind, super::super::Kind::Left if bank > 0.005) || matches!(s.kind, super::super::Kind::Right if bank < -0.005));
            }
        }
        let mut rng = Rng::new(3);
        let layout = std::iter::repeat_with(|| draw(&GEN3, &mut rng)).flatten().next().unwrap();
        let (Hills::Knots(knots), lap) = (&layout.hills, layout.pieces.iter().map(Piece::length).sum::<f64>()) else { panic!("not knotted") };
        for &(at, z, slope) in knots.iter().chain([&(lap, knots[0].1, knots[0].2)]) {
            let (before, after) = (height(&layout.hills, lap, at - 1e-7), height(&layout.hills, lap, (at + 1e-7) % lap));
            for (z_there, slope_there) in [before, after] {
                assert!((z_there - z).abs() < 1e-6 && (slope_there - slope).abs() < 1e-5, "at {at} m: {z_there} m, {slope_there} against {z} m, {slope}");
            }
        }
        grades.sort_by(f64::total_cmp);
        let (median, p90) = (grades[grades.len() / 2], grades[grades.len() * 9 / 10]);
        assert!((0.01..0.03).contains(&median) && p90 > 0.05, "median {median}, 90th percentile {p90}");
        assert!(sharpest > 1.0 / 250.0, "the sharpest crest or dip {sharpest} 1/m");
        assert!(off_camber > 0, "no corner off camber");
    }

    #[test]
    fn a_road_that_comes_back_near_itself_is_refused() {
        // Two ovals: with 12 m corners the straights pass 24 m apart, closer
        // than the road and its grass need (27 m); with 100 m ones, 200 m.
        let oval = |radius: f64| Layout {
            width: 12.0,
            sides: [5.0, 5.0],
            pieces: vec![
                Piece::Straight { length: 400.0 },
                Piece::Arc { radius, angle: PI },
                Piece::Straight { length: 400.0 },
                Piece::Arc { radius, angle: PI },
            ],
            hills: Hills::Sines(Vec::new()),
            banking: vec![0.0; 4],
        };
        let clear = |l: &Layout| keeps_clear(&Track::parse(&write_xml("oval", l), Path::new("<generated>")).unwrap(), clearance(l));
        assert!(!clear(&oval(12.0)));
        assert!(clear(&oval(100.0)));
    }
}
