//! Report figures with plotters: mean curves with 95% bands per algorithm, as PNG and SVG.
//! Text is rendered from the embedded DejaVu Sans, so no system fonts are needed.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use slicc::experiment::report::GroupSummary;
use slicc::experiment::stats::Band;

const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Makes the embedded DejaVu Sans the "sans-serif" font (once).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// One curve: x positions and its band.
pub struct Curve<'a> {
    /// Legend label.
    pub label: String,
    /// x of each point.
    pub x: Vec<f64>,
    /// The band (mean, lo, hi) at each x.
    pub band: &'a Band,
    /// Colour index.
    pub color: usize,
    /// Dashed (for greedy-evaluation curves).
    pub dashed: bool,
}

fn thin(n: usize, max: usize) -> Vec<usize> {
    let step = n.div_ceil(max.max(1)).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    y_range: Option<(f64, f64)>,
    curves: &[Curve],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for c in curves {
        for (i, &x) in c.x.iter().enumerate() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(c.band.lo[i]);
            y1 = y1.max(c.band.hi[i]);
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.05).max(1e-3);
    let (y0, y1) = match y_range {
        Some((lo, hi)) => (lo + pad, hi - pad),
        None => (y0, y1),
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1.max(x0 + 1.0), (y0 - pad)..(y1 + pad))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .draw()
        .map_err(e)?;
    for c in curves {
        let color = PALETTE[c.color % PALETTE.len()];
        let idx = thin(c.x.len(), 600);
        let mut poly: Vec<(f64, f64)> = idx.iter().map(|&i| (c.x[i], c.band.hi[i])).collect();
        poly.extend(idx.iter().rev().map(|&i| (c.x[i], c.band.lo[i])));
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                color.mix(0.18).filled(),
            )))
            .map_err(e)?;
        let points: Vec<(f64, f64)> = idx.iter().map(|&i| (c.x[i], c.band.mean[i])).collect();
        let style = ShapeStyle::from(color).stroke_width(2);
        if c.dashed {
            chart
                .draw_series(DashedLineSeries::new(points, 6, 4, style))
                .map_err(e)?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    // Dashed in the legend too, so a dashed curve can be told from its twin.
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (7, 0)], color)
                        + PathElement::new(vec![(11, 0), (18, 0)], color)
                });
        } else {
            chart
                .draw_series(LineSeries::new(points, style))
                .map_err(e)?
                .label(c.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// Writes `<dir>/<stem>.png` and `<dir>/<stem>.svg`.
pub fn figure(
    dir: &Path,
    stem: &str,
    title: &str,
    y_label: &str,
    y_range: Option<(f64, f64)>,
    curves: &[Curve],
) -> Result<(), String> {
    register_font();
    let png = dir.join(format!("{stem}.png"));
    draw(
        BitMapBackend::new(&png, (960, 600)).into_drawing_area(),
        title,
        y_label,
        y_range,
        curves,
    )
    .map_err(|e| format!("{}: {e}", png.display()))?;
    let svg = dir.join(format!("{stem}.svg"));
    draw(
        SVGBackend::new(&svg, (960, 600)).into_drawing_area(),
        title,
        y_label,
        y_range,
        curves,
    )
    .map_err(|e| format!("{}: {e}", svg.display()))?;
    Ok(())
}

/// The three report figures; returns `(title, file)` pairs for the Markdown.
pub fn report_figures(
    dir: &Path,
    groups: &[GroupSummary],
    window: usize,
) -> Result<Vec<(&'static str, &'static str)>, String> {
    let episodes = |n: usize| (1..=n).map(|e| e as f64).collect::<Vec<_>>();
    let curves = |f: fn(&GroupSummary) -> &Band| -> Vec<Curve> {
        groups
            .iter()
            .enumerate()
            .map(|(k, g)| Curve {
                label: g.label.clone(),
                x: episodes(f(g).mean.len()),
                band: f(g),
                color: k,
                dashed: false,
            })
            .collect()
    };
    figure(
        dir,
        "reward",
        &format!("Average reward per episode ({window}-episode moving average; paper Fig. 5)"),
        "episode reward (r^P + r^I, or r^g)",
        None,
        &curves(|g| &g.reward),
    )?;
    let mut success = curves(|g| &g.success);
    for c in &mut success {
        c.label = format!("{} (training)", c.label);
    }
    for (k, g) in groups.iter().enumerate() {
        if !g.eval_episodes.is_empty() {
            success.push(Curve {
                label: format!("{} (greedy)", g.label),
                x: g.eval_episodes.iter().map(|&e| e as f64).collect(),
                band: &g.eval_success,
                color: k,
                dashed: true,
            });
        }
    }
    figure(
        dir,
        "success",
        &format!("Success ratio (training: {window}-episode moving average; paper Fig. 6)"),
        "success ratio",
        Some((-0.02, 1.02)),
        &success,
    )?;
    figure(
        dir,
        "length",
        &format!("Episode length ({window}-episode moving average)"),
        "steps",
        None,
        &curves(|g| &g.length),
    )?;
    Ok(vec![
        ("Average reward per episode (Fig. 5)", "reward.svg"),
        ("Success ratio (Fig. 6)", "success.svg"),
        ("Episode length", "length.svg"),
    ])
}
