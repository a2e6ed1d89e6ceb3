//! What a set of tracks is made of, in the terms the generated courses are
//! drawn in (`sim::track::generate`): per track and over the set, each
//! figure weighted by the length of road it holds. It compares a family of
//! generated courses with the tracks it is meant to stand for.
//!
//!     cargo run --release -p tests --example track_stats -- TRACK,TRACK,...
//!
//! Columns: the lap; the road's width (least, most); the grass or sand
//! beyond each edge, border included (the narrowest of the two sides: the
//! 10th percentile and the median); the share of the lap in corners of
//! radius under 35 m, 35-90 m, 90-300 m; the grade |dz/ds| (median, 90th
//! percentile, most); the banking in corners (90th percentile of |bank|,
//! and the share banked against the turn by more than 1 %); the vertical
//! curvature (the 1st percentile: crests, 1/m; the 99th: dips); and how often the road's width changes from one XML
//! segment to the next.

use sim::track::{Kind, Track};

/// Values with the road length each holds.
#[derive(Default)]
struct Weighted(Vec<(f64, f64)>);

impl Weighted {
    fn push(&mut self, value: f64, weight: f64) {
        self.0.push((value, weight));
    }

    fn extend(&mut self, other: &Weighted) {
        self.0.extend_from_slice(&other.0);
    }

    /// The value below which `q` of the weight lies.
    fn quantile(&self, q: f64) -> f64 {
        let mut v = self.0.clone();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = v.iter().map(|x| x.1).sum();
        let mut seen = 0.0;
        for (value, weight) in &v {
            seen += weight;
            if seen >= q * total {
                return *value;
            }
        }
        v.last().map_or(f64::NAN, |x| x.0)
    }

    /// The share of the weight whose value passes `keep`.
    fn share(&self, keep: impl Fn(f64) -> bool) -> f64 {
        let total: f64 = self.0.iter().map(|x| x.1).sum();
        // (+ 0.0: an empty sum is -0.0)
        (self.0.iter().filter(|x| keep(x.0)).map(|x| x.1).sum::<f64>() + 0.0) / total.max(1e-9)
    }
}

/// One track's (or the set's) figures.
#[derive(Default)]
struct Stats {
    lap: f64,
    width: Weighted,
    grass: Weighted,
    radius: Weighted,
    grade: Weighted,
    /// Banking times the turn's sign: positive into the turn.
    bank_into: Weighted,
    z_curvature: Weighted,
    width_changes: usize,
    segments: usize,
}

impl Stats {
    fn of(track: &Track) -> Stats {
        let mut s = Stats { lap: track.length, ..Stats::default() };
        let mut last_width = None;
        for seg in &track.segments {
            let w = seg.length;
            s.width.push(seg.width, w);
            let side = |i: usize| seg.borders[i].width + seg.sides[i].width;
            s.grass.push(side(0).min(side(1)), w);
            s.radius.push(if seg.kind == Kind::Straight { f64::INFINITY } else { seg.radius }, w);
            s.grade.push(seg.rise().abs(), w);
            let turn = match seg.kind {
                Kind::Left => 1.0,
                Kind::Right => -1.0,
                Kind::Straight => 0.0,
            };
            if turn != 0.0 {
                // TORCS's sign: + the left edge higher, which banks a
                // right-hander into its turn.
                s.bank_into.push(-turn * seg.slope_at(seg.length / 2.0).1, w);
            }
            for c in seg.z_curvature {
                s.z_curvature.push(c, w / 2.0);
            }
            if last_width.is_some_and(|l: f64| (l - seg.width).abs() > 0.05) {
                s.width_changes += 1;
            }
            last_width = Some(seg.width);
            s.segments += 1;
        }
        s
    }

    fn add(&mut self, other: &Stats) {
        self.lap += other.lap;
        self.width.extend(&other.width);
        self.grass.extend(&other.grass);
        self.radius.extend(&other.radius);
        self.grade.extend(&other.grade);
        self.bank_into.extend(&other.bank_into);
        self.z_curvature.extend(&other.z_curvature);
        self.width_changes += other.width_changes;
        self.segments += other.segments;
    }

    fn row(&self, name: &str) -> String {
        let pct = |x: f64| format!("{:.0}", 100.0 * x);
        format!(
            "| {name} | {:.0} | {:.1}-{:.1} | {:.1} / {:.1} | {} / {} / {} | {:.3} / {:.3} / {:.3} | {:.3} / {} | {:.4} / {:.4} | {:.1} |",
            self.lap,
            self.width.quantile(0.0),
            self.width.quantile(1.0),
            self.grass.quantile(0.1),
            self.grass.quantile(0.5),
            pct(self.radius.share(|r| r < 35.0)),
            pct(self.radius.share(|r| (35.0..90.0).contains(&r))),
            pct(self.radius.share(|r| (90.0..300.0).contains(&r))),
            self.grade.quantile(0.5),
            self.grade.quantile(0.9),
            self.grade.quantile(1.0),
            Weighted(self.bank_into.0.iter().map(|&(b, l)| (b.abs(), l)).collect()).quantile(0.9),
            pct(self.bank_into.share(|b| b < -0.01)),
            self.z_curvature.quantile(0.01),
            self.z_curvature.quantile(0.99),
            100.0 * self.width_changes as f64 / self.segments.max(1) as f64,
        )
    }
}

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_else(|| {
        eprintln!("usage: track_stats TRACK,TRACK,...");
        std::process::exit(2);
    });
    println!("| track | lap m | width m | grass m (p10 / median) | corners % of lap (<35 / 35-90 / 90-300 m) | grade (median / p90 / most) | corner bank p90 / % against | z-curvature p1 / p99 (crests / dips) 1/m | width changes % |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut all = Stats::default();
    for name in arg.split(',') {
        let track = Track::load(name).unwrap_or_else(|e| {
            eprintln!("track_stats: {name}: {e}");
            std::process::exit(2);
        });
        let stats = Stats::of(&track);
        println!("{}", stats.row(name));
        all.add(&stats);
    }
    println!("{}", all.row("**all**"));
}
