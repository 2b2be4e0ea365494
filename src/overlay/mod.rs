//! Debug overlays: the probe, tone-mapped, with every region's box (or, after a
//! refinement, every cell's boundary) and every light's centroid drawn on it, so
//! that a conversion can be checked by eye.
//!
//! - Region boundaries are magenta lines on a black halo (visible on sky, sun and
//!   shadow alike). Regions live in lat-long grid cells; on an angular image their
//!   straight edges become curves, traced by adaptive subdivision. Lloyd's cells
//!   (`Conversion::cells`) are drawn as the output pixels where the cell changes
//!   ([`cells`]).
//! - Each light is a disc on a black outline with a black centre pixel: the centre
//!   is the pixel its direction falls in; the disc's area grows with the light's
//!   energy relative to the brightest, and its colour says how its energy compares
//!   with an equal share (`1/n`): blue below, green equal, red above ([`marker_colour`]).
//! - Optional labels number the lights in the JSON's order (0 = brightest).
//!
//! Nothing is drawn outside an angular map's circle: those pixels carry no light
//! (the beach probe has its copyright text there) and are left as they are.

pub mod cells;
pub mod draw;
pub mod resample;
pub mod tonemap;

use crate::lights::{Conversion, Light};
use crate::partition::{CellBox, EnergyGrid};
use crate::picture::{self, Picture};
use crate::probe::{Layout, Probe};
use draw::Canvas;
use rayon::prelude::*;
use std::collections::HashMap;
use std::io;
use std::path::Path;
use tonemap::Exposure;

/// Core colour of region boundaries.
pub const LINE: [u8; 3] = [255, 96, 255];
/// Halo around lines and outline of markers and labels.
pub const DARK: [u8; 3] = [0, 0, 0];
/// The pixel a light's direction falls in.
pub const CENTRE: [u8; 3] = [0, 0, 0];
/// Label digits.
pub const LABEL: [u8; 3] = [255, 255, 255];
/// The ring around a compact source's marker (a light with an angular diameter,
/// `convert --sun`): white, a colour the markers' blue-to-red ramp never takes.
pub const SOURCE: [u8; 3] = [255, 255, 255];

/// Which picture the overlay is drawn on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    /// The probe's own image (angular probes stay angular).
    #[default]
    Probe,
    /// A lat-long image, the layout the partition works in (an angular probe is resampled).
    LatLong,
}

#[derive(Clone, Debug, Default)]
pub struct OverlayOptions {
    /// Output width in pixels (the height follows the view's aspect); default: the
    /// view's native size. Larger probes are box-filtered down in linear radiance.
    pub width: Option<usize>,
    /// Exposure in stops (radiance x 2^stops); default: automatic.
    pub exposure: Option<f64>,
    /// Number the lights (0 = the first light in the JSON, the brightest).
    pub labels: bool,
    pub view: View,
}

/// A rendered overlay and how it was exposed.
pub struct Overlay {
    pub image: Picture,
    pub layout: Layout,
    pub exposure: Exposure,
}

/// Sizes of the marks, in output pixels, scaled with the image and the light count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    /// Radius of a line's core: 0.5 is one pixel wide, 1.5 three pixels.
    pub line_radius: f64,
    /// Width of the dark halo around lines and markers.
    pub halo: f64,
    /// Marker radius of the faintest light and of the brightest.
    pub marker_min: f64,
    pub marker_max: f64,
    /// Smallest radius of a marker crowded by its neighbours.
    pub marker_crowded: f64,
    /// Size of a font pixel of the labels.
    pub label_scale: i64,
}

impl Style {
    pub fn new(width: usize, height: usize, lights: usize) -> Style {
        let size = width.max(height) as f64;
        // One-pixel lines up to 2047 px, three from 2048 (a 3000 px probe), ...
        let k = (size / 2048.0).floor();
        let line_radius = k + 0.5;
        let halo = k.max(1.0);
        // A fraction of the typical region's side, so that 1024 lights stay apart,
        // but never huge on a large image with few lights.
        let side = (width as f64 * height as f64 / lights.max(1) as f64).sqrt();
        let marker_max = (0.2 * side).min(size / 160.0).max(2.5 + k);
        let marker_crowded = 1.5 + k;
        let marker_min = (0.4 * marker_max).max(marker_crowded);
        let label_scale = ((size / 512.0).round() as i64).max(1);
        Style { line_radius, halo, marker_min, marker_max, marker_crowded, label_scale }
    }

    /// Marker radius of a light with `energy` when the brightest has `max_energy`:
    /// the disc's area grows linearly with energy.
    pub fn marker_radius(&self, energy: f64, max_energy: f64) -> f64 {
        let t = if max_energy > 0.0 { (energy / max_energy).clamp(0.0, 1.0).sqrt() } else { 1.0 };
        self.marker_min + (self.marker_max - self.marker_min) * t
    }

    /// Marker radii of `lights` centred at `centres`: by energy, but at most
    /// `CROWDING` x the distance to the nearest other light, so that the many lights
    /// median cut puts on a softbox neither hide each other nor the small boxes
    /// around them. A light holding well over an equal share (a sun in a single
    /// cell: what the overlay is there to show) keeps its full size.
    pub fn marker_radii(&self, lights: &[Light], centres: &[(f64, f64)]) -> Vec<f64> {
        const CROWDING: f64 = 0.45;
        const OUTSTANDING_SHARE: f64 = 2.0;
        let max_energy = lights.iter().map(|l| l.energy).fold(0.0, f64::max);
        // Only neighbours closer than `cell` can shrink a marker: bucket the centres
        // so that a million lights do not need a million squared distances.
        let cell = self.marker_max / CROWDING + 1.0;
        let key = |&(x, y): &(f64, f64)| ((x / cell).floor() as i64, (y / cell).floor() as i64);
        let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (i, c) in centres.iter().enumerate() {
            buckets.entry(key(c)).or_default().push(i);
        }
        lights
            .iter()
            .zip(centres)
            .enumerate()
            .map(|(i, (light, c))| {
                let r = self.marker_radius(light.energy, max_energy);
                if light.energy_fraction * lights.len() as f64 >= OUTSTANDING_SHARE {
                    return r;
                }
                let (bx, by) = key(c);
                let mut nearest = f64::INFINITY;
                for b in (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (bx + dx, by + dy))) {
                    for &j in buckets.get(&b).into_iter().flatten().filter(|&&j| j != i) {
                        nearest = nearest.min((centres[j].0 - c.0).hypot(centres[j].1 - c.1));
                    }
                }
                r.min((CROWDING * nearest).max(self.marker_crowded))
            })
            .collect()
    }

    /// How far from a light's centre pixel its marker may paint.
    pub fn marker_extent(&self) -> f64 {
        self.marker_max + self.halo
    }
}

/// Marker colour of a light holding `fraction` of the probe's energy among `count`
/// lights: by `log2(fraction x count)`, blue at 1/8 of an equal share or less,
/// cyan at 1/2.8, green at an equal share, yellow at 2.8x, red at 8x or more.
pub fn marker_colour(fraction: f64, count: usize) -> [u8; 3] {
    const RAMP: [[f64; 3]; 5] =
        [[40.0, 110.0, 255.0], [0.0, 215.0, 235.0], [60.0, 225.0, 60.0], [255.0, 220.0, 0.0], [255.0, 45.0, 30.0]];
    let share = fraction * count as f64;
    let t = if share > 0.0 { (share.log2() / 3.0).clamp(-1.0, 1.0) } else { -1.0 };
    let s = (t + 1.0) * 0.5 * (RAMP.len() - 1) as f64;
    let i = (s.floor() as usize).min(RAMP.len() - 2);
    let f = s - i as f64;
    let c = |k: usize| (RAMP[i][k] * (1.0 - f) + RAMP[i + 1][k] * f).round() as u8;
    [c(0), c(1), c(2)]
}

/// Size `(width, height)` of the overlay image for `probe` and `grid` under `options`.
pub fn overlay_size(probe: &Probe, grid: &EnergyGrid, options: &OverlayOptions) -> (usize, usize) {
    let layout = view_layout(probe, options.view);
    // A lat-long view of an angular probe is the partition's own grid.
    let (nw, nh) = if layout == probe.layout { (probe.width, probe.height) } else { (grid.width, grid.height) };
    match options.width {
        Some(w) => {
            let w = w.max(1);
            (w, ((w as f64 * nh as f64 / nw as f64).round() as usize).max(1))
        }
        None => (nw, nh),
    }
}

fn view_layout(probe: &Probe, view: View) -> Layout {
    match view {
        View::Probe => probe.layout,
        View::LatLong => Layout::LatLong,
    }
}

/// Draw `conversion` (made from `probe` and `grid`) on the tone-mapped probe.
pub fn render_overlay(probe: &Probe, grid: &EnergyGrid, conversion: &Conversion, options: &OverlayOptions) -> Overlay {
    let layout = view_layout(probe, options.view);
    let (w, h) = overlay_size(probe, grid, options);
    // The probe's own pixels at its own size, not a copy (54 MB of fresh pages on studio).
    let radiance = resample::radiance(probe, layout, w, h);
    let carries_light = |i: usize| layout.carries_light(i % w, i / w, w, h);
    let exposure = Exposure::measure(&radiance, carries_light, options.exposure);
    // In parallel: three sRGB encodings a pixel were a fifth of a 3000x1500 overlay's time.
    let image = Picture { width: w, height: h, data: radiance.par_iter().map(|&p| exposure.apply(p)).collect() };

    let mut canvas = Canvas::new(image, layout == Layout::Angular);
    let style = Style::new(w, h, conversion.lights.len());
    let mapping = Mapping { layout, w, h, gw: grid.width, gh: grid.height };
    let lines: Vec<Vec<(f64, f64)>> = match &conversion.cells {
        // A cell's boundary pixels, each a point (a segment of no length).
        Some(cells) => cells::boundary_pixels(&cells::cell_image(probe, grid, cells, layout, w, h), w, layout)
            .into_iter()
            .map(|(x, y)| vec![(x as f64 + 0.5, y as f64 + 0.5); 2])
            .collect(),
        None => conversion
            .partition
            .regions
            .iter()
            .flat_map(|r| r.wrapped_parts(grid.width))
            .flat_map(|r| mapping.box_outline(&r))
            .collect(),
    };
    // All halos before all cores, so that no halo cuts through a neighbour's line.
    for (radius, colour) in [(style.line_radius + style.halo, DARK), (style.line_radius, LINE)] {
        for line in &lines {
            for pair in line.windows(2) {
                canvas.segment(pair[0], pair[1], radius, colour);
            }
        }
    }

    let count = conversion.lights.len();
    let centres: Vec<(f64, f64)> = conversion
        .lights
        .iter()
        .map(|l| {
            let (x, y) = layout.pixel_of(l.direction, w, h);
            (x as f64 + 0.5, y as f64 + 0.5)
        })
        .collect();
    let radii = style.marker_radii(&conversion.lights, &centres);
    // Faintest first, so the brightest lights (the ones that matter) stay on top.
    for ((light, &c), &r) in conversion.lights.iter().zip(&centres).zip(&radii).rev() {
        if light.angular_diameter > 0.0 {
            let ring = (r * 0.5).max(2.0 * style.line_radius);
            canvas.disc(c, r + 2.0 * style.halo + ring, DARK);
            canvas.disc(c, r + style.halo + ring, SOURCE);
        }
        canvas.disc(c, r + style.halo, DARK);
        canvas.disc(c, r, marker_colour(light.energy_fraction, count));
    }
    if options.labels {
        for (i, (&(cx, cy), &r)) in centres.iter().zip(&radii).enumerate().rev() {
            let text = i.to_string();
            let gap = r + style.halo + style.label_scale as f64;
            let tw = picture::text_width(text.len(), style.label_scale) as f64;
            // Right of the marker, or left of it at the image's right edge.
            let x = if cx + gap + tw < w as f64 { cx + gap } else { cx - gap - tw };
            let y = cy - (picture::GLYPH_H as i64 * style.label_scale) as f64 * 0.5;
            canvas.digits(x.round() as i64, y.round() as i64, &text, style.label_scale, LABEL, DARK);
        }
    }
    for &c in &centres {
        canvas.disc(c, style.line_radius, CENTRE);
    }
    Overlay { image: canvas.image, layout, exposure }
}

/// Render the overlay and write it to `path` as PNG, atomically.
pub fn write_overlay(
    path: &Path,
    probe: &Probe,
    grid: &EnergyGrid,
    conversion: &Conversion,
    options: &OverlayOptions,
) -> io::Result<Overlay> {
    let overlay = render_overlay(probe, grid, conversion, options);
    overlay.image.write_png(path)?;
    Ok(overlay)
}

/// From lat-long grid positions to output image positions.
struct Mapping {
    layout: Layout,
    w: usize,
    h: usize,
    gw: usize,
    gh: usize,
}

/// Subdivision of a curved edge stops once consecutive points are this close (px)...
const CURVE_STEP: f64 = 1.0;
/// ...or after this many halvings of a grid cell; points still apart then straddle
/// the angular map's singular point +Z (the whole rim), and the curve is broken there.
const CURVE_MAX_DEPTH: u32 = 12;

impl Mapping {
    /// Continuous output position of grid position `(gx, gy)`.
    fn map(&self, gx: f64, gy: f64) -> (f64, f64) {
        match self.layout {
            // The grid and the view are both lat-long: a plain scaling (no seam to wrap).
            Layout::LatLong => (gx * self.w as f64 / self.gw as f64, gy * self.h as f64 / self.gh as f64),
            Layout::Angular => {
                let d = Layout::LatLong.direction_at(gx, gy, self.gw, self.gh).expect("lat-long covers the sphere");
                self.layout.position_of(d, self.w, self.h)
            }
        }
    }

    /// The centre of the pixel containing `p` (clamped to the image). Lines run
    /// through pixel centres, so a boundary at cell edge `x` paints the column of the
    /// cell right of it, and two boxes sharing an edge paint the same pixels.
    fn snap(&self, p: (f64, f64)) -> (f64, f64) {
        let s = |v: f64, n: usize| v.floor().clamp(0.0, (n - 1) as f64) + 0.5;
        (s(p.0, self.w), s(p.1, self.h))
    }

    /// The outline of `r` as polylines of snapped output positions.
    fn box_outline(&self, r: &CellBox) -> Vec<Vec<(f64, f64)>> {
        let (x0, y0, x1, y1) = (r.x0 as f64, r.y0 as f64, r.x1 as f64, r.y1 as f64);
        let mut lines = Vec::new();
        for (a, b) in [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))] {
            self.edge(a, b, &mut lines);
        }
        lines
    }

    /// Trace the straight grid edge `a`-`b` into `lines`.
    fn edge(&self, a: (f64, f64), b: (f64, f64), lines: &mut Vec<Vec<(f64, f64)>>) {
        let at = |t: f64| self.map(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        let mut raw: Vec<Vec<(f64, f64)>> = vec![vec![at(0.0)]];
        if self.layout == Layout::LatLong {
            raw[0].push(at(1.0));
        } else {
            // One start point per grid cell (an edge can leave and come back to the
            // same image point, e.g. once round the equator), then refine.
            let cells = ((b.0 - a.0).abs() + (b.1 - a.1).abs()).ceil().max(1.0) as usize;
            for i in 0..cells {
                let (t0, t1) = (i as f64 / cells as f64, (i + 1) as f64 / cells as f64);
                self.refine(&at, (t0, at(t0)), (t1, at(t1)), 0, &mut raw);
            }
        }
        for line in raw {
            let mut snapped: Vec<(f64, f64)> = line.into_iter().map(|p| self.snap(p)).collect();
            snapped.dedup();
            // A lone point is a sample caught between two jumps at +Z (or an edge
            // along a pole, which is a point): nothing to draw.
            if snapped.len() >= 2 {
                lines.push(snapped);
            }
        }
    }

    /// Append the curve from `p0` (already in `out`) to `p1`, halving the parameter
    /// interval until steps are short, and breaking the line at a jump.
    fn refine(
        &self,
        at: &dyn Fn(f64) -> (f64, f64),
        (t0, p0): (f64, (f64, f64)),
        (t1, p1): (f64, (f64, f64)),
        depth: u32,
        out: &mut Vec<Vec<(f64, f64)>>,
    ) {
        let dist = (p1.0 - p0.0).hypot(p1.1 - p0.1);
        if dist <= CURVE_STEP {
            out.last_mut().expect("a line is open").push(p1);
        } else if depth == CURVE_MAX_DEPTH {
            out.push(vec![p1]);
        } else {
            let tm = 0.5 * (t0 + t1);
            let pm = at(tm);
            self.refine(at, (t0, p0), (tm, pm), depth + 1, out);
            self.refine(at, (tm, pm), (t1, p1), depth + 1, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marker_colours_run_from_blue_to_red() {
        assert_eq!(marker_colour(1.0 / 64.0, 64), [60, 225, 60]);
        assert_eq!(marker_colour(0.0, 64), [40, 110, 255]);
        assert_eq!(marker_colour(0.9, 64), [255, 45, 30]);
    }

    #[test]
    fn style_scales_with_the_image_and_the_count() {
        let small = Style::new(1024, 512, 64);
        let large = Style::new(3000, 1500, 64);
        assert_eq!(small.line_radius, 0.5);
        assert_eq!(large.line_radius, 1.5);
        assert!(large.marker_max > small.marker_max);
        assert!(Style::new(1024, 512, 1024).marker_max < small.marker_max);
        assert!(small.marker_min < small.marker_max);
    }

    #[test]
    fn crowded_markers_shrink_unless_outstanding_and_lone_ones_keep_their_size() {
        let light = |energy: f64, fraction: f64| Light {
            direction: glam::DVec3::NEG_Z,
            rgb: [energy; 3],
            power: [energy; 3],
            solid_angle: 1.0,
            energy,
            energy_fraction: fraction,
            concentration: 1.0,
            angular_diameter: 0.0,
            region: CellBox { x0: 0, y0: 0, x1: 1, y1: 1 },
        };
        let style = Style::new(1024, 512, 4);
        let lights = [light(1.0, 0.2), light(1.0, 0.2), light(1.0, 0.2), light(2.0, 0.4)];
        let centres = [(100.0, 100.0), (104.0, 100.0), (600.0, 300.0), (102.0, 100.0)];
        let radii = style.marker_radii(&lights, &centres);
        let equal = style.marker_radius(1.0, 2.0);
        assert_eq!(radii[0], (0.45f64 * 2.0).max(style.marker_crowded));
        assert_eq!(radii[1], radii[0]);
        assert_eq!(radii[2], equal, "alone");
        // 0.4 of the energy among 4 lights is 1.6 shares: crowded too.
        assert_eq!(radii[3], radii[0]);
        // 0.7 of the energy among 4 lights is 2.8 shares.
        let sun = [light(1.0, 0.1), light(7.0, 0.7), light(1.0, 0.1), light(1.0, 0.1)];
        let radii = style.marker_radii(&sun, &centres);
        assert_eq!(radii[1], style.marker_max, "a sun keeps its size");
        assert!(radii[0] < radii[1]);
    }

    #[test]
    fn the_central_meridian_of_an_angular_map_is_its_vertical_diameter() {
        let m = Mapping { layout: Layout::Angular, w: 200, h: 200, gw: 64, gh: 32 };
        let mut lines = Vec::new();
        // phi = 0 is grid column 32 (of 64): from +Y through -Z (the centre) to -Y.
        m.edge((32.0, 0.0), (32.0, 32.0), &mut lines);
        assert_eq!(lines.len(), 1, "a meridian through the centre is one curve");
        let line = &lines[0];
        assert!(line.iter().all(|p| p.0 == 100.5), "phi = 0 maps to the vertical diameter: {line:?}");
        // From +Y (b = 1/2, y = 50) down to -Y (y = 150).
        assert_eq!(line.first(), Some(&(100.5, 50.5)));
        assert_eq!(line.last(), Some(&(100.5, 150.5)));
    }

    #[test]
    fn the_seam_meridian_is_broken_at_plus_z() {
        let m = Mapping { layout: Layout::Angular, w: 200, h: 200, gw: 64, gh: 32 };
        let mut lines = Vec::new();
        m.edge((0.0, 0.0), (0.0, 32.0), &mut lines);
        assert_eq!(lines.len(), 2, "the seam passes through +Z, which is the whole rim");
        for line in &lines {
            for pair in line.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                assert!((a.0 - b.0).abs() <= 1.0 && (a.1 - b.1).abs() <= 1.0, "{a:?} {b:?}");
            }
        }
    }
}
