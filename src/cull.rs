//! Leaving out what a scene does not need: lights it cannot see (below its ground
//! plane) and lights too dim to matter, with exact bookkeeping of the energy
//! left out (`Conversion::left_out`).
//!
//! Restricting the partition itself to a hemisphere (`Domain::Hemisphere`, so that
//! all `n` lights land above the horizon) happens in the grid; this module only
//! removes or merges lights of a finished conversion.

use crate::color;
use crate::lights::{Conversion, LeftOut, Light};
use glam::DVec3;

/// Drop every light whose direction is not above the plane with normal `normal`
/// (`normal . d <= 0`): Debevec's whole-sphere partition, minus what lights nothing.
pub fn cull_below(c: &mut Conversion, normal: DVec3) {
    let normal = normal.normalize();
    let (kept, dropped): (Vec<Light>, Vec<Light>) = c.lights.drain(..).partition(|l| normal.dot(l.direction) > 0.0);
    c.lights = kept;
    record(
        c,
        format!("below the horizon of ({:.4}, {:.4}, {:.4}) in the probe frame", normal.x, normal.y, normal.z),
        &dropped,
    );
}

/// Drop lights whose share of the probe's energy is below `min_fraction`. With
/// `fold`, each dropped light's power goes to its nearest kept light (by angle),
/// whose direction becomes the energy-weighted mean of the two, so no energy is lost.
pub fn drop_dim(c: &mut Conversion, min_fraction: f64, fold: bool) {
    let (kept, dropped): (Vec<Light>, Vec<Light>) = c.lights.drain(..).partition(|l| l.energy_fraction >= min_fraction);
    c.lights = kept;
    if fold && !c.lights.is_empty() {
        for d in &dropped {
            let nearest = nearest_light(&c.lights, d.direction);
            merge_into(&mut c.lights[nearest], d);
        }
        c.refresh_totals();
        return;
    }
    record(c, format!("share of the energy below {min_fraction}"), &dropped);
}

/// Index of the light closest in angle to `d`; ties go to the brighter (earlier) one.
fn nearest_light(lights: &[Light], d: DVec3) -> usize {
    let mut best = 0;
    for (i, l) in lights.iter().enumerate() {
        if l.direction.dot(d) > lights[best].direction.dot(d) {
            best = i;
        }
    }
    best
}

/// Fold light `d` into `k`: powers and intensities add, the direction is the
/// energy-weighted mean (the first moment of the pair, as for a region).
fn merge_into(k: &mut Light, d: &Light) {
    let m = k.energy * k.direction + d.energy * d.direction;
    if m.length() > 0.0 {
        k.direction = m.normalize();
    }
    k.rgb = color::add(k.rgb, d.rgb);
    k.power = color::add(k.power, d.power);
    k.energy += d.energy;
    k.solid_angle += d.solid_angle;
}

/// Book `dropped` as left out for `reason` and refresh the totals.
fn record(c: &mut Conversion, reason: String, dropped: &[Light]) {
    if !dropped.is_empty() {
        let power = dropped.iter().fold([0.0; 3], |a, l| color::add(a, l.power));
        c.left_out.push(LeftOut { reason, lights: dropped.len(), power });
    }
    c.refresh_totals();
}
