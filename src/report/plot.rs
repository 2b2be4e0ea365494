//! The log-log plot of error against time per image, one curve per estimator and
//! setting, with the reference's noise floor and the crossovers, as SVG and PNG.
//!
//! plotters draws both from the same code. Its default features find system fonts
//! through font-kit, which a fresh CI machine may not have; here text is drawn by
//! ab_glyph from DejaVu Sans embedded in the binary (the `dejavu` crate), so the PNG
//! needs no font on the machine. The SVG names the family `sans-serif` and leaves the
//! glyphs to the viewer. The PNG is a [`Picture`], staged like every other picture.

use super::{CrossoverKind, EstimatorKind, Report};
use crate::lights::Intensity;
use crate::output::{self, Staged};
use crate::partition::Method;
use crate::picture::Picture;
use clap::ValueEnum;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io;
use std::path::{Path, PathBuf};

pub const SIZE: (u32, u32) = (1200, 660);
const FONT: &str = "sans-serif";

/// Register the embedded font with plotters, once.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans is a valid font"));
    });
}

/// Moment-preserving lights are drawn dashed, summed ones solid.
fn intensity_dash(i: Option<Intensity>) -> bool {
    i == Some(Intensity::Moment)
}

/// Sampling is black; each partition method gets the next colour of a palette
/// (Tableau 10's first colours), in the order `Method` lists them, so a new method
/// needs no entry here.
fn colour(estimator: EstimatorKind, method: Option<Method>) -> RGBColor {
    const PALETTE: [RGBColor; 6] = [
        RGBColor(31, 110, 200),
        RGBColor(230, 120, 0),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
    ];
    match (estimator, method) {
        (EstimatorKind::Lights, Some(m)) => {
            let index = Method::value_variants().iter().position(|v| *v == m).unwrap_or(0);
            PALETTE[index % PALETTE.len()]
        }
        (EstimatorKind::SourcesMap | EstimatorKind::SourcesLights, _) => RGBColor(214, 39, 40),
        _ => RGBColor(20, 20, 20),
    }
}

/// A percentage with as many decimals as its size needs: `120%`, `5%`, `0.3%`, `0.02%`.
fn percent(v: f64) -> String {
    let p = 100.0 * v;
    let decimals = if p >= 1.0 { 0 } else { (-p.log10()).ceil() as usize };
    format!("{p:.decimals$}%")
}

fn seconds(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0} s")
    } else if v >= 1e-3 {
        format!("{:.0} ms", v * 1e3)
    } else {
        format!("{:.0} us", v * 1e6)
    }
}

/// Whether `v` is 1, 2 or 5 times a power of ten: the only ticks labelled, so that a
/// narrow log axis does not crowd its labels into each other.
fn is_round(v: f64) -> bool {
    let m = v / 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().any(|r| (m - r).abs() < 1e-6 * r)
}

/// Axis range in log space: the data's with a margin of `pad` (a factor) each side.
fn log_range(values: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
    let (lo, hi) =
        values.filter(|v| *v > 0.0 && v.is_finite()).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi { 1e-3..1.0 } else { lo / pad..hi * pad }
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
enum Key {
    Line { colour: RGBColor, width: u32, dashed: bool, filled: bool },
    Cross(RGBColor),
}

const CROSS_RED: RGBColor = RGBColor(200, 0, 40);
const NOISE_GREY: RGBColor = RGBColor(120, 120, 120);

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, report: &Report) -> io::Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| io::Error::other(format!("drawing the plot: {err}"));
    root.fill(&WHITE).map_err(e)?;
    let title =
        format!("{} on {} ({}x{}): error against time", report.probe, report.scene, report.width, report.height);
    // A little room above the title: ab_glyph's text box is measured from the baseline up.
    let root = root.margin(10, 0, 0, 0).titled(&title, (FONT, 24)).map_err(e)?;
    // The legend gets a panel of its own beside the chart, so that it never hides a curve.
    let (chart_area, legend_area) = root.split_horizontally(SIZE.0 - LEGEND_WIDTH);
    let noise = report.reference.noise_rel_rmse;
    let xs = log_range(report.points.iter().map(|p| p.seconds), 1.4);
    let ys = log_range(report.points.iter().map(|p| p.rel_rmse).chain([noise]), 1.6);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(14)
        .x_label_area_size(56)
        .y_label_area_size(78)
        .build_cartesian_2d(xs.clone().log_scale(), ys.clone().log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("time per image: setup (conversion or sampling tables) + render")
        .y_desc("relative RMSE against the reference")
        .x_label_formatter(&|v| if is_round(*v) { seconds(*v) } else { String::new() })
        .y_label_formatter(&|v| if is_round(*v) { percent(*v) } else { String::new() })
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(e)?;
    let mut legend: Vec<(String, Key)> = Vec::new();

    if noise > 0.0 {
        chart
            .draw_series(DashedLineSeries::new([(xs.start, noise), (xs.end, noise)], 8, 6, NOISE_GREY.stroke_width(2)))
            .map_err(e)?;
        legend.push((
            format!("reference noise floor ({} spp, {})", report.reference.spp, percent(noise)),
            Key::Line { colour: NOISE_GREY, width: 2, dashed: true, filled: false },
        ));
    }

    for (name, points) in report.curves() {
        let first = points[0];
        let c = colour(first.estimator, first.method);
        let sampled = matches!(first.estimator, EstimatorKind::Probe | EstimatorKind::SourcesMap);
        let width = if sampled { 3 } else { 2 };
        let style = c.stroke_width(width);
        let line: Vec<(f64, f64)> = points.iter().map(|p| (p.seconds, p.rel_rmse.max(ys.start))).collect();
        let dashed = intensity_dash(first.intensity) || first.estimator == EstimatorKind::SourcesLights;
        if dashed {
            chart.draw_series(DashedLineSeries::new(line.clone(), 10, 5, style)).map_err(e)?;
        } else {
            chart.draw_series(LineSeries::new(line.clone(), style)).map_err(e)?;
        }
        let marker = if dashed { c.stroke_width(2) } else { c.filled() };
        chart.draw_series(line.iter().map(|&p| Circle::new(p, 3, marker))).map_err(e)?;
        legend.push((
            match first.estimator {
                EstimatorKind::Probe => "probe: map + BSDF sampling (MIS)".to_string(),
                EstimatorKind::SourcesMap => "sources exact + residual map (MIS)".to_string(),
                EstimatorKind::SourcesLights => "sources + (N - sources) residual lights".to_string(),
                EstimatorKind::Lights => name.clone(),
            },
            Key::Line { colour: c, width, dashed, filled: !dashed },
        ));
        // The sweep parameter beside every other point of the two reference curves,
        // so that a time can be read as a count.
        let annotate = sampled
            || first.estimator == EstimatorKind::SourcesLights
            || (first.method == Some(Method::MedianCut) && first.intensity == Some(Intensity::Sum));
        if annotate {
            let probe = sampled;
            // The sources' lights stand almost on one time (the split's): labels to their left.
            let offset = match (probe, first.estimator) {
                (true, _) => (7, 0),
                (false, EstimatorKind::SourcesLights) => (-46, -7),
                (false, _) => (-6, -19),
            };
            let font = (FONT, 13).into_font().color(&c);
            let labels =
                points.iter().zip(&line).filter(|(p, _)| p.parameter().trailing_zeros() % 2 == 0).map(|(p, &at)| {
                    let text = if probe { format!("{} spp", p.parameter()) } else { format!("n={}", p.parameter()) };
                    EmptyElement::at(at) + Text::new(text, offset, font.clone())
                });
            chart.draw_series(labels).map_err(e)?;
        }
    }

    let crossings: Vec<(&str, f64, f64)> = report
        .crossovers
        .iter()
        .filter(|c| c.kind == CrossoverKind::Crosses)
        .filter_map(|c| Some((c.curve.as_str(), c.seconds?, c.rel_rmse?)))
        .collect();
    if !crossings.is_empty() {
        chart
            .draw_series(crossings.iter().map(|&(_, t, err)| Cross::new((t, err), 9, CROSS_RED.stroke_width(3))))
            .map_err(e)?;
        legend.push(("crossover: lights stop beating sampling".into(), Key::Cross(CROSS_RED)));
    }
    draw_legend(&legend_area, &legend, report).map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

const LEGEND_WIDTH: u32 = 330;

/// The legend panel: a key per curve, then one line per lights curve on how it
/// compares with sampling.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Key)],
    report: &Report,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = (FONT, 14).into_font();
    let (x0, mut y) = (8i32, 30i32);
    for (label, key) in entries {
        match *key {
            Key::Line { colour, width, dashed, filled } => {
                let style = colour.stroke_width(width);
                let segments: &[(i32, i32)] = if dashed { &[(0, 8), (12, 20), (24, 30)] } else { &[(0, 30)] };
                for &(a, b) in segments {
                    area.draw(&PathElement::new(vec![(x0 + a, y), (x0 + b, y)], style))?;
                }
                let marker = if filled { colour.filled() } else { colour.stroke_width(2) };
                if colour != NOISE_GREY {
                    area.draw(&Circle::new((x0 + 15, y), 3, marker))?;
                }
            }
            Key::Cross(colour) => area.draw(&Cross::new((x0 + 15, y), 6, colour.stroke_width(3)))?,
        }
        area.draw(&Text::new(label.clone(), (x0 + 40, y - 8), font.clone()))?;
        y += 24;
    }
    y += 14;
    area.draw(&Text::new("solid: intensity sum; dashed: moment", (x0, y), font.clone()))?;
    y += 20;
    area.draw(&Text::new("lights' setup = conversion", (x0, y), font.clone()))?;
    y += 34;
    area.draw(&Text::new("lights against sampling:", (x0, y), font.clone()))?;
    y += 22;
    for c in &report.crossovers {
        let curve = c.curve.trim_start_matches("lights ");
        let verdict = match c.kind {
            CrossoverKind::Crosses => {
                format!("better up to {} ({})", seconds(c.seconds.unwrap_or(0.0)), percent(c.rel_rmse.unwrap_or(0.0)))
            }
            CrossoverKind::LightsBetterThroughout => "better throughout".into(),
            CrossoverKind::SamplingBetterThroughout => "worse throughout".into(),
            CrossoverKind::LightsBetterBeyond => format!("better beyond {}", seconds(c.seconds.unwrap_or(0.0))),
            CrossoverKind::NoOverlap => "nothing to compare".into(),
        };
        area.draw(&Text::new(format!("{curve}: {verdict}"), (x0 + 8, y), font.clone()))?;
        y += 20;
    }
    Ok(())
}

/// The plot as SVG text.
pub fn svg(report: &Report) -> io::Result<String> {
    register_font();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(&root, report)?;
    }
    Ok(text)
}

/// The plot as an RGB picture.
pub fn picture(report: &Report) -> io::Result<Picture> {
    register_font();
    let (w, h) = SIZE;
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
        draw(&root, report)?;
    }
    let data = buffer.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok(Picture { width: w as usize, height: h as usize, data })
}

/// Stage `<stem>.svg` and `<stem>.png` in `dir` (see [`crate::output::stage`]):
/// nothing is in place until the caller commits them.
pub fn stage(report: &Report, dir: &Path, stem: &str) -> io::Result<Vec<(Staged, PathBuf)>> {
    let svg_path = dir.join(format!("{stem}.svg"));
    let text = svg(report)?;
    let svg = output::stage(&svg_path, |out| out.write_all(text.as_bytes()))?;
    let png_path = dir.join(format!("{stem}.png"));
    let png = picture(report)?.stage_png(&png_path)?;
    Ok(vec![(svg, svg_path), (png, png_path)])
}
