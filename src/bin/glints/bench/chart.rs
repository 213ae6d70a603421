//! `glints chart`: speed–accuracy charts as PNG (plotters, bitmap backend, DejaVu Sans), at
//! the P-NDF level (from [`super::workload`]) and the scene level (from [`super::scene`]);
//! and the half-vector chart, the image error of the constant and the turning half vector
//! per scene (from [`super::image`]).

use super::image::{image_csv, image_table, percent, resolved, run_image_bench, ImageBench, BLOCK};
use super::scene::{equal_error, equal_error_table, measure, scene_table, time_at_spp};
use super::workload::{
    build_cases, footprint_timings, run, smooth_beyond, table, write_csv, FootprintSweep,
    FootprintTiming, Row, Sweep, Workload,
};
use glints::ndf::Method;
use plotters::coord::combinators::{BindKeyPoints, WithKeyPoints};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontDesc, FontStyle};
use std::path::{Path, PathBuf};

/// Where the chart font is read from (Debian package `fonts-dejavu-core`).
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

fn load_font() -> Result<(), String> {
    let bytes = std::fs::read(FONT_PATH).map_err(|e| format!("chart font {FONT_PATH}: {e}"))?;
    register_font(
        "sans-serif",
        FontStyle::Normal,
        Box::leak(bytes.into_boxed_slice()),
    )
    .map_err(|_| format!("chart font {FONT_PATH}: not a usable TrueType font"))
}

const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(120, 120, 120),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
];

/// One named curve of `(x, y)` points.
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Points, drawn in order.
    pub points: Vec<(f64, f64)>,
}

/// The bounds `(x0, x1, y0, y1)` of the points of `curves` that `keep` accepts, or an error
/// when they span no x range.
fn bounds(
    title: &str,
    curves: &[Curve],
    keep: impl Fn(&(f64, f64)) -> bool,
) -> Result<(f64, f64, f64, f64), String> {
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, 0.0f64);
    for &(x, y) in curves
        .iter()
        .flat_map(|c| c.points.iter())
        .filter(|p| keep(p))
    {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 < x1 && y0 <= y1 {
        Ok((x0, x1, y0, y1))
    } else {
        Err(format!("chart {title}: nothing to plot"))
    }
}

/// Runs `draw` on a temporary PNG beside `path` and renames it into place; refuses a
/// missing directory or a non-regular target first, and removes the temporary on failure.
fn write_png(path: &Path, draw: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    glints::io::check_writable(path).map_err(|e| e.to_string())?;
    let tmp = path.with_extension("tmp.png");
    let drawn = draw(&tmp)
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display())));
    if drawn.is_err() {
        // The temporary may not exist; nothing more to report.
        let _ = std::fs::remove_file(&tmp);
    }
    drawn
}

/// A failure drawing on a chart's bitmap.
type ChartError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Draws a chart of `size` pixels on white with `draw` and writes it to `path` as
/// [`write_png`] does; a drawing failure is reported as `chart {title}: …`.
fn write_chart(
    path: &Path,
    title: &str,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), ChartError>,
) -> Result<(), String> {
    write_png(path, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| format!("chart {title}: {e}");
        root.fill(&WHITE).map_err(err)?;
        draw(&root).map_err(err)?;
        root.present().map_err(err)
    })
}

/// What a logarithmic axis measures, which decides how its ticks read: only decades are
/// labelled, as a person writes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// A count or a size: 0.001, 0.01, 0.1, 1, 10, 100, 1 k, 10 k, 100 k, 1 M … 100 M;
    /// `1e-4`, `1e9` beyond.
    Count,
    /// Seconds: 1 ns … 100 ns, 1 µs … 100 µs, 1 ms … 100 ms, 1 s, 10 s, 100 s, 1000 s;
    /// `1e-10 s`, `1e4 s` beyond.
    Seconds,
    /// A fraction (a relative error) in percent: 0.001 %, 0.01 %, 0.1 %, 1 %, 10 %, 100 %,
    /// 1000 %, 10 000 %, 100 000 %; `1e-4 %`, `1e6 %` beyond.
    Percent,
}

/// A logarithmic axis: its description and its unit.
#[derive(Clone, Copy, Debug)]
pub struct LogAxis<'a> {
    /// The axis title.
    pub desc: &'a str,
    /// How its ticks read.
    pub unit: Unit,
}

/// Most labelled ticks on one axis: at least 60 pixels each on the shortest axis drawn
/// (450 pixels of y), wider than the widest label (`10 000 %`, about 70 pixels, is on the
/// x axis only where it has 90 pixels a label).
pub const MAX_LABELS: usize = 8;

/// `10^k` written with digit groups of three (`10 000`), for `k ≥ 0`.
fn grouped_power(k: i32) -> String {
    let digits = format!("1{}", "0".repeat(k as usize));
    if digits.len() <= 4 {
        return digits;
    }
    let head = digits.len() % 3;
    let mut out = digits[..head].to_string();
    for (n, chunk) in digits.as_bytes()[head..].chunks(3).enumerate() {
        if n > 0 || head > 0 {
            out.push(' ');
        }
        out.push_str(std::str::from_utf8(chunk).expect("ascii"));
    }
    out
}

/// `10^k` below 1 as a decimal (`0.01` for `k = -2`).
fn decimal_power(k: i32) -> String {
    format!("0.{}1", "0".repeat((-k - 1) as usize))
}

/// The label of the decade tick `10^k` on an axis of `unit` (see [`Unit`]).
pub fn decade_label(k: i32, unit: Unit) -> String {
    match unit {
        Unit::Count => match k {
            -3..=-1 => decimal_power(k),
            0..=2 => grouped_power(k),
            3..=8 => format!(
                "{} {}",
                grouped_power(k % 3),
                ["k", "M"][(k / 3 - 1) as usize]
            ),
            _ => format!("1e{k}"),
        },
        Unit::Seconds => match k {
            -9..=-1 => format!(
                "{} {}",
                grouped_power(k.rem_euclid(3)),
                ["ns", "µs", "ms"][((k + 9) / 3) as usize]
            ),
            0..=3 => format!("{} s", grouped_power(k)),
            _ => format!("1e{k} s"),
        },
        Unit::Percent => match k + 2 {
            p @ -3..=-1 => format!("{} %", decimal_power(p)),
            p @ 0..=5 => format!("{} %", grouped_power(p)),
            p => format!("1e{p} %"),
        },
    }
}

/// The label of a tick at `v`: the decade nearest it ([`decade_label`]); the axes label
/// only decades.
pub fn tick_label(v: f64, unit: Unit) -> String {
    decade_label(v.log10().round() as i32, unit)
}

/// The ticks of a logarithmic axis ([`log_ticks`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LogTicks {
    /// The axis range.
    pub range: (f64, f64),
    /// Decades with a label: every decade in the range, or every 2nd, 3rd … (multiples
    /// of the step, so `1, 100, 10 k`) when there are more than the labels allowed.
    pub labelled: Vec<f64>,
    /// Unlabelled minor ticks (light grid lines): 2…9 × each decade when every decade is
    /// labelled, else the decades between the labelled ones.
    pub minor: Vec<f64>,
}

/// Ticks of a log axis over the data `lo..=hi` (both > 0), widened by the factor `pad`
/// each way: at most `max_labels` labelled decades, and at least two decades in the
/// range (it is widened to the nearest decade on the side that needs the smaller stretch,
/// or on both).
pub fn log_ticks(lo: f64, hi: f64, pad: f64, max_labels: usize) -> LogTicks {
    const EPS: f64 = 1e-9;
    let (mut a, mut b) = (lo / pad, hi * pad);
    let first = |a: f64| (a.log10() - EPS).ceil() as i32;
    let last = |b: f64| (b.log10() + EPS).floor() as i32;
    let inside = last(b) - first(a) + 1;
    if inside < 2 {
        let below = 10f64.powi((a.log10() + EPS).floor() as i32);
        let above = 10f64.powi((b.log10() - EPS).ceil() as i32);
        if inside == 1 && (a / below) < (above / b) {
            a = below;
        } else if inside == 1 {
            b = above;
        } else {
            (a, b) = (below, above);
        }
    }
    let (k0, k1) = (first(a), last(b));
    let n = (k1 - k0 + 1) as usize;
    let step = n.div_ceil(max_labels.max(1)).max(1) as i32;
    let mut labelled = Vec::new();
    let mut minor = Vec::new();
    for k in k0 - 1..=k1 {
        let decade = 10f64.powi(k);
        if k >= k0 {
            if k.rem_euclid(step) == 0 {
                labelled.push(decade);
            } else {
                minor.push(decade);
            }
        }
        if step == 1 {
            minor.extend(
                (2..=9)
                    .map(|m| f64::from(m) * decade)
                    .filter(|&v| v >= a && v <= b),
            );
        }
    }
    LogTicks {
        range: (a, b),
        labelled,
        minor,
    }
}

/// A log axis's coordinate over `ticks`: its range, its labelled decades as the bold
/// ticks, its minor ticks as light grid lines.
fn log_coord(ticks: &LogTicks) -> WithKeyPoints<LogCoord<f64>> {
    let coord: LogCoord<f64> = (ticks.range.0..ticks.range.1).log_scale().into();
    coord
        .with_key_points(ticks.labelled.clone())
        .with_light_points(ticks.minor.clone())
}

/// Plot width (axes and their labels included) of the line charts; the legend column is
/// added to the right of it.
const PLOT_WIDTH: u32 = 900;
/// Legend labels, points.
const LEGEND_FONT: u32 = 17;
/// Legend notes (lines under the entries), points.
const NOTE_FONT: u32 = 14;

/// One line of a chart's legend: its label, colour, and whether the points are marked.
struct Entry<'a> {
    label: &'a str,
    color: RGBColor,
    marker: bool,
}

/// `text`'s width in `size`-point sans-serif (an estimate of 0.6 em a character when the
/// font cannot lay it out).
fn text_width(text: &str, size: u32) -> u32 {
    FontDesc::from(("sans-serif", f64::from(size)))
        .box_size(text)
        .map_or(text.chars().count() as u32 * size * 3 / 5, |(w, _)| w)
}

/// The legend column's width: its widest entry (with its 30-pixel swatch) or note, and
/// 15-pixel margins.
fn legend_width(entries: &[Entry<'_>], notes: &[String]) -> u32 {
    let entries = entries
        .iter()
        .map(|e| 40 + text_width(e.label, LEGEND_FONT));
    let notes = notes.iter().map(|n| text_width(n, NOTE_FONT));
    entries.chain(notes).max().unwrap_or(0) + 30
}

/// The legend as a column in `area`, right of the plot and so never over its data: from
/// pixel `top`, one line per entry (its colour as a line, with a point where the chart
/// marks them), then the notes in smaller type.
fn draw_legend_column<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[Entry<'_>],
    notes: &[String],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let text = TextStyle::from(("sans-serif", LEGEND_FONT).into_font())
        .pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = top;
    for e in entries {
        area.draw(&PathElement::new(
            vec![(10, y), (40, y)],
            e.color.stroke_width(2),
        ))?;
        if e.marker {
            area.draw(&Circle::new((25, y), 4, e.color.filled()))?;
        }
        area.draw(&Text::new(e.label.to_string(), (50, y), text.clone()))?;
        y += 28;
    }
    let note = TextStyle::from(("sans-serif", NOTE_FONT).into_font())
        .pos(Pos::new(HPos::Left, VPos::Center));
    y += 14;
    for n in notes {
        area.draw(&Text::new(n.clone(), (10, y), note.clone()))?;
        y += 21;
    }
    Ok(())
}

/// The colour of the `i`-th curve.
fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

/// A log–log line chart of `curves` with points marked, written to `path` (PNG, through a
/// temporary file): decade ticks labelled as [`Unit`] writes them, the legend (and then
/// `notes`, one line each) in a column right of the plot.
pub fn log_log_chart(
    path: &Path,
    title: &str,
    x: LogAxis<'_>,
    y: LogAxis<'_>,
    curves: &[Curve],
    notes: &[String],
) -> Result<(), String> {
    load_font()?;
    let positive = |p: &(f64, f64)| p.0 > 0.0 && p.1 > 0.0;
    let (x0, x1, y0, y1) = bounds(title, curves, positive)?;
    let (xt, yt) = (
        log_ticks(x0, x1, 1.5, MAX_LABELS),
        log_ticks(y0, y1, 1.5, MAX_LABELS),
    );
    let entries: Vec<Entry<'_>> = curves
        .iter()
        .enumerate()
        .map(|(i, c)| Entry {
            label: &c.label,
            color: color(i),
            marker: true,
        })
        .collect();
    let width = PLOT_WIDTH + legend_width(&entries, notes);
    write_chart(path, title, (width, 700), |root| {
        let body = root.titled(title, ("sans-serif", 26))?;
        let (plot, legend) = body.split_horizontally(PLOT_WIDTH);
        let mut chart = ChartBuilder::on(&plot)
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(100)
            .build_cartesian_2d(log_coord(&xt), log_coord(&yt))?;
        chart
            .configure_mesh()
            .x_desc(x.desc)
            .y_desc(y.desc)
            .label_style(("sans-serif", 16))
            .x_label_formatter(&|v| tick_label(*v, x.unit))
            .y_label_formatter(&|v| tick_label(*v, y.unit))
            .draw()?;
        for (i, c) in curves.iter().enumerate() {
            let p: Vec<(f64, f64)> = c.points.iter().copied().filter(positive).collect();
            chart.draw_series(LineSeries::new(p.clone(), color(i).stroke_width(2)))?;
            chart.draw_series(p.into_iter().map(|q| Circle::new(q, 4, color(i).filled())))?;
        }
        draw_legend_column(&legend, 40, &entries, notes)
    })
}

/// Speed–accuracy curves from benchmark rows: per method, mean over maps of the time per
/// query against the mean error, one point per parameter.
pub fn speed_accuracy_curves(rows: &[Row]) -> Vec<Curve> {
    let mut curves = Vec::new();
    for method in [
        "exact",
        "yan14",
        "lod",
        "lobes",
        "smooth",
        "auto",
        "yan16",
        "wu25",
        "reference",
        "auto+prefilter",
        "prefiltered",
    ] {
        let mut params: Vec<&str> = Vec::new();
        for r in rows.iter().filter(|r| r.method == method) {
            if !params.contains(&r.param.as_str()) {
                params.push(&r.param);
            }
        }
        if params.is_empty() {
            continue;
        }
        let points = params
            .iter()
            .map(|p| {
                let sel: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.method == method && r.param == *p)
                    .collect();
                let n = sel.len() as f64;
                (
                    sel.iter().map(|r| r.secs_per_query).sum::<f64>() / n,
                    sel.iter().map(|r| r.err_mean).sum::<f64>() / n,
                )
            })
            .collect();
        let label = curve_label(method, &params);
        curves.push(Curve { label, points });
    }
    curves
}

/// A curve's legend: the method's display name and its parameters as measured (`κ = 2…5`
/// when they share a name, else listed).
fn curve_label(method: &str, params: &[&str]) -> String {
    let name = match method {
        "lobes" => "exact, flat triangles as lobes",
        "reference" => "reference MC",
        "auto+prefilter" => "auto, prefilter = true",
        "prefiltered" => "prefiltered, bin ratio",
        m => m,
    };
    let keyed: Vec<(&str, &str)> = params.iter().filter_map(|p| p.split_once('=')).collect();
    let shared = keyed.len() == params.len()
        && keyed.windows(2).all(|w| w[0].0 == w[1].0)
        && !keyed.is_empty()
        && !keyed.iter().any(|(_, v)| v.contains(' '));
    let detail = match params {
        [] | ["-"] => return name.to_string(),
        _ if shared && keyed.len() == 1 => format!("{} = {}", keyed[0].0, keyed[0].1),
        _ if shared => format!(
            "{} = {}…{}",
            keyed[0].0,
            keyed[0].1,
            keyed[keyed.len() - 1].1
        ),
        _ => params.join("; "),
    };
    let detail = detail.replace("β = ", "").replace("σr=0", "σr = 0");
    format!("{name} ({detail})")
}

/// `glints chart` without `--scene`: the P-NDF workload (`quick`: the small one) measured,
/// its table printed (and written as CSV to `csv`), `speed-accuracy.png` and
/// `time-vs-footprint.png` written in `out`.
pub fn run_pndf_charts(
    quick: bool,
    out: &Path,
    cache: &Path,
    csv: Option<&Path>,
) -> Result<(), String> {
    let w = if quick {
        Workload::quick()
    } else {
        Workload::full()
    };
    let maps = build_cases(&w, cache)?;
    let rows = run(&maps, Sweep::Curves)?;
    print!("{}", table(&rows));
    if let Some(p) = csv {
        write_csv(&rows, p)?;
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    log_log_chart(
        &out.join("speed-accuracy.png"),
        "P-NDF: error against time per query",
        SECONDS_PER_QUERY,
        LogAxis {
            desc: "mean of max|ΔD| / max D",
            unit: Unit::Percent,
        },
        &speed_accuracy_curves(&rows),
        &[],
    )?;
    // Large footprints, where the prefiltered pyramid serves queries.
    let large = build_cases(&Workload::large(), cache)?;
    let large_rows = run(&large, Sweep::Large)?;
    print!("{}", table(&large_rows));
    if let Some(p) = csv {
        write_csv(&large_rows, &p.with_file_name(csv_name_beside(p, "large")))?;
    }
    log_log_chart(
        &out.join("speed-accuracy-large.png"),
        "P-NDF at footprints of 16–64 texels: error against time per query",
        SECONDS_PER_QUERY,
        LogAxis {
            desc: "mean of max|ΔD| / max D (against exact)",
            unit: Unit::Percent,
        },
        &speed_accuracy_curves(&large_rows),
        &[],
    )?;
    footprint_chart(quick, out, csv)
}

/// The cost-against-footprint chart: [`footprint_timings`] over σ = 1, 2, 4 … 1024 texels
/// (`quick`: 0.5 s per method and size, else 2 s), its table printed (and written as CSV
/// beside `csv`), `time-vs-footprint.png` in `out`.
fn footprint_chart(quick: bool, out: &Path, csv: Option<&Path>) -> Result<(), String> {
    let sweep = FootprintSweep {
        size: FOOTPRINT_MAP,
        sigmas: (0..=10).map(|i| f64::from(1u32 << i)).collect(),
        max_queries: 2000,
        min_queries: 3,
        seconds_per_point: if quick { 0.5 } else { 2.0 },
        stop_above: FOOTPRINT_STOP,
    };
    let timings = footprint_timings(&sweep)?;
    print!("{}", footprint_table(&timings));
    if let Some(p) = csv {
        let path = p.with_file_name(csv_name_beside(p, "footprint"));
        glints::io::write_text(&path, &footprint_csv(&timings)).map_err(|e| e.to_string())?;
    }
    let (curves, notes) = footprint_curves(&timings, &sweep);
    log_log_chart(
        &out.join("time-vs-footprint.png"),
        &format!(
            "Time per query against footprint size (scratches {}², σr = 0.005)",
            sweep.size
        ),
        LogAxis {
            desc: "footprint σ (texels)",
            unit: Unit::Count,
        },
        SECONDS_PER_QUERY,
        &curves,
        &notes,
    )
}

/// The time axis of the P-NDF charts.
const SECONDS_PER_QUERY: LogAxis<'static> = LogAxis {
    desc: "seconds per query (1 thread)",
    unit: Unit::Seconds,
};

/// Side of the cost-against-footprint chart's map (wrap addressing): footprints up to
/// σ = 128 texels lie within one period (±3σ), larger ones span it. Its whole prefiltered
/// pyramid fits the default 512 MiB budget; 2048²'s does not (at σ = 256 the budget is
/// spent and the pyramid's footprints go to `exact`).
const FOOTPRINT_MAP: usize = 1024;
/// The cost-against-footprint chart times a method at no larger footprint once a query
/// took more than this (seconds): the next, twice as wide, would take up to 4× as long.
const FOOTPRINT_STOP: f64 = 0.5;

/// The methods of the cost-against-footprint chart, in legend order, with their labels.
const FOOTPRINT_METHODS: [(&str, &str); 9] = [
    ("exact", "exact"),
    ("yan14", "yan14"),
    ("lod", "lod"),
    ("auto", "auto (exact within 1 %, or smooth)"),
    ("auto+prefilter", "auto, prefilter = true"),
    ("prefiltered", "prefiltered (pyramid from σ = 16)"),
    ("yan16", "yan16"),
    ("wu25", "wu25"),
    ("smooth", "smooth"),
];

/// The cost-against-footprint chart's curves (per method, seconds per query against σ)
/// and its notes: the map and setup, and where a slow method stopped.
fn footprint_curves(
    timings: &[FootprintTiming],
    sweep: &FootprintSweep,
) -> (Vec<Curve>, Vec<String>) {
    let curves: Vec<Curve> = FOOTPRINT_METHODS
        .iter()
        .map(|(m, label)| Curve {
            label: label.to_string(),
            points: timings
                .iter()
                .filter(|t| t.method == *m)
                .map(|t| (t.sigma, t.secs_per_query))
                .collect(),
        })
        .filter(|c| !c.points.is_empty())
        .collect();
    let largest = sweep.sigmas.last().copied().unwrap_or(0.0);
    let mut stops: Vec<(f64, Vec<&str>)> = Vec::new();
    let mut capped = Vec::new();
    for (m, _) in FOOTPRINT_METHODS {
        let last = timings
            .iter()
            .filter(|t| t.method == m)
            .map(|t| t.sigma)
            .fold(0.0, f64::max);
        if let Some(cap) = smooth_beyond(m).filter(|&cap| cap < largest) {
            capped.push(format!("{m} past σ = {}", cap.round()));
        } else if last > 0.0 && last < largest {
            match stops.iter_mut().find(|(s, _)| *s == last) {
                Some((_, names)) => names.push(m),
                None => stops.push((last, vec![m])),
            }
        }
    }
    stops.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut notes = vec![
        format!(
            "{}² wrap map: σ ≥ {} spans its period",
            sweep.size,
            sweep.size / 4
        ),
        "index and pyramid built before timing".to_string(),
    ];
    if !capped.is_empty() {
        notes.push("smooth answers (the papers' 3σ caps), not drawn:".to_string());
        notes.push(format!("  {}", capped.join(", ")));
    }
    if !stops.is_empty() {
        notes.push(format!(
            "not timed past a point over {} ms a query:",
            sweep.stop_above * 1e3
        ));
        for (sigma, names) in stops {
            notes.push(format!("  {} after σ = {sigma}", names.join(", ")));
        }
    }
    (curves, notes)
}

/// The cost-against-footprint timings as a Markdown table: seconds per query, one row per
/// method, one column per σ (`-` where not timed).
fn footprint_table(timings: &[FootprintTiming]) -> String {
    let mut sigmas: Vec<f64> = timings.iter().map(|t| t.sigma).collect();
    sigmas.sort_by(f64::total_cmp);
    sigmas.dedup();
    let mut s = String::from("| method |");
    for sigma in &sigmas {
        s.push_str(&format!(" σ = {sigma} |"));
    }
    s.push_str(&format!("\n|---|{}\n", "---|".repeat(sigmas.len())));
    for (m, _) in FOOTPRINT_METHODS {
        s.push_str(&format!("| {m} |"));
        for sigma in &sigmas {
            match timings.iter().find(|t| t.method == m && t.sigma == *sigma) {
                Some(t) => s.push_str(&format!(" {:.2e} |", t.secs_per_query)),
                None => s.push_str(" - |"),
            }
        }
        s.push('\n');
    }
    s
}

/// The cost-against-footprint timings as CSV: `method,sigma,secs_per_query,queries`.
fn footprint_csv(timings: &[FootprintTiming]) -> String {
    let mut s = String::from("method,sigma,secs_per_query,queries\n");
    for t in timings {
        s.push_str(&format!(
            "{},{},{:.4e},{}\n",
            t.method, t.sigma, t.secs_per_query, t.queries
        ));
    }
    s
}

/// A CSV's name beside `csv` for the rows of `what`: `NAME-what.csv`.
fn csv_name_beside(csv: &Path, what: &str) -> String {
    let stem = csv
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("speed-accuracy");
    format!("{stem}-{what}.csv")
}

/// Brute-force rays per pixel of the chart.
pub const BRUTE_SPP: [u32; 6] = [4, 16, 64, 256, 1024, 4096];

/// `glints chart --scene`: measures, prints the table and the equal-error ratios, writes
/// `speed-accuracy-scene.png` in `out`.
pub fn run_scene_chart(
    width: usize,
    height: usize,
    reference_spp: u32,
    out: &Path,
    cache_dir: &Path,
) -> Result<(), String> {
    if width == 0 || height == 0 || width > 4096 || height > 4096 {
        return Err(format!(
            "scene chart: window {width}×{height} must be in 1..=4096 per side"
        ));
    }
    if reference_spp < 4 * BRUTE_SPP[BRUTE_SPP.len() - 1] {
        return Err(format!(
            "scene chart: --reference-spp {reference_spp} must be at least {}",
            4 * BRUTE_SPP[BRUTE_SPP.len() - 1]
        ));
    }
    let pndf = [
        (Method::Exact, 1),
        (Method::Yan14, 1),
        (Method::Smooth, 1),
        (Method::Auto, 1),
        (Method::Lod, 1),
        (Method::Yan16, 1),
        (Method::Wu25, 1),
        (Method::Prefiltered, 1),
        (Method::Exact, 4),
    ];
    let rows = measure(width, height, reference_spp, &BRUTE_SPP, &pndf, cache_dir)?;
    println!("demo window {width}×{height}, converged reference {reference_spp} rays/pixel");
    print!("{}", scene_table(&rows));
    let brute_times: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.method == "reference")
        .map(|r| (r.spp as f64, r.render_seconds))
        .collect();
    let (c, eq) = equal_error(&rows, reference_spp)
        .ok_or_else(|| "scene chart: no brute-force rows".to_string())?;
    println!(
        "brute-force noise constant c = {c:.1} (true rel. RMSE = c/√N); the reference's own \
         noise c/√{reference_spp} = {:.3}",
        c / (reference_spp as f64).sqrt()
    );
    let brute_setup = rows
        .iter()
        .filter(|r| r.method == "reference")
        .map(|r| r.setup_seconds)
        .sum::<f64>()
        / brute_times.len() as f64;
    print!("{}", equal_error_table(&eq, c, &brute_times, brute_setup));
    let mut curves = vec![Curve {
        label: format!("brute force ({}…{} rays/px)", BRUTE_SPP[0], BRUTE_SPP[5]),
        points: rows
            .iter()
            .filter(|r| r.method == "reference")
            .map(|r| (r.render_seconds, r.rel_rmse))
            .collect(),
    }];
    for m in [
        "exact",
        "yan14",
        "lod",
        "smooth",
        "auto",
        "yan16",
        "wu25",
        "prefiltered",
    ] {
        let label = match m {
            "exact" => "exact (1, 4 spp)".to_string(),
            "yan16" => "yan16 (rate 4, 1 spp)".to_string(),
            "wu25" => "wu25 (σr = 0, cluster θ = 0.004, 1 spp)".to_string(),
            _ => format!("{m} (1 spp)"),
        };
        curves.push(Curve {
            label,
            points: rows
                .iter()
                .filter(|r| r.method == m)
                .map(|r| (r.render_seconds, r.rel_rmse))
                .collect(),
        });
    }
    let (t0, t1) = (
        rows.iter()
            .map(|r| r.render_seconds)
            .fold(f64::INFINITY, f64::min),
        time_at_spp(&brute_times, 65536.0).unwrap_or(f64::NAN),
    );
    curves.push(Curve {
        label: "brute force c/√N, N = 4096…65536 (model)".to_string(),
        points: [4096.0, 16384.0, 65536.0]
            .iter()
            .map(|&n: &f64| {
                (
                    time_at_spp(&brute_times, n).unwrap_or(f64::NAN),
                    c / n.sqrt(),
                )
            })
            .collect(),
    });
    curves.push(Curve {
        label: format!("the reference's own noise c/√{reference_spp}"),
        points: vec![
            (t0, c / (reference_spp as f64).sqrt()),
            (t1, c / (reference_spp as f64).sqrt()),
        ],
    });
    for curve in &mut curves {
        if curve.points.len() == 1 {
            curve.label = curve.label.replace("(1, 4 spp)", "(1 spp)");
        }
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    log_log_chart(
        &out.join("speed-accuracy-scene.png"),
        &format!("Demo window {width}×{height}: error against render time"),
        LogAxis {
            desc: "render time (2 threads)",
            unit: Unit::Seconds,
        },
        LogAxis {
            desc: &format!("relative RMSE vs brute force at {reference_spp} rays/px"),
            unit: Unit::Percent,
        },
        &curves,
        &[],
    )
}

/// A line chart with a linear x axis (e.g. frame numbers) and a logarithmic y axis of a
/// fraction (ticks in percent, [`Unit::Percent`]), written to `path` (PNG, through a
/// temporary file), the legend in a column right of the plot; points with `y ≤ 0` are left
/// out.
pub fn lin_log_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<(), String> {
    load_font()?;
    let (x0, x1, y0, y1) = bounds(title, curves, |p| p.1 > 0.0)?;
    let yt = log_ticks(y0, y1, 1.5, MAX_LABELS);
    let entries: Vec<Entry<'_>> = curves
        .iter()
        .enumerate()
        .map(|(i, c)| Entry {
            label: &c.label,
            color: color(i),
            marker: false,
        })
        .collect();
    let width = PLOT_WIDTH + legend_width(&entries, &[]);
    write_chart(path, title, (width, 600), |root| {
        let body = root.titled(title, ("sans-serif", 24))?;
        let (plot, legend) = body.split_horizontally(PLOT_WIDTH);
        let mut chart = ChartBuilder::on(&plot)
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(100)
            .build_cartesian_2d(x0..x1, log_coord(&yt))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .max_light_lines(1)
            .x_label_formatter(&|v| {
                if v.fract() == 0.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v}")
                }
            })
            .y_label_formatter(&|v| tick_label(*v, Unit::Percent))
            .draw()?;
        for (i, c) in curves.iter().enumerate() {
            let p: Vec<(f64, f64)> = c.points.iter().copied().filter(|p| p.1 > 0.0).collect();
            chart.draw_series(LineSeries::new(p, color(i).stroke_width(2)))?;
        }
        draw_legend_column(&legend, 40, &entries, &[])
    })
}

/// One scene on the half-vector chart: its label and, at full resolution and for the block
/// means, the error of the constant and of the turning half vector and the smallest error
/// the reference resolves.
#[derive(Clone, Debug, PartialEq)]
pub struct HalfVectorBars {
    pub label: String,
    /// `[full resolution, block means]`.
    pub constant: [f64; 2],
    pub turning: [f64; 2],
    pub resolution: [f64; 2],
}

impl HalfVectorBars {
    /// The bars of `bench`'s one-sample `auto` rows, labelled `label`; `None` without them.
    pub fn from_bench(label: &str, bench: &ImageBench) -> Option<HalfVectorBars> {
        let row = |turning: bool| {
            bench
                .rows
                .iter()
                .find(|r| r.method == Method::Auto && r.spp == 1 && r.turning == turning)
                .map(|r| [r.rel_rmse, r.rel_rmse_blocks])
        };
        Some(HalfVectorBars {
            label: label.to_string(),
            constant: row(false)?,
            turning: row(true)?,
            resolution: [bench.resolution, bench.resolution_blocks],
        })
    }
}

/// Labels for scene files: their stems, less the prefix up to a `-` they all share.
pub fn scene_labels(scenes: &[PathBuf]) -> Vec<String> {
    let stems: Vec<String> = scenes
        .iter()
        .map(|p| {
            p.file_stem()
                .map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into())
        })
        .collect();
    let shared = match stems.as_slice() {
        [first, rest @ ..] if !rest.is_empty() => {
            let common = first
                .char_indices()
                .find(|&(i, c)| rest.iter().any(|s| !s[i..].starts_with(c)))
                .map_or(first.len(), |(i, _)| i);
            first[..common].rfind('-').map_or(0, |i| i + 1)
        }
        _ => 0,
    };
    stems.iter().map(|s| s[shared..].to_string()).collect()
}

/// Bar colours of the half-vector chart: constant (red), turning (blue); block means in the
/// [`lighter`] shade.
const CONSTANT: RGBColor = RGBColor(214, 39, 40);
const TURNING: RGBColor = RGBColor(31, 119, 180);

/// The half-vector chart: per scene, four bars on a log axis — the constant and the turning
/// half vector's error at full resolution, then of the block means — each labelled with its
/// value, the smallest error the reference resolves as a dashed line over each pair, the
/// legend to the right of the plot. An error below that is a marker under the line.
pub fn half_vector_chart(
    path: &Path,
    title: &str,
    y_label: &str,
    bars: &[HalfVectorBars],
) -> Result<(), String> {
    load_font()?;
    let values = bars
        .iter()
        .flat_map(|b| b.constant.iter().chain(&b.turning).chain(&b.resolution))
        .copied()
        .filter(|&v| v > 0.0 && v.is_finite());
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if bars.is_empty() || hi <= 0.0 {
        return Err(format!("chart {title}: nothing to plot"));
    }
    let yt = log_ticks(lo, hi, 2.5, MAX_LABELS);
    let y0 = yt.range.0;
    let n = bars.len() as f64;
    write_chart(path, title, (1150, 650), |root| {
        let (plot, legend) = root.split_horizontally(840);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.5..n - 0.5, log_coord(&yt))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .y_label_formatter(&|v| tick_label(*v, Unit::Percent))
            .draw()?;
        let label_style = TextStyle::from(("sans-serif", 13).into_font())
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        let width = 0.17;
        for (i, b) in bars.iter().enumerate() {
            let x = i as f64;
            // Full resolution left, block means right; constant then turning in each.
            for (k, (scale, offsets)) in [(0usize, [-0.36, -0.18]), (1, [0.04, 0.22])]
                .into_iter()
                .enumerate()
            {
                let shade = |c: RGBColor| if k == 0 { c } else { lighter(c) };
                for (value, color, dx) in [
                    (b.constant[scale], CONSTANT, offsets[0]),
                    (b.turning[scale], TURNING, offsets[1]),
                ] {
                    let (left, right) = (x + dx, x + dx + width);
                    let centre = (left + right) / 2.0;
                    let limit = b.resolution[scale];
                    if value < limit {
                        // Not resolved: a marker pointing down from the limit.
                        let (px, py) = chart.backend_coord(&(centre, limit));
                        plot.draw(&Polygon::new(
                            vec![(px - 7, py + 5), (px + 7, py + 5), (px, py + 17)],
                            color.filled(),
                        ))?;
                        plot.draw(&Text::new(
                            resolved(value, limit),
                            (px, py + 20),
                            TextStyle::from(("sans-serif", 13).into_font())
                                .pos(Pos::new(HPos::Center, VPos::Top)),
                        ))?;
                        continue;
                    }
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(left, y0), (right, value)],
                        shade(color).filled(),
                    )))?;
                    chart.draw_series(std::iter::once(Text::new(
                        percent(value),
                        (centre, value * 1.08),
                        label_style.clone(),
                    )))?;
                }
                let (a, z) = (x + offsets[0] - 0.02, x + offsets[1] + width + 0.02);
                chart.draw_series(DashedLineSeries::new(
                    [(a, b.resolution[scale]), (z, b.resolution[scale])],
                    6,
                    4,
                    BLACK.stroke_width(2),
                ))?;
            }
            let (px, py) = chart.backend_coord(&(x, y0));
            for (line, (text, size)) in [(b.label.as_str(), 18), ("per pixel | 8×8 blocks", 14)]
                .into_iter()
                .enumerate()
            {
                plot.draw(&Text::new(
                    text.to_string(),
                    (px, py + 8 + 22 * line as i32),
                    TextStyle::from(("sans-serif", size).into_font())
                        .pos(Pos::new(HPos::Center, VPos::Top)),
                ))?;
            }
        }
        let entries: [(&str, ShapeStyle); 5] = [
            ("constant half vector, per pixel", CONSTANT.filled()),
            ("turning half vector, per pixel", TURNING.filled()),
            ("constant, 8×8 block means", lighter(CONSTANT).filled()),
            ("turning, 8×8 block means", lighter(TURNING).filled()),
            (
                "smallest error the reference resolves",
                BLACK.stroke_width(2),
            ),
        ];
        let text = TextStyle::from(("sans-serif", 16).into_font());
        for (k, (label, style)) in entries.into_iter().enumerate() {
            let y = 90 + 34 * k as i32;
            if k == 4 {
                legend.draw(&PathElement::new(vec![(10, y + 9), (20, y + 9)], style))?;
                legend.draw(&PathElement::new(vec![(26, y + 9), (36, y + 9)], style))?;
            } else {
                legend.draw(&Rectangle::new([(10, y), (36, y + 18)], style))?;
            }
            legend.draw(&Text::new(label.to_string(), (46, y), text.clone()))?;
        }
        let y = 90 + 34 * 5;
        legend.draw(&Polygon::new(
            vec![(16, y + 3), (30, y + 3), (23, y + 15)],
            BLACK.filled(),
        ))?;
        legend.draw(&Text::new(
            "below it: not resolved".to_string(),
            (46, y),
            text.clone(),
        ))?;
        legend.draw(&Text::new(
            format!("{BLOCK}×{BLOCK} blocks: errors of the block means"),
            (10, y + 44),
            TextStyle::from(("sans-serif", 14).into_font()),
        ))?;
        Ok(())
    })
}

/// `color` at 45 % over white: the block means' shade.
fn lighter(color: RGBColor) -> RGBColor {
    let RGBColor(r, g, b) = color;
    let over = |c: u8| (c as f64 * 0.45 + 255.0 * 0.55).round() as u8;
    RGBColor(over(r), over(g), over(b))
}

/// `glints chart --image`: [`run_image_bench`] on every scene (references cached in
/// `cache_dir`), each table printed, the rows written as CSV to `csv`, and
/// `half-vector.png` in `out`: per scene, the one-sample `auto` image's error with the
/// constant and the turning half vector ([`half_vector_chart`]).
pub fn run_image_chart(
    scenes: &[PathBuf],
    reference_spp: u32,
    out: &Path,
    cache_dir: &Path,
    csv: Option<&Path>,
) -> Result<(), String> {
    let mut benches = Vec::new();
    for scene in scenes {
        let bench = run_image_bench(scene, reference_spp, cache_dir)?;
        println!("{}", image_table(&bench));
        benches.push(bench);
    }
    if let Some(p) = csv {
        glints::io::write_text(p, &image_csv(&benches)).map_err(|e| e.to_string())?;
    }
    let bars = scene_labels(scenes)
        .iter()
        .zip(&benches)
        .map(|(label, b)| {
            HalfVectorBars::from_bench(label, b)
                .ok_or_else(|| "chart --image: no one-sample auto rows".to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    half_vector_chart(
        &out.join("half-vector.png"),
        "One sample per pixel (auto): constant against turning half vector",
        &format!("relative RMSE vs the per-ray reference ({reference_spp} rays/px)"),
        &bars,
    )
}

#[cfg(test)]
mod tests {
    use super::{
        curve_label, decade_label, footprint_curves, log_ticks, scene_labels, tick_label,
        FootprintSweep, FootprintTiming, Unit, MAX_LABELS,
    };
    use std::path::PathBuf;

    #[test]
    fn scene_labels_drop_the_shared_prefix() {
        let paths =
            ["scenes/half-vector-glinty.toml", "half-vector-slopes.toml"].map(PathBuf::from);
        assert_eq!(scene_labels(&paths), ["glinty", "slopes"]);
        assert_eq!(scene_labels(&paths[..1]), ["half-vector-glinty"]);
        let unrelated = ["a-x.toml", "b-x.toml"].map(PathBuf::from);
        assert_eq!(scene_labels(&unrelated), ["a-x", "b-x"]);
    }

    #[test]
    fn curve_labels_name_the_parameters_measured() {
        assert_eq!(curve_label("exact", &["κ=2", "κ=5"]), "exact (κ = 2…5)");
        assert_eq!(curve_label("yan16", &["rate=4"]), "yan16 (rate = 4)");
        assert_eq!(curve_label("smooth", &["-"]), "smooth");
        assert_eq!(
            curve_label("prefiltered", &["β=0.5", "β=2"]),
            "prefiltered, bin ratio (0.5…2)"
        );
        assert_eq!(
            curve_label("wu25", &["σr=0", "G_r 5×5"]),
            "wu25 (σr = 0; G_r 5×5)"
        );
    }

    #[test]
    fn decade_ticks_read_as_people_write_them() {
        let cases: [(f64, Unit, &str); 22] = [
            (1.0, Unit::Count, "1"),
            (10.0, Unit::Count, "10"),
            (100.0, Unit::Count, "100"),
            (1000.0, Unit::Count, "1 k"),
            (1e4, Unit::Count, "10 k"),
            (1e6, Unit::Count, "1 M"),
            (1e9, Unit::Count, "1e9"),
            (0.01, Unit::Count, "0.01"),
            (1e-4, Unit::Count, "1e-4"),
            (1e-9, Unit::Seconds, "1 ns"),
            (1e-6, Unit::Seconds, "1 µs"),
            (1e-5, Unit::Seconds, "10 µs"),
            (1e-4, Unit::Seconds, "100 µs"),
            (0.01, Unit::Seconds, "10 ms"),
            (1.0, Unit::Seconds, "1 s"),
            (1000.0, Unit::Seconds, "1000 s"),
            (1e4, Unit::Seconds, "1e4 s"),
            (1e-3, Unit::Percent, "0.1 %"),
            (0.01, Unit::Percent, "1 %"),
            (1.0, Unit::Percent, "100 %"),
            (100.0, Unit::Percent, "10 000 %"),
            (1e-6, Unit::Percent, "1e-4 %"),
        ];
        for (v, unit, want) in cases {
            assert_eq!(tick_label(v, unit), want, "{v} {unit:?}");
        }
        // Decades computed in floating point land on their labels.
        assert_eq!(
            tick_label(10f64.powi(-5) * (1.0 + 1e-12), Unit::Seconds),
            "10 µs"
        );
        assert_eq!(tick_label(0.1 * 0.1 * 0.1, Unit::Seconds), "1 ms");
        assert_eq!(decade_label(-1, Unit::Seconds), "100 ms");
        assert_eq!(decade_label(-3, Unit::Percent), "0.1 %");
        assert_eq!(decade_label(5, Unit::Count), "100 k");
    }

    #[test]
    fn log_ticks_label_only_decades() {
        let t = log_ticks(1.0, 1024.0, 1.5, MAX_LABELS);
        assert_eq!(t.labelled, [1.0, 10.0, 100.0, 1000.0]);
        let labels: Vec<String> = t
            .labelled
            .iter()
            .map(|&v| tick_label(v, Unit::Count))
            .collect();
        assert_eq!(labels, ["1", "10", "100", "1 k"]);
        assert!((t.range.0 - 1.0 / 1.5).abs() < 1e-12 && (t.range.1 - 1536.0).abs() < 1e-9);
        // Minor ticks at 2…9 × each decade, none of them a decade, all inside the range.
        let has = |v: f64| t.minor.iter().any(|m| (m / v - 1.0).abs() < 1e-12);
        assert!(has(0.7) && has(2.0) && has(900.0));
        assert!(!has(2000.0) && !has(0.6));
        assert!(!t.minor.iter().any(|m| t.labelled.contains(m)));
        assert!(t.minor.iter().all(|&m| m >= t.range.0 && m <= t.range.1));
    }

    #[test]
    fn log_ticks_keep_two_decades_and_at_most_max_labels() {
        // Within one decade: widened to the decades on both sides.
        let t = log_ticks(3.0, 5.0, 1.5, MAX_LABELS);
        assert_eq!(
            (t.range, t.labelled.clone()),
            ((1.0, 10.0), vec![1.0, 10.0])
        );
        // One decade inside: widened on the side needing the smaller stretch (2.5 → 1).
        let t = log_ticks(3.0, 30.0, 1.2, MAX_LABELS);
        assert_eq!(t.labelled, [1.0, 10.0]);
        assert!((t.range.1 - 36.0).abs() < 1e-9);
        // Thirteen decades: every second one labelled, the others minor, no 2…9 ticks.
        let t = log_ticks(1e-9, 1e3, 1.0, MAX_LABELS);
        let k: Vec<i32> = t
            .labelled
            .iter()
            .map(|v| v.log10().round() as i32)
            .collect();
        assert_eq!(k, [-8, -6, -4, -2, 0, 2]);
        assert_eq!(t.minor.len(), 7);
        // Any range: at least two and at most MAX_LABELS labels, all distinct.
        for (lo, hi) in [
            (1e-7, 1e-6),
            (0.002, 5.0),
            (1e-12, 1e12),
            (7.0, 7.0),
            (0.5, 73.0),
        ] {
            let t = log_ticks(lo, hi, 1.5, MAX_LABELS);
            let n = t.labelled.len();
            assert!((2..=MAX_LABELS).contains(&n), "{lo}..{hi}: {n} labels");
            let mut labels: Vec<String> = t
                .labelled
                .iter()
                .map(|&v| tick_label(v, Unit::Seconds))
                .collect();
            labels.dedup();
            assert_eq!(labels.len(), n, "{lo}..{hi}");
        }
    }

    #[test]
    fn footprint_notes_name_where_slow_methods_stopped() {
        let sweep = FootprintSweep {
            size: 2048,
            sigmas: vec![1.0, 2.0, 4.0],
            max_queries: 1,
            min_queries: 1,
            seconds_per_point: 0.0,
            stop_above: 0.5,
        };
        let t = |method, sigma| FootprintTiming {
            method,
            sigma,
            secs_per_query: 1.0,
            queries: 1,
        };
        let timings = [
            t("exact", 1.0),
            t("exact", 2.0),
            t("yan14", 1.0),
            t("yan14", 2.0),
            t("lod", 1.0),
            t("smooth", 1.0),
            t("smooth", 2.0),
            t("smooth", 4.0),
        ];
        let (curves, notes) = footprint_curves(&timings, &sweep);
        let labels: Vec<&str> = curves.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["exact", "yan14", "lod", "smooth"]);
        assert_eq!(curves[0].points, [(1.0, 1.0), (2.0, 1.0)]);
        assert_eq!(
            notes[2..],
            [
                "not timed past a point over 500 ms a query:",
                "  lod after σ = 1",
                "  exact, yan14 after σ = 2"
            ]
        );
    }
}
