//! The SCR rangefinders: a ray from the car to the first crossing of an edge
//! of the main track (the sides do not count), walking sub-segment to
//! sub-segment until the 200 m range runs out. Exact line and circle
//! intersections; O(segments crossed) per beam.

use super::{Kind, Segment, Track, TrackPos};

/// Range of the SCR rangefinders, m.
pub const RANGE: f64 = 200.0;

/// Rays start this far past a boundary so they do not hit it again.
const EPS: f64 = 1e-9;

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// What a ray does inside one segment.
enum Exit {
    /// Hits a track edge at this ray parameter.
    Edge(f64),
    /// Leaves through the segment's end (into the next) at this parameter.
    End(f64),
    /// Leaves through its start (into the previous).
    Start(f64),
    /// Numerical corner case: leaves nowhere; treat as a hit.
    Stuck,
}

impl Segment {
    /// The cross-section line at `along`: a point on the centre line and the
    /// direction of travel there.
    fn section(&self, along: f64) -> ([f64; 2], [f64; 2]) {
        let h = self.heading_at(along);
        (self.world(along, 0.0), [h.cos(), h.sin()])
    }

    /// Parameter `t > t0` where the ray `p + t d` crosses the cross-section at
    /// `along` within the track width, if it does while moving past it in
    /// the direction `sign` (+1 forward through the end, -1 back through the
    /// start).
    fn crosses_section(&self, along: f64, sign: f64, p: [f64; 2], d: [f64; 2], t0: f64) -> Option<f64> {
        let (c, tangent) = self.section(along);
        let speed = dot(d, tangent) * sign;
        if speed <= 0.0 {
            return None;
        }
        let t = dot([c[0] - p[0], c[1] - p[1]], tangent) / dot(d, tangent);
        (t > t0 - EPS).then_some(t.max(t0))
    }

    fn trace(&self, p: [f64; 2], d: [f64; 2], t0: f64) -> Exit {
        let half = self.width / 2.0;
        let start = self.crosses_section(0.0, -1.0, p, d, t0);
        let end = self.crosses_section(self.length, 1.0, p, d, t0);
        let edge = match self.kind {
            Kind::Straight => {
                let n = [-self.heading.sin(), self.heading.cos()];
                let q = [p[0] + t0 * d[0], p[1] + t0 * d[1]];
                let m0 = dot([q[0] - self.start[0], q[1] - self.start[1]], n);
                let dm = dot(d, n);
                if dm > 0.0 {
                    Some(t0 + (half - m0) / dm)
                } else if dm < 0.0 {
                    Some(t0 + (-half - m0) / dm)
                } else {
                    None
                }
            }
            Kind::Left | Kind::Right => {
                // The inner edge from outside it (first root), the outer edge
                // from inside it (second root).
                let v = [p[0] - self.center[0], p[1] - self.center[1]];
                let b = dot(v, d);
                let c0 = dot(v, v);
                let mut best: Option<f64> = None;
                for (r, first) in [(self.radius - half, true), (self.radius + half, false)] {
                    let disc = b * b - (c0 - r * r);
                    if disc < 0.0 {
                        continue;
                    }
                    let root = disc.sqrt();
                    let t = if first { -b - root } else { -b + root };
                    if t > t0 + EPS {
                        best = Some(best.map_or(t, |bt: f64| bt.min(t)));
                    }
                }
                best
            }
        };
        let exit = [start.map(Exit::Start), end.map(Exit::End)]
            .into_iter()
            .flatten()
            .min_by(|a, b| param(a).total_cmp(&param(b)));
        match (edge, exit) {
            (Some(te), Some(x)) if te <= param(&x) => Exit::Edge(te),
            (_, Some(x)) => x,
            (Some(te), None) => Exit::Edge(te),
            (None, None) => Exit::Stuck,
        }
    }
}

fn param(e: &Exit) -> f64 {
    match *e {
        Exit::Edge(t) | Exit::End(t) | Exit::Start(t) => t,
        Exit::Stuck => f64::INFINITY,
    }
}

impl Track {
    /// Distance from a point on the track along a world heading to the first
    /// edge of the main track, capped at [`RANGE`].
    pub fn ray(&self, pos: &TrackPos, heading: f64) -> f64 {
        let seg = &self.segments[pos.segment];
        let p = seg.world(pos.along, pos.to_middle);
        let d = [heading.cos(), heading.sin()];
        // Walk the merged runs: the same edges, far fewer boundaries.
        let runs = &self.merged;
        let mut i = self.merged_of[pos.segment] as usize;
        let mut t = 0.0;
        // Each step crosses one run; a 200 m ray crosses a bounded number.
        for _ in 0..runs.len() * 2 {
            if t >= RANGE {
                return RANGE;
            }
            match runs[i].trace(p, d, t) {
                Exit::Edge(te) => return te.min(RANGE),
                Exit::End(tx) => {
                    t = tx;
                    i = (i + 1) % runs.len();
                }
                Exit::Start(tx) => {
                    t = tx;
                    i = (i + runs.len() - 1) % runs.len();
                }
                Exit::Stuck => return t.min(RANGE),
            }
        }
        RANGE
    }

    /// The 19 SCR rangefinders for a car pose given as SCR reports it:
    /// `dist_from_start` and `track_pos` place the car, `angle` (track
    /// tangent minus yaw) orients it, beams at `angles_deg` (negative = left
    /// of the car's heading, as TORCS's `-90` beam reads the left edge).
    /// Off the track (|track_pos| > 1) every beam reads -1, as SCR sends.
    pub fn rangefinders_at(&self, dist_from_start: f32, track_pos: f32, angle: f32, angles_deg: &[f32; 19]) -> [f32; 19] {
        if track_pos.abs() > 1.0 {
            return [-1.0; 19];
        }
        let probe = self.pos_at(dist_from_start as f64, 0.0);
        let half = self.segments[probe.segment].width / 2.0;
        let pos = TrackPos { to_middle: track_pos as f64 * half, ..probe };
        let yaw = self.segments[pos.segment].heading_at(pos.along) - angle as f64;
        let mut out = [0.0; 19];
        for (o, a) in out.iter_mut().zip(angles_deg) {
            *o = self.ray(&pos, yaw - (*a as f64).to_radians()) as f32;
        }
        out
    }
}
