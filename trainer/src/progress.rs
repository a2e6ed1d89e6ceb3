//! Progress of long work: indicatif's bar on a terminal; elsewhere (a log
//! file, CI) a plain line at a steady interval, so a log never sits silent
//! for minutes.

use std::{
    io::IsTerminal,
    time::{Duration, Instant},
};

use indicatif::{ProgressBar, ProgressStyle};

/// How often the plain line is printed.
pub const PLAIN_EVERY: Duration = Duration::from_secs(30);

/// Reports `position` out of `total` units (steps, fits) of one piece of work.
pub struct Reporter {
    what: &'static str,
    total: u64,
    bar: Option<ProgressBar>,
    plain: Option<Plain>,
    message: String,
}

struct Plain {
    started: Instant,
    from: u64,
    last: Instant,
}

impl Reporter {
    /// `quiet`: nothing at all. Otherwise a bar if stderr is a terminal,
    /// else plain lines every [`PLAIN_EVERY`].
    pub fn new(what: &'static str, total: u64, from: u64, quiet: bool) -> Reporter {
        let (bar, plain) = match (quiet, std::io::stderr().is_terminal()) {
            (true, _) => (None, None),
            (false, true) => {
                let bar = ProgressBar::new(total);
                bar.set_style(
                    ProgressStyle::with_template(&format!("{{bar:30}} {{pos}}/{{len}} {what}  {{per_sec}}  eta {{eta}}  {{msg}}"))
                        .unwrap_or_else(|_| ProgressStyle::default_bar()),
                );
                bar.set_position(from);
                (Some(bar), None)
            }
            (false, false) => {
                let now = Instant::now();
                (None, Some(Plain { started: now, from, last: now }))
            }
        };
        Reporter { what, total, bar, plain, message: String::new() }
    }

    /// The work done so far.
    pub fn position(&mut self, position: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(position);
        }
        if let Some(p) = &mut self.plain {
            if p.last.elapsed() >= PLAIN_EVERY {
                p.last = Instant::now();
                eprintln!("{}", plain_line(self.what, position, self.total, p.from, p.started.elapsed(), &self.message));
            }
        }
    }

    /// What to show beside the count (the last episode, say).
    pub fn message(&mut self, message: String) {
        if let Some(bar) = &self.bar {
            bar.set_message(message.clone());
        }
        self.message = message;
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// `trainer: 1200/30000 steps (4 %), 41 steps/s, eta 11 min 42 s; MESSAGE`
pub fn plain_line(what: &str, position: u64, total: u64, from: u64, elapsed: Duration, message: &str) -> String {
    let rate = position.saturating_sub(from) as f64 / elapsed.as_secs_f64().max(1e-9);
    let eta = if rate > 0.0 {
        let s = (total.saturating_sub(position) as f64 / rate).round() as u64;
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        "unknown".into()
    };
    let percent = 100 * position / total.max(1);
    let mut line = format!("trainer: {position}/{total} {what} ({percent} %), {rate:.0} {what}/s, eta {eta}");
    if !message.is_empty() {
        line.push_str("; ");
        line.push_str(message);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plain_line_says_how_far_how_fast_and_how_long_to_go() {
        let line = plain_line("steps", 3000, 30_000, 1000, Duration::from_secs(20), "ep 12 return 480");
        assert_eq!(line, "trainer: 3000/30000 steps (10 %), 100 steps/s, eta 4 min 30 s; ep 12 return 480");
        assert!(plain_line("fits", 0, 10, 0, Duration::from_secs(1), "").ends_with("eta unknown"));
    }
}
