//! Refinement after the cut: energy-weighted Lloyd relaxation on the sphere
//! (spherical k-means started from the cut's lights, as Kollig and Keller do for
//! environment maps: "Efficient Illumination by High Dynamic Range Images",
//! EGSR 2003; issue 12, item 1).
//!
//! Each pixel `p` (energy `E_p = Y_p dw_p`, direction `w_p`) belongs to the light
//! whose direction `c_i` is nearest on the sphere (largest `c_i . w_p`); each light
//! then moves to its cell's energy-weighted mean direction `normalize(sum E_p w_p)`.
//! Every step lowers `sum_p E_p |w_p - c_(i(p))|^2` (the variance the cut methods
//! measure, `partition::variance`), so the iterations converge; they stop after a
//! fixed bound or once no light moves.
//!
//! The cells are the Voronoi cells of the lights, clipped by nothing but the
//! domain (and, with the horizon option, the horizon: a pixel only joins a light
//! on its own side). Every pixel of the domain belongs to exactly one cell, so the
//! lights' power sums to the probe's (exact books, to rounding).
//!
//! Cost: the pixels are visited in image tiles; a cone around each tile's
//! directions bounds which lights can be nearest to any of its pixels (any light
//! farther from the tile's axis than the nearest one plus twice the cone's radius
//! is never nearest), so each pixel compares a handful of lights, not all.
//! Tiles run in parallel; their sums are folded in tile order, so the result does
//! not depend on the thread count.

use crate::lights::RegionSums;
use crate::partition::EnergyGrid;
use crate::partition::horizon::horizon_row;
use crate::probe::pixel_luminance;
use glam::DVec3;
use rayon::prelude::*;

/// Pixels per side of a tile.
const TILE: usize = 16;

/// Lloyd iterations when none are asked for: the error curves of docs/fidelity.md
/// flatten well before this.
pub const DEFAULT_ITERATIONS: u32 = 8;

/// A light moving less than this (in `1 - cos` of its step) has converged.
const STILL: f64 = 1e-12;

/// Slack on the candidate bound (radians), for rounding in the angles.
const BOUND_SLACK: f64 = 1e-9;

/// What the relaxation made: one set of sums per starting light (its cell), and
/// how many iterations ran.
#[derive(Clone, Debug)]
pub struct Relaxed {
    pub sums: Vec<RegionSums>,
    /// The lights' final directions (each the mean direction of its cell).
    pub directions: Vec<DVec3>,
    pub iterations: u32,
}

/// A tile of probe pixels and a cone that holds all of its directions in the domain.
struct Tile {
    x: std::ops::Range<usize>,
    y: std::ops::Range<usize>,
    axis: DVec3,
    /// The cone's half-angle (radians).
    radius: f64,
    /// The sums of the tile's pixels above the horizon and below it: a tile whose
    /// pixels can only join one light adds these whole, without visiting them.
    sums: [RegionSums; 2],
}

/// Relax the lights starting at `start` over `grid`'s probe pixels for at most
/// `iterations` steps. With `upper`, light `i` may only take pixels on its own
/// side of the horizon (`upper[i]`: above), a pixel's side being its grid row's.
pub fn relax(grid: &EnergyGrid, start: &[DVec3], upper: Option<&[bool]>, iterations: u32) -> Relaxed {
    let tiles = tile_rows(grid);
    let sides = Sides::new(start.len(), upper);
    let mut centres = start.to_vec();
    let mut ran = 0;
    for _ in 0..iterations {
        let moments =
            sweep(grid, &tiles, &centres, &sides, |m: &mut DVec3, p, e| *m += e * p.w, |s| s.luminance_moment());
        let mut moved = 0f64;
        for (c, m) in centres.iter_mut().zip(&moments) {
            if m.length_squared() > 0.0 {
                let next = m.normalize();
                moved = moved.max(1.0 - next.dot(*c));
                *c = next;
            }
        }
        ran += 1;
        if moved < STILL {
            break;
        }
    }
    let sums = sweep(grid, &tiles, &centres, &sides, |s: &mut RegionSums, p, _| s.add(p.radiance, p.dw, p.w), |s| *s);
    Relaxed { sums, directions: centres, iterations: ran }
}

/// For every pixel of the domain, the index of its cell's light among `centres`
/// (`u32::MAX` outside the domain), in probe pixel order: for pictures of the cells.
pub fn cell_of_pixels(grid: &EnergyGrid, centres: &[DVec3], upper: Option<&[bool]>) -> Vec<u32> {
    let (probe, _) = grid.probe();
    let tiles = tile_rows(grid);
    let sides = Sides::new(centres.len(), upper);
    let mut out = vec![u32::MAX; probe.width * probe.height];
    let assigned: Vec<Vec<(usize, u32)>> = tiles
        .par_iter()
        .map(|row| {
            let mut v = Vec::new();
            for t in row {
                let candidates = sides.candidates(t, centres);
                for_nearest(grid, t, centres, sides.split, &candidates, |x, y, p, slot| {
                    v.push((y * probe.width + x, candidates[p.side][slot] as u32));
                });
            }
            v
        })
        .collect();
    for (at, i) in assigned.into_iter().flatten() {
        out[at] = i;
    }
    out
}

/// Which lights a pixel may join: all of them (one group), or those on its side.
struct Sides {
    /// `groups[s]`: indices of the lights of side `s` (0: above or everything, 1: below).
    groups: [Vec<usize>; 2],
    split: bool,
}

impl Sides {
    fn new(k: usize, upper: Option<&[bool]>) -> Self {
        match upper {
            None => Sides { groups: [(0..k).collect(), Vec::new()], split: false },
            Some(u) => {
                let groups: [Vec<usize>; 2] = [(0..k).filter(|&i| u[i]).collect(), (0..k).filter(|&i| !u[i]).collect()];
                // With every light on one side, the other side's pixels have nowhere else to go.
                if groups.iter().any(Vec::is_empty) {
                    return Sides::new(k, None);
                }
                Sides { groups, split: true }
            }
        }
    }

    /// For each side, the lights that can be nearest to some direction of tile `t`.
    fn candidates(&self, t: &Tile, centres: &[DVec3]) -> [Vec<usize>; 2] {
        // In cosines (one acos and one cos a tile, not one per light): a light is a
        // candidate when its angle from the axis is at most `reach`.
        let pick = |group: &[usize]| -> Vec<usize> {
            let dots: Vec<f64> = group.iter().map(|&i| t.axis.dot(centres[i])).collect();
            let nearest = dots.iter().copied().fold(f64::NEG_INFINITY, f64::max).clamp(-1.0, 1.0).acos();
            let reach = nearest + 2.0 * t.radius + BOUND_SLACK;
            if reach >= std::f64::consts::PI {
                return group.to_vec();
            }
            let floor = reach.cos();
            group.iter().zip(&dots).filter(|&(_, &d)| d >= floor).map(|(&i, _)| i).collect()
        };
        [pick(&self.groups[0]), if self.split { pick(&self.groups[1]) } else { Vec::new() }]
    }
}

/// The position in `candidates` of the light with the largest `c . w` (the
/// first on ties), if any.
#[inline]
fn nearest(candidates: &[usize], centres: &[DVec3], w: DVec3) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (slot, &i) in candidates.iter().enumerate() {
        let d = centres[i].dot(w);
        if best.is_none_or(|(_, b)| d > b) {
            best = Some((slot, d));
        }
    }
    best.map(|(slot, _)| slot)
}

/// Call `f(x, y, pixel, slot)` for every pixel of tile `t` in the domain, `slot`
/// being the position of its nearest light in `candidates[pixel.side]`.
#[inline]
fn for_nearest(
    grid: &EnergyGrid,
    t: &Tile,
    centres: &[DVec3],
    split: bool,
    candidates: &[Vec<usize>; 2],
    mut f: impl FnMut(usize, usize, &Pixel, usize),
) {
    for_pixels(grid, t, split, |x, y, p| {
        if let Some(slot) = nearest(&candidates[p.side], centres, p.w) {
            f(x, y, p, slot);
        }
    });
}

/// One pixel of the domain as the relaxation sees it.
struct Pixel {
    radiance: [f32; 3],
    dw: f64,
    w: DVec3,
    /// 0 above the horizon (or when sides are not split), 1 below.
    side: usize,
}

/// Call `f(x, y, pixel)` for every pixel of tile `t` inside the grid's domain,
/// with its side of the horizon if `split` (else side 0 for all).
#[inline]
fn for_pixels(grid: &EnergyGrid, t: &Tile, split: bool, mut f: impl FnMut(usize, usize, &Pixel)) {
    let (probe, geometry) = grid.probe();
    let row = if split { horizon_row(grid) } else { usize::MAX };
    for y in t.y.clone() {
        for x in t.x.clone() {
            let Some((dw, w)) = geometry.at(x, y) else { continue };
            if !grid.domain.contains(w) {
                continue;
            }
            let Some(cell) = grid.source_cell(x, y) else { continue };
            let side = (cell / grid.width >= row) as usize;
            f(x, y, &Pixel { radiance: probe.pixel(x, y), dw, w, side });
        }
    }
}

/// One pass over the pixels: each joins its nearest allowed light, and `add`
/// accumulates it (with its energy `Y dw`) into that light's `T`; a tile side
/// whose pixels can only join one light adds `whole` of its sums instead. Tile
/// rows run in parallel into sparse per-tile sums, folded in tile order.
fn sweep<T: Clone + Default + Send + Sync + Merge>(
    grid: &EnergyGrid,
    tiles: &[Vec<Tile>],
    centres: &[DVec3],
    sides: &Sides,
    add: impl Fn(&mut T, &Pixel, f64) + Sync,
    whole: impl Fn(&RegionSums) -> T + Sync,
) -> Vec<T> {
    let partial: Vec<Vec<(usize, T)>> = tiles
        .par_iter()
        .map(|row| {
            let mut out = Vec::new();
            for t in row {
                let candidates = sides.candidates(t, centres);
                // Sides whose pixels all go to one light (without split, side 0 is every pixel).
                let single = [candidates[0].len() == 1, sides.split && candidates[1].len() == 1];
                for side in 0..2 {
                    let light = if sides.split { side } else { 0 };
                    if single[light] {
                        out.push((candidates[light][0], whole(&t.sums[side])));
                    }
                }
                if single[0] && (single[1] || !sides.split) {
                    continue;
                }
                // Local sums for this tile's candidates, indexed by position in the list.
                let mut local: [Vec<T>; 2] =
                    [vec![T::default(); candidates[0].len()], vec![T::default(); candidates[1].len()]];
                for_nearest(grid, t, centres, sides.split, &candidates, |_, _, p, slot| {
                    if !single[p.side] {
                        add(&mut local[p.side][slot], p, pixel_luminance(p.radiance) * p.dw);
                    }
                });
                for (side, (list, sums)) in candidates.iter().zip(local).enumerate() {
                    if !single[side] {
                        out.extend(list.iter().copied().zip(sums));
                    }
                }
            }
            out
        })
        .collect();
    let mut total = vec![T::default(); centres.len()];
    for (i, s) in partial.into_iter().flatten() {
        total[i].merge(&s);
    }
    total
}

/// Adding one light's partial sums into another's.
trait Merge {
    fn merge(&mut self, other: &Self);
}

impl Merge for DVec3 {
    fn merge(&mut self, other: &Self) {
        *self += *other;
    }
}

impl Merge for RegionSums {
    fn merge(&mut self, other: &Self) {
        RegionSums::merge(self, other);
    }
}

/// The probe's pixels in `TILE x TILE` tiles, by rows of tiles, each with its
/// cone; tiles with no pixel in the domain are left out.
fn tile_rows(grid: &EnergyGrid) -> Vec<Vec<Tile>> {
    let (probe, geometry) = grid.probe();
    (0..probe.height)
        .into_par_iter()
        .step_by(TILE)
        .map(|ty| {
            let ys = ty..(ty + TILE).min(probe.height);
            (0..probe.width)
                .step_by(TILE)
                .filter_map(|tx| {
                    let xs = tx..(tx + TILE).min(probe.width);
                    let dirs: Vec<DVec3> = ys
                        .clone()
                        .flat_map(|y| xs.clone().map(move |x| (x, y)))
                        .filter_map(|(x, y)| geometry.at(x, y).map(|(_, w)| w))
                        .filter(|w| grid.domain.contains(*w))
                        .collect();
                    let sum: DVec3 = dirs.iter().copied().sum();
                    let axis = if sum.length_squared() > 0.0 { sum.normalize() } else { *dirs.first()? };
                    let cos_r = dirs.iter().map(|w| axis.dot(*w)).fold(1.0f64, f64::min).clamp(-1.0, 1.0);
                    let mut tile = Tile { x: xs, y: ys.clone(), axis, radius: cos_r.acos(), sums: Default::default() };
                    let mut sums: [RegionSums; 2] = Default::default();
                    for_pixels(grid, &tile, true, |_, _, p| sums[p.side].add(p.radiance, p.dw, p.w));
                    tile.sums = sums;
                    Some(tile)
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::{Domain, median_cut};
    use crate::probe::{Layout, PixelGeometry, Probe};
    use crate::synthetic::sky_with_suns;

    fn textured(w: usize, h: usize, layout: Layout) -> Probe {
        let mut p = sky_with_suns(layout, w, h, 0.2, &[(w / 3, h / 4, 300.0), (w / 2 + 3, h / 2 + 5, 40.0)]);
        for (i, px) in p.pixels.iter_mut().enumerate() {
            px[0] += (i % 7) as f32 * 0.05;
            px[2] += (i % 3) as f32 * 0.1;
        }
        p
    }

    fn starts(grid: &EnergyGrid, n: usize) -> Vec<DVec3> {
        let p = median_cut(grid, n);
        let sums = crate::lights::region_sums(grid, &p.regions);
        sums.iter().map(|s| s.luminance_moment().normalize()).collect()
    }

    /// Every pixel joins its nearest light (checked against a scan of all lights),
    /// and the cells' power adds up to the probe's.
    #[test]
    fn cells_are_nearest_light_cells_with_exact_books() {
        for layout in [Layout::LatLong, Layout::Angular] {
            let probe = if layout == Layout::LatLong { textured(96, 48, layout) } else { textured(64, 64, layout) };
            for domain in [Domain::Sphere, Domain::Hemisphere(DVec3::new(0.1, 1.0, 0.2).normalize())] {
                let grid = EnergyGrid::new(&probe, domain);
                let start = starts(&grid, 12);
                let r = relax(&grid, &start, None, 5);
                let cells = cell_of_pixels(&grid, &r.directions, None);
                let geometry = PixelGeometry::new(&probe);
                for y in 0..probe.height {
                    for x in 0..probe.width {
                        let c = cells[y * probe.width + x];
                        let Some((_, w)) = geometry.at(x, y).filter(|(_, w)| domain.contains(*w)) else {
                            assert_eq!(c, u32::MAX);
                            continue;
                        };
                        let best = r.directions.iter().map(|d| d.dot(w)).fold(f64::MIN, f64::max);
                        assert!(r.directions[c as usize].dot(w) >= best - 1e-15, "{layout:?} ({x}, {y})");
                    }
                }
                let power = r.sums.iter().fold([0.0; 3], |a, s| crate::color::add(a, s.power));
                for (got, want) in power.iter().zip(grid.domain_power()) {
                    assert!((got - want).abs() <= 1e-12 * want, "{layout:?}: {got} vs {want}");
                }
            }
        }
    }

    /// Each step lowers the energy-weighted spread `sum E |w - c|^2`, and the
    /// result does not depend on the thread count.
    #[test]
    fn relaxation_lowers_the_spread_and_is_deterministic() {
        let probe = textured(128, 64, Layout::LatLong);
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let start = starts(&grid, 16);
        let spread = |dirs: &[DVec3]| {
            let geometry = PixelGeometry::new(&probe);
            let mut s = 0.0;
            for y in 0..probe.height {
                for x in 0..probe.width {
                    let (dw, w) = geometry.at(x, y).unwrap();
                    let e = pixel_luminance(probe.pixel(x, y)) * dw;
                    s += e * dirs.iter().map(|c| (w - *c).length_squared()).fold(f64::MAX, f64::min);
                }
            }
            s
        };
        let mut last = spread(&start);
        for k in 1..5 {
            let r = relax(&grid, &start, None, k);
            let now = spread(&r.directions);
            assert!(now <= last * (1.0 + 1e-12), "{k}: {now} > {last}");
            last = now;
        }
        let bits = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let r = relax(&grid, &start, None, 4);
                r.sums.iter().map(|s| s.power.map(f64::to_bits)).collect::<Vec<_>>()
            })
        };
        assert_eq!(bits(1), bits(3));
    }

    /// With sides, no pixel crosses the horizon: every light stays on its side.
    #[test]
    fn sides_keep_lights_on_their_side_of_the_horizon() {
        let probe = textured(96, 48, Layout::LatLong);
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let p = crate::partition::horizon::partition_at_horizon(&grid, 10, crate::partition::Method::MedianCut);
        let sums = crate::lights::region_sums(&grid, &p.regions);
        let start: Vec<DVec3> = sums.iter().map(|s| s.luminance_moment().normalize()).collect();
        let upper: Vec<bool> = p.regions.iter().map(|r| r.y1 <= horizon_row(&grid)).collect();
        let r = relax(&grid, &start, Some(&upper), 8);
        for (d, &u) in r.directions.iter().zip(&upper) {
            assert_eq!(d.y > 0.0, u, "{d:?}");
        }
    }
}
