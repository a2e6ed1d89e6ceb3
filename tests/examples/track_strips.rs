//! What a track has beyond its edges, as the simulator loaded it: per XML
//! segment, where it starts, its width, and each side's border, side and
//! barrier (width, m; friction; rolling resistance).
//!
//!     cargo run --release -p tests --example track_strips -- TRACK [FROM_M] [TO_M]

use sim::track::{Surface, Track};

fn surface(s: &Surface) -> String {
    format!("f {:.2} rr {:.3}", s.friction, s.rolling_resistance)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().expect("usage: track_strips TRACK [FROM_M] [TO_M]");
    let from: f64 = args.get(1).map_or(0.0, |v| v.parse().expect("FROM_M is a number"));
    let to: f64 = args.get(2).map_or(f64::MAX, |v| v.parse().expect("TO_M is a number"));
    let track = Track::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
    println!("start m  segment          width | left: border, side, barrier | right: border, side, barrier");
    let mut last = None;
    for s in &track.segments {
        if s.start_dist + s.length < from || s.start_dist > to || last == Some(&s.name) {
            continue;
        }
        last = Some(&s.name);
        let strip = |i: usize| {
            format!(
                "{:.1} m ({}), {:.1} m ({}), barrier f {:.2} rebound {:.2}",
                s.borders[i].width,
                surface(&s.borders[i].surface),
                s.sides[i].width,
                surface(&s.sides[i].surface),
                s.barriers[i].friction,
                s.barriers[i].rebound
            )
        };
        println!("{:7.1}  {:16} {:5.1} | {} | {}", s.start_dist, s.name, s.width, strip(0), strip(1));
    }
}
