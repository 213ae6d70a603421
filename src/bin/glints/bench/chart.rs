//! `glints chart`: speed–accuracy charts as PNG (plotters, bitmap backend, DejaVu Sans), at
//! the P-NDF level (from [`super::workload`]) and the scene level (from [`super::scene`]);
//! and the half-vector chart, the image error of the constant and the turning half vector
//! per scene (from [`super::image`]).

use super::image::{image_csv, image_table, percent, resolved, run_image_bench, ImageBench, BLOCK};
use super::scene::{equal_error, equal_error_table, measure, scene_table, time_at_spp};
use super::workload::{
    build_cases, footprint_timings, run, table, write_csv, Row, Sweep, Workload,
};
use glints::ndf::Method;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};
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

/// Every chart's frame on `area`: the caption `title` in `caption_size` points, a 15-pixel
/// margin, `x_label_area` pixels under the plot for the x axis and 80 left of it for the y.
fn chart_frame<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &'b str,
    caption_size: u32,
    x_label_area: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, ("sans-serif", caption_size))
        .margin(15)
        .x_label_area_size(x_label_area)
        .y_label_area_size(80);
    builder
}

/// One curve of a line chart: `points` joined in `color`, with its entry in the legend.
fn draw_line<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: Vec<(f64, f64)>,
    label: &str,
    color: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .draw_series(LineSeries::new(points, color.stroke_width(2)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    Ok(())
}

/// A line chart's legend at `position`: a white box, 80 % opaque, a black border and
/// 18-point labels.
fn draw_legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 18))
        .draw()
}

/// A log–log line chart of `curves`, written to `path` (PNG, through a temporary file).
pub fn log_log_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<(), String> {
    load_font()?;
    let (x0, x1, y0, y1) = bounds(title, curves, |p| p.0 > 0.0 && p.1 > 0.0)?;
    write_chart(path, title, (1000, 700), |root| {
        let mut chart = chart_frame(root, title, 26, 50).build_cartesian_2d(
            (x0 / 2.0..x1 * 2.0).log_scale(),
            (y0 / 3.0..y1 * 3.0).log_scale(),
        )?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for (i, c) in curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let p: Vec<(f64, f64)> = c
                .points
                .iter()
                .cloned()
                .filter(|p| p.0 > 0.0 && p.1 > 0.0)
                .collect();
            draw_line(&mut chart, p.clone(), &c.label, color)?;
            chart.draw_series(p.into_iter().map(|q| Circle::new(q, 4, color.filled())))?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        Ok(())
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
        "seconds per query (1 thread)",
        "mean of max|ΔD| / max D",
        &speed_accuracy_curves(&rows),
    )?;
    // Large footprints, where the prefiltered pyramid serves queries.
    let large = build_cases(&Workload::large(), cache)?;
    let large_rows = run(&large, Sweep::Large)?;
    print!("{}", table(&large_rows));
    if let Some(p) = csv {
        write_csv(&large_rows, &p.with_file_name(large_csv_name(p)))?;
    }
    log_log_chart(
        &out.join("speed-accuracy-large.png"),
        "P-NDF at footprints of 16–64 texels: error against time per query",
        "seconds per query (1 thread)",
        "mean of max|ΔD| / max D (against exact)",
        &speed_accuracy_curves(&large_rows),
    )?;
    let size = if quick { 128 } else { 512 };
    let sigmas: &[f64] = if quick {
        &[0.5, 1.0, 2.0, 4.0, 8.0]
    } else {
        &[0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0]
    };
    let timings = footprint_timings(size, sigmas, if quick { 200 } else { 50 })?;
    let curves: Vec<Curve> = ["exact", "yan14", "lod", "smooth", "auto", "yan16", "wu25"]
        .iter()
        .map(|m| Curve {
            label: m.to_string(),
            points: timings
                .iter()
                .filter(|t| t.0 == *m)
                .map(|t| (t.1, t.2))
                .collect(),
        })
        .collect();
    for c in &curves {
        println!("{}: {:?}", c.label, c.points);
    }
    log_log_chart(
        &out.join("time-vs-footprint.png"),
        &format!("Time per query against footprint size (scratches {size}², σr = 0.005)"),
        "footprint σ (texels)",
        "seconds per query (1 thread)",
        &curves,
    )
}

/// The large-footprint table's CSV name beside `csv`: `NAME-large.csv`.
fn large_csv_name(csv: &Path) -> String {
    let stem = csv
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("speed-accuracy");
    format!("{stem}-large.csv")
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
        "render seconds (2 threads)",
        &format!("relative RMSE vs brute force at {reference_spp} rays/px"),
        &curves,
    )
}

/// A line chart with a linear x axis (e.g. frame numbers) and a logarithmic y axis, written
/// to `path` (PNG, through a temporary file); points with `y ≤ 0` are left out.
pub fn lin_log_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<(), String> {
    load_font()?;
    let (x0, x1, y0, y1) = bounds(title, curves, |p| p.1 > 0.0)?;
    write_chart(path, title, (1000, 600), |root| {
        let mut chart = chart_frame(root, title, 24, 50)
            .build_cartesian_2d(x0..x1, (y0 / 2.0..y1 * 2.0).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .max_light_lines(1)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for (i, c) in curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let p: Vec<(f64, f64)> = c.points.iter().copied().filter(|p| p.1 > 0.0).collect();
            draw_line(&mut chart, p, &c.label, color)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerMiddle)?;
        Ok(())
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

/// A percentage for a log axis's tick: whole from 1 %, else with the decimals it needs.
fn axis_percent(v: f64) -> String {
    let p = 100.0 * v;
    if p >= 0.995 {
        format!("{p:.0} %")
    } else if p >= 0.0995 {
        format!("{p:.1} %")
    } else {
        format!("{p:.2} %")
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
    let (y0, y1) = (lo / 2.5, hi * 2.5);
    let n = bars.len() as f64;
    write_chart(path, title, (1150, 650), |root| {
        let (plot, legend) = root.split_horizontally(840);
        let mut chart = chart_frame(&plot, title, 22, 60)
            .build_cartesian_2d(-0.5..n - 0.5, (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .y_label_formatter(&|v| axis_percent(*v))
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
    use super::{axis_percent, curve_label, scene_labels};
    use std::path::PathBuf;

    #[test]
    fn scene_labels_drop_the_shared_prefix() {
        let paths =
            ["scenes/half-vector-glinty.toml", "half-vector-slopes.toml"].map(PathBuf::from);
        assert_eq!(scene_labels(&paths), ["glinty", "slopes"]);
        assert_eq!(scene_labels(&paths[..1]), ["half-vector-glinty"]);
        let unrelated = ["a-x.toml", "b-x.toml"].map(PathBuf::from);
        assert_eq!(scene_labels(&unrelated), ["a-x", "b-x"]);
        assert_eq!(axis_percent(0.1), "10 %");
        assert_eq!(axis_percent(0.005), "0.5 %");
        assert_eq!(axis_percent(0.0002), "0.02 %");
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
}
