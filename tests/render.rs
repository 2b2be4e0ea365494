//! The renderer's acceptance tests (issue 4): furnaces, a one-pixel probe against
//! the analytic image, both estimators converging to the same image, determinism,
//! the reference cache and the command line. Images are tiny so that the suite
//! runs in seconds, in debug builds too.

mod common;

use glam::DVec3;
use probecut::lights::{self, Intensity, Light};
use probecut::partition::{Domain, EnergyGrid};
use probecut::picture::HdrImage;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::probe::{Layout, Probe};
use probecut::render::bsdf::{FresnelKind, Material};
use probecut::render::check::{self, image_error, irradiance_error};
use probecut::render::environment::EnvironmentLight;
use probecut::render::geometry::{ShadingFrame, Shape};
use probecut::render::scene::{Object, Scene};
use probecut::render::{LightsEstimator, ProbeEstimator, Progress, Render, render};
use std::path::Path;

fn constant_probe(layout: Layout, w: usize, h: usize, value: f32) -> Probe {
    Probe { width: w, height: h, layout, pixels: vec![[value; 3]; w * h] }
}

fn small(mut scene: Scene, w: usize, h: usize) -> Scene {
    (scene.camera.width, scene.camera.height) = (w, h);
    scene
}

fn sphere_with(material: Material) -> Scene {
    let mut s = small(Scene::preset("sphere").unwrap(), 24, 18);
    s.objects[0].material = material;
    s
}

fn probe_render(scene: &Scene, probe: &Probe, spp: u32, seed: u64) -> Render {
    let estimator = ProbeEstimator { environment: EnvironmentLight::new(probe), spp, seed };
    render(scene, probe, &estimator, &Progress::hidden())
}

fn lights_render(scene: &Scene, probe: &Probe, lights: &[Light]) -> Render {
    render(scene, probe, &LightsEstimator { lights }, &Progress::hidden())
}

fn convert(probe: &Probe, n: usize) -> Vec<Light> {
    let grid = EnergyGrid::new(probe, Domain::Sphere);
    lights::convert(&grid, n, Intensity::Sum).lights
}

fn hit_values(r: &Render) -> Vec<[f32; 3]> {
    r.image.data.iter().zip(&r.hit).filter(|(_, h)| **h).map(|(p, _)| *p).collect()
}

#[test]
fn furnace_lambertian_renders_its_albedo_by_both_estimators() {
    let a = 0.6;
    let scene = sphere_with(Material::Diffuse { albedo: [a; 3] });
    for (layout, w, h) in [(Layout::LatLong, 128, 64), (Layout::Angular, 128, 128)] {
        let probe = constant_probe(layout, w, h, 1.0);
        let r = probe_render(&scene, &probe, 128, 1);
        let hits = hit_values(&r);
        assert!(hits.len() > 100);
        // Per pixel within the noise of 128 samples; the mean over ~200 pixels tighter.
        for p in &hits {
            for c in p {
                assert!((*c as f64 - a).abs() < 0.05 * a, "{layout:?}: probe estimator gave {c}, not {a}");
            }
        }
        let mean = hits.iter().map(|p| p[1] as f64).sum::<f64>() / hits.len() as f64;
        assert!((mean - a).abs() < 0.003 * a, "{layout:?}: mean {mean}");
        // Missed rays see the map.
        assert!(r.image.data.iter().zip(&r.hit).all(|(p, h)| *h || *p == [1.0; 3]));
    }
    // The lights estimator converges as the number of lights grows: one light per
    // pixel of a 32x16 map is within 1% everywhere.
    let probe = constant_probe(Layout::LatLong, 32, 16, 1.0);
    let worst = |n| {
        let r = lights_render(&scene, &probe, &convert(&probe, n));
        hit_values(&r).iter().map(|p| (p[0] as f64 - a).abs()).fold(0.0, f64::max)
    };
    let (coarse, fine) = (worst(8), worst(512));
    assert!(fine < 0.01 * a && fine < coarse, "8 lights: {coarse}, 512 lights: {fine}");
}

#[test]
fn furnace_ggx_never_reflects_more_than_it_receives() {
    // Sample by sample, the BSDF's own weights never exceed 1 (bsdf.rs unit tests);
    // here the whole estimator, MIS with the map, under radiance 1.
    let probe = constant_probe(Layout::LatLong, 128, 64, 1.0);
    for alpha in [0.05, 0.3, 1.0] {
        for (f0, fresnel) in [([1.0; 3], FresnelKind::Constant), ([0.9, 0.6, 0.3], FresnelKind::Schlick)] {
            let scene = sphere_with(Material::Glossy { alpha, f0, fresnel });
            let r = probe_render(&scene, &probe, 64, 2);
            let hits = hit_values(&r);
            for v in hits.iter().flatten() {
                assert!(*v <= 1.03, "alpha {alpha}: reflected {v}");
            }
            let mean = hits.iter().map(|p| p[0] as f64).sum::<f64>() / hits.len() as f64;
            // Single-scattering GGX loses energy as alpha grows (Heitz et al. 2016).
            assert!(mean > 0.35 && mean <= 1.002, "alpha {alpha}: mean {mean}");
        }
    }
}

/// A black map but one pixel, a diffuse and a glossy sphere on a plane, and the
/// image a single directional light gives, computed here from the scene's geometry.
#[test]
fn one_pixel_probe_is_one_light_for_both_estimators() {
    // 1024x512: the pixel spans 0.35 degrees, so the probe estimator's soft shadow
    // edges cover few camera pixels.
    let (w, h) = (1024, 512);
    let (px, py) = (600, 160);
    let radiance = [2000.0f32, 1000.0, 500.0];
    let mut probe = constant_probe(Layout::LatLong, w, h, 0.0);
    probe.pixels[py * w + px] = radiance;
    let dir = probe.direction(px, py).unwrap();
    let dw = probe.solid_angle(px, py);
    let l = radiance.map(|c| c as f64 * dw);

    let lights = convert(&probe, 1);
    assert_eq!(lights.len(), 1);
    assert!((lights[0].direction - dir).length() < 1e-12);

    let mut scene = small(Scene::preset("sphere-on-plane").unwrap(), 40, 30);
    scene.objects[0].shape = Shape::Sphere { center: DVec3::new(-1.1, 1.0, 0.0), radius: 1.0 };
    scene.objects.push(Object {
        shape: Shape::Sphere { center: DVec3::new(1.1, 1.0, 0.0), radius: 1.0 },
        material: Material::Glossy { alpha: 0.4, f0: [0.9; 3], fresnel: FresnelKind::Schlick },
    });
    let rays = scene.camera.rays();
    let mut analytic = HdrImage::new(40, 30);
    // Pixels in a penumbra (the light pixel's corners not all visible or all hidden)
    // are left out of the probe comparison: there the map's pixel is not a point light.
    let corners: Vec<DVec3> = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
        .iter()
        .map(|(dx, dy)| Layout::LatLong.direction_at(px as f64 + dx, py as f64 + dy, w, h).unwrap())
        .collect();
    let mut umbra_or_lit = vec![false; 40 * 30];
    for y in 0..30 {
        for x in 0..40 {
            let ray = rays.ray(x, y);
            let Some(hit) = scene.intersect(&ray) else { continue };
            let origin = Scene::spawn_origin(&hit);
            let blocked = |d: DVec3| hit.n.dot(d) <= 0.0 || scene.occluded(origin, d);
            umbra_or_lit[y * 40 + x] = corners.iter().all(|&c| blocked(c) == blocked(dir));
            if blocked(dir) {
                continue;
            }
            let frame = ShadingFrame::from_z(hit.n);
            let f = scene.objects[hit.object].material.f(frame.to_local(-ray.d), frame.to_local(dir));
            analytic.data[y * 40 + x] = [0, 1, 2].map(|c| (f[c] * l[c] * hit.n.dot(dir)) as f32);
        }
    }
    let by_lights = lights_render(&scene, &probe, &lights);
    for ((a, b), _) in by_lights.image.data.iter().zip(&analytic.data).zip(&by_lights.hit).filter(|(_, h)| **h) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-5 * b[c].max(1e-3), "lights {a:?} vs analytic {b:?}");
        }
    }
    let by_probe = probe_render(&scene, &probe, 64, 3);
    let mask: Vec<bool> = by_probe.hit.iter().zip(&umbra_or_lit).map(|(a, b)| *a && *b).collect();
    assert!(mask.iter().filter(|m| **m).count() > 800, "too many penumbra pixels");
    let e = image_error(&by_probe.image, &analytic, &by_probe.noise, &mask);
    assert!(e.rel_rmse < 0.01 && e.max_rel < 0.05, "probe vs analytic: {e:?}");
    assert!(by_probe.hit.iter().filter(|h| **h).count() > 500);
}

/// Box-filter a lat-long probe by `k` in each direction, weighting by solid angle
/// so that the map's energy is kept.
fn downsample(p: &Probe, k: usize) -> Probe {
    let (w, h) = (p.width / k, p.height / k);
    let mut pixels = vec![[0.0f32; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let (mut s, mut wsum) = ([0.0f64; 3], 0.0);
            for yy in y * k..(y + 1) * k {
                for xx in x * k..(x + 1) * k {
                    let dw = p.solid_angle(xx, yy);
                    let v = p.pixel(xx, yy);
                    for c in 0..3 {
                        s[c] += v[c] as f64 * dw;
                    }
                    wsum += dw;
                }
            }
            pixels[y * w + x] = s.map(|c| (c / wsum) as f32);
        }
    }
    Probe { width: w, height: h, layout: p.layout, pixels }
}

fn shared_probe(name: &str) -> Probe {
    let path = common::shared_probes().join(name);
    read_probe(&path, LayoutChoice::Auto).unwrap().0
}

#[test]
fn both_estimators_converge_to_the_same_image_on_a_real_probe() {
    let grace = shared_probe("grace_latlong_256.hdr");
    // 128x64: one light per pixel is 8192 lights, the probe estimator's limit.
    let probe = downsample(&grace, 2);
    let lights = convert(&probe, probe.width * probe.height);
    assert_eq!(lights.len(), probe.pixels.iter().filter(|p| **p != [0.0; 3]).count());
    // The squared error is the squared difference of the limits plus the reference's
    // noise. The limits differ only where a light's pixel is partly visible or its
    // cosine varies across it: little on a lone sphere, more along shadow edges.
    let mut scene = small(Scene::preset("sphere-on-plane").unwrap(), 32, 24);
    for (preset, tolerance) in [("sphere", 0.005), ("sphere-on-plane", 0.02)] {
        scene = small(Scene::preset(preset).unwrap(), 32, 24);
        let by_lights = lights_render(&scene, &probe, &lights);
        let by_probe = probe_render(&scene, &probe, 1024, 4);
        let e = image_error(&by_lights.image, &by_probe.image, &by_probe.noise, &by_probe.hit);
        let bias = e.denoised();
        eprintln!("{preset}: {e:?} bias {bias}");
        assert!(bias < tolerance && e.noise_rel_rmse < 0.02, "{preset}: {e:?}");
    }
    let by_probe = probe_render(&scene, &probe, 256, 4);
    let e = image_error(&lights_render(&scene, &probe, &lights).image, &by_probe.image, &by_probe.noise, &by_probe.hit);
    // ...and with few lights the error is far larger than the reference's noise.
    let few = lights_render(&scene, &probe, &convert(&probe, 4));
    let e4 = image_error(&few.image, &by_probe.image, &by_probe.noise, &by_probe.hit);
    assert!(e4.rel_rmse > 3.0 * e.rel_rmse, "4 lights {e4:?} vs 512 lights {e:?}");
    // The noise-free irradiance check: one light per pixel is exact.
    let irr = irradiance_error(&probe, &lights, 300);
    assert!(irr.rel_rms < 1e-5, "{irr:?}");
    assert!(irradiance_error(&probe, &convert(&probe, 4), 300).rel_rms > 0.01);
}

/// Over `seeds` renders of `spp`: the spread of each lit pixel's value across the
/// seeds (its variance, summed over pixels and channels), and the mean of the
/// renders' own estimates of it (their noise squared, summed the same way).
fn noise_against_seeds(scene: &Scene, probe: &Probe, spp: u32, seeds: u64) -> (f64, f64, Vec<f64>) {
    let renders: Vec<Render> = (0..seeds).map(|s| probe_render(scene, probe, spp, 100 + s)).collect();
    let hit = &renders[0].hit;
    let (mut spread, mut estimated) = (0.0, 0.0);
    for i in (0..hit.len()).filter(|&i| hit[i]) {
        for c in 0..3 {
            let v: Vec<f64> = renders.iter().map(|r| r.image.data[i][c] as f64).collect();
            let mean = v.iter().sum::<f64>() / seeds as f64;
            spread += v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64;
            estimated += renders.iter().map(|r| (r.noise.data[i][c] as f64).powi(2)).sum::<f64>() / seeds as f64;
        }
    }
    (spread, estimated, renders.iter().map(|r| r.beta.unwrap()).collect())
}

#[test]
fn a_renders_own_noise_estimate_is_the_spread_over_seeds() {
    // One scrambled sequence a pixel: the halves of a faster-than-random sequence
    // differ by more than its noise, and the estimate takes out what its measured
    // rate puts in (render::noise). Its variance, summed over the lit pixels, is the
    // variance of 32 independently seeded renders within their sampling error; the
    // plain half difference (beta 0.5) would claim about twice it.
    // At 192 (three times a power of two, the ladder's other kind of total) the
    // halves are not nets and the estimate runs a little high. Measured: quarry 1.12
    // at 256 and 1.15 at 192, grace 1.15 at 256.
    for (name, spp) in [("quarry_01_latlong.hdr", 256), ("quarry_01_latlong.hdr", 192), ("grace_latlong.exr", 256)] {
        let probe = shared_probe(name);
        let scene = small(Scene::preset("sphere-on-plane").unwrap(), 32, 24);
        let (spread, estimated, betas) = noise_against_seeds(&scene, &probe, spp, 32);
        let ratio = estimated / spread;
        eprintln!("{name} {spp} spp: estimated / spread {ratio:.3}, beta {betas:.2?}");
        assert!((0.75..1.35).contains(&ratio), "{name} {spp}: {ratio}");
        // Without the rate taken out the estimate would be far from the spread.
        let plain = estimated * betas.iter().map(|b| 2f64.powf(2.0 * b) - 1.0).sum::<f64>() / betas.len() as f64;
        assert!(plain / spread > 1.6, "{name}: the test could not tell the plain half difference: {}", plain / spread);
        let range = probecut::render::noise::BETA_RANGE;
        assert!(betas.iter().all(|b| (range.0..=range.1).contains(b)), "{betas:?}");
    }
}

#[test]
fn renders_are_reproducible_whatever_the_thread_count() {
    let mut probe = constant_probe(Layout::LatLong, 64, 32, 0.5);
    probe.pixels[10 * 64 + 40] = [500.0; 3];
    let scene = small(Scene::preset("three-spheres").unwrap(), 32, 18);
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| probe_render(&scene, &probe, 8, seed))
    };
    let (one, two) = (run(1, 7), run(2, 7));
    assert_eq!(one.image, two.image);
    assert_eq!(one.noise, two.noise);
    assert_ne!(one.image, run(2, 8).image, "the seed must matter");
}

#[test]
fn reference_cache_returns_the_same_render() {
    let dir = tempfile::tempdir().unwrap();
    let mut probe = constant_probe(Layout::LatLong, 32, 16, 0.2);
    probe.pixels[5 * 32 + 20] = [300.0, 200.0, 100.0];
    let lights = convert(&probe, 16);
    let scene = small(Scene::preset("sphere-on-plane").unwrap(), 16, 12);
    let check =
        |probe: &Probe, spp| check::check(probe, &lights, &scene, spp, 0, Some(dir.path()), &Progress::hidden());
    let (first, second) = (check(&probe, 8), check(&probe, 8));
    assert!(!first.reference.cached && second.reference.cached);
    let (a, b) = (&first.reference.render, &second.reference.render);
    assert_eq!((&a.image, &a.noise, &a.marks, a.beta, &a.hit), (&b.image, &b.noise, &b.marks, b.beta, &b.hit));
    assert!(!a.marks.is_empty() && a.noise.data.iter().flatten().any(|&c| c > 0.0));
    assert_eq!(first.image.rel_rmse, second.image.rel_rmse);
    // A cache file cut short anywhere, or one whose marks are not those of its total,
    // is a miss: rendered again, never a panic or a reference without its noise.
    let file = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path()).next().unwrap();
    let bytes = std::fs::read(&file).unwrap();
    let header = 8 + 8 + 4 + 4 + 4 + 8 + 8 + 8 + 4;
    let marks_at = bytes.len() - a.marks.len() * (4 + 16 * 12 * 12);
    let mut wrong_mark = bytes.clone();
    wrong_mark[marks_at] ^= 1;
    let mut wrong_count = bytes.clone();
    wrong_count[header - 4] += 1;
    let mut wrong_beta = bytes.clone();
    wrong_beta[44..52].copy_from_slice(&(-7.0f64).to_bits().to_le_bytes());
    for (what, damaged) in [
        ("empty", vec![]),
        ("header only", bytes[..header].to_vec()),
        ("one byte short", bytes[..bytes.len() - 1].to_vec()),
        ("a mark's count", wrong_mark),
        ("the number of marks", wrong_count),
        ("beta", wrong_beta),
    ] {
        std::fs::write(&file, &damaged).unwrap();
        let again = check(&probe, 8);
        assert!(!again.reference.cached, "{what}: loaded");
        assert_eq!(again.reference.render.noise, a.noise, "{what}");
    }
    // A named pipe where the cache file goes is neither read nor written (both would
    // wait for the other end forever): the check renders, and notes that it could
    // not cache.
    std::fs::remove_file(&file).unwrap();
    assert!(std::process::Command::new("mkfifo").arg(&file).status().unwrap().success());
    let (done, finished) = std::sync::mpsc::channel();
    let (probe_for_pipe, lights_for_pipe, scene_for_pipe, dir_for_pipe) =
        (probe.clone(), lights.clone(), scene.clone(), dir.path().to_path_buf());
    std::thread::spawn(move || {
        let c = check::check(
            &probe_for_pipe,
            &lights_for_pipe,
            &scene_for_pipe,
            8,
            0,
            Some(&dir_for_pipe),
            &Progress::hidden(),
        );
        done.send(c).unwrap();
    });
    let piped = finished.recv_timeout(std::time::Duration::from_secs(120)).expect("the check waited on the pipe");
    assert!(!piped.reference.cached && piped.reference.render.noise == a.noise);
    assert!(piped.notes.iter().any(|n| n.contains("could not cache")), "{:?}", piped.notes);
    std::fs::remove_file(&file).unwrap();
    // Another spp or another probe is another entry.
    assert!(!check(&probe, 10).reference.cached);
    probe.pixels[0] = [1.0; 3];
    assert!(!check(&probe, 8).reference.cached);
}

#[test]
fn sources_and_sky_have_the_skys_noise() {
    // The sources add the same to every sample, so the estimator of sources plus sky
    // has the sky's noise (its marks carry the sources n times over n samples).
    use probecut::render::estimate::SourcesAndMapEstimator;
    let probe = shared_probe("quarry_01_latlong.hdr");
    let scene = small(Scene::preset("sphere-on-plane").unwrap(), 24, 18);
    let lights = convert(&probe, 8);
    let sky = probe_render(&scene, &probe, 64, 9);
    let both = SourcesAndMapEstimator {
        sources: LightsEstimator { lights: &lights },
        residual: ProbeEstimator { environment: EnvironmentLight::new(&probe), spp: 64, seed: 9 },
    };
    let both = render(&scene, &probe, &both, &Progress::hidden());
    let (mut largest, mut differs) = (0.0f32, 0.0f32);
    for (n, m) in both.noise.data.iter().flatten().zip(sky.noise.data.iter().flatten()) {
        largest = largest.max(*m);
        differs = differs.max((n - m).abs());
    }
    assert!(largest > 0.0 && differs <= 1e-4 * largest.max(1.0), "{differs} of {largest}");
    assert!((both.beta.unwrap() - sky.beta.unwrap()).abs() < 1e-5, "{:?} {:?}", both.beta, sky.beta);
}

mod cli {
    use super::*;
    use assert_cmd::Command;

    fn probe_file(dir: &Path) -> std::path::PathBuf {
        let mut img = HdrImage::new(64, 32);
        for p in &mut img.data {
            *p = [0.3, 0.4, 0.5];
        }
        img.data[8 * 64 + 40] = [900.0, 800.0, 700.0];
        let path = dir.join("sky.exr");
        img.write_exr(&path).unwrap();
        path
    }

    #[test]
    fn convert_checks_by_default_and_not_with_no_check() {
        let dir = tempfile::tempdir().unwrap();
        let probe = probe_file(dir.path());
        let out = dir.path().join("out");
        let run = |extra: &[&str]| {
            let output = Command::cargo_bin("probecut")
                .unwrap()
                .env("PROBECUT_CACHE_DIR", dir.path().join("cache"))
                .args(["convert", probe.to_str().unwrap(), "-n", "8", "--out-dir", out.to_str().unwrap()])
                .args(extra)
                .output()
                .unwrap();
            assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
            String::from_utf8(output.stderr).unwrap()
        };
        let quick = run(&[]);
        assert!(
            quick.contains("check (quick") && quick.contains("rel RMSE") && quick.contains("irradiance"),
            "{quick}"
        );
        assert!(out.join("sky-8-check.png").exists() && out.join("sky-8-check-reference.exr").exists());
        let cache = dir.path().join("cache").display().to_string();
        assert!(quick.contains(&format!("(now cached in {cache})")), "{quick}");
        assert!(run(&[]).contains(&format!("(from the cache in {cache})")));
        assert!(!run(&["--no-check"]).contains("check ("));
        let full = run(&["--check-scene", "sphere", "--check-spp", "4"]);
        assert!(full.contains("check (sphere"), "{full}");
    }

    #[test]
    fn render_writes_png_and_exr_and_refuses_other_names() {
        let dir = tempfile::tempdir().unwrap();
        let probe = probe_file(dir.path());
        for (estimator, name) in [("lights", "a.png"), ("probe", "b.exr")] {
            let out = dir.path().join(name);
            Command::cargo_bin("probecut")
                .unwrap()
                .args(["render", probe.to_str().unwrap(), "--estimator", estimator, "--spp", "4", "--width", "24"])
                .args(["--out", out.to_str().unwrap()])
                .assert()
                .success();
            assert!(out.exists());
        }
        let compared = Command::cargo_bin("probecut")
            .unwrap()
            .env("PROBECUT_CACHE_DIR", dir.path().join("cache"))
            .args(["render", probe.to_str().unwrap(), "--estimator", "lights", "--compare", "--spp", "4"])
            .args(["--width", "24", "--out", dir.path().join("c.png").to_str().unwrap()])
            .output()
            .unwrap();
        assert!(compared.status.success() && String::from_utf8_lossy(&compared.stderr).contains("rel RMSE"));
        assert!(dir.path().join("c-check.png").exists());
        let exr = read_probe(&dir.path().join("b.exr"), LayoutChoice::Fixed(Layout::LatLong)).unwrap().0;
        assert_eq!((exr.width, exr.height), (24, 18));
        let bad = Command::cargo_bin("probecut")
            .unwrap()
            .args(["render", probe.to_str().unwrap(), "--out", dir.path().join("x.jpg").to_str().unwrap()])
            .output()
            .unwrap();
        assert!(!bad.status.success());
        let err = String::from_utf8(bad.stderr).unwrap();
        assert!(err.starts_with("probecut: error:") && err.contains(".png or .exr"), "{err}");
        let scene = dir.path().join("bad.json");
        std::fs::write(&scene, "{\"camera\": {}}").unwrap();
        let bad = Command::cargo_bin("probecut")
            .unwrap()
            .args(["render", probe.to_str().unwrap(), "--scene", scene.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8(bad.stderr).unwrap();
        assert!(!bad.status.success() && err.contains("bad.json"), "{err}");
    }
}
