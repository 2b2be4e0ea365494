//! Refinement after the cut: energy-weighted Lloyd relaxation on the sphere
//! (spherical k-means started from the cut's lights, as Kollig and Keller do for
//! environment maps: "Efficient Illumination by High Dynamic Range Images",
//! EGSR 2003; issue 12, item 1).
//!
//! The relaxation runs on blocks of pixels, not on pixels: the probe image is
//! cut into square blocks (about `BLOCKS_PER_LIGHT` per light, within
//! `MIN_BLOCKS..=MAX_BLOCKS` whatever the image size), and each block into its
//! part above the horizon and its part below (`partition::cells::pixel_side`):
//! an *atom*. An atom's sums (power, first moments, solid angle) are the exact
//! sums of its pixels, made once; the iterations then never visit a pixel. Each
//! atom `a` (energy `E_a`, first moment `M_a = sum Y dw w` over its pixels) joins
//! the light whose direction `c_i` has the largest `c_i . M_a`, and each light
//! moves to its cell's energy-weighted mean direction `normalize(sum M_a)`. That
//! is Lloyd's algorithm for `sum_p E_p |w_p - c(p)|^2 = sum_a (2 E_a - 2 M_a . c(a))`
//! over assignments that keep every atom whole: both steps lower it, so the
//! iterations converge; they stop after a fixed bound or once no light moves by
//! more than [`STILL`].
//!
//! The final cells are pixel exact: an atom whose cone of directions lies wholly
//! in one light's Voronoi cell joins it whole, and the pixels of the atoms a cell
//! boundary crosses each join their own nearest light. A cell is thus the
//! Voronoi cell of its light on the sphere, clipped by nothing but the domain
//! and, with the horizon option, the horizon: a pixel only joins a light on its
//! own side. Every pixel of the domain ends in exactly one cell, so the lights'
//! power sums to the probe's (exact books, to rounding).
//!
//! Cost: the atoms are grouped in tiles of `TILE_BLOCKS x TILE_BLOCKS` blocks; a
//! cone around each tile's pixel directions bounds which lights can be nearest to
//! any of them (any light farther from the tile's axis than the nearest one plus
//! twice the cone's radius is never nearest), kept while the lights move less
//! than a margin; a tile side with a single candidate adds its moment whole, and
//! Hamerly's bounds skip the atoms whose light cannot have changed. Tile rows run
//! in parallel; their sums are folded in row order, so the result does not
//! depend on the thread count.

use crate::lights::{RegionSums, fold_row, row_sums};
use crate::partition::EnergyGrid;
use crate::partition::cells::{CellMap, nearest_centre, pixel_side, pixel_side_at};
use glam::DVec3;
use rayon::prelude::*;

/// Blocks per light: the image is cut into about this many blocks per light
/// (a cell is then some 6 x 6 blocks across; its boundary is made pixel exact
/// at the end)...
const BLOCKS_PER_LIGHT: usize = 32;

/// ...but no fewer than this (a 128 x 64 grid of them for a lat-long map) and no
/// more than `MAX_BLOCKS` (512 x 256), whatever the image size.
const MIN_BLOCKS: usize = 128 * 64;
const MAX_BLOCKS: usize = 512 * 256;

/// Blocks per side of a tile (the unit of pruning and of parallel work).
const TILE_BLOCKS: usize = 4;

/// Lloyd iterations when none are asked for: the error curves of docs/fidelity.md
/// flatten well before this.
pub const DEFAULT_ITERATIONS: u32 = 16;

/// A light moving less than this (in `1 - cos` of its step) has converged.
const STILL: f64 = 1e-12;

/// Slack on the candidate bound (radians), for rounding in the angles.
const BOUND_SLACK: f64 = 1e-9;

/// What the relaxation made: one set of sums per starting light (its cell), how
/// many iterations ran, and which cell every pixel went to.
#[derive(Clone, Debug)]
pub struct Relaxed {
    pub sums: Vec<RegionSums>,
    /// The lights' final directions (each the mean direction of its cell).
    pub directions: Vec<DVec3>,
    pub iterations: u32,
    /// The cells, by blocks of pixels (cell `i` is the cell of `start[i]`).
    pub cells: CellMap,
}

/// Relax the lights starting at `start` over `grid`'s probe pixels for at most
/// `iterations` steps. With `upper`, light `i` may only take atoms on its own
/// side of the horizon (`upper[i]`: above).
pub fn relax(grid: &EnergyGrid, start: &[DVec3], upper: Option<&[bool]>, iterations: u32) -> Relaxed {
    let atoms = Atoms::new(grid, start.len());
    let sides = Sides::new(start.len(), upper);
    let mut centres = start.to_vec();
    let mut ran = 0;
    let mut bounds = vec![Bounds::default(); atoms.rows.len()];
    let mut steps: Option<Vec<f64>> = None;
    for _ in 0..iterations {
        let moments = moments(&atoms, &centres, &sides, &mut bounds, steps.as_deref());
        let mut moved = 0f64;
        let mut step = vec![0f64; centres.len()];
        for ((c, m), d) in centres.iter_mut().zip(&moments).zip(&mut step) {
            if m.length_squared() > 0.0 {
                let next = m.normalize();
                moved = moved.max(1.0 - next.dot(*c));
                *d = angle_above(next.dot(*c));
                *c = next;
            }
        }
        steps = Some(step);
        ran += 1;
        if moved < STILL {
            break;
        }
    }
    let (sums, atom_cells) = exact_cells(grid, &atoms, &centres, &sides);
    let cells = atoms.cell_map(&atom_cells, &centres);
    Relaxed { sums, directions: centres, iterations: ran, cells }
}

/// The blocks' parts on either side of the horizon, with their exact sums, by
/// tile rows (`TILE_BLOCKS` block rows each), tile by tile within a row.
struct Atoms {
    rows: Vec<TileRow>,
    shape: BlockShape,
}

/// A tile of atoms and a cone that holds all of their pixels' directions.
struct Tile {
    atoms: std::ops::Range<usize>,
    axis: DVec3,
    /// The cone's half-angle (radians).
    radius: f64,
    /// The moments of the tile's atoms above the horizon and below it: a tile
    /// side whose atoms can only join one light adds these whole.
    moment: [DVec3; 2],
}

/// Pixels per side of a block for a `w x h` image cut for `lights` lights: the
/// smallest side that keeps the block count within `BLOCKS_PER_LIGHT` blocks a
/// light (clamped to `MIN_BLOCKS..=MAX_BLOCKS`).
fn block_side(w: usize, h: usize, lights: usize) -> usize {
    let max = (lights.saturating_mul(BLOCKS_PER_LIGHT)).clamp(MIN_BLOCKS, MAX_BLOCKS);
    let mut b = ((w * h) as f64 / max as f64).sqrt().ceil().max(1.0) as usize;
    while w.div_ceil(b) * h.div_ceil(b) > max {
        b += 1;
    }
    b
}

/// The atoms of one row of tiles, the atoms of a tile contiguous.
#[derive(Default)]
struct TileRow {
    /// `sum Y dw w` of each atom's pixels.
    moment: Vec<DVec3>,
    /// The direction that decides an atom's nearest light: its mean direction
    /// `normalize(moment)`, or for an atom without energy its pixels' mean direction.
    dir: Vec<DVec3>,
    /// A cone around each atom's pixel directions: its axis and half-angle (radians).
    axis: Vec<DVec3>,
    radius: Vec<f64>,
    /// 0 above the horizon, 1 below ([`pixel_side`]).
    side: Vec<u8>,
    sums: Vec<RegionSums>,
    /// The block (row-major) each atom is part of.
    block_of: Vec<u32>,
    tiles: Vec<Tile>,
}

/// One atom's running sums while its pixels are visited.
#[derive(Clone, Copy, Default)]
struct Gather {
    sums: RegionSums,
    /// `sum dw w`: the direction of an atom without energy.
    geometric: DVec3,
    pixels: u32,
}

impl Gather {
    fn merge(&mut self, other: &Gather) {
        self.sums.merge(&other.sums);
        self.geometric += other.geometric;
        self.pixels += other.pixels;
    }
}

impl Atoms {
    /// Cut `grid`'s probe into blocks and sum every block's pixels on each side of
    /// the horizon: one pass over the pixels, tile rows in parallel.
    fn new(grid: &EnergyGrid, lights: usize) -> Atoms {
        let (probe, _) = grid.probe();
        let block = block_side(probe.width, probe.height, lights);
        let (blocks_x, blocks_y) = (probe.width.div_ceil(block), probe.height.div_ceil(block));
        let trig = if grid.is_plain_latlong() { block_column_trig(grid, block) } else { Vec::new() };
        let shape = BlockShape { block, blocks_x, blocks_y };
        let rows = (0..blocks_y.div_ceil(TILE_BLOCKS))
            .into_par_iter()
            .map_init(Vec::new, |gather, r| tile_row(grid, shape, &trig, r, gather))
            .collect();
        Atoms { rows, shape }
    }

    /// The cell map of the exact cells' `atom_cells` (one per tile row, in atom order).
    fn cell_map(&self, atom_cells: &[AtomCells], centres: &[DVec3]) -> CellMap {
        let BlockShape { block, blocks_x, blocks_y } = self.shape;
        let mut cells = vec![[u32::MAX; 2]; blocks_x * blocks_y];
        let mut lists: Vec<&[u32]> = vec![&[]; 2 * blocks_x * blocks_y];
        for (row, atoms) in self.rows.iter().zip(atom_cells) {
            for (((&b, &s), &l), near) in row.block_of.iter().zip(&row.side).zip(&atoms.labels).zip(&atoms.near) {
                cells[b as usize][s as usize] = l;
                lists[2 * b as usize + s as usize] = near;
            }
        }
        let mut near_start = Vec::with_capacity(lists.len() + 1);
        near_start.push(0);
        let mut near = Vec::new();
        for list in lists {
            near.extend_from_slice(list);
            near_start.push(near.len() as u32);
        }
        CellMap { block, blocks_x, labels: cells, roll: 0, centres: centres.to_vec(), near_start, near }
    }
}

/// How the image is cut into blocks.
#[derive(Clone, Copy)]
struct BlockShape {
    /// Pixels per side of a block.
    block: usize,
    blocks_x: usize,
    blocks_y: usize,
}

impl BlockShape {
    /// The probe pixels of block `b` (row-major): its columns and rows.
    fn pixels(&self, b: usize, w: usize, h: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let (bx, by) = (b % self.blocks_x, b / self.blocks_x);
        let s = self.block;
        (bx * s..((bx + 1) * s).min(w), by * s..((by + 1) * s).min(h))
    }
}

/// The atoms of tile row `r` (block rows `r * TILE_BLOCKS ..`), tile by tile;
/// `trig` is [`block_column_trig`] for a plain lat-long grid (else empty), and
/// `gather` scratch space, reused from row to row.
fn tile_row(
    grid: &EnergyGrid,
    shape: BlockShape,
    trig: &[(f64, f64)],
    r: usize,
    gather: &mut Vec<[Gather; 2]>,
) -> TileRow {
    let (probe, _) = grid.probe();
    let BlockShape { block, blocks_x, blocks_y } = shape;
    let rows = r * TILE_BLOCKS..((r + 1) * TILE_BLOCKS).min(blocks_y);
    gather.clear();
    gather.resize(rows.len() * blocks_x, [Gather::default(); 2]);
    let pixel_rows = rows.start * block..(rows.end * block).min(probe.height);
    if grid.is_plain_latlong() {
        for y in pixel_rows {
            let Some(side) = pixel_side(grid, 0, y) else { continue };
            let line = &mut gather[(y / block - rows.start) * blocks_x..][..blocks_x];
            latlong_row(grid, y, block, trig, |bx, g| line[bx][side].merge(g));
        }
    } else {
        for y in pixel_rows {
            let line = &mut gather[(y / block - rows.start) * blocks_x..][..blocks_x];
            // Block by block along the row (each block's pixels in order, as pixel by
            // pixel), so that no pixel pays an integer division for its block.
            for (bx, parts) in line.iter_mut().enumerate() {
                for x in bx * block..((bx + 1) * block).min(probe.width) {
                    let Some((side, (dw, w))) = pixel_side_at(grid, x, y) else { continue };
                    let g = &mut parts[side];
                    g.sums.add(probe.pixel(x, y), dw, w);
                    g.geometric += dw * w;
                    g.pixels += 1;
                }
            }
        }
    }
    let most = 2 * rows.len() * blocks_x;
    let mut out = TileRow {
        moment: Vec::with_capacity(most),
        dir: Vec::with_capacity(most),
        axis: Vec::with_capacity(most),
        radius: Vec::with_capacity(most),
        side: Vec::with_capacity(most),
        sums: Vec::with_capacity(most),
        block_of: Vec::with_capacity(most),
        tiles: Vec::new(),
    };
    for tx in (0..blocks_x).step_by(TILE_BLOCKS) {
        let first = out.moment.len();
        for by in rows.clone() {
            for bx in tx..(tx + TILE_BLOCKS).min(blocks_x) {
                for (side, g) in gather[(by - rows.start) * blocks_x + bx].iter().enumerate() {
                    if g.pixels == 0 {
                        continue;
                    }
                    let b = by * blocks_x + bx;
                    let m = g.sums.luminance_moment();
                    let axis = g.geometric.normalize_or(DVec3::Y);
                    out.moment.push(m);
                    out.dir.push(if m.length_squared() > 0.0 { m.normalize() } else { axis });
                    out.axis.push(axis);
                    out.radius.push(atom_radius(grid, shape, b, side, axis));
                    out.side.push(side as u8);
                    out.sums.push(g.sums);
                    out.block_of.push(b as u32);
                }
            }
        }
        let atoms = first..out.moment.len();
        let Some(&any) = out.axis.get(first) else { continue };
        let axis = out.axis[atoms.clone()].iter().copied().sum::<DVec3>().normalize_or(any);
        let radius =
            atoms.clone().map(|a| axis.dot(out.axis[a]).clamp(-1.0, 1.0).acos() + out.radius[a]).fold(0.0, f64::max);
        let mut moment = [DVec3::ZERO; 2];
        for a in atoms.clone() {
            moment[out.side[a] as usize] += out.moment[a];
        }
        out.tiles.push(Tile { atoms, axis, radius, moment });
    }
    out
}

/// The largest angle between `axis` and the direction of a pixel of block `b` on
/// `side` (plus slack for rounding). On a plain lat-long map a block's row is an
/// arc of one polar angle whose azimuths span less than a half turn, and its
/// pixel farthest from any axis within that span is at one of its ends: two
/// pixels a row. Elsewhere every pixel is measured.
fn atom_radius(grid: &EnergyGrid, shape: BlockShape, b: usize, side: usize, axis: DVec3) -> f64 {
    let (probe, _) = grid.probe();
    let (xs, ys) = shape.pixels(b, probe.width, probe.height);
    let ends = [xs.start, xs.end - 1];
    let mut cos_r = 1f64;
    for y in ys {
        let mut visit = |x: usize| {
            if let Some((s, (_, w))) = pixel_side_at(grid, x, y)
                && s == side
            {
                cos_r = cos_r.min(axis.dot(w));
            }
        };
        if grid.is_plain_latlong() {
            ends.iter().for_each(|&x| visit(x));
        } else {
            xs.clone().for_each(&mut visit);
        }
    }
    cos_r.clamp(-1.0, 1.0).acos() + BOUND_SLACK
}

/// A lat-long map's `(sum sin p, sum cos p)` over the columns of each block
/// column (`w = (sin t sin p, cos t, -sin t cos p)`, CONVENTIONS section 1): with a
/// row's polar angle, the sum of its pixel directions in the block.
fn block_column_trig(grid: &EnergyGrid, block: usize) -> Vec<(f64, f64)> {
    let (_, geometry) = grid.probe();
    geometry
        .latlong_columns()
        .chunks(block)
        .map(|c| c.iter().fold((0.0, 0.0), |(s, k), &(sp, cp)| (s + sp, k + cp)))
        .collect()
}

/// Row `y` of a lat-long map over the whole sphere, summed block by block: every
/// pixel of a row has the same `dw` and polar angle, so a block's part of the row
/// needs only `sum L`, `sum L sin p` and `sum L cos p` per channel
/// (`lights::row_sums`, turned into sums by `lights::fold_row`, as a region's row is).
/// Calls `f(block column, sums)` for each block of the row; `trig` is
/// [`block_column_trig`].
fn latlong_row(grid: &EnergyGrid, y: usize, block: usize, trig: &[(f64, f64)], mut f: impl FnMut(usize, &Gather)) {
    let (probe, geometry) = grid.probe();
    let (st, ct, dw) = geometry.latlong_row(y);
    let row = &probe.pixels[y * probe.width..][..probe.width];
    let columns = geometry.latlong_columns().chunks(block);
    for (bx, ((pixels, columns), &(s, c))) in row.chunks(block).zip(columns).zip(trig).enumerate() {
        let mut sums = RegionSums::default();
        fold_row(&mut sums, (st, ct, dw), pixels.len(), &row_sums(pixels, columns));
        let n = pixels.len() as f64;
        f(bx, &Gather { sums, geometric: dw * DVec3::new(st * s, ct * n, -st * c), pixels: pixels.len() as u32 });
    }
}

/// Which lights an atom may join: all of them (one group), or those on its side.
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
                // With every light on one side, the other side's atoms have nowhere else to go.
                if groups.iter().any(Vec::is_empty) {
                    return Sides::new(k, None);
                }
                Sides { groups, split: true }
            }
        }
    }

    /// The group an atom of `side` chooses from.
    #[inline]
    fn group_of(&self, side: u8) -> usize {
        if self.split { side as usize } else { 0 }
    }

    /// For each group, the lights that can be nearest to some direction of tile `t`
    /// while no light moves farther than `margin` from `centres`.
    ///
    /// With `a1` the nearest light's angle from the tile's axis, a light farther than
    /// `reach = a1 + 2 radius + 2 margin` from it is never nearest: once lights have
    /// moved by `d <= margin`, it is farther than `reach - d - radius >= a1 + d + radius`
    /// from every direction of the tile, and the first light is within that.
    fn candidates(&self, t: &Tile, centres: &[DVec3], margin: f64) -> [Candidates; 2] {
        // In cosines (one acos and one cos a tile, not one per light): a light is a
        // candidate when its angle from the axis is at most `reach`.
        let pick = |group: &[usize]| -> Candidates {
            let dots: Vec<f64> = group.iter().map(|&i| t.axis.dot(centres[i])).collect();
            let nearest = dots.iter().copied().fold(f64::NEG_INFINITY, f64::max).clamp(-1.0, 1.0).acos();
            let reach = nearest + 2.0 * (t.radius + margin) + BOUND_SLACK;
            if reach >= std::f64::consts::PI {
                return Candidates { lights: group.to_vec(), others_beyond: f64::INFINITY };
            }
            let floor = reach.cos();
            let lights = group.iter().zip(&dots).filter(|&(_, &d)| d >= floor).map(|(&i, _)| i).collect();
            // A light left out is farther than `reach` from the axis, so farther than
            // `reach - margin - radius` from every direction of the tile.
            Candidates { lights, others_beyond: reach - margin - t.radius }
        };
        let none = Candidates { lights: Vec::new(), others_beyond: f64::INFINITY };
        [pick(&self.groups[0]), if self.split { pick(&self.groups[1]) } else { none }]
    }
}

/// The lights of a group that can be nearest to a direction of a tile, and a
/// lower bound on the angle from any direction of the tile to every other light
/// of the group.
#[derive(Clone)]
struct Candidates {
    lights: Vec<usize>,
    others_beyond: f64,
}

/// Hamerly's bounds ("Making k-means even faster", SDM 2010) for one tile row's
/// atoms, in angles on the sphere (a metric, so the triangle inequality holds):
/// each atom's light, an upper bound on its angle to that light and a lower bound
/// on its angle to every other light it may join. When a step moves light `i` by
/// `d_i`, the upper bound grows by its light's `d` and the lower one shrinks by the
/// largest; while `upper < lower` the atom's light cannot have changed, and it is
/// not compared with any light.
#[derive(Clone, Default)]
struct Bounds {
    light: Vec<u32>,
    upper: Vec<f64>,
    lower: Vec<f64>,
    /// Each tile's candidates, kept while the lights have moved by at most the
    /// tile's radius since they were found ([`Sides::candidates`]), and how far.
    tiles: Vec<Option<([Candidates; 2], f64)>>,
}

/// How far [`fast_acos`] may be from the angle between two unit vectors whose
/// dot product it is given: the polynomial's error (Abramowitz & Stegun 4.4.46:
/// `2e-8`) plus what a rounding of `1e-16` in the dot product makes of the angle
/// near 1 (`acos(1 - e) ~ sqrt(2 e)`: `1.5e-8`), with room to spare.
const ANGLE_ERROR: f64 = 1e-7;

/// `acos(x)` to within `2e-8` (Abramowitz & Stegun 4.4.46: `sqrt(1 - x)` times a
/// polynomial of degree 7 on `[0, 1]`, and `acos(x) = pi - acos(-x)` below 0):
/// a square root and eight multiply-adds instead of a library `acos`.
#[inline]
fn fast_acos(x: f64) -> f64 {
    const A: [f64; 8] = [
        1.5707963050,
        -0.2145988016,
        0.0889789874,
        -0.0501743046,
        0.0308918810,
        -0.0170881256,
        0.0066700901,
        -0.0012624911,
    ];
    let t = x.abs().min(1.0);
    let p = A.iter().rev().fold(0.0, |acc, &a| acc * t + a);
    let r = (1.0 - t).sqrt() * p;
    if x < 0.0 { std::f64::consts::PI - r } else { r }
}

/// An upper bound and a lower bound on the angle between two unit vectors whose
/// dot product is `d`.
#[inline]
fn angle_above(d: f64) -> f64 {
    fast_acos(d) + ANGLE_ERROR
}

#[inline]
fn angle_below(d: f64) -> f64 {
    fast_acos(d) - ANGLE_ERROR
}

/// One assignment step: each atom joins its nearest allowed light (the first on
/// ties), and each light's `sum M` of its atoms is returned. `moved` holds how far
/// each light moved in the previous step (`None` on the first: every atom is then
/// searched). Tile rows run in parallel into their own sums, folded in row order,
/// so the result does not depend on the thread count.
fn moments(
    atoms: &Atoms,
    centres: &[DVec3],
    sides: &Sides,
    bounds: &mut [Bounds],
    moved: Option<&[f64]>,
) -> Vec<DVec3> {
    let most = moved.map_or(0.0, |m| m.iter().copied().fold(0.0, f64::max));
    let partial: Vec<Vec<DVec3>> = atoms
        .rows
        .par_iter()
        .zip(bounds.par_iter_mut())
        .map(|(row, b)| {
            if b.light.is_empty() {
                let n = row.dir.len();
                let tiles = (0..row.tiles.len()).map(|_| None).collect();
                *b = Bounds { light: vec![u32::MAX; n], upper: vec![0.0; n], lower: vec![0.0; n], tiles };
            }
            let mut sums = vec![DVec3::ZERO; centres.len()];
            for (t, cache) in row.tiles.iter().zip(&mut b.tiles) {
                // The lights have moved by at most `most` since the last step.
                let stale = match cache {
                    Some((_, drift)) => {
                        *drift += most;
                        *drift > 0.25 * t.radius
                    }
                    None => false,
                };
                if stale {
                    *cache = None;
                }
                let (candidates, _) = cache.get_or_insert_with(|| (sides.candidates(t, centres, 0.25 * t.radius), 0.0));
                // A side whose atoms can only join one light: its moment whole. Its
                // atoms' bounds are forgotten (searched afresh when next needed).
                let single = [0u8, 1].map(|side| match &candidates[sides.group_of(side)].lights[..] {
                    [only] => Some(*only),
                    _ => None,
                });
                for (side, light) in single.iter().enumerate() {
                    if let Some(light) = *light {
                        sums[light] += t.moment[side];
                    }
                }
                for a in t.atoms.clone() {
                    let (dir, l) = (row.dir[a], b.light[a]);
                    if single[row.side[a] as usize].is_some() {
                        b.light[a] = u32::MAX;
                        continue;
                    }
                    if let Some(moved) = moved.filter(|_| l != u32::MAX) {
                        b.upper[a] += moved[l as usize];
                        b.lower[a] -= most;
                        if b.upper[a] < b.lower[a] {
                            sums[l as usize] += row.moment[a];
                            continue;
                        }
                        b.upper[a] = angle_above(centres[l as usize].dot(dir));
                        if b.upper[a] < b.lower[a] {
                            sums[l as usize] += row.moment[a];
                            continue;
                        }
                    }
                    let group = &candidates[sides.group_of(row.side[a])];
                    let Some((light, second)) = nearest_two(&group.lights, centres, dir) else { continue };
                    b.light[a] = light as u32;
                    b.upper[a] = angle_above(centres[light].dot(dir));
                    b.lower[a] = second.map_or(f64::INFINITY, angle_below).min(group.others_beyond);
                    sums[light] += row.moment[a];
                }
            }
            sums
        })
        .collect();
    let mut total = vec![DVec3::ZERO; centres.len()];
    for row in partial {
        total.iter_mut().zip(&row).for_each(|(t, s)| *t += *s);
    }
    total
}

/// The light among `candidates` with the largest `c . w` (the first on ties) and
/// the second largest dot product, if any.
#[inline]
fn nearest_two(candidates: &[usize], centres: &[DVec3], w: DVec3) -> Option<(usize, Option<f64>)> {
    let (mut best, mut second): (Option<(usize, f64)>, Option<f64>) = (None, None);
    for &i in candidates {
        let d = centres[i].dot(w);
        match best {
            Some((_, b)) if d <= b => second = Some(second.map_or(d, |s: f64| s.max(d))),
            _ => {
                second = best.map(|(_, b)| b);
                best = Some((i, d));
            }
        }
    }
    best.map(|(i, _)| (i, second))
}

/// The final, pixel-exact cells of `centres`: an atom whose cone lies wholly in
/// one light's cell ([`whole_light`]) joins it with its sums; the pixels of the
/// other atoms (those a cell boundary crosses) each join their own nearest
/// allowed light. Returns each light's sums and each atom's light per tile row
/// (`CellMap::MIXED` for an atom split pixel by pixel). Deterministic as [`moments`].
fn exact_cells(
    grid: &EnergyGrid,
    atoms: &Atoms,
    centres: &[DVec3],
    sides: &Sides,
) -> (Vec<RegionSums>, Vec<AtomCells>) {
    let (probe, geometry) = grid.probe();
    // A plain lat-long row lies on one side of the horizon: tested once a row.
    let plain = grid.is_plain_latlong();
    let rows: Vec<(Vec<RegionSums>, AtomCells)> = atoms
        .rows
        .par_iter()
        .map(|row| {
            let mut sums = vec![RegionSums::default(); centres.len()];
            let mut labels = vec![u32::MAX; row.dir.len()];
            let mut near_lists = vec![Vec::new(); row.dir.len()];
            for t in &row.tiles {
                let candidates = sides.candidates(t, centres, 0.0);
                for a in t.atoms.clone() {
                    let side = row.side[a] as usize;
                    let group = &candidates[sides.group_of(row.side[a])].lights;
                    if let Some(light) = whole_light(group, centres, row.axis[a], row.radius[a]) {
                        sums[light].merge(&row.sums[a]);
                        labels[a] = light as u32;
                        continue;
                    }
                    labels[a] = CellMap::MIXED;
                    let near = near_cone(group, centres, row.axis[a], row.radius[a]);
                    near_lists[a] = near.iter().map(|&i| i as u32).collect();
                    let (xs, ys) = atoms.shape.pixels(row.block_of[a] as usize, probe.width, probe.height);
                    for y in ys {
                        if plain && pixel_side(grid, xs.start, y) != Some(side) {
                            continue;
                        }
                        for x in xs.clone() {
                            let at = if plain {
                                geometry.at(x, y)
                            } else {
                                pixel_side_at(grid, x, y).filter(|&(s, _)| s == side).map(|(_, at)| at)
                            };
                            let Some((dw, w)) = at else { continue };
                            if let Some(light) = nearest_centre(near.iter().copied(), centres, w) {
                                sums[light].add(probe.pixel(x, y), dw, w);
                            }
                        }
                    }
                }
            }
            (sums, AtomCells { labels, near: near_lists })
        })
        .collect();
    let mut total = vec![RegionSums::default(); centres.len()];
    let mut cells = Vec::with_capacity(rows.len());
    for (sums, c) in rows {
        total.iter_mut().zip(&sums).for_each(|(t, s)| t.merge(s));
        cells.push(c);
    }
    (total, cells)
}

/// One tile row's atoms as the exact cells left them: each atom's light (or
/// [`CellMap::MIXED`]), and for a mixed atom the lights its pixels were compared with.
struct AtomCells {
    labels: Vec<u32>,
    near: Vec<Vec<u32>>,
}

/// The lights of `group` (in its order) that can be nearest to a direction within
/// `radius` of `axis`: those within `a1 + 2 radius` of the axis, `a1` the nearest's
/// angle (a farther one is farther than `a1 + radius` from every such direction).
fn near_cone(group: &[usize], centres: &[DVec3], axis: DVec3, radius: f64) -> Vec<usize> {
    let nearest = group.iter().map(|&i| centres[i].dot(axis)).fold(f64::NEG_INFINITY, f64::max);
    let reach = angle_above(nearest) + 2.0 * radius + BOUND_SLACK;
    if reach >= std::f64::consts::PI {
        return group.to_vec();
    }
    let floor = reach.cos();
    group.iter().copied().filter(|&i| centres[i].dot(axis) >= floor).collect()
}

/// The light of `group` nearest to every direction within `radius` of `axis`, if
/// one is: the nearest light to the axis at angle `a1` and the next at `a2`, with
/// `a2 - a1 > 2 radius` (by the triangle inequality every such direction is then
/// within `a1 + radius` of the first and farther than that from every other).
fn whole_light(group: &[usize], centres: &[DVec3], axis: DVec3, radius: f64) -> Option<usize> {
    let (mut best, mut second) = ((usize::MAX, f64::NEG_INFINITY), f64::NEG_INFINITY);
    for &i in group {
        let d = centres[i].dot(axis);
        if d > best.1 {
            second = best.1;
            best = (i, d);
        } else if d > second {
            second = d;
        }
    }
    if best.0 == usize::MAX {
        return None;
    }
    if group.len() == 1 {
        return Some(best.0);
    }
    let angle = |d: f64| d.clamp(-1.0, 1.0).acos();
    (angle(second) - angle(best.1) > 2.0 * radius).then_some(best.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::horizon::horizon_row;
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

    /// A cell map's pixels are in the cell a scan of all the lights they may join
    /// gives (the first nearest), though it compares a mixed part's pixels only with
    /// its near list: on both layouts, both domains, with lights held to their side of
    /// the horizon, and on a lat-long map rolled for its seam; the lists are short and
    /// the test covers mixed parts.
    #[test]
    fn cells_from_the_near_lists_are_the_cells_of_the_full_scan() {
        let mut maps = Vec::new();
        for layout in [Layout::LatLong, Layout::Angular] {
            let probe = if layout == Layout::LatLong { textured(512, 256, layout) } else { textured(384, 384, layout) };
            maps.push((probe, Domain::Sphere));
        }
        maps.push((textured(256, 128, Layout::LatLong), Domain::Hemisphere(DVec3::new(0.1, 1.0, 0.2).normalize())));
        // (cell map, lights each side may take from (None: all), grid)
        let mut cases = Vec::new();
        for (probe, domain) in &maps {
            let start = starts(&EnergyGrid::new(probe, *domain), 24);
            let upper: Vec<bool> = start.iter().map(|d| d.y > 0.0).collect();
            // Lights all on one side take every pixel (Sides::new).
            let split = upper.contains(&true) && upper.contains(&false);
            for sides in [None, split.then_some(upper.clone())] {
                let grid = EnergyGrid::new(probe, *domain);
                cases.push((relax(&grid, &start, sides.as_deref(), 5).cells, sides, grid));
            }
        }
        // A sun across the seam: the conversion partitions the map rolled.
        let mut seam = textured(512, 256, Layout::LatLong);
        for y in 100..104 {
            for x in [0, 1, 510, 511] {
                seam.pixels[y * 512 + x] = [5000.0; 3];
            }
        }
        let grid = EnergyGrid::new(&seam, Domain::Sphere);
        let options = crate::fit::Options { horizon: false, ..crate::fit::Options::DEFAULT };
        let rolled = crate::fit::convert(&grid, 24, crate::lights::Intensity::Sum, &options).cells.unwrap();
        assert_ne!(rolled.roll, 0, "the seam case rolls");
        cases.push((rolled, None, grid));
        assert!(cases.iter().filter(|c| c.1.is_some()).count() >= 2, "lights held to their side");
        let (mut mixed, mut listed) = (0usize, 0usize);
        for (cells, upper, grid) in &cases {
            for part in 0..cells.labels.len() * 2 {
                let list = &cells.near[cells.near_start[part] as usize..cells.near_start[part + 1] as usize];
                assert_eq!(!list.is_empty(), cells.labels[part / 2][part % 2] == CellMap::MIXED);
                assert!(list.windows(2).all(|w| w[0] < w[1]), "in index order");
                mixed += !list.is_empty() as usize;
                listed += list.len();
            }
            let (probe, geometry) = grid.probe();
            for y in 0..probe.height {
                for x in 0..probe.width {
                    let scan = pixel_side(grid, x, y).and_then(|side| {
                        let xr = (x + probe.width - cells.roll) % probe.width;
                        let may = |i: &usize| upper.as_ref().is_none_or(|u| u[*i] == (side == 0));
                        let w = geometry.at(xr, y)?.1;
                        nearest_centre((0..cells.centres.len()).filter(may), &cells.centres, w).map(|i| i as u32)
                    });
                    assert_eq!(cells.cell_of_pixel(grid, x, y), scan, "{:?} ({x}, {y})", probe.layout);
                }
            }
        }
        assert!(mixed > 50, "{mixed} mixed parts");
        assert!((listed as f64 / mixed as f64) < 8.0, "{:.1} lights a list of 24", listed as f64 / mixed as f64);
    }

    /// Every pixel of the domain is in the cell of its nearest light (checked
    /// against a scan of all lights), the pixels the cell map gives a cell sum to
    /// its light, and the cells' power adds up to the probe's. The images are large
    /// enough for blocks of several pixels.
    #[test]
    fn cells_are_nearest_light_cells_with_exact_books() {
        for layout in [Layout::LatLong, Layout::Angular] {
            let probe =
                if layout == Layout::LatLong { textured(1024, 512, layout) } else { textured(640, 640, layout) };
            for domain in [Domain::Sphere, Domain::Hemisphere(DVec3::new(0.1, 1.0, 0.2).normalize())] {
                let grid = EnergyGrid::new(&probe, domain);
                let start = starts(&grid, 12);
                let r = relax(&grid, &start, None, 5);
                assert!(Atoms::new(&grid, start.len()).shape.block > 1, "{layout:?}: blocks of one pixel test nothing");
                let geometry = PixelGeometry::new(&probe);
                let mut by_pixels = vec![[0f64; 3]; start.len()];
                for y in 0..probe.height {
                    for x in 0..probe.width {
                        let cell = r.cells.cell_of_pixel(&grid, x, y);
                        let Some((dw, _)) = geometry.at(x, y).filter(|(_, w)| domain.contains(*w)) else {
                            assert_eq!(cell, None, "{layout:?} ({x}, {y})");
                            continue;
                        };
                        let p = probe.pixel(x, y).map(|v| v as f64 * dw);
                        let c = cell.expect("every pixel of the domain is in a cell") as usize;
                        let w = geometry.at(x, y).unwrap().1;
                        let best = r.directions.iter().map(|d| d.dot(w)).fold(f64::MIN, f64::max);
                        assert!(
                            r.directions[c].dot(w) >= best - 1e-15,
                            "{layout:?} ({x}, {y}) not in its nearest cell"
                        );
                        by_pixels[c] = crate::color::add(by_pixels[c], p);
                    }
                }
                for (got, s) in by_pixels.iter().zip(&r.sums) {
                    for (g, want) in got.iter().zip(s.power) {
                        assert!((g - want).abs() <= 1e-12 * want.max(1e-300), "{layout:?}: {g} vs {want}");
                    }
                }
                let power = r.sums.iter().fold([0.0; 3], |a, s| crate::color::add(a, s.power));
                for (got, want) in power.iter().zip(grid.domain_power()) {
                    assert!((got - want).abs() <= 1e-12 * want, "{layout:?}: {got} vs {want}");
                }
            }
        }
    }

    /// Each step lowers the energy-weighted spread `sum_a (E_a - M_a . c(a))` over
    /// the atoms, and the result does not depend on the thread count.
    #[test]
    fn relaxation_lowers_the_spread_and_is_deterministic() {
        let probe = textured(1024, 512, Layout::LatLong);
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let start = starts(&grid, 16);
        let atoms = Atoms::new(&grid, start.len());
        let spread = |dirs: &[DVec3]| {
            let atom =
                |(s, m): (&RegionSums, &DVec3)| dirs.iter().map(|c| s.energy() - m.dot(*c)).fold(f64::MAX, f64::min);
            atoms.rows.iter().flat_map(|row| row.sums.iter().zip(&row.moment).map(atom)).sum::<f64>()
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
                (r.sums.iter().map(|s| s.power.map(f64::to_bits)).collect::<Vec<_>>(), r.cells)
            })
        };
        assert_eq!(bits(1), bits(3));
    }

    /// With sides, no atom crosses the horizon: every light stays on its side.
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

    /// The fast `acos` is within its stated error everywhere on [-1, 1].
    #[test]
    fn fast_acos_is_within_its_error() {
        let worst = (0..=200_000)
            .map(|i| -1.0 + i as f64 * 1e-5)
            .chain([-1.0, -1.0 + 1e-16, 1.0 - 1e-16, 1.0, 0.0])
            .map(|x: f64| (fast_acos(x) - x.clamp(-1.0, 1.0).acos()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 3e-8, "{worst}");
    }

    /// The block grid stays within its bound whatever the image size.
    #[test]
    fn blocks_stay_within_the_bound() {
        for (w, h) in [(1, 1), (96, 48), (1024, 512), (3000, 1500), (1001, 1001), (8192, 4096)] {
            for lights in [1, 64, 300, 100_000] {
                let most = (lights * BLOCKS_PER_LIGHT).clamp(MIN_BLOCKS, MAX_BLOCKS);
                let b = block_side(w, h, lights);
                assert!(w.div_ceil(b) * h.div_ceil(b) <= most, "{w}x{h}: {b}");
                assert!(b == 1 || w.div_ceil(b - 1) * h.div_ceil(b - 1) > most, "{w}x{h}: {b} is not the smallest");
            }
        }
    }
}
