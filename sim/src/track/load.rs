//! Reading TORCS track XML into sub-segments (the rules of track4.cpp's
//! `CreateSegRing`: widths, profil steps, spirals; elevation and banking are
//! read by TORCS but this simulator's model is flat).

use std::{
    fmt,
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
    /// Loads a track by file path, or by name: the project's bundled tracks
    /// first, then `<torcs data>/tracks/<category>/<name>/<name>.xml`.
    pub fn load(name_or_path: &str) -> Result<Track, TrackError> {
        Track::load_from(name_or_path, &torcs_data_dir())
    }

    /// [`Track::load`] with an explicit TORCS data folder.
    pub fn load_from(name_or_path: &str, torcs_data: &Path) -> Result<Track, TrackError> {
        let as_path = Path::new(name_or_path);
        if name_or_path.ends_with(".xml") || as_path.is_file() {
            return Track::from_file(as_path);
        }
        if let Some((name, text)) = BUNDLED_TRACKS.iter().find(|(n, _)| *n == name_or_path) {
            let path = PathBuf::from(format!("<bundled>/{name}.xml"));
            let params = Params::parse(text, Path::new("."), &path)?;
            return Ok(build(&params)?);
        }
        let mut searched = vec![PathBuf::from("<bundled tracks>")];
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
}

/// Side state carried from segment to segment, as TORCS does.
#[derive(Clone)]
struct SideState {
    width: f64,
    surface: String,
}

fn surface(params: &Params, name: &str) -> Surface {
    let Some(s) = params.root.path("Surfaces").and_then(|s| s.section(name)) else { return Surface::DEFAULT };
    Surface {
        friction: s.num("friction").unwrap_or(Surface::DEFAULT.friction),
        rolling_resistance: s.num("rolling resistance").unwrap_or(Surface::DEFAULT.rolling_resistance),
    }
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
    let width = main.num("width").unwrap_or(15.0);
    if width.is_nan() || width <= 0.0 {
        return Err(params.error("Main Track", "width must be positive"));
    }
    let global_step = main.num("profil steps length").unwrap_or(0.0);
    let mut material = main.str("surface").unwrap_or("asphalt").to_string();
    let side_init = |name: &str| {
        let s = main.section(name);
        SideState {
            width: s.and_then(|s| s.num("width")).unwrap_or(0.0),
            surface: s.and_then(|s| s.str("surface")).unwrap_or("grass").to_string(),
        }
    };
    let mut sides = [side_init("Left Side"), side_init("Right Side")];

    let mut segments: Vec<Segment> = Vec::new();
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
        for (side, name) in sides.iter_mut().zip(["Left Side", "Right Side"]) {
            if let Some(s) = seg.section(name) {
                side.width = s.num("end width").or(s.num("width")).unwrap_or(side.width);
                if let Some(m) = s.str("surface") {
                    side.surface = m.to_string();
                }
            }
        }
        let (length, radius, end_radius, arc) = match kind {
            Kind::Straight => {
                let lg = seg.num("lg").ok_or_else(|| params.error(&at, "straight without `lg`"))?;
                (lg, 0.0, 0.0, 0.0)
            }
            Kind::Left | Kind::Right => {
                let r = seg.num("radius").ok_or_else(|| params.error(&at, "curve without `radius`"))?;
                let re = seg.num("end radius").unwrap_or(r);
                let arc = seg.num("arc").ok_or_else(|| params.error(&at, "curve without `arc`"))?;
                if r <= width / 2.0 || re <= width / 2.0 || arc <= 0.0 || r.is_nan() || re.is_nan() || arc.is_nan() {
                    return Err(params.error(&at, "radius must exceed half the width, arc must be positive"));
                }
                ((r + re) / 2.0 * arc, r, re, arc)
            }
        };
        if length.is_nan() || length <= 0.0 {
            return Err(params.error(&at, "segment length must be positive"));
        }
        let steps = profil_steps(seg, length, global_step);
        let name: Arc<str> = seg.name.as_str().into();
        let main_surface = surface(params, &material);
        let side_values = [
            Side { width: sides[0].width, surface: surface(params, &sides[0].surface) },
            Side { width: sides[1].width, surface: surface(params, &sides[1].surface) },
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
        for _ in 0..steps {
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
                sides: side_values,
            };
            let end = s.world(sub_length, 0.0);
            heading = s.heading_at(sub_length);
            x = end[0];
            y = end[1];
            total += sub_length;
            segments.push(s);
            if kind != Kind::Straight {
                r += dradius;
            }
        }
    }
    if segments.is_empty() {
        return Err(params.error(&format!("Main Track/{list_name}"), "no segments"));
    }
    let header = root.section("Header");
    let name = header.and_then(|h| h.str("name")).unwrap_or(&root.name).to_string();
    let category = header.and_then(|h| h.str("category")).unwrap_or("road").to_string();
    Ok(Track::new(name, category, segments, grid(root)))
}

fn profil_steps(seg: &Section, length: f64, global_step: f64) -> usize {
    if seg.str("profil") == Some("linear") {
        return 1;
    }
    let steps = seg.num("profil steps").unwrap_or(1.0) as i64;
    if steps == 1 {
        let step_length = seg.num("profil steps length").unwrap_or(global_step);
        if step_length > 0.0 {
            return (length / step_length) as usize + 1;
        }
        return 1;
    }
    steps.clamp(1, 10_000) as usize
}

fn grid(root: &Section) -> Grid {
    let d = Grid::default();
    let Some(g) = root.section("Starting Grid") else { return d };
    Grid {
        rows: g.num("rows").map_or(d.rows, |r| (r as usize).max(1)),
        distance_to_start: g.num("distance to start").unwrap_or(d.distance_to_start),
        distance_between_columns: g.num("distance between columns").unwrap_or(d.distance_between_columns),
        offset_within_column: g.num("offset within a column").unwrap_or(d.offset_within_column),
        pole_side: if g.str("pole position side") == Some("right") { -1.0 } else { 1.0 },
    }
}
