//! What the glossy check's largest pixel error with sources + residual map is made
//! of (docs/sky.md, "The largest pixel error"): on the three-spheres preset, R
//! independent 512-spp references (seeds 0..R) give each pixel's standard error
//! from their spread, and R sources + map renders (the residual at 512 spp, as the check) give
//! the test's. Printed per probe: the check's statistic (largest relative pixel
//! error against reference 0), the same statistic for an independent reference
//! against reference 0 (pure noise), the largest z = |test - ref| / sigma, the
//! share of pixels beyond 3 sigma, and the sources' own part: the sun-only map
//! (probe less residual) rendered by MIS against the sources as lights.
//! `cargo run --release --example sun_check_noise -- [R] [PROBE...]`; with `--check`, only the
//! criterion as `convert --sun --check-scene three-spheres` measures it (one reference more).

#[path = "common/mod.rs"]
mod common;

use probecut::convert::{SourcesOptions, disc_lights};
use probecut::lights::{Intensity, Light};
use probecut::picture::HdrImage;
use probecut::probe::Probe;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::{default_cache_dir, reference, relative_errors};
use probecut::render::environment::EnvironmentLight;
use probecut::render::estimate::{LightsEstimator, ProbeEstimator, render};
use probecut::render::{Progress, scene::Scene};

const SUN_PROBES: &[&str] = &[
    "quarry_01_latlong.hdr",
    "quarry_01_angular_derived.hdr",
    "spruit_sunrise_latlong.hdr",
    "venice_sunset_latlong.hdr",
    "pedestrian_overpass_latlong.hdr",
    "cedar_city_latlong.hdr",
];
const REFERENCE_SPP: u32 = 512;
/// The check's: the reference's samples.
const RESIDUAL_SPP: u32 = 512;

fn main() {
    let mut args = std::env::args().skip(1).peekable();
    let diffuse_mode = args.next_if(|a| a == "--diffuse").is_some();
    let check_mode = args.next_if(|a| a == "--check").is_some();
    let replicas: usize = args.next_if(|a| a.parse::<usize>().is_ok()).map_or(4, |a| a.parse().unwrap());
    let named: Vec<String> = args.collect();
    let names: Vec<String> = if named.is_empty() { SUN_PROBES.iter().map(|s| s.to_string()).collect() } else { named };
    let dir = common::probes_dir();
    let present = common::probe_names(&dir);
    if let Some(missing) = names.iter().find(|n| !present.contains(n)) {
        panic!("{missing} is not in {}", dir.display());
    }
    if diffuse_mode {
        return diffuse(&dir, &names, replicas);
    }
    if check_mode {
        return check_table(&dir, &names);
    }
    let scene = Scene::preset("three-spheres").unwrap();
    let progress = Progress::hidden();
    println!(
        "three-spheres {}x{}, {replicas} references of {REFERENCE_SPP} spp, sources + map with the residual at {RESIDUAL_SPP} spp\n",
        scene.camera.width, scene.camera.height
    );
    for name in names {
        let (probe, _) = read_probe(&dir.join(&name), LayoutChoice::Auto).unwrap();
        let split = SourcesOptions::default().split(&probe).unwrap();
        let x = &split.extraction;
        let sources = split.source_lights(Intensity::Sum);
        let mut notes = Vec::new();
        let refs: Vec<HdrImage> = (0..replicas as u64)
            .map(|seed| {
                reference(&probe, &scene, REFERENCE_SPP, seed, default_cache_dir().as_deref(), &progress, &mut notes)
                    .render
            })
            .map(|r| r.image)
            .collect();
        let hit = reference(&probe, &scene, REFERENCE_SPP, 0, default_cache_dir().as_deref(), &progress, &mut notes)
            .render
            .hit;
        println!("## {name}: {} source(s)", sources.len());
        for k in [1usize, 16, 64] {
            if k > 1 && sources.iter().all(|s| s.angular_diameter <= 0.0) {
                continue;
            }
            let lights: Vec<Light> = sources.iter().flat_map(|l| disc_lights(l, k)).collect();
            // As the check makes it: the sources' render plus the residual's MIS render
            // (cached like a reference), on the pixels that hit geometry.
            let lit = render(&scene, &probe, &LightsEstimator { lights: &lights }, &progress);
            let tests: Vec<HdrImage> = (0..replicas as u64)
                .map(|seed| {
                    let cache = default_cache_dir();
                    let sky = reference(
                        &x.residual,
                        &scene,
                        RESIDUAL_SPP,
                        1000 + seed,
                        cache.as_deref(),
                        &progress,
                        &mut notes,
                    );
                    let mut image = lit.image.clone();
                    for (i, p) in image.data.iter_mut().enumerate().filter(|(i, _)| hit[*i]) {
                        *p = [0, 1, 2].map(|c| p[c] + sky.render.image.data[i][c]);
                    }
                    image
                })
                .collect();
            let label = if k == 1 { "point sources".to_string() } else { format!("--sun-disc {k}") };
            report(&label, &refs, &tests, &hit);
            if !sources.is_empty() {
                shape_error(&label, &probe, &x.residual, &lights, &scene, &refs, &hit, &progress);
            }
        }
        if sources.is_empty() {
            println!("(no source: sources + map is the probe sampled again)");
        }
        println!();
    }
}

/// Per pixel, the sum over channels of the sample variance of `images` (one render's).
fn variance(images: &[HdrImage]) -> Vec<f64> {
    let n = images.len() as f64;
    (0..images[0].data.len())
        .map(|i| {
            (0..3)
                .map(|c| {
                    let mean = images.iter().map(|im| im.data[i][c] as f64).sum::<f64>() / n;
                    images.iter().map(|im| (im.data[i][c] as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0)
                })
                .sum()
        })
        .collect()
}

fn norm(p: [f32; 3]) -> f64 {
    p.iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt()
}

fn diff(a: [f32; 3], b: [f32; 3]) -> f64 {
    norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

/// The check's statistic and the z-scores of `tests[0]` and of `refs[1]` against `refs[0]`.
fn report(label: &str, refs: &[HdrImage], tests: &[HdrImage], hit: &[bool]) {
    // Each comparison's variance comes from renders other than the two compared, so
    // that the pair's own difference does not bound its z (R >= 4).
    // Both from R - 2 renders each, so that the two z's have the same law.
    let (vr, vt) = (variance(&refs[2..]), variance(&tests[2..]));
    let (r0, t0) = (&refs[0], &tests[0]);
    let (errors, floor) = relative_errors(t0, r0, hit);
    let (noise_errors, _) = relative_errors(&refs[1], r0, hit);
    let argmax = |e: &[Option<f64>]| {
        e.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, v))).fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
    };
    let (at, max) = argmax(&errors);
    let (nat, nmax) = argmax(&noise_errors);
    let w = r0.width;
    let scale = |i: usize| norm(r0.data[i]).max(floor);
    let sigma_test = |i: usize| (vr[i] + vt[i]).sqrt();
    let sigma_noise = |i: usize| (2.0 * vr[i]).sqrt();
    let (mut zmax, mut zat, mut over3, mut nzmax, mut nover3, mut pixels) = (0.0f64, 0, 0, 0.0f64, 0, 0);
    for i in (0..hit.len()).filter(|&i| hit[i]) {
        pixels += 1;
        let z = diff(t0.data[i], r0.data[i]) / sigma_test(i).max(1e-12 * floor);
        let nz = diff(refs[1].data[i], r0.data[i]) / sigma_noise(i).max(1e-12 * floor);
        if z > zmax {
            (zmax, zat) = (z, i);
        }
        nzmax = nzmax.max(nz);
        over3 += (z > 3.0) as usize;
        nover3 += (nz > 3.0) as usize;
    }
    // Relative RMSE over the hit pixels, of the test and of noise alone.
    let rmse = |t: &HdrImage| {
        let (mut e2, mut r2) = (0.0, 0.0);
        for i in (0..hit.len()).filter(|&i| hit[i]) {
            e2 += diff(t.data[i], r0.data[i]).powi(2);
            r2 += norm(r0.data[i]).powi(2);
        }
        (e2 / r2).sqrt()
    };
    println!(
        "{label}: rel RMSE {:.2}% against reference 0; an independent reference {:.2}%",
        100.0 * rmse(t0),
        100.0 * rmse(&refs[1])
    );
    // The test's bias at its worst pixel: the mean of the tests against the mean of the references.
    let mean = |ims: &[HdrImage], i: usize| {
        [0, 1, 2].map(|c| (ims.iter().map(|im| im.data[i][c] as f64).sum::<f64>() / ims.len() as f64) as f32)
    };
    let n = refs.len() as f64;
    let bias = |i: usize| diff(mean(tests, i), mean(refs, i)) / ((vr[i] + vt[i]) / n).sqrt().max(1e-12 * floor);
    println!(
        "{label}: largest error {:.1}% at ({}, {}) (reference {:.2} x the RMS) where sigma is {:.1}% (ref {:.1}%, test {:.1}%), z {:.1}, mean-of-{} bias z {:.1}; \
         an independent reference: largest {:.1}% at ({}, {}) (sigma {:.1}%); largest z {:.1} at ({}, {}) [noise alone {:.1}]; \
         pixels beyond 3 sigma {:.2}% [noise alone {:.2}%] of {pixels}",
        100.0 * max,
        at % w,
        at / w,
        norm(r0.data[at]) / (100.0 * floor),
        100.0 * sigma_test(at) / scale(at),
        100.0 * vr[at].sqrt() / scale(at),
        100.0 * vt[at].sqrt() / scale(at),
        diff(t0.data[at], r0.data[at]) / sigma_test(at),
        refs.len(),
        bias(at),
        100.0 * nmax,
        nat % w,
        nat / w,
        100.0 * sigma_noise(nat) / scale(nat),
        zmax,
        zat % w,
        zat / w,
        nzmax,
        100.0 * over3 as f64 / pixels as f64,
        100.0 * nover3 as f64 / pixels as f64,
    );
}

/// The sources' part alone: the sun-only map (probe less residual, the sources'
/// pixels) by MIS at 512 spp against `lights`, relative to the full reference.
#[allow(clippy::too_many_arguments)]
fn shape_error(
    label: &str,
    probe: &Probe,
    residual: &Probe,
    lights: &[Light],
    scene: &Scene,
    refs: &[HdrImage],
    hit: &[bool],
    progress: &Progress,
) {
    let mut sun = probe.clone();
    for (s, r) in sun.pixels.iter_mut().zip(&residual.pixels) {
        *s = [0, 1, 2].map(|c| (s[c] - r[c]).max(0.0));
    }
    let exact =
        render(scene, &sun, &ProbeEstimator { environment: EnvironmentLight::new(&sun), spp: 512, seed: 7 }, progress);
    let points = render(scene, &sun, &LightsEstimator { lights }, progress);
    let (_, floor) = relative_errors(&refs[0], &refs[0], hit);
    let (mut max, mut at) = (0.0, 0);
    for i in (0..hit.len()).filter(|&i| hit[i]) {
        let e = diff(points.image.data[i], exact.image.data[i]) / norm(refs[0].data[i]).max(floor);
        if e > max {
            (max, at) = (e, i);
        }
    }
    let w = refs[0].width;
    // Where that is: the object hit, and the brightest light's elevation above its surface.
    let brightest = lights.iter().max_by(|a, b| a.energy.total_cmp(&b.energy)).map(|l| l.direction);
    let place = scene.intersect(&scene.camera.rays().ray(at % w, at / w)).map_or("nothing hit".into(), |h| {
        let up = brightest.map_or(0.0, |d| 90.0 - h.n.dot(d).clamp(-1.0, 1.0).acos().to_degrees());
        format!("object {}, the source {up:.2} degrees above its surface", h.object)
    });
    let across = across_the_disc(scene, lights, (at % w, at / w));
    println!(
        "  {label}, the sources alone against their pixels: largest error {:.1}% of the full reference at ({}, {}) (sun-map MIS noise there {:.1}%; {place})",
        100.0 * max,
        at % w,
        at / w,
        100.0 * norm(exact.noise.data[at]) / norm(refs[0].data[at]).max(floor),
    );
    println!("    {across}");
}

/// At pixel `(x, y)`: `f cos V` of the brightest light's direction and of 64 points
/// over its disc (what a point and a disc give), the view's cosine, and the angle
/// from the sun to the mirror direction of the view.
fn across_the_disc(scene: &Scene, lights: &[Light], (x, y): (usize, usize)) -> String {
    use probecut::render::geometry::ShadingFrame;
    let Some(sun) = lights.iter().max_by(|a, b| a.energy.total_cmp(&b.energy)) else { return String::new() };
    let ray = scene.camera.rays().ray(x, y);
    let Some(h) = scene.intersect(&ray) else { return "nothing hit".into() };
    let frame = ShadingFrame::from_z(h.n);
    let material = &scene.objects[h.object].material;
    let wo = frame.to_local(-ray.d);
    let origin = Scene::spawn_origin(&h);
    let value = |d: glam::DVec3| {
        let wi = frame.to_local(d);
        let f = probecut::color::luminance(material.f(wo, wi));
        (f * wi.z.max(0.0), scene.occluded(origin, d))
    };
    let mut disc_sun = sun.clone();
    disc_sun.angular_diameter = disc_sun.angular_diameter.max(0.53f64.to_radians());
    let points = disc_lights(&disc_sun, 64);
    let values: Vec<(f64, bool)> = points.iter().map(|l| value(l.direction)).collect();
    let lit = |v: &(f64, bool)| if v.1 { 0.0 } else { v.0 };
    let mean = values.iter().map(lit).sum::<f64>() / values.len() as f64;
    let (lo, hi) = values.iter().map(lit).fold((f64::MAX, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (centre, shadowed) = value(sun.direction);
    let mirror = probecut::render::bsdf::reflect(-ray.d, h.n);
    format!(
        "f cos of the centre {centre:.4e}{}; over a {:.2}-degree disc of 64: mean {mean:.4e}, from {lo:.4e} to {hi:.4e}, {} shadowed; view cosine {:.4}; sun {:.2} degrees from the mirror direction",
        if shadowed { " (shadowed)" } else { "" },
        disc_sun.angular_diameter.to_degrees(),
        values.iter().filter(|v| v.1).count(),
        wo.z,
        mirror.angle_between(sun.direction).to_degrees(),
    )
}

/// The diffuse preset (sphere-on-plane 160 x 120, reference 512 spp): 64 plain lights
/// against the sources + 64 residual lights (`--sun --residual lights -n 65`, the
/// residual cut with `convert::Options`' defaults), noise-free RMSE and the largest
/// pixel error, where it is, how dark the reference is there, and what each light
/// set gives at that pixel (lights unshadowed and above its horizon).
fn diffuse(dir: &std::path::Path, names: &[String], replicas: usize) {
    use probecut::convert::{Options, Residual};
    use probecut::render::check::image_error;
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (160, 120);
    let progress = Progress::hidden();
    println!("| probe | sources + 64 lights | the same, sources as discs | 64 lights | reference noise |");
    println!("|---|---|---|---|---|");
    let mut details = Vec::new();
    for name in names {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let mut notes = Vec::new();
        let cache = default_cache_dir();
        let refs: Vec<probecut::render::Render> = (0..replicas as u64)
            .map(|seed| reference(&probe, &scene, REFERENCE_SPP, seed, cache.as_deref(), &progress, &mut notes).render)
            .collect();
        let r = &refs[0];
        let plain = Options::default().run(&probe).unwrap().conversion.lights;
        let sources = Options {
            lights: 65,
            sources: Some(SourcesOptions { residual: Residual::Lights, ..SourcesOptions::default() }),
            ..Options::default()
        };
        let split = sources.sources.as_ref().unwrap().split(&probe).unwrap();
        let split_lights = sources.run_split(&split).unwrap().conversion.lights;
        let mut cells = Vec::new();
        let disc = probecut::convert::as_rendered(&split_lights, 1);
        for lights in [&split_lights, &disc, &plain] {
            let test = render(&scene, &probe, &LightsEstimator { lights }, &progress);
            let e = image_error(&test.image, &r.image, &r.noise, &r.hit);
            let clean = e.denoised();
            cells.push(format!(
                "{:.2}%, max {:.1}% at ({}, {})",
                100.0 * clean,
                100.0 * e.max_rel,
                e.max_at.0,
                e.max_at.1
            ));
            details.push(at_pixel(name, &scene, &refs, &test.image, lights, e.max_at));
        }
        let noise = image_error(&r.image, &r.image, &r.noise, &r.hit).noise_rel_rmse;
        println!(
            "| {name} ({} source(s)) | {} | {} | {} | {:.2}% |",
            split.extraction.sources.len(),
            cells[0],
            cells[1],
            cells[2],
            100.0 * noise
        );
    }
    println!();
    for d in details {
        println!("{d}");
    }
}

/// At `(x, y)`: the reference's value against the image's RMS, its spread over the
/// replicas, the lights' value, and how many lights reach the hit point.
fn at_pixel(
    name: &str,
    scene: &Scene,
    refs: &[probecut::render::Render],
    test: &HdrImage,
    lights: &[Light],
    (x, y): (usize, usize),
) -> String {
    let images: Vec<HdrImage> = refs.iter().map(|r| r.image.clone()).collect();
    let (_, floor) = relative_errors(&images[0], &images[0], &refs[0].hit);
    let i = y * images[0].width + x;
    let sigma = variance(&images[1..])[i].sqrt();
    let lum = |p: [f32; 3]| probecut::color::luminance(p.map(|c| c as f64));
    let mean = images.iter().map(|im| lum(im.data[i])).sum::<f64>() / images.len() as f64;
    let ray = scene.camera.rays().ray(x, y);
    let (mut lit, mut above) = (0, 0);
    if let Some(h) = scene.intersect(&ray) {
        let origin = Scene::spawn_origin(&h);
        for l in lights {
            if h.n.dot(l.direction) > 0.0 {
                above += 1;
                lit += !scene.occluded(origin, l.direction) as usize;
            }
        }
    }
    format!(
        "{name}, {} lights, ({x}, {y}): reference Y {:.4} ({:.3} x the image's RMS), mean of {} references {:.4}, one reference's sigma {:.1}%; lights Y {:.4}; {lit} of {above} lights above its horizon unshadowed",
        lights.len(),
        lum(images[0].data[i]),
        norm(images[0].data[i]) / (100.0 * floor),
        images.len(),
        mean,
        100.0 * sigma / norm(images[0].data[i]).max(floor),
        lum(test.data[i]),
    )
}

/// The criterion on the check's own test image (`convert::Split::check_sources`:
/// the sources as `convert::as_rendered` gives them, the residual at 512 spp): its
/// largest pixel error against 3x that of an independent reference (seed 1).
fn check_table(dir: &std::path::Path, names: &[String]) {
    use probecut::render::check::image_error;
    let scene = Scene::preset("three-spheres").unwrap();
    let (progress, cache) = (Progress::hidden(), default_cache_dir());
    println!("| probe (sources) | check | noise alone | ratio |");
    println!("|---|---|---|---|");
    for name in names {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let reference =
            |seed| reference(&probe, &scene, REFERENCE_SPP, seed, cache.as_deref(), &progress, &mut Vec::new());
        let (first, second) = (reference(0), reference(1));
        let r = &first.render;
        let noise_alone = image_error(&second.render.image, &r.image, &r.noise, &r.hit).max_rel;
        let split = SourcesOptions::default().split(&probe).unwrap();
        let sources = split.source_lights(Intensity::Sum);
        let check = split.check_sources(&probe, &scene, first.clone(), 1, cache.as_deref(), &progress);
        let e = check.image;
        println!(
            "| {name} ({}) | {:.1}% at ({}, {}) | {:.1}% | {:.2} |",
            sources.len(),
            100.0 * e.max_rel,
            e.max_at.0,
            e.max_at.1,
            100.0 * noise_alone,
            e.max_rel / noise_alone
        );
    }
}
