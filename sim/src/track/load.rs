//! Reading TORCS track XML into sub-segments (the rules of track4.cpp's
//! `CreateSegRing`: widths, profil steps, spirals, and the road's heights:
//! elevation, banking and their spline profiles).

use std::{
    fmt,
    ops::RangeInclusive,
    path::{Path, PathBuf},
    sync::Arc,
};

use super::{Grid, Kind, Segment, Side, Surface, Track};
use crate::params::{Params, ParamsError, Section};

/// Why a track could not be loaded.
#[derive(Debug)]
pub enum TrackError {
    /// The file could not be read or parsed.
    Params(ParamsError),
    /// No track of that name under the data folder.
    NotFound {
        /// The name asked for.
        name: String,
        /// Folders searched.
        searched: Vec<PathBuf>,
    },
}

impl fmt::Display for TrackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrackError::Params(e) => e.fmt(f),
            TrackError::NotFound { name, searched } => {
                write!(f, "no track `{name}` in ")?;
                let dirs: Vec<String> = searched.iter().map(|p| p.display().to_string()).collect();
                write!(f, "{} (install torcs-data, set --torcs-data, or give a path to an XML file)", dirs.join(", "))
            }
        }
    }
}

impl std::error::Error for TrackError {}

impl From<ParamsError> for TrackError {
    fn from(e: ParamsError) -> Self {
        TrackError::Params(e)
    }
}

/// Where Debian's torcs-data puts the tracks; `TORCS_DATA` overrides it.
pub fn torcs_data_dir() -> PathBuf {
    std::env::var_os("TORCS_DATA").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("/usr/share/games/torcs"))
}

/// The project's own tracks (`sim/tracks/NAME.xml`), built into the binary
/// so the default needs neither TORCS nor the source tree.
pub const BUNDLED_TRACKS: &[(&str, &str)] = &[
    ("opgd-speedway", include_str!("../../tracks/opgd-speedway.xml")),
    ("opgd-oval", include_str!("../../tracks/opgd-oval.xml")),
];

impl Track {
    /// Loads a track by file path, or by name: a generated course
    /// (`gen-SEED`, `gen2-SEED`, `gen3-SEED`: [`super::generate`]), the project's bundled tracks, then
    /// `<torcs data>/tracks/<category>/<name>/<name>.xml`.
    pub fn load(name_or_path: &str) -> Result<Track, TrackError> {
        Track::load_from(name_or_path, &torcs_data_dir())
    }

    /// [`Track::load`] with an explicit TORCS data folder.
    pub fn load_from(name_or_path: &str, torcs_data: &Path) -> Result<Track, TrackError> {
        let as_path = Path::new(name_or_path);
        if name_or_path.ends_with(".xml") || as_path.is_file() {
            return Track::from_file(as_path);
        }
        if let Some(track) = super::generate::named(name_or_path) {
            return track;
        }
        if let Some((name, text)) = BUNDLED_TRACKS.iter().find(|(n, _)| *n == name_or_path) {
            return Track::parse(text, Path::new(&format!("<bundled>/{name}.xml")));
        }
        let mut searched = vec![PathBuf::from("<bundled tracks>"), PathBuf::from("<generated tracks: gen-SEED, gen2-SEED, gen3-SEED>")];
        for category in ["road", "oval", "dirt"] {
            let dir = torcs_data.join("tracks").join(category);
            let file = dir.join(name_or_path).join(format!("{name_or_path}.xml"));
            if file.is_file() {
                return Track::from_file(&file);
            }
            searched.push(dir);
        }
        Err(TrackError::NotFound { name: name_or_path.into(), searched })
    }

    /// Every track XML under `<torcs data>/tracks`, sorted.
    pub fn all_in(torcs_data: &Path) -> Vec<PathBuf> {
        let mut files = Vec::new();
        for category in ["road", "oval", "dirt"] {
            let Ok(entries) = std::fs::read_dir(torcs_data.join("tracks").join(category)) else { continue };
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                let file = e.path().join(format!("{name}.xml"));
                if file.is_file() {
                    files.push(file);
                }
            }
        }
        files.sort();
        files
    }

    /// Loads one track XML file.
    pub fn from_file(path: &Path) -> Result<Track, TrackError> {
        let params = Params::read(path)?;
        Ok(build(&params)?)
    }

    /// A track from XML text; `path` names it in errors and places its
    /// `SYSTEM` entities.
    pub fn parse(text: &str, path: &Path) -> Result<Track, TrackError> {
        let params = Params::parse(text, path.parent().unwrap_or(Path::new(".")), path)?;
        Ok(build(&params)?)
    }
}

/// A strip's settings as TORCS carries them from segment to segment
/// (track4.cpp): a segment that names none keeps the last one's.
#[derive(Clone)]
struct SideState {
    /// Width at the segment's start and end, m (a side may taper; a border
    /// keeps one width).
    start_width: f64,
    end_width: f64,
    surface: String,
}

// What a track's numbers may be (SI). Real tracks lie far inside these
// (torcs-data 1.3.7: widths 10-30 m, radii 10-3550 m, straights up to
// 550 m, arcs up to 180 degrees); outside them the geometry is meaningless
// and, for huge or tiny values, its tables would not fit in memory.
const TRACK_WIDTH: RangeInclusive<f64> = 1.0..=200.0;
const SIDE_WIDTH: RangeInclusive<f64> = 0.0..=1000.0;
const SEGMENT_LENGTH: RangeInclusive<f64> = 0.01..=100_000.0;
const RADIUS: RangeInclusive<f64> = 0.01..=100_000.0;
const ARC: RangeInclusive<f64> = 1e-6..=2.0 * std::f64::consts::PI;
const STEP_LENGTH: RangeInclusive<f64> = 0.0..=100_000.0;
const MAX_STEPS: usize = 10_000;
const GRIP: RangeInclusive<f64> = 0.0..=10.0;
/// Bump heights and wavelengths, m (torcs-data: up to 0.05 and 0.2..4).
const ROUGHNESS: RangeInclusive<f64> = 0.0..=1.0;
const WAVELENGTH: RangeInclusive<f64> = 0.01..=1000.0;
const REBOUND: RangeInclusive<f64> = 0.0..=1.0;
const DAMAGE: RangeInclusive<f64> = 0.0..=1000.0;
const GRID_DISTANCE: RangeInclusive<f64> = -10_000.0..=10_000.0;
/// Longest lap, m: the O(1) lookup keeps an entry per metre.
const MAX_LAP: f64 = 100_000.0;
/// How far the end of the last segment may be from the start line, m:
/// TORCS's own tracks close within centimetres.
pub const MAX_RING_GAP: f64 = 1.0;

fn surface(params: &Params, name: &str) -> Result<Surface, ParamsError> {
    let Some(s) = params.root.path("Surfaces").and_then(|s| s.section(name)) else { return Ok(Surface::DEFAULT) };
    let at = format!("Surfaces/{name}");
    Ok(Surface {
        friction: params.num_in(s, &at, "friction", GRIP)?.unwrap_or(Surface::DEFAULT.friction),
        rebound: params.num_in(s, &at, "rebound", REBOUND)?.unwrap_or(Surface::DEFAULT.rebound),
        damage: params.num_in(s, &at, "dammage", DAMAGE)?.unwrap_or(Surface::DEFAULT.damage),
        rolling_resistance: params.num_in(s, &at, "rolling resistance", GRIP)?.unwrap_or(Surface::DEFAULT.rolling_resistance),
        roughness: params.num_in(s, &at, "roughness", ROUGHNESS)?.map_or(Surface::DEFAULT.roughness, |r| r / 2.0),
        roughness_wavenumber: params
            .num_in(s, &at, "roughness wavelength", WAVELENGTH)?
            .map_or(Surface::DEFAULT.roughness_wavenumber, |l| 2.0 * std::f64::consts::PI / l),
    })
}

fn build(params: &Params) -> Result<Track, ParamsError> {
    let root = &params.root;
    let main = root.section("Main Track").ok_or_else(|| params.error("Main Track", "missing"))?;
    // Version 4 files say `Track Segments`; version 3 ones `segments`.
    let list_name = ["Track Segments", "Segments", "segments"]
        .into_iter()
        .find(|n| main.section(n).is_some())
        .ok_or_else(|| params.error("Main Track", "no `Track Segments` section"))?;
    let list = main.section(list_name).ok_or_else(|| params.error("Main Track", "no segments"))?;
    let width = params.num_in(main, "Main Track", "width", TRACK_WIDTH)?.unwrap_or(15.0);
    let global_step = params.num_in(main, "Main Track", "profil steps length", STEP_LENGTH)?.unwrap_or(0.0);
    let mut material = main.str("surface").unwrap_or("asphalt").to_string();
    let side_init = |name: &str| -> Result<SideState, ParamsError> {
        let s = main.section(name);
        let width = match s {
            Some(s) => params.num_in(s, &format!("Main Track/{name}"), "width", SIDE_WIDTH)?,
            None => None,
        };
        let width = width.unwrap_or(0.0);
        Ok(SideState {
            start_width: width,
            end_width: width,
            surface: s.and_then(|s| s.str("surface")).unwrap_or("grass").to_string(),
        })
    };
    // Outward from the main track's edge: the border (a kerb, a strip of
    // grass), then the side, then the barrier.
    let mut borders = [side_init("Left Border")?, side_init("Right Border")?];
    let mut sides = [side_init("Left Side")?, side_init("Right Side")?];
    let barrier_init = |name: &str| main.section(name).and_then(|s| s.str("surface")).unwrap_or("barrier").to_string();
    let mut barriers = [barrier_init("Left Barrier"), barrier_init("Right Barrier")];

    let mut segments: Vec<Segment> = Vec::new();
    let mut heights = Heights::default();
    let (mut x, mut y, mut heading) = (0.0f64, 0.0f64, 0.0f64);
    let mut total = 0.0;
    for seg in &list.sections {
        let at = format!("Main Track/{list_name}/{}", seg.name);
        let Some(kind) = seg.str("type") else { continue };
        let kind = match kind {
            "str" => Kind::Straight,
            "lft" => Kind::Left,
            "rgt" => Kind::Right,
            other => return Err(params.error(&at, format!("unknown segment type `{other}`"))),
        };
        material = seg.str("surface").unwrap_or(&material).to_string();
        // A side tapers from its start width (the last end width unless
        // given) to its end width (its width unless given).
        for (side, name) in sides.iter_mut().zip(["Left Side", "Right Side"]) {
            side.start_width = side.end_width;
            if let Some(s) = seg.section(name) {
                let at = format!("{at}/{name}");
                let start = params.num_in(s, &at, "start width", SIDE_WIDTH)?.unwrap_or(side.end_width);
                let width = params.num_in(s, &at, "width", SIDE_WIDTH)?.unwrap_or(start);
                side.start_width = start;
                side.end_width = params.num_in(s, &at, "end width", SIDE_WIDTH)?.unwrap_or(width);
                if let Some(m) = s.str("surface") {
                    side.surface = m.to_string();
                }
            }
        }
        for (barrier, name) in barriers.iter_mut().zip(["Left Barrier", "Right Barrier"]) {
            if let Some(m) = seg.section(name).and_then(|s| s.str("surface")) {
                *barrier = m.to_string();
            }
        }
        for (border, name) in borders.iter_mut().zip(["Left Border", "Right Border"]) {
            if let Some(s) = seg.section(name) {
                let at = format!("{at}/{name}");
                let width = params.num_in(s, &at, "width", SIDE_WIDTH)?.unwrap_or(border.end_width);
                (border.start_width, border.end_width) = (width, width);
                if let Some(m) = s.str("surface") {
                    border.surface = m.to_string();
                }
            }
        }
        let (length, radius, end_radius, arc) = match kind {
            Kind::Straight => {
                let lg = params.num_in(seg, &at, "lg", SEGMENT_LENGTH)?;
                (lg.ok_or_else(|| params.error(&at, "straight without `lg`"))?, 0.0, 0.0, 0.0)
            }
            Kind::Left | Kind::Right => {
                let r = params.num_in(seg, &at, "radius", RADIUS)?;
                let r = r.ok_or_else(|| params.error(&at, "curve without `radius`"))?;
                let re = params.num_in(seg, &at, "end radius", RADIUS)?.unwrap_or(r);
                let arc = params.num_in(seg, &at, "arc", ARC)?;
                let arc = arc.ok_or_else(|| params.error(&at, "curve without `arc`"))?;
                if r <= width / 2.0 || re <= width / 2.0 {
                    return Err(params.error(&at, format!("`radius` must exceed half the width ({} m)", width / 2.0)));
                }
                ((r + re) / 2.0 * arc, r, re, arc)
            }
        };
        if !SEGMENT_LENGTH.contains(&length) {
            return Err(params.error(&at, format!("its length, {length} m, is outside {SEGMENT_LENGTH:?}")));
        }
        let steps = profil_steps(params, seg, &at, length, global_step)?;
        let profile = heights.segment(params, seg, &at, length, width)?;
        let name: Arc<str> = seg.name.as_str().into();
        let main_surface = surface(params, &material)?;
        let side_surfaces = [surface(params, &sides[0].surface)?, surface(params, &sides[1].surface)?];
        let barrier_surfaces = [surface(params, &barriers[0])?, surface(params, &barriers[1])?];
        let border_values = [
            Side { width: borders[0].end_width, surface: surface(params, &borders[0].surface)? },
            Side { width: borders[1].end_width, surface: surface(params, &borders[1].surface)? },
        ];
        // Sub-segment lengths and radii (track4.cpp: a spiral keeps the
        // length per step and steps the radius so the arcs add up).
        let mut cur_length = length / steps as f64;
        let mut dradius = 0.0;
        if kind != Kind::Straight && end_radius != radius {
            dradius = (end_radius - radius) / steps as f64;
            if steps != 1 {
                dradius = (end_radius - radius) / (steps - 1) as f64;
                let mut angle = 0.0;
                let mut r = radius;
                for _ in 0..steps {
                    angle += cur_length / r;
                    r += dradius;
                }
                cur_length *= arc / angle;
            }
        }
        let mut r = radius;
        let mut z_start = [profile.z[0], profile.z[1]];
        for step in 0..steps {
            let z_end = profile.at((step + 1) as f64 / steps as f64);
            let sub_arc = match kind {
                Kind::Straight => 0.0,
                _ if dradius != 0.0 => cur_length / r,
                _ => arc / steps as f64,
            };
            let sub_length = if kind == Kind::Straight { cur_length } else { sub_arc * r };
            let n = [-heading.sin(), heading.cos()];
            let center = match kind {
                Kind::Straight => [0.0, 0.0],
                Kind::Left => [x + r * n[0], y + r * n[1]],
                Kind::Right => [x - r * n[0], y - r * n[1]],
            };
            let s = Segment {
                index: segments.len(),
                name: name.clone(),
                kind,
                start_dist: total,
                length: sub_length,
                width,
                start: [x, y],
                heading,
                radius: r,
                arc: sub_arc,
                center,
                surface: main_surface,
                borders: border_values,
                barriers: barrier_surfaces,
                // Each sub-segment's side as wide as the taper is at its middle.
                sides: [0, 1].map(|i| {
                    let taper = (step as f64 + 0.5) / steps as f64;
                    let width = sides[i].start_width + (sides[i].end_width - sides[i].start_width) * taper;
                    Side { width, surface: side_surfaces[i] }
                }),
                z: [z_start[0], z_start[1], z_end[0], z_end[1]],
                z_curvature: [0.0; 2],
            };
            z_start = z_end;
            let end = s.world(sub_length, 0.0);
            heading = s.heading_at(sub_length);
            x = end[0];
            y = end[1];
            total += sub_length;
            if total > MAX_LAP {
                return Err(params.error(&at, format!("the lap is longer than {MAX_LAP} m here")));
            }
            segments.push(s);
            if kind != Kind::Straight {
                r += dradius;
            }
        }
    }
    let list_at = format!("Main Track/{list_name}");
    if segments.is_empty() {
        return Err(params.error(&list_at, "no segments"));
    }
    // A ring: the last segment ends where the first begins.
    let gap = (x - segments[0].start[0]).hypot(y - segments[0].start[1]);
    if gap.is_nan() || gap > MAX_RING_GAP {
        return Err(params.error(&list_at, format!("the segments do not close: the last ends {gap:.1} m from the start line")));
    }
    let header = root.section("Header");
    let name = header.and_then(|h| h.str("name")).unwrap_or(&root.name).to_string();
    let category = header.and_then(|h| h.str("category")).unwrap_or("road").to_string();
    Ok(Track::new(name, category, segments, grid(params)?))
}

/// Heights carried from segment to segment (track4.cpp): each starts where
/// the last ended, at its left and right edges, with the last's end tangents.
#[derive(Clone, Copy, Debug, Default)]
struct Heights {
    /// End heights of the last segment: left, right, m.
    end: [f64; 2],
    /// Its end tangents (slopes): left, right.
    end_tangent: [f64; 2],
    /// A `grade` once given holds for the segments after it.
    grade: Option<f64>,
}

/// One XML segment's profile: corner heights and the tangents of its
/// cubic (Hermite) spline along each edge.
struct Profile {
    /// Start left, start right, end left, end right, m.
    z: [f64; 4],
    /// Tangents times the length: start left, start right, end left, end right.
    tangent: [f64; 4],
}

impl Profile {
    /// Left and right heights at the fraction `t` of the segment.
    fn at(&self, t: f64) -> [f64; 2] {
        let (t2, t3) = (t * t, t * t * t);
        let (h00, h01, h10, h11) = (2.0 * t3 - 3.0 * t2 + 1.0, -2.0 * t3 + 3.0 * t2, t3 - 2.0 * t2 + t, t3 - t2);
        let side = |i: usize| h00 * self.z[i] + h01 * self.z[i + 2] + h10 * self.tangent[i] + h11 * self.tangent[i + 2];
        [side(0), side(1)]
    }
}

const HEIGHT: RangeInclusive<f64> = -10_000.0..=10_000.0;
const TANGENT: RangeInclusive<f64> = -100.0..=100.0;
const BANKING: RangeInclusive<f64> = -1.5..=1.5;

impl Heights {
    /// The profile of the segment `seg` of `length` m on a track `width` m wide.
    fn segment(&mut self, params: &Params, seg: &Section, at: &str, length: f64, width: f64) -> Result<Profile, ParamsError> {
        let num = |name: &str, range: RangeInclusive<f64>| params.num_in(seg, at, name, range);
        let [mut sl, mut sr] = self.end;
        sl = num("z start left", HEIGHT)?.unwrap_or(sl);
        sr = num("z start right", HEIGHT)?.unwrap_or(sr);
        let mut el = num("z end left", HEIGHT)?.unwrap_or(self.end[0]);
        let mut er = num("z end right", HEIGHT)?.unwrap_or(self.end[1]);
        self.grade = num("grade", TANGENT)?.or(self.grade);
        if let Some(z) = num("z start", HEIGHT)? {
            (sl, sr) = (z, z);
        }
        let zs = (sl + sr) / 2.0;
        let ze = match (num("z end", HEIGHT)?, self.grade) {
            (Some(z), _) => {
                (el, er) = (z, z);
                z
            }
            (None, Some(grade)) => zs + length * grade,
            (None, None) => (el + er) / 2.0,
        };
        let bank_start = num("banking start", BANKING)?.unwrap_or((sl - sr).atan2(width));
        let bank_end = num("banking end", BANKING)?.unwrap_or((el - er).atan2(width));
        let (ds, de) = (bank_start.tan() * width / 2.0, bank_end.tan() * width / 2.0);
        let z = [zs + ds, zs - ds, ze + de, ze - de];
        let [mut tsl, mut tsr] = self.end_tangent;
        let [mut tel, mut ter] = self.end_tangent;
        if seg.str("profil") == Some("linear") {
            (tsl, tel) = ((z[2] - z[0]) / length, (z[2] - z[0]) / length);
            (tsr, ter) = ((z[3] - z[1]) / length, (z[3] - z[1]) / length);
        } else {
            tsl = num("profil start tangent left", TANGENT)?.unwrap_or(tsl);
            tel = num("profil end tangent left", TANGENT)?.unwrap_or(tel);
            tsr = num("profil start tangent right", TANGENT)?.unwrap_or(tsr);
            ter = num("profil end tangent right", TANGENT)?.unwrap_or(ter);
            if let Some(t) = num("profil start tangent", TANGENT)? {
                (tsl, tsr) = (t, t);
            }
            if let Some(t) = num("profil end tangent", TANGENT)? {
                (tel, ter) = (t, t);
            }
        }
        self.end = [z[2], z[3]];
        self.end_tangent = [tel, ter];
        Ok(Profile { z, tangent: [tsl * length, tsr * length, tel * length, ter * length] })
    }
}

fn profil_steps(params: &Params, seg: &Section, at: &str, length: f64, global_step: f64) -> Result<usize, ParamsError> {
    if seg.str("profil") == Some("linear") {
        return Ok(1);
    }
    let steps = params.num_in(seg, at, "profil steps", 0.0..=MAX_STEPS as f64)?.unwrap_or(1.0) as usize;
    if steps == 1 {
        let step_length = params.num_in(seg, at, "profil steps length", STEP_LENGTH)?.unwrap_or(global_step);
        if step_length > 0.0 {
            return Ok(((length / step_length) as usize + 1).min(MAX_STEPS));
        }
        return Ok(1);
    }
    Ok(steps.clamp(1, MAX_STEPS))
}

fn grid(params: &Params) -> Result<Grid, ParamsError> {
    let d = Grid::default();
    let Some(g) = params.root.section("Starting Grid") else { return Ok(d) };
    let at = "Starting Grid";
    let distance = |name: &str, default: f64| Ok::<_, ParamsError>(params.num_in(g, at, name, GRID_DISTANCE)?.unwrap_or(default));
    Ok(Grid {
        rows: params.num_in(g, at, "rows", 1.0..=100.0)?.map_or(d.rows, |r| r as usize),
        distance_to_start: distance("distance to start", d.distance_to_start)?,
        distance_between_columns: distance("distance between columns", d.distance_between_columns)?,
        offset_within_column: distance("offset within a column", d.offset_within_column)?,
        pole_side: if g.str("pole position side") == Some("right") { -1.0 } else { 1.0 },
    })
}
