//! `slicc render`: draw an episode top-down from a trajectory CSV (`slicc eval --trajectory`
//! or `slicc transfer`),
//! as an SVG still (trails, footprints every few steps, the object, the target heading) or an
//! animated GIF.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use plotters::coord::Shift;
use plotters::prelude::*;

use slicc::train::eval::{TrajectoryStep, read_trajectory_csv};

use crate::CliResult;

/// Draw an episode top-down: both robots as oriented footprints, the carried object between
/// them, their trails and the target heading. `.svg` and `.png` give a still with footprints
/// along the way; `.gif` an animation.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A trajectory CSV written by `slicc eval --trajectory` or `slicc transfer`.
    #[arg(long, value_name = "FILE")]
    trajectory: PathBuf,
    /// Output file: .svg or .png (still) or .gif (animation).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Target heading θ* (rad) to draw [default: π/4, the paper's].
    #[arg(long, default_value_t = std::f64::consts::FRAC_PI_4, allow_hyphen_values = true, hide_default_value = true)]
    target_heading: f64,
    /// Draw every Nth step (footprints in the still, frames in the animation); at least 1.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// Robot whose footprint to draw.
    #[arg(long, default_value = "burger",
          value_parser = clap::builder::PossibleValuesParser::new(slicc::env::RobotProfile::NAMES))]
    robot: String,
    /// The object's length σ (m), to draw it at its own pose when the trajectory has one
    /// (physics); otherwise the object is drawn from robot to robot.
    #[arg(long, default_value_t = 0.5)]
    sigma: f64,
    /// A title above the picture (e.g. the target's name).
    #[arg(long)]
    title: Option<String>,
}

/// What the drawing needs beyond the steps.
struct Style<'a> {
    target: f64,
    /// Footprint (length along the heading, width) in metres, and whether it is round.
    footprint: (f64, f64, bool),
    sigma: f64,
    title: Option<&'a str>,
}

/// A point of the plane (m).
type Point = (f64, f64);

/// A robot footprint: its profile's `length x width` rectangle, or a disk for a round base,
/// with a nose marking its heading.
fn footprint(s: &[f64; 4], (length, width, round): (f64, f64, bool)) -> (Vec<Point>, [Point; 2]) {
    let (x, y, th) = (s[0], s[1], s[2]);
    let (c, sn) = (th.cos(), th.sin());
    let corner = |dx: f64, dy: f64| (x + dx * c - dy * sn, y + dx * sn + dy * c);
    let (hl, hw) = (length / 2.0, width / 2.0);
    let body = if round {
        (0..32)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 32.0;
                corner(hl * a.cos(), hl * a.sin())
            })
            .collect()
    } else {
        vec![
            corner(hl, hw),
            corner(-hl, hw),
            corner(-hl, -hw),
            corner(hl, -hw),
        ]
    };
    (body, [(x, y), corner(hl + 0.04, 0.0)])
}

/// One drawing of the episode up to step `upto`: the axes, the target heading, each robot's
/// trail, then the object and the robots at the footprint steps and at `upto`, and the legend.
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    steps: &[TrajectoryStep],
    upto: usize,
    bounds: (f64, f64, f64, f64),
    style: &Style,
    footprints_every: Option<usize>,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let s = &steps[upto];
    let prefix = style.title.map(|t| format!("{t}   ")).unwrap_or_default();
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!(
                "{prefix}t = {:.1} s   distance error {:.3} m",
                s.time, s.distance_error
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(bounds.0..bounds.1, bounds.2..bounds.3)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    draw_target_heading(&mut chart, &steps[0], style.target).map_err(e)?;
    draw_trails(&mut chart, &steps[..=upto]).map_err(e)?;
    let mut marks: Vec<usize> = match footprints_every {
        Some(k) => (0..=upto).step_by(k.max(1)).collect(),
        None => vec![],
    };
    marks.push(upto);
    for &k in &marks {
        let alpha = if k == upto { 1.0 } else { 0.35 };
        draw_team(&mut chart, &steps[k], alpha, style).map_err(e)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// A frame's axes: metres on both.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// What drawing on a chart of `DB` can fail with.
type DrawError<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

/// P blue, the followers red, orange, purple.
const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
];

/// The target heading `target`, dashed, from the robots' centroid at the `start`.
fn draw_target_heading<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    start: &TrajectoryStep,
    target: f64,
) -> Result<(), DrawError<DB>> {
    let n = start.states.len() as f64;
    let (sx, sy) = (
        start.states.iter().map(|q| q[0]).sum::<f64>() / n,
        start.states.iter().map(|q| q[1]).sum::<f64>() / n,
    );
    let len = 0.5;
    chart
        .draw_series(DashedLineSeries::new(
            vec![(sx, sy), (sx + len * target.cos(), sy + len * target.sin())],
            5,
            4,
            ShapeStyle::from(RGBColor(44, 160, 44)).stroke_width(2),
        ))?
        .label("target heading")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], RGBColor(44, 160, 44)));
    Ok(())
}

/// Each robot's path over `steps`, labelled with its role for the legend.
fn draw_trails<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    steps: &[TrajectoryStep],
) -> Result<(), DrawError<DB>> {
    let robots = steps[0].states.len();
    let labels: Vec<String> = slicc::env::task::agent_names(robots.saturating_sub(1).max(1))
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let role = if k == 0 { "prosocial" } else { "introspective" };
            format!("{name} ({role})")
        })
        .collect();
    for (which, label) in labels.iter().enumerate() {
        let col = COLOURS[which % COLOURS.len()];
        let trail: Vec<(f64, f64)> = steps
            .iter()
            .map(|s| (s.states[which][0], s.states[which][1]))
            .collect();
        chart
            .draw_series(LineSeries::new(trail, col.mix(0.6)))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col));
    }
    Ok(())
}

/// The object and every robot's footprint at one step, at opacity `alpha`.
fn draw_team<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &TrajectoryStep,
    alpha: f64,
    style: &Style,
) -> Result<(), DrawError<DB>> {
    // The object: at its own pose if simulated as a bar, else from robot to robot (a team's
    // plate as the outline through its grips).
    let bar = match st.object {
        Some([ox, oy, oth]) if st.states.len() == 2 => {
            let (dx, dy) = (style.sigma / 2.0 * oth.cos(), style.sigma / 2.0 * oth.sin());
            vec![(ox - dx, oy - dy), (ox + dx, oy + dy)]
        }
        _ => outline(&st.states),
    };
    chart.draw_series(std::iter::once(PathElement::new(
        bar,
        ShapeStyle::from(RGBColor(120, 80, 40).mix(alpha)).stroke_width(3),
    )))?;
    for (k, s4) in st.states.iter().enumerate() {
        let col = COLOURS[k % COLOURS.len()];
        let (body, nose) = footprint(s4, style.footprint);
        chart.draw_series(std::iter::once(Polygon::new(
            body,
            col.mix(alpha * 0.8).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            nose.to_vec(),
            ShapeStyle::from(BLACK.mix(alpha)).stroke_width(2),
        )))?;
    }
    Ok(())
}

/// The object drawn between the robots: the bar from P to I, or for a team the closed
/// outline through every robot, in order of angle around their centroid.
fn outline(states: &[[f64; 4]]) -> Vec<(f64, f64)> {
    if states.len() <= 2 {
        return states.iter().map(|q| (q[0], q[1])).collect();
    }
    let n = states.len() as f64;
    let cx = states.iter().map(|q| q[0]).sum::<f64>() / n;
    let cy = states.iter().map(|q| q[1]).sum::<f64>() / n;
    let mut points: Vec<(f64, f64)> = states.iter().map(|q| (q[0], q[1])).collect();
    points.sort_by(|a, b| {
        (a.1 - cy)
            .atan2(a.0 - cx)
            .total_cmp(&(b.1 - cy).atan2(b.0 - cx))
    });
    points.push(points[0]);
    points
}

/// The whole episode in one picture, with footprints every `a.every` steps.
fn still<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    steps: &[TrajectoryStep],
    bounds: (f64, f64, f64, f64),
    style: &Style,
    every: usize,
) -> Result<(), String> {
    frame(&root, steps, steps.len() - 1, bounds, style, Some(every))
}

pub fn run(a: RenderArgs) -> CliResult {
    crate::plots::register_font();
    let robot = slicc::env::RobotProfile::named(&a.robot).expect("clap checked the name");
    slicc::error::check::positive("--sigma", a.sigma)?;
    if !a.target_heading.is_finite() {
        return Err(format!(
            "--target-heading {}: a finite angle in radians is needed",
            a.target_heading
        )
        .into());
    }
    let style = Style {
        target: a.target_heading,
        footprint: (robot.length, robot.width, robot.round),
        sigma: a.sigma,
        title: a.title.as_deref(),
    };
    let steps = read_trajectory_csv(&a.trajectory).map_err(|e| e.to_string())?;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in &steps {
        for q in &s.states {
            x0 = x0.min(q[0]);
            x1 = x1.max(q[0]);
            y0 = y0.min(q[1]);
            y1 = y1.max(q[1]);
        }
    }
    // Equal scale on both axes, with room for footprints.
    let pad = 0.3;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let half = ((x1 - x0).max((y1 - y0) * 1.6) / 2.0 + pad).max(0.6);
    let bounds = (cx - half, cx + half, cy - half / 1.6, cy + half / 1.6);
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(format!(
            "--out {}: the directory {} does not exist (create it first)",
            a.out.display(),
            dir.display()
        )
        .into());
    }
    if !matches!(ext.as_str(), "svg" | "png" | "gif") {
        return Err(format!(
            "--out {}: use a .svg or .png (stills) or .gif (animation) file name",
            a.out.display()
        )
        .into());
    }
    // Drawn into a file beside the output, renamed over it once whole: a killed render
    // leaves the previous picture, not a truncated one.
    let partial = partial_path(&a.out, &ext);
    let drawn = draw(&a, &ext, &partial, &steps, bounds, &style);
    let done = drawn.and_then(|()| {
        std::fs::File::open(&partial)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&partial, &a.out))
            .map_err(|e| format!("{}: {e}", a.out.display()).into())
    });
    if done.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    done?;
    eprintln!("{} steps drawn: {}", steps.len(), a.out.display());
    Ok(ExitCode::SUCCESS)
}

/// GIF frames above which `render` says how long it may take and how to draw fewer.
const MANY_FRAMES: usize = 2000;

/// `.NAME.partial-PID.EXT` beside `out` (the extension kept: the image encoder reads it).
fn partial_path(out: &std::path::Path, ext: &str) -> PathBuf {
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("render");
    let name = format!(".{stem}.partial-{}.{ext}", std::process::id());
    out.with_file_name(name)
}

/// Draws the still or the animation `ext` names into `path`, with a progress bar over an
/// animation's frames.
fn draw(
    a: &RenderArgs,
    ext: &str,
    path: &std::path::Path,
    steps: &[TrajectoryStep],
    bounds: (f64, f64, f64, f64),
    style: &Style,
) -> Result<(), Box<dyn std::error::Error>> {
    let size = (960, 600);
    let every = a.every as usize;
    match ext {
        "svg" => still(
            SVGBackend::new(path, size).into_drawing_area(),
            steps,
            bounds,
            style,
            every,
        )?,
        "png" => still(
            BitMapBackend::new(path, size).into_drawing_area(),
            steps,
            bounds,
            style,
            every,
        )?,
        _ => {
            let frames = steps.len().div_ceil(every) + 1;
            if frames > MANY_FRAMES {
                eprintln!(
                    "warning: {frames} frames ({} steps, --every {every}): this takes a while and \
                     makes a large GIF; --every {} draws about {MANY_FRAMES}",
                    steps.len(),
                    steps.len().div_ceil(MANY_FRAMES)
                );
            }
            let root = BitMapBackend::gif(path, size, 100)
                .map_err(|e| format!("{}: {e}", a.out.display()))?
                .into_drawing_area();
            // A bar where the animation takes more than a few seconds.
            let bar = if frames < 200 {
                indicatif::ProgressBar::hidden()
            } else {
                indicatif::ProgressBar::with_draw_target(
                    Some(frames as u64),
                    indicatif::ProgressDrawTarget::stderr_with_hz(4),
                )
            };
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "[{elapsed_precise}] {bar:30.cyan/blue} {pos}/{len} frames (eta {eta})",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            let mut k = 0;
            while k < steps.len() {
                frame(&root, steps, k, bounds, style, None)?;
                bar.inc(1);
                k += every;
            }
            frame(&root, steps, steps.len() - 1, bounds, style, None)?;
            bar.finish_and_clear();
        }
    }
    Ok(())
}
