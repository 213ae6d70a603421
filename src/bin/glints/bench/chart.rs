//! `glints chart`: speed–accuracy charts as PNG (plotters, bitmap backend, DejaVu Sans), at
//! the P-NDF level (from [`super::workload`]) and the scene level (from [`super::scene`]).

use super::scene::{equal_error, equal_error_table, measure, scene_table, time_at_spp};
use super::workload::{
    build_cases, footprint_timings, run, table, write_csv, Row, Sweep, Workload,
};
use glints::ndf::Method;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;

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
    write_png(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1000, 700)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| format!("chart {title}: {e}");
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(
                (x0 / 2.0..x1 * 2.0).log_scale(),
                (y0 / 3.0..y1 * 3.0).log_scale(),
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(err)?;
        for (i, c) in curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let p: Vec<(f64, f64)> = c
                .points
                .iter()
                .cloned()
                .filter(|p| p.0 > 0.0 && p.1 > 0.0)
                .collect();
            chart
                .draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))
                .map_err(err)?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(p.into_iter().map(|q| Circle::new(q, 4, color.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)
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
    write_png(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1000, 600)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| format!("chart {title}: {e}");
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (y0 / 2.0..y1 * 2.0).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .max_light_lines(1)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(err)?;
        for (i, c) in curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let p: Vec<(f64, f64)> = c.points.iter().copied().filter(|p| p.1 > 0.0).collect();
            chart
                .draw_series(LineSeries::new(p, color.stroke_width(2)))
                .map_err(err)?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerMiddle)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)
    })
}

#[cfg(test)]
mod tests {
    use super::curve_label;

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
