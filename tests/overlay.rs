//! Debug overlays, checked on the PNGs read back: size, a line on every region
//! edge, a marker on every light's pixel, nothing drawn outside an angular circle.

mod common;

use assert_cmd::Command;
use probecut::lights::{self, Conversion, Intensity};
use probecut::overlay::{self, CENTRE, LINE, OverlayOptions, Style, View, marker_colour};
use probecut::partition::{Domain, EnergyGrid};
use probecut::picture::Picture;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::probe::{Layout, Probe};
use std::path::{Path, PathBuf};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("probes").join(name)
}

/// A dim sky with a few bright 3x3 spots (and, on an angular map, a bright
/// "copyright text" corner outside the circle that must stay as it is).
fn spots(layout: Layout, width: usize, height: usize) -> Probe {
    let mut pixels = vec![[0.05f32, 0.08, 0.12]; width * height];
    let spots = [(0.2, 0.3, 500.0), (0.55, 0.45, 2000.0), (0.8, 0.7, 300.0), (0.4, 0.8, 100.0)];
    for &(u, v, value) in &spots {
        let (cx, cy) = ((u * width as f64) as usize, (v * height as f64) as usize);
        for y in cy - 1..=cy + 1 {
            for x in cx - 1..=cx + 1 {
                pixels[y * width + x] = [value, value * 0.9, value * 0.7];
            }
        }
    }
    if layout == Layout::Angular {
        for y in height - 4..height {
            for x in width - 8..width {
                pixels[y * width + x] = [5.0, 5.0, 5.0];
            }
        }
    }
    Probe { width, height, layout, pixels }
}

fn convert(probe: &Probe, n: usize) -> (EnergyGrid<'_>, Conversion) {
    let grid = EnergyGrid::new(probe, Domain::Sphere);
    let conversion = lights::convert(&grid, n, Intensity::Sum);
    (grid, conversion)
}

/// Write `probe` as a little-endian PFM (rows bottom to top).
fn write_pfm(path: &Path, probe: &Probe) {
    let mut bytes = format!("PF\n{} {}\n-1.0\n", probe.width, probe.height).into_bytes();
    for y in (0..probe.height).rev() {
        for p in &probe.pixels[y * probe.width..(y + 1) * probe.width] {
            p.iter().for_each(|c| bytes.extend_from_slice(&c.to_le_bytes()));
        }
    }
    std::fs::write(path, bytes).unwrap();
}

/// A PNG the command line wrote, decoded.
fn read_png(path: &Path) -> Picture {
    let png = image::open(path).unwrap().to_rgb8();
    let (width, height) = (png.width() as usize, png.height() as usize);
    Picture { width, height, data: png.pixels().map(|p| p.0).collect() }
}

/// Light centre pixels in the overlay and the style it was drawn with.
fn centres(conversion: &Conversion, layout: Layout, image: &Picture) -> Vec<(i64, i64)> {
    let (w, h) = (image.width, image.height);
    conversion
        .lights
        .iter()
        .map(|l| {
            let (x, y) = layout.pixel_of(l.direction, w, h);
            (x as i64, y as i64)
        })
        .collect()
}

fn near_a_marker(p: (i64, i64), centres: &[(i64, i64)], style: &Style) -> bool {
    let reach = style.marker_extent() + 1.0;
    centres.iter().any(|&c| (((p.0 - c.0).pow(2) + (p.1 - c.1).pow(2)) as f64) <= reach * reach)
}

/// Grid positions along every region edge, one per cell side (cell centres along the edge).
fn edge_samples(conversion: &Conversion) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for r in &conversion.partition.regions {
        for x in r.x0..r.x1 {
            out.push((x as f64 + 0.5, r.y0 as f64));
            out.push((x as f64 + 0.5, r.y1 as f64));
        }
        for y in r.y0..r.y1 {
            out.push((r.x0 as f64, y as f64 + 0.5));
            out.push((r.x1 as f64, y as f64 + 0.5));
        }
    }
    out
}

/// Every light's direction falls in a pixel of the centre colour, inside a disc of its
/// marker colour (checked where no other marker is close enough to cover it).
fn assert_markers(conversion: &Conversion, layout: Layout, image: &Picture) -> usize {
    let style = Style::new(image.width, image.height, conversion.lights.len());
    let cs = centres(conversion, layout, image);
    let mut rings = 0;
    for (i, (light, &c)) in conversion.lights.iter().zip(&cs).enumerate() {
        assert_eq!(image.pixel(c.0 as usize, c.1 as usize), CENTRE, "light {i} centre at {c:?}");
        let alone = cs.iter().enumerate().all(|(j, &o)| {
            j == i || (((o.0 - c.0).pow(2) + (o.1 - c.1).pow(2)) as f64).sqrt() > 2.0 * style.marker_extent() + 1.0
        });
        if alone && c.0 + 1 < image.width as i64 {
            let want = marker_colour(light.energy_fraction, conversion.lights.len());
            assert_eq!(image.pixel(c.0 as usize + 1, c.1 as usize), want, "light {i} ring");
            rings += 1;
        }
    }
    rings
}

/// Lat-long overlay: the pixel under every region edge (away from markers) is the line colour.
fn assert_latlong_edges(conversion: &Conversion, grid: &EnergyGrid, image: &Picture) -> usize {
    let (w, h) = (image.width, image.height);
    let style = Style::new(w, h, conversion.lights.len());
    let cs = centres(conversion, Layout::LatLong, image);
    let mut checked = 0;
    for (gx, gy) in edge_samples(conversion) {
        let px = ((gx * w as f64 / grid.width as f64).floor() as i64).min(w as i64 - 1);
        let py = ((gy * h as f64 / grid.height as f64).floor() as i64).min(h as i64 - 1);
        if near_a_marker((px, py), &cs, &style) {
            continue;
        }
        assert_eq!(image.pixel(px as usize, py as usize), LINE, "edge sample ({gx}, {gy}) at pixel ({px}, {py})");
        checked += 1;
    }
    checked
}

#[test]
fn latlong_overlay_has_lines_on_every_edge_and_markers_on_every_light() {
    let probe = spots(Layout::LatLong, 128, 64);
    let (grid, conversion) = convert(&probe, 16);
    let o = overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions::default());
    assert_eq!((o.image.width, o.image.height), (128, 64));
    assert!(assert_latlong_edges(&conversion, &grid, &o.image) > 200);
    assert!(assert_markers(&conversion, Layout::LatLong, &o.image) > 0);
}

#[test]
fn downscaled_overlay_keeps_lines_and_markers_in_place() {
    let probe = spots(Layout::LatLong, 256, 128);
    let (grid, conversion) = convert(&probe, 32);
    let options = OverlayOptions { width: Some(100), ..Default::default() };
    let o = overlay::render_overlay(&probe, &grid, &conversion, &options);
    assert_eq!((o.image.width, o.image.height), (100, 50));
    assert!(assert_latlong_edges(&conversion, &grid, &o.image) > 100);
    assert_markers(&conversion, Layout::LatLong, &o.image);
}

#[test]
fn labels_do_not_move_the_markers() {
    let probe = spots(Layout::LatLong, 256, 128);
    let (grid, conversion) = convert(&probe, 8);
    let plain = overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions::default());
    let labelled =
        overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions { labels: true, ..Default::default() });
    assert_ne!(plain.image, labelled.image, "labels were drawn");
    assert!(labelled.image.data.contains(&overlay::LABEL));
    assert_markers(&conversion, Layout::LatLong, &labelled.image);
}

#[test]
fn angular_overlay_draws_curves_inside_the_circle_and_nothing_outside() {
    let probe = spots(Layout::Angular, 96, 96);
    let (grid, conversion) = convert(&probe, 16);
    let o = overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions::default());
    let (w, h) = (96usize, 96usize);
    assert_eq!((o.image.width, o.image.height), (96, 96));

    // Outside the circle: exactly the tone-mapped probe.
    assert!(assert_outside_plain(&probe, &o) > 1000);
    assert_eq!(o.image.pixel(95, 95), o.exposure.apply([5.0; 3]), "the 'text' corner is left as it is");

    // Every region edge: its direction's pixel (or one next to it: curves run
    // between samples) carries the line colour, away from markers and the rim.
    let style = Style::new(w, h, conversion.lights.len());
    let cs = centres(&conversion, Layout::Angular, &o.image);
    let mut checked = 0;
    for (gx, gy) in edge_samples(&conversion) {
        let d = grid.cell_direction(gx, gy);
        let (x, y) = Layout::Angular.pixel_of(d, w, h);
        let (a, b) = (2.0 * (x as f64 + 0.5) / w as f64 - 1.0, 1.0 - 2.0 * (y as f64 + 0.5) / h as f64);
        if a.hypot(b) > 1.0 - 4.0 / w as f64 || near_a_marker((x as i64, y as i64), &cs, &style) {
            continue;
        }
        let hit = (-1i64..=1).any(|dy| {
            (-1i64..=1).any(|dx| {
                let (px, py) = (x as i64 + dx, y as i64 + dy);
                px >= 0 && py >= 0 && px < w as i64 && py < h as i64 && o.image.pixel(px as usize, py as usize) == LINE
            })
        });
        assert!(hit, "edge sample ({gx}, {gy}) -> pixel ({x}, {y}) has no line near it");
        checked += 1;
    }
    assert!(checked > 100, "{checked}");
    assert_markers(&conversion, Layout::Angular, &o.image);
}

#[test]
fn latlong_view_of_an_angular_probe_is_the_grid() {
    let probe = spots(Layout::Angular, 96, 96);
    let (grid, conversion) = convert(&probe, 16);
    let options = OverlayOptions { view: View::LatLong, ..Default::default() };
    let o = overlay::render_overlay(&probe, &grid, &conversion, &options);
    assert_eq!((o.image.width, o.image.height), (grid.width, grid.height));
    assert!(assert_latlong_edges(&conversion, &grid, &o.image) > 100);
    assert_markers(&conversion, Layout::LatLong, &o.image);
}

#[test]
fn the_sun_of_quarry_gets_a_marker_at_its_pixel_and_the_sky_is_not_black() {
    let (probe, _) = read_probe(&shipped("quarry_01_latlong.hdr"), LayoutChoice::Auto).unwrap();
    let (grid, conversion) = convert(&probe, 64);
    let o = overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions::default());
    assert_eq!((o.image.width, o.image.height), (1024, 512));
    assert!(assert_latlong_edges(&conversion, &grid, &o.image) > 3000);
    assert_markers(&conversion, Layout::LatLong, &o.image);
    // The brightest light is the sun at pixel (614, 227) (MANIFEST.md).
    let (x, y) = Layout::LatLong.pixel_of(conversion.lights[0].direction, 1024, 512);
    assert!((x as i64 - 614).abs() <= 2 && (y as i64 - 227).abs() <= 2, "sun light at ({x}, {y})");
    // Automatic exposure: the sky (top-left, away from the sun) is a mid tone, not black.
    let sky = o.image.pixel(60, 40);
    assert!(sky.iter().any(|&c| c > 60), "sky {sky:?}");
}

#[test]
fn convert_writes_the_overlay_png_and_the_overlay_command_draws_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let probe = spots(Layout::LatLong, 128, 64);
    let input = dir.path().join("spots.pfm");
    write_pfm(&input, &probe);
    let (from_convert, from_command) = (dir.path().join("a.png"), dir.path().join("b.png"));
    let overlay_of_convert = |png: &Path, extra: &[&str]| {
        Command::cargo_bin("probecut")
            .unwrap()
            .args(["convert", "-n", "16", "--out-dir"])
            .arg(dir.path())
            .arg(&input)
            .arg("--overlay")
            .arg(png)
            .args(extra)
            .assert()
            .success();
    };
    overlay_of_convert(&from_convert, &[]);
    Command::cargo_bin("probecut")
        .unwrap()
        .args(["overlay", "-n", "16", "-o"])
        .arg(&from_command)
        .arg(&input)
        .assert()
        .success();
    let a = read_png(&from_convert);
    let b = read_png(&from_command);
    assert_eq!((a.width, a.height), (128, 64));
    assert!(a == b, "convert --overlay and overlay differ");
    // The PNG read back carries the cell boundaries and markers of the library's
    // default conversion (Lloyd's cells)...
    let outcome = probecut::convert::Options { lights: 16, ..Default::default() }.run(&probe).unwrap();
    assert!(assert_cell_edges(&outcome.conversion, &outcome.grid, &a) > 200);
    assert_markers(&outcome.conversion, Layout::LatLong, &a);
    // ...and with every refinement off, median cut's boxes.
    let boxes = dir.path().join("c.png");
    overlay_of_convert(&boxes, &["--method", "median-cut", "--horizon", "off", "--lloyd", "0"]);
    let c = read_png(&boxes);
    let (grid, conversion) = convert(&probe, 16);
    assert!(assert_latlong_edges(&conversion, &grid, &c) > 200);
    assert_markers(&conversion, Layout::LatLong, &c);
}

/// Lat-long overlay at the probe's size: every pixel whose cell (as the
/// conversion's cell map says) differs from its right neighbour's (across the
/// seam too) or from the one below is the line colour, away from markers.
fn assert_cell_edges(conversion: &Conversion, grid: &EnergyGrid, image: &Picture) -> usize {
    let (w, h) = (image.width, image.height);
    assert_eq!((w, h), (grid.width, grid.height), "drawn at the probe's own size");
    let cells = conversion.cells.as_ref().expect("the default's regions are cells");
    let style = Style::new(w, h, conversion.lights.len());
    let cs = centres(conversion, Layout::LatLong, image);
    let cell = |x: usize, y: usize| cells.cell_of_pixel(grid, x, y);
    let mut checked = 0;
    for y in 0..h {
        for x in 0..w {
            let edge = cell(x, y) != cell((x + 1) % w, y) || (y + 1 < h && cell(x, y) != cell(x, y + 1));
            if !edge || near_a_marker((x as i64, y as i64), &cs, &style) {
                continue;
            }
            assert_eq!(image.pixel(x, y), LINE, "cell edge at pixel ({x}, {y})");
            checked += 1;
        }
    }
    checked
}

#[test]
fn overlay_flags_set_width_and_exposure() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("spots.pfm");
    write_pfm(&input, &spots(Layout::LatLong, 128, 64));
    let out = dir.path().join("o.png");
    let run = |extra: &[&str]| {
        Command::cargo_bin("probecut")
            .unwrap()
            .args(["overlay", "-n", "4", "-o"])
            .arg(&out)
            .arg(&input)
            .args(extra)
            .assert()
            .success();
        read_png(&out)
    };
    let small = run(&["--overlay-width", "64"]);
    assert_eq!((small.width, small.height), (64, 32));
    let dark = run(&["--exposure", "-6"]);
    let bright = run(&["--exposure", "4"]);
    let mean = |i: &Picture| i.data.iter().map(|p| p[1] as f64).sum::<f64>() / i.data.len() as f64;
    assert!(mean(&dark) + 20.0 < mean(&bright));
}

#[test]
fn real_beach_probe_keeps_its_copyright_text_outside_the_circle() {
    let dir = common::shared_probes();
    let path = dir.join("beach_angular.hdr");
    let (probe, _) = read_probe(&path, LayoutChoice::Auto).unwrap();
    let (grid, conversion) = convert(&probe, 64);
    let o = overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions::default());
    let (w, h) = (probe.width, probe.height);
    let mut text = 0;
    for y in 0..h {
        for x in 0..w {
            if Layout::Angular.direction_at(x as f64 + 0.5, y as f64 + 0.5, w, h).is_none() {
                let want = o.exposure.apply(probe.pixel(x, y));
                assert_eq!(o.image.pixel(x, y), want, "outside pixel ({x}, {y})");
                text += (want != [0, 0, 0]) as usize;
            }
        }
    }
    assert!(text > 1000, "the text is visible: {text} pixels");
    assert_markers(&conversion, Layout::Angular, &o.image);
}

/// Outside an angular overlay's circle, every pixel is the tone-mapped probe.
fn assert_outside_plain(probe: &Probe, o: &overlay::Overlay) -> usize {
    let (w, h) = (o.image.width, o.image.height);
    let base = overlay::resample::resample(probe, Layout::Angular, w, h);
    let mut outside = 0;
    for y in 0..h {
        for x in 0..w {
            if Layout::Angular.direction_at(x as f64 + 0.5, y as f64 + 0.5, w, h).is_none() {
                let want = o.exposure.apply(base.data[y * w + x]);
                assert_eq!(o.image.pixel(x, y), want, "outside pixel ({x}, {y})");
                outside += 1;
            }
        }
    }
    outside
}

#[test]
fn lines_that_graze_the_rim_stop_at_the_circle() {
    // At 1024 lights, latitude edges near the equator sweep along the rim (+Z, behind):
    // without the clip their halos would spill outside.
    let (probe, _) = read_probe(&shipped("quarry_01_angular_derived.hdr"), LayoutChoice::Auto).unwrap();
    let (grid, conversion) = convert(&probe, 1024);
    let o =
        overlay::render_overlay(&probe, &grid, &conversion, &OverlayOptions { width: Some(512), ..Default::default() });
    assert_eq!((o.image.width, o.image.height), (512, 512));
    assert!(assert_outside_plain(&probe, &o) > 10_000);
    assert_markers(&conversion, Layout::Angular, &o.image);
}
