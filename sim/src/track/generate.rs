//! Generated road courses: `gen-SEED` and `gen2-SEED` name a closed road
//! made from the seed alone, so a student can be taught on as many tracks
//! as it needs beside torcs-data's few (docs/RESULTS.md section 26). Each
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
//! sum of sines of the distance along the lap, periodic, so the ring closes
//! in height too. Everything comes out as TORCS track XML, read by the same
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
}

/// The first family: flat corners, long gentle hills, 3-10 m of grass.
pub const GEN1: Family =
    Family { prefix: "gen-", salt: 0x6765_6e2d_7472_6b73, width: (10.0, 15.0), sides: (3.0, 10.0), steepest: 0.08, most_waves: 3, banked: 0.0, banking: (0.0, 0.0) };

/// The second: more like torcs-data's road tracks where the first family's
/// students left them (docs/RESULTS.md section 26): corners banked up to 7
/// %, hills up to 12 % and shorter, grass as narrow as 1 m, roads from 9 m.
pub const GEN2: Family =
    Family { prefix: "gen2-", salt: 0x6765_6e32_2d74_726b, width: (9.0, 15.0), sides: (1.0, 10.0), steepest: 0.12, most_waves: 8, banked: 0.6, banking: (0.02, 0.07) };

/// Every family, by prefix.
pub const FAMILIES: [Family; 2] = [GEN1, GEN2];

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
    /// Height over the lap: (amplitude m, waves per lap, phase rad).
    hills: Vec<(f64, f64, f64)>,
    /// Each piece's banking at its middle, rad (+: the left edge higher, as
    /// TORCS has it); rising from 0 and falling back over the piece.
    banking: Vec<f64>,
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
        hills: Vec::new(),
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
    let uniform = |rng: &mut Rng, (lo, hi): (f64, f64)| lo + (hi - lo) * rng.next_f64();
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
            p if p < 0.25 => uniform(rng, (15.0, 35.0)),
            p if p < 0.65 => uniform(rng, (35.0, 90.0)),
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
            uniform(rng, (20.0, 350.0))
        };
        pieces.push(Piece::Straight { length: length.round() });
    }
    close(&mut pieces)?;
    let lap: f64 = pieces.iter().map(Piece::length).sum();
    if !(1500.0..=6000.0).contains(&lap) {
        return None;
    }
    // Hills: a third of the courses flat, the rest up to about the
    // family's steepest grade (three sines, each a third of it at most).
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
    // Banking, into the turn: the outside edge higher.
    let banking = pieces
        .iter()
        .map(|p| match *p {
            Piece::Arc { angle, .. } if family.banked > 0.0 && rng.next_f64() < family.banked => -angle.signum() * uniform(rng, family.banking),
            _ => 0.0,
        })
        .collect();
    Some(Layout { width, sides, pieces, hills, banking })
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
fn height(hills: &[(f64, f64, f64)], lap: f64, s: f64) -> (f64, f64) {
    hills.iter().fold((0.0, 0.0), |(z, dz), &(a, waves, phase)| {
        let k = 2.0 * PI * waves / lap;
        (z + a * (k * s + phase).sin(), dz + a * k * (k * s + phase).cos())
    })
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
        let parts = (length / 100.0).ceil().max(if bank == 0.0 { 1.0 } else { 2.0 });
        for part_index in 0..parts as usize {
            let part = length / parts;
            let (z0, dz0) = height(&layout.hills, lap, s);
            let (z1, dz1) = height(&layout.hills, lap, s + part);
            let _ = write!(x, "      <section name=\"s{index}\">");
            match *piece {
                Piece::Straight { .. } => {
                    let _ = write!(x, "<attstr name=\"type\" val=\"str\"/><attnum name=\"lg\" unit=\"m\" val=\"{part:.9}\"/>");
                }
                Piece::Arc { radius, angle } => {
                    let kind = if angle > 0.0 { "lft" } else { "rgt" };
                    let arc = (angle.abs() / parts).to_degrees();
                    let _ = write!(x, "<attstr name=\"type\" val=\"{kind}\"/><attnum name=\"radius\" unit=\"m\" val=\"{radius}\"/><attnum name=\"arc\" unit=\"deg\" val=\"{arc:.9}\"/>");
                }
            }
            if bank != 0.0 {
                let at = |k: usize| (bank * (PI * k as f64 / parts).sin()).to_degrees();
                let (start, end) = (at(part_index), at(part_index + 1));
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
        }
        assert_ne!(xml(GEN1, 1), xml(GEN1, 2));
        assert_ne!(xml(GEN1, 1), xml(GEN2, 1));
    }

    #[test]
    fn a_generated_name_stands_for_its_family_and_seed() {
        assert_eq!(family_and_seed("gen-42"), Some((GEN1, 42)));
        assert_eq!(family_and_seed("gen2-7"), Some((GEN2, 7)));
        for other in ["gen-", "gen-x", "gen3-1", "g-track-1", "gen2--1"] {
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
            hills: Vec::new(),
            banking: vec![0.0; 4],
        };
        let clear = |l: &Layout| keeps_clear(&Track::parse(&write_xml("oval", l), Path::new("<generated>")).unwrap(), clearance(l));
        assert!(!clear(&oval(12.0)));
        assert!(clear(&oval(100.0)));
    }
}
