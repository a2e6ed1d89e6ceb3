//! PNG plots of `metrics.csv`: `train.png` for one run (return and losses
//! against environment steps), and the paper's Figure 2 for a comparison
//! (`reward.png`: return against environment ticks and against wall time;
//! `loss.png`: critic loss, the critic's overestimation, OPGD's
//! orthogonality residual and f_grad's loss; per algorithm the mean across
//! seeds with a 95 % bootstrap confidence band of that mean).
//!
//! Labels use a TrueType font read at run time (Debian's fonts-dejavu-core,
//! which `make` installs, or the file named by `OPGD_PLOT_FONT`), so no font
//! is compiled in and no fontconfig is needed.

use std::{
    ops::Range,
    path::{Path, PathBuf},
    sync::OnceLock,
};

use anyhow::{anyhow, Context, Result};
use plotters::{coord::Shift, prelude::*};

use crate::{
    metrics::{self, Episode},
    train::Algo,
};

const FONT: &str = "sans-serif";
const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];
/// Bins of the step axis in Figure 2 (seeds' episodes end at different steps).
const BINS: usize = 40;
/// Episodes in the moving average of `train.png`'s return.
const SMOOTHING: usize = 10;

/// One line of a panel, with an optional band (x, low, high) behind it.
struct Curve {
    label: String,
    color: RGBColor,
    points: Vec<(f64, f64)>,
    band: Vec<(f64, f64, f64)>,
}

fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let paths: Vec<PathBuf> = match std::env::var_os("OPGD_PLOT_FONT") {
                Some(p) => vec![p.into()],
                None => FONT_CANDIDATES.iter().map(PathBuf::from).collect(),
            };
            for path in &paths {
                if let Ok(bytes) = std::fs::read(path) {
                    // plotters keeps fonts for the whole process.
                    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                    return plotters::style::register_font(FONT, FontStyle::Normal, bytes)
                        .map_err(|_| format!("{}: not a TrueType font", path.display()));
                }
            }
            Err(format!(
                "no font for the plot labels (looked for {}): install fonts-dejavu-core \
                 (`make setup` does) or set OPGD_PLOT_FONT=/path/to/font.ttf",
                paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ))
        })
        .clone()
        .map_err(|e| anyhow!(e))
}

/// The y range covering every point and band, widened when flat; `None`
/// when there is nothing to draw (on a log axis: nothing positive).
fn y_range(curves: &[Curve], log: bool) -> Option<Range<f64>> {
    let values = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1).chain(c.band.iter().flat_map(|b| [b.1, b.2])))
        .filter(|v| v.is_finite() && (!log || *v > 0.0));
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return None;
    }
    Some(if log {
        // Whole decades, so the log axis always has labelled ticks.
        10f64.powf(lo.log10().floor())..10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0))
    } else if hi - lo < 1e-9 {
        lo - 1.0..hi + 1.0
    } else {
        let pad = (hi - lo) * 0.05;
        lo - pad..hi + pad
    })
}

/// A tick label: three significant digits, k and M for large values.
fn short(v: f64) -> String {
    fn sig3(x: f64) -> String {
        let digits = (2 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
        let text = format!("{x:.digits$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text
        }
    }
    let a = v.abs();
    if a < 1e-9 {
        "0".into()
    } else if a >= 1e7 {
        format!("{}M", sig3(v / 1e6))
    } else if a >= 1e4 {
        format!("{}k", sig3(v / 1e3))
    } else if a < 1e-3 {
        format!("{v:.1e}")
    } else {
        sig3(v)
    }
}

/// Draws one panel: the curves against environment steps `0..x_max`, on a
/// log axis when `log` and the values span more than a decade.
fn panel(area: &DrawingArea<BitMapBackend, Shift>, title: &str, y_desc: &str, curves: &[Curve], log: bool, x: &XAxis) -> Result<()> {
    let (x_max, x_desc) = (x.max, x.desc);
    let draw_err = |e: DrawingAreaErrorKind<_>| anyhow!("drawing {title}: {e}");
    let log = log && y_range(curves, true).is_some_and(|r| r.end / r.start > 10.0 + 1e-9);
    let Some(y) = y_range(curves, log) else {
        area.titled(&format!("{title}: no data"), (FONT, 20)).map_err(draw_err)?;
        return Ok(());
    };
    let title = if log { format!("{title} (log scale)") } else { title.to_string() };
    let mut builder = ChartBuilder::on(area);
    builder.caption(&title, (FONT, 20)).margin(12).x_label_area_size(36).y_label_area_size(72);
    let x = 0.0..x_max.max(1e-9);
    // The two axis kinds are different types: one generic body for both.
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(y_desc)
                .label_style((FONT, 14))
                .x_label_formatter(&|v| short(*v))
                .y_label_formatter(&|v| short(*v))
                .draw()
                .map_err(draw_err)?;
            for c in curves {
                if c.band.len() > 1 {
                    let outline: Vec<(f64, f64)> =
                        c.band.iter().map(|b| (b.0, b.2)).chain(c.band.iter().rev().map(|b| (b.0, b.1))).collect();
                    chart.draw_series(std::iter::once(Polygon::new(outline, c.color.mix(0.18).filled()))).map_err(draw_err)?;
                }
                let points = c.points.iter().copied().filter(|p| p.1.is_finite() && (!log || p.1 > 0.0));
                let color = c.color;
                chart
                    .draw_series(LineSeries::new(points, color.stroke_width(2)))
                    .map_err(draw_err)?
                    .label(c.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(draw_err)?;
        }};
    }
    if log {
        body!(builder.build_cartesian_2d(x, y.log_scale()).map_err(draw_err)?);
    } else {
        body!(builder.build_cartesian_2d(x, y).map_err(draw_err)?);
    }
    Ok(())
}

/// A panel's x axis: what it shows, up to where.
struct XAxis {
    desc: &'static str,
    max: f64,
}

/// Writes a PNG of `rows` stacked panels of `width` x `row_height` pixels.
fn figure(path: &Path, rows: usize, draw: impl FnOnce(&[DrawingArea<BitMapBackend, Shift>]) -> Result<()>) -> Result<()> {
    register_font()?;
    let root = BitMapBackend::new(path, (1000, 330 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    draw(&root.split_evenly((rows, 1)))?;
    root.present().map_err(|e| anyhow!("writing {}: {e}", path.display()))?;
    Ok(())
}

fn series(episodes: &[Episode], value: impl Fn(&Episode) -> f64) -> Vec<(f64, f64)> {
    episodes.iter().map(|e| (e.step as f64, value(e))).collect()
}

fn moving_average(points: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
    (0..points.len())
        .map(|i| {
            let from = (i + 1).saturating_sub(window);
            let slice = &points[from..=i];
            (points[i].0, slice.iter().map(|p| p.1).sum::<f64>() / slice.len() as f64)
        })
        .collect()
}

fn curve(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Curve {
    Curve { label: label.into(), color, points, band: Vec::new() }
}

/// Colour of an algorithm, the same in every figure.
fn color_of(algo: Algo) -> RGBColor {
    match algo {
        Algo::Opgd => RGBColor(0, 90, 200),
        Algo::Ddpg => RGBColor(220, 80, 0),
        Algo::Td3 => RGBColor(0, 150, 70),
    }
}

/// `train.png` of one run, titled `title`: return (raw and a 10-episode
/// moving average), critic loss, actor loss and, when the run logged one
/// (OPGD), the orthogonality residual.
pub fn train_png(episodes: &[Episode], title: &str, path: &Path) -> Result<()> {
    let x_max = &XAxis { desc: "steps (decisions)", max: episodes.last().map_or(1.0, |e| e.step as f64) };
    let returns = series(episodes, |e| e.ret);
    let has_residual = episodes.iter().any(|e| e.orth_residual > 0.0);
    let color = RGBColor(0, 90, 200);
    figure(path, if has_residual { 4 } else { 3 }, |areas| {
        let smooth = moving_average(&returns, SMOOTHING);
        let raw = curve("per episode", RGBColor(170, 170, 170), returns.clone());
        panel(&areas[0], &format!("{title}: episode return"), "return", &[raw, curve("10-episode mean", color, smooth)], false, x_max)?;
        let trained: Vec<Episode> = episodes.iter().filter(|e| e.critic_loss > 0.0).cloned().collect();
        let critic = curve("critic (TD) loss", color, series(&trained, |e| e.critic_loss));
        panel(&areas[1], "critic loss", "mean per episode", &[critic], true, x_max)?;
        let actor = curve("actor loss", color, series(&trained, |e| e.actor_loss));
        panel(&areas[2], "actor loss", "mean per episode", &[actor], false, x_max)?;
        if has_residual {
            let orth = curve("f_grad residual", color, series(&trained, |e| e.orth_residual));
            panel(&areas[3], "OPGD orthogonality residual", "mean per episode", &[orth], true, x_max)?;
        }
        Ok(())
    })
    .with_context(|| format!("plotting {}", path.display()))
}

/// Redraws `RUN/train.png` from `RUN/metrics.csv`, titled with the folder's
/// name; returns the episodes it read.
pub fn run_png(run: &Path) -> Result<Vec<Episode>> {
    let episodes = crate::metrics::read(&run.join("metrics.csv"))?;
    let title = run.file_name().map_or("run".into(), |n| n.to_string_lossy().to_string());
    train_png(&episodes, &title, &run.join("train.png"))?;
    Ok(episodes)
}

/// Per algorithm, the mean across seeds of `value` in each bin of `x`
/// (environment ticks or wall time), with the 95 % bootstrap confidence
/// interval of that mean as its band.
fn across_seeds(
    runs: &[(Algo, Vec<Episode>)],
    algo: Algo,
    x: &dyn Fn(&Episode) -> f64,
    x_max: f64,
    value: &dyn Fn(&Episode) -> Option<f64>,
) -> Curve {
    let width = x_max.max(1e-9) / BINS as f64;
    let seeds: Vec<&Vec<Episode>> = runs.iter().filter(|r| r.0 == algo).map(|r| &r.1).collect();
    let mut points = Vec::new();
    let mut band = Vec::new();
    for bin in 0..BINS {
        let (from, to) = (bin as f64 * width, (bin + 1) as f64 * width);
        let per_seed: Vec<f64> = seeds
            .iter()
            .filter_map(|episodes| {
                let v: Vec<f64> = episodes
                    .iter()
                    .filter(|e| (from..to).contains(&x(e)) || (bin + 1 == BINS && x(e) == to))
                    .filter_map(value)
                    .filter(|v| v.is_finite())
                    .collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            })
            .collect();
        if per_seed.is_empty() {
            continue;
        }
        let mid = (from + to) / 2.0;
        let mean = per_seed.iter().sum::<f64>() / per_seed.len() as f64;
        points.push((mid, mean));
        let (lo, hi) = metrics::bootstrap_mean_ci(&per_seed).unwrap_or((mean, mean));
        band.push((mid, lo, hi));
    }
    let label = match seeds.len() {
        1 => format!("{} (1 seed)", format!("{algo:?}").to_uppercase()),
        n => format!("{} (mean of {n} seeds, 95 % CI)", format!("{algo:?}").to_uppercase()),
    };
    Curve { label, color: color_of(algo), points, band }
}

/// The paper's Figure 2 for `runs` (algorithm, episodes of one seed):
/// `reward.png` (return against environment ticks, and against wall time)
/// and `loss.png` (critic loss, the critic's mean Q minus the return
/// actually obtained, OPGD's orthogonality residual, f_grad's loss and its
/// relative error) in `out`.
pub fn figure2(runs: &[(Algo, Vec<Episode>)], out: &Path) -> Result<()> {
    let algos = crate::compare::distinct(runs.iter().map(|r| r.0));
    let last = |f: &dyn Fn(&Episode) -> f64| runs.iter().filter_map(|r| r.1.last()).map(f).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let ticks = XAxis { desc: "environment steps (20 ms ticks)", max: last(&|e| e.ticks as f64) };
    let wall = XAxis { desc: "wall time, s", max: last(&|e| e.wall_s) };
    let curves = |x: &dyn Fn(&Episode) -> f64, x_max: f64, value: &dyn Fn(&Episode) -> Option<f64>| -> Vec<Curve> {
        algos.iter().map(|&a| across_seeds(runs, a, x, x_max, value)).filter(|c| !c.points.is_empty()).collect()
    };
    let by_ticks = |value: &dyn Fn(&Episode) -> Option<f64>| curves(&|e| e.ticks as f64, ticks.max, value);
    let reward = out.join("reward.png");
    figure(&reward, 2, |areas| {
        panel(&areas[0], "episode return", "return", &by_ticks(&|e| Some(e.ret)), false, &ticks)?;
        panel(&areas[1], "episode return against wall time", "return", &curves(&|e| e.wall_s, wall.max, &|e| Some(e.ret)), false, &wall)
    })
    .with_context(|| format!("plotting {}", reward.display()))?;
    let loss = out.join("loss.png");
    figure(&loss, 5, |areas| {
        let critic = by_ticks(&|e| (e.critic_loss > 0.0).then_some(e.critic_loss));
        panel(&areas[0], "critic loss", "mean per episode", &critic, true, &ticks)?;
        let bias = by_ticks(&|e| Some(e.q_estimate - e.mc_return));
        panel(&areas[1], "critic overestimation: Q(s, a) minus the return obtained", "scaled return", &bias, false, &ticks)?;
        // The actors' own losses are not comparable (-Q for DDPG and TD3, a
        // product with f_grad for OPGD); OPGD's loss curve in the paper's
        // Figure 2 is its orthogonality residual.
        let residual = by_ticks(&|e| (e.orth_residual > 0.0).then_some(e.orth_residual));
        panel(&areas[2], "OPGD orthogonality residual", "mean per episode", &residual, true, &ticks)?;
        let grad = by_ticks(&|e| (e.grad_loss > 0.0).then_some(e.grad_loss));
        panel(&areas[3], "OPGD f_grad loss", "mean per episode", &grad, true, &ticks)?;
        let rel = by_ticks(&|e| (e.grad_rel_error > 0.0).then_some(e.grad_rel_error));
        panel(&areas[4], "OPGD f_grad relative error |f_grad - QTable difference| / |QTable difference|", "mean per episode", &rel, false, &ticks)
    })
    .with_context(|| format!("plotting {}", loss.display()))
}
