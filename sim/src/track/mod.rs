//! Track geometry: TORCS's sub-segments as exact lines and circular arcs.
//!
//! A track is a ring of segments laid end to end from the origin, heading
//! +x with +y to the left, as TORCS's `CreateSegRing` (track4.cpp) lays them.
//! Each XML segment is split into `profil steps` sub-segments (or
//! `length / profil steps length + 1`); a spiral (`end radius`) steps its
//! radius from sub-segment to sub-segment. The SCR sensors are defined on
//! these sub-segments, so the simulator keeps them too.
//!
//! Coordinates along the track: `dist` from the start line along the centre
//! line, `to_middle` from the centre line, positive to the left (SCR's
//! `trackPos = to_middle / (width / 2)`).

pub mod generate;
mod load;
mod raycast;

pub use load::{torcs_data_dir, TrackError, BUNDLED_TRACKS, MAX_RING_GAP};

use std::f64::consts::PI;

/// The shape of a segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A straight line.
    Straight,
    /// An arc turning left (counter-clockwise).
    Left,
    /// An arc turning right.
    Right,
}

/// Grip and texture of a surface (TORCS `friction`, `rolling resistance`,
/// `roughness`, `roughness wavelength`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Tyre friction multiplier (asphalt 1.2, grass 0.4).
    pub friction: f64,
    /// Rolling resistance coefficient.
    pub rolling_resistance: f64,
    /// Amplitude of the road's bumps, m: half the XML `roughness`
    /// (track4.cpp). The height is `roughness * sin(k * to_right) * sin(k *
    /// along)` (rttrack.cpp RtTrackHeightL).
    pub roughness: f64,
    /// Their wavenumber `k`, rad/m: 2 pi over the `roughness wavelength`.
    pub roughness_wavenumber: f64,
    /// As a barrier (where `friction` is the share of a corner's speed into
    /// it that the barrier takes and turns into a spin; torcs-data's
    /// barriers 0-1): the share of that speed it takes back (`rebound`).
    pub rebound: f64,
    /// As a barrier: the damage scale of a hit (`dammage`).
    pub damage: f64,
}

impl Surface {
    /// TORCS's defaults for a surface with no values (track4.cpp).
    pub const DEFAULT: Surface = Surface {
        friction: 0.8,
        rolling_resistance: 0.001,
        roughness: 0.0,
        roughness_wavenumber: 2.0 * std::f64::consts::PI,
        rebound: 0.5,
        damage: 10.0,
    };

    /// The height of its bumps at `to_right` m from the strip's right edge
    /// and `along` m from the segment's start.
    pub fn bump(&self, to_right: f64, along: f64) -> f64 {
        let k = self.roughness_wavenumber;
        self.roughness * (k * to_right).sin() * (k * along).sin()
    }
}

/// A strip beside the main track: its border (next to the edge: a kerb, a
/// strip of grass) or, beyond that, its side out to the barrier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Side {
    /// Width, m (0 when there is none: the barrier is at the track edge).
    pub width: f64,
    /// Its surface.
    pub surface: Surface,
}

/// One sub-segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Index in the ring.
    pub index: usize,
    /// The XML segment it comes from.
    pub name: std::sync::Arc<str>,
    /// Line or arc.
    pub kind: Kind,
    /// Distance of its start from the start line, m.
    pub start_dist: f64,
    /// Centre-line length, m.
    pub length: f64,
    /// Main track width, m.
    pub width: f64,
    /// Centre line at the start, world m.
    pub start: [f64; 2],
    /// Heading at the start, rad (0 = +x).
    pub heading: f64,
    /// Centre-line radius, m (arcs only).
    pub radius: f64,
    /// Angle turned, rad (arcs only).
    pub arc: f64,
    /// Centre of the arc, world m (arcs only).
    pub center: [f64; 2],
    /// Main track surface.
    pub surface: Surface,
    /// Its borders, next to its edges: left, right (width 0: none).
    pub borders: [Side; 2],
    /// Its sides, beyond the borders out to the barriers: left, right.
    pub sides: [Side; 2],
    /// The barriers' surfaces: left, right.
    pub barriers: [Surface; 2],
    /// Road heights at its corners, m: start left, start right, end left,
    /// end right (track4.cpp's `vertex[..].z`; a flat track is all 0).
    pub z: [f64; 4],
    /// The centre line's vertical curvature d²z/ds² in the segment's first
    /// and second half, 1/m: negative over a crest, positive in a dip (the
    /// grade taken as changing linearly from each sub-segment's middle to
    /// the next one's; set by the ring, [`Track::new`]).
    pub z_curvature: [f64; 2],
}

/// A point in track coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPos {
    /// Sub-segment index.
    pub segment: usize,
    /// Distance along the segment's centre line from its start, m.
    pub along: f64,
    /// Offset from the centre line, m, + left.
    pub to_middle: f64,
}

/// Where the start grid puts cars (TORCS `Starting Grid`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Cars side by side in a row.
    pub rows: usize,
    /// Distance of the first car behind the start line, m.
    pub distance_to_start: f64,
    /// Distance between rows, m.
    pub distance_between_columns: f64,
    /// Stagger within a row, m.
    pub offset_within_column: f64,
    /// Pole on the left (+1) or the right (-1).
    pub pole_side: f64,
}

impl Default for Grid {
    /// What TORCS's practice and quick race use (config/raceman): the real
    /// capture starts 25 m behind the line, 1/3 of the width left of centre.
    fn default() -> Self {
        Grid { rows: 2, distance_to_start: 25.0, distance_between_columns: 20.0, offset_within_column: 10.0, pole_side: 1.0 }
    }
}

/// A loaded track.
#[derive(Clone, Debug)]
pub struct Track {
    /// Display name (`Header/name`).
    pub name: String,
    /// Category: road, oval, dirt.
    pub category: String,
    /// Centre-line length of a lap, m.
    pub length: f64,
    /// Sub-segments, in driving order.
    pub segments: Vec<Segment>,
    /// Start grid.
    pub grid: Grid,
    /// Sub-segment at each metre of `dist`, so lookups are O(1).
    by_metre: Vec<u32>,
    /// Runs of sub-segments on the same line or circle, merged: the edges a
    /// ray can hit are the same, and a 200 m beam then crosses a handful of
    /// segments instead of dozens.
    pub(crate) merged: Vec<Segment>,
    /// For each sub-segment, its merged segment.
    pub(crate) merged_of: Vec<u32>,
}

/// Wraps an angle to [-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a < -PI {
        a += 2.0 * PI;
    }
    a
}

impl Segment {
    /// The road's slope `along` metres in: (grade, banking), rad. Grade is
    /// positive uphill; banking positive when the left edge is higher
    /// (TORCS's sign). The road is a plane across its width and changes
    /// linearly along the sub-segment, as TORCS's are.
    pub fn slope_at(&self, along: f64) -> (f64, f64) {
        let [sl, sr, el, er] = self.z;
        let f = (along / self.length).clamp(0.0, 1.0);
        let (left, right) = (sl + f * (el - sl), sr + f * (er - sr));
        let grade = ((el + er) - (sl + sr)) / 2.0 / self.length;
        (grade.atan(), (left - right).atan2(self.width))
    }

    /// The centre line's rise per metre (tan of the grade).
    pub fn rise(&self) -> f64 {
        ((self.z[2] + self.z[3]) - (self.z[0] + self.z[1])) / 2.0 / self.length
    }

    /// The road's height gradient `along` metres in, world frame (dz/dx,
    /// dz/dy): a car's vertical speed is its velocity dotted with it.
    pub fn height_gradient_at(&self, along: f64) -> [f64; 2] {
        let (grade, bank) = self.slope_at(along);
        let h = self.heading_at(along);
        let (rise, left_rise) = (grade.tan(), bank.tan());
        [rise * h.cos() - left_rise * h.sin(), rise * h.sin() + left_rise * h.cos()]
    }

    /// [`Segment::z_curvature`] `along` metres in.
    pub fn z_curvature_at(&self, along: f64) -> f64 {
        self.z_curvature[usize::from(along > self.length / 2.0)]
    }

    fn left_normal(heading: f64) -> [f64; 2] {
        [-heading.sin(), heading.cos()]
    }

    /// Heading of the centre line `along` metres in.
    pub fn heading_at(&self, along: f64) -> f64 {
        match self.kind {
            Kind::Straight => self.heading,
            Kind::Left => self.heading + along / self.radius,
            Kind::Right => self.heading - along / self.radius,
        }
    }

    /// World position of a track position on this segment.
    pub fn world(&self, along: f64, to_middle: f64) -> [f64; 2] {
        match self.kind {
            Kind::Straight => {
                let n = Self::left_normal(self.heading);
                let (c, s) = (self.heading.cos(), self.heading.sin());
                [self.start[0] + along * c + to_middle * n[0], self.start[1] + along * s + to_middle * n[1]]
            }
            Kind::Left => {
                let h = self.heading_at(along);
                let r = self.radius - to_middle;
                [self.center[0] + r * h.sin(), self.center[1] - r * h.cos()]
            }
            Kind::Right => {
                let h = self.heading_at(along);
                let r = self.radius + to_middle;
                [self.center[0] - r * h.sin(), self.center[1] + r * h.cos()]
            }
        }
    }

    /// Local coordinates (along, to_middle) of a world point, relative to this
    /// segment (along may fall outside 0..length).
    pub fn local(&self, p: [f64; 2]) -> (f64, f64) {
        match self.kind {
            Kind::Straight => {
                let d = [p[0] - self.start[0], p[1] - self.start[1]];
                let n = Self::left_normal(self.heading);
                (d[0] * self.heading.cos() + d[1] * self.heading.sin(), d[0] * n[0] + d[1] * n[1])
            }
            Kind::Left => {
                let v = [p[0] - self.center[0], p[1] - self.center[1]];
                let r = v[0].hypot(v[1]);
                let h = v[0].atan2(-v[1]);
                (wrap_angle(h - self.heading) * self.radius, self.radius - r)
            }
            Kind::Right => {
                let v = [p[0] - self.center[0], p[1] - self.center[1]];
                let r = v[0].hypot(v[1]);
                let h = (-v[0]).atan2(v[1]);
                (wrap_angle(self.heading - h) * self.radius, r - self.radius)
            }
        }
    }
}

/// Merges consecutive sub-segments that lie on one line or one circle.
fn merge_runs(segments: &[Segment]) -> (Vec<Segment>, Vec<u32>) {
    let same = |a: &Segment, b: &Segment| {
        a.kind == b.kind
            && a.width == b.width
            && match a.kind {
                Kind::Straight => (wrap_angle(a.heading - b.heading)).abs() < 1e-12,
                Kind::Left | Kind::Right => {
                    (a.radius - b.radius).abs() < 1e-9
                        && (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]) < 1e-6
                }
            }
    };
    let mut merged: Vec<Segment> = Vec::new();
    let mut merged_of = Vec::with_capacity(segments.len());
    for seg in segments {
        match merged.last_mut() {
            Some(run) if same(run, seg) && run.arc + seg.arc < 2.0 * PI - 1e-6 => {
                run.length += seg.length;
                run.arc += seg.arc;
            }
            _ => {
                let mut run = seg.clone();
                run.index = merged.len();
                merged.push(run);
            }
        }
        merged_of.push((merged.len() - 1) as u32);
    }
    // The ring's last run may continue its first (a lap starting mid-run):
    // keep them apart; a ray walks across the seam like any other boundary.
    (merged, merged_of)
}

impl Track {
    /// Builds the ring's lookup tables; `segments` must be laid end to end.
    pub(crate) fn new(name: String, category: String, mut segments: Vec<Segment>, grid: Grid) -> Track {
        let length: f64 = segments.iter().map(|s| s.length).sum();
        let metres = length.ceil() as usize + 1;
        let mut by_metre = Vec::with_capacity(metres);
        let mut seg = 0;
        for m in 0..metres {
            let d = m as f64;
            while seg + 1 < segments.len() && segments[seg + 1].start_dist <= d {
                seg += 1;
            }
            by_metre.push(seg as u32);
        }
        // Each half of a sub-segment curves by the change of the rise to
        // its neighbour's over the distance between their middles.
        let n = segments.len();
        let curvature: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let (prev, this, next) = (&segments[(i + n - 1) % n], &segments[i], &segments[(i + 1) % n]);
                let towards = |other: &Segment| (other.rise() - this.rise()) / ((other.length + this.length) / 2.0);
                [-towards(prev), towards(next)]
            })
            .collect();
        for (seg, k) in segments.iter_mut().zip(curvature) {
            seg.z_curvature = k;
        }
        let (merged, merged_of) = merge_runs(&segments);
        Track { name, category, length, segments, grid, by_metre, merged, merged_of }
    }

    /// The centre line's curvature at the middle of each metre of the lap
    /// (1/m, + left; 0 on a straight): ObsSpec v2's
    /// `runtime::obs::TrackProfile`.
    pub fn curvature_profile(&self) -> Vec<f32> {
        (0..self.length.ceil() as usize)
            .map(|m| {
                let seg = &self.segments[self.segment_at(m as f64 + 0.5)];
                match seg.kind {
                    Kind::Straight => 0.0,
                    Kind::Left => (1.0 / seg.radius) as f32,
                    Kind::Right => (-1.0 / seg.radius) as f32,
                }
            })
            .collect()
    }

    /// The sub-segment holding `dist` (wrapped into the lap).
    pub fn segment_at(&self, dist: f64) -> usize {
        let d = dist.rem_euclid(self.length);
        let mut i = self.by_metre[(d as usize).min(self.by_metre.len() - 1)] as usize;
        while i + 1 < self.segments.len() && self.segments[i + 1].start_dist <= d {
            i += 1;
        }
        i
    }

    /// Track position of a distance and offset.
    pub fn pos_at(&self, dist: f64, to_middle: f64) -> TrackPos {
        let segment = self.segment_at(dist);
        let along = dist.rem_euclid(self.length) - self.segments[segment].start_dist;
        TrackPos { segment, along, to_middle }
    }

    /// The next and the previous sub-segment in the ring.
    pub fn next(&self, i: usize) -> usize {
        (i + 1) % self.segments.len()
    }

    /// The previous sub-segment.
    pub fn prev(&self, i: usize) -> usize {
        (i + self.segments.len() - 1) % self.segments.len()
    }

    /// The sub-segment `offset` metres along the track from `at` (negative:
    /// behind it).
    ///
    /// A position off the track's numbers (not finite, over a lap away)
    /// stays in its own sub-segment.
    pub fn segment_ahead(&self, at: &TrackPos, offset: f64) -> usize {
        let along = at.along + offset;
        if !along.is_finite() || along.abs() > self.length {
            return at.segment;
        }
        self.segment_at(self.segments[at.segment].start_dist + along)
    }

    /// Distance from the start line of a track position.
    pub fn dist(&self, pos: &TrackPos) -> f64 {
        (self.segments[pos.segment].start_dist + pos.along).rem_euclid(self.length)
    }

    /// Projects a world point, starting from a nearby sub-segment `hint` (the
    /// car's previous one): walks forward or back while the point is beyond
    /// the segment's ends, so a moving car costs O(1) per query.
    pub fn locate(&self, p: [f64; 2], hint: usize) -> TrackPos {
        let mut i = hint % self.segments.len();
        // A lap's worth of steps bounds the walk even for a teleported point.
        for _ in 0..self.segments.len() {
            let seg = &self.segments[i];
            let (along, to_middle) = seg.local(p);
            if along < 0.0 {
                let prev = self.prev(i);
                // Stop if stepping back would just step forward again.
                let (pa, _) = self.segments[prev].local(p);
                if pa > self.segments[prev].length {
                    return TrackPos { segment: i, along: 0.0, to_middle };
                }
                i = prev;
            } else if along > seg.length {
                let next = self.next(i);
                let (na, _) = self.segments[next].local(p);
                if na < 0.0 {
                    return TrackPos { segment: i, along: seg.length, to_middle };
                }
                i = next;
            } else {
                return TrackPos { segment: i, along, to_middle };
            }
        }
        let (along, to_middle) = self.segments[i].local(p);
        TrackPos { segment: i, along: along.clamp(0.0, self.segments[i].length), to_middle }
    }

    /// World position and heading of the `k`-th grid slot (0 = pole).
    pub fn grid_slot(&self, k: usize) -> ([f64; 2], f64) {
        let g = &self.grid;
        let rows = g.rows.max(1);
        let (row, col) = (k / rows, k % rows);
        let behind = g.distance_to_start + row as f64 * g.distance_between_columns + col as f64 * g.offset_within_column;
        let width = self.segments[self.segment_at(self.length - behind)].width;
        let to_middle = g.pole_side * (width / 2.0 - (col as f64 + 1.0) * width / (rows as f64 + 1.0));
        let pos = self.pos_at(self.length - behind, to_middle);
        let seg = &self.segments[pos.segment];
        (seg.world(pos.along, to_middle), seg.heading_at(pos.along))
    }
}
