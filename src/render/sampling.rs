//! Random numbers and sampling routines, named as in pbrt-v4 ("Physically Based
//! Rendering", 4th edition, sections 2.3 (`SampleUniformDiskPolar`,
//! `SampleCosineHemisphere`), A.1 (`PiecewiseConstant1D`/`2D`), B.2 (`RNG`, PCG32),
//! and 2.2.2 (`PowerHeuristic`)).

use glam::DVec3;
use rayon::prelude::*;

/// PCG32 (O'Neill 2014), the generator pbrt-v4 uses: a 64-bit LCG state with a
/// permuted 32-bit output. One independent stream per pixel makes renders
/// reproducible and independent of how pixels are spread over threads.
#[derive(Clone, Debug)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

const PCG32_MULT: u64 = 0x5851_f42d_4c95_7f2d;

impl Pcg32 {
    /// pbrt-v4's `RNG::SetSequence(sequence, offset)`: `sequence` selects the stream.
    pub fn new(sequence: u64, offset: u64) -> Self {
        let mut rng = Pcg32 { state: 0, inc: (sequence << 1) | 1 };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(offset);
        rng.next_u32();
        rng
    }

    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG32_MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1) with 53 bits of resolution (two draws).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        let bits = ((self.next_u32() as u64) << 32 | self.next_u32() as u64) >> 11;
        bits as f64 * (1.0 / (1u64 << 53) as f64)
    }

    #[inline]
    pub fn uniform2(&mut self) -> [f64; 2] {
        [self.uniform(), self.uniform()]
    }
}

/// The first two dimensions of the Sobol' sequence, Owen-scrambled: a randomized
/// (0,2)-sequence, as pbrt-v4's `SobolSample` with its `FastOwenScrambler` gives them
/// (sections 8.7.2 and 8.7.4). Every prefix of `2^m` points puts exactly one point in
/// each `2^-a x 2^-(m-a)` box, and the scramble keeps that while making every point
/// uniform on the unit square, so estimates stay unbiased and differently seeded
/// sets are independent.
///
/// The probe estimator gives its light sample and its BSDF sample a set each, as
/// pbrt-v4's `PaddedSobolSampler` pads dimensions: the two terms of `EstimateDirect`
/// are separate 2D integrals, each then as evenly stratified as two dimensions allow.
/// (pbrt also permutes the sample index per pair of dimensions; with the two terms
/// summed and scrambled independently that changes nothing here, so it is left out.) On the quick check's scene
/// under quarry this cut the reference's variance per sample by 30-40% against one
/// randomly shifted 4D R4 set (whose 2D projections are coarser lattices).
#[derive(Clone, Copy, Debug)]
pub struct OwenSobol2D {
    seeds: [u32; 2],
}

impl OwenSobol2D {
    pub fn new(rng: &mut Pcg32) -> Self {
        OwenSobol2D { seeds: [rng.next_u32(), rng.next_u32()] }
    }

    /// Point `i` (`i < 2^32`). The scramble works on reversed fractions, so each
    /// coordinate is built reversed (the van der Corput point reversed is `i` itself)
    /// and reversed once at the end.
    #[inline]
    pub fn point(&self, i: u32) -> [f64; 2] {
        let (x, y) = (i, sobol_2d_reversed(i));
        [
            unit_from_bits(owen_hash(x, self.seeds[0]).reverse_bits()),
            unit_from_bits(owen_hash(y, self.seeds[1]).reverse_bits()),
        ]
    }
}

/// Sobol's second dimension of point `i`, bits reversed: for each set bit `k` of `i`
/// the direction number `v_k` of the polynomial `x + 1`, which is column `k` of
/// Pascal's triangle mod 2 (`v_0 = 1/2`, `v_k = v_(k-1) ^ (v_(k-1) >> 1)`), reversed
/// (`1`, then `w ^ (w << 1)`, the polynomial `(1 + x)^k`). So bit `j` of the result is
/// the XOR of the bits `k` of `i` with `C(k, j)` odd, which by Lucas' theorem are the
/// `k` whose binary digits include `j`'s: a sum over supersets, made one index bit at
/// a time (bit `j` takes bit `j + 2^b` for the `j` without bit `b`), five steps for
/// any `i` instead of a step per bit of `i`.
#[inline]
fn sobol_2d_reversed(i: u32) -> u32 {
    let mut y = i;
    y ^= (y >> 1) & 0x5555_5555;
    y ^= (y >> 2) & 0x3333_3333;
    y ^= (y >> 4) & 0x0f0f_0f0f;
    y ^= (y >> 8) & 0x00ff_00ff;
    y ^= (y >> 16) & 0x0000_ffff;
    y
}

/// pbrt-v4's `FastOwenScrambler` (after Laine and Karras 2011, with Vegdahl's
/// constants) on a fraction given with its bits reversed: a hash in which every bit
/// depends only on the bits below it, so that each bit of the fraction is flipped by a
/// hash of the bits above it. That is Owen's nested scramble, one random flip per node
/// of the tree.
#[inline]
fn owen_hash(mut v: u32, seed: u32) -> u32 {
    v ^= v.wrapping_mul(0x3d20_adea);
    v = v.wrapping_add(seed);
    v = v.wrapping_mul((seed >> 16) | 1);
    v ^= v.wrapping_mul(0x0552_6c56);
    v ^= v.wrapping_mul(0x53a2_2864);
    v
}

/// A 32-bit fraction as a float in [0, 1): exact, since f64 holds 32 bits.
#[inline]
fn unit_from_bits(v: u32) -> f64 {
    v as f64 * (1.0 / (1u64 << 32) as f64)
}

/// The power heuristic with beta = 2 (Veach 1997; pbrt-v4 eq. 2.15) for one sample
/// from each of two strategies with densities `f_pdf` (the one used) and `g_pdf`.
#[inline]
pub fn power_heuristic(f_pdf: f64, g_pdf: f64) -> f64 {
    let (f, g) = (f_pdf * f_pdf, g_pdf * g_pdf);
    if f.is_infinite() {
        return 1.0;
    }
    if f + g == 0.0 { 0.0 } else { f / (f + g) }
}

/// Uniform point on the unit disk by the polar map (pbrt-v4 `SampleUniformDiskPolar`).
#[inline]
pub fn sample_uniform_disk_polar(u: [f64; 2]) -> (f64, f64) {
    let r = u[0].sqrt();
    let (s, c) = crate::angles::sin_cos_turn(u[1]);
    (r * c, r * s)
}

/// Cosine-weighted direction about +z (Malley's method, pbrt-v4 `SampleCosineHemisphere`);
/// its density is `cos(theta) / pi`.
#[inline]
pub fn sample_cosine_hemisphere(u: [f64; 2]) -> DVec3 {
    let (x, y) = sample_uniform_disk_polar(u);
    DVec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt())
}

/// A piecewise-constant density on [0, 1] with `func.len()` equal cells
/// (pbrt-v4 `PiecewiseConstant1D`), sampled by inverting its CDF.
///
/// Only the cells of positive weight are stored, with their CDF entries: a sample
/// never lands in a cell of zero weight, and pbrt-v4's compensated map distribution
/// zeroes every pixel at or below the map's mean, 81-95% of them on the shared
/// probes (studio 81%, quarry 95%; many rows wholly). The CDF values are pbrt's over
/// all cells, so a sample is the same bits as from the full table (tested); studio's
/// rows take 20 MB instead of 72, and the search runs over their support alone.
///
/// The inversion is pbrt's `FindInterval` (the last CDF entry `<= u`), found through
/// a guide table (Chen and Asau 1974, the "cutpoint method" of Devroye's
/// "Non-Uniform Random Variate Generation", section III.2.4): bucket `k` of `m`
/// equal buckets of `[0, 1)` holds how many CDF entries are `<= k / m`, so only the
/// entries inside `u`'s bucket are searched. The answer is the same index the
/// whole-array search gives (the CDF is non-decreasing), for a fraction of its
/// cache misses: a reference render spends most of its light samples' time there.
#[derive(Clone, Debug)]
pub struct PiecewiseConstant1D {
    /// Per cell of positive weight, in order: the CDF at its start, its weight and
    /// its index; then the CDF's end (1) at index `n`. A sample reads an entry and
    /// the next (24 bytes each, side by side). (Only the two ends for an all-zero
    /// function.)
    entries: Vec<Entry>,
    /// The number of cells.
    n: usize,
    func_int: f64,
    guide: Vec<u32>,
}

#[derive(Clone, Copy, Debug)]
struct Entry {
    cdf: f64,
    func: f64,
    cell: u32,
}

/// Entries per guide-table bucket: a byte an entry beside its 24, and a search over
/// a handful of entries.
const CELLS_PER_BUCKET: usize = 4;

/// `#{i : cdf[i] <= k / m}` for `k` in `0..m`, by one merge-like sweep.
fn guide_table(entries: &[Entry], m: usize) -> Vec<u32> {
    let mut guide = Vec::with_capacity(m);
    let mut count = 0;
    for k in 0..m {
        let t = bucket_start(k, m);
        while count < entries.len() && entries[count].cdf <= t {
            count += 1;
        }
        guide.push(count as u32);
    }
    guide
}

/// Where bucket `k` of `m` starts: the one rounding of `k / m` that both the table
/// and the lookup use.
#[inline]
fn bucket_start(k: usize, m: usize) -> f64 {
    k as f64 / m as f64
}

impl PiecewiseConstant1D {
    /// `func` must be non-negative and finite; an all-zero function samples uniformly
    /// (as pbrt does) but has pdf 0.
    pub fn new(func: Vec<f64>) -> Self {
        let n = func.len();
        assert!(n > 0, "PiecewiseConstant1D needs at least one cell");
        assert!(n < u32::MAX as usize, "PiecewiseConstant1D holds under 2^32 cells");
        debug_assert!(func.iter().all(|f| f.is_finite() && *f >= 0.0), "a density's weights are finite and >= 0");
        // pbrt's CDF over all cells: cdf[i + 1] = cdf[i] + func[i] / n, normalised.
        let mut total = 0.0;
        let mut starts = Vec::new();
        for (i, &f) in func.iter().enumerate() {
            if f > 0.0 {
                starts.push(Entry { cdf: total, func: f, cell: i as u32 });
            }
            total += f / n as f64;
        }
        let func_int = total;
        // An all-zero function (the rows of a map wholly under its mean, most of some
        // maps) keeps no cells: it samples uniformly from `cdf[i] = i / n` ([`Self::sample`]).
        let entries: Vec<Entry> = if func_int == 0.0 {
            vec![Entry { cdf: 0.0, func: 0.0, cell: 0 }, Entry { cdf: 1.0, func: 0.0, cell: n as u32 }]
        } else {
            let end = Entry { cdf: func_int, func: 0.0, cell: n as u32 };
            starts.into_iter().chain([end]).map(|e| Entry { cdf: e.cdf / func_int, ..e }).collect()
        };
        let guide = guide_table(&entries, (entries.len() - 1).div_ceil(CELLS_PER_BUCKET).max(1));
        PiecewiseConstant1D { entries, n, func_int, guide }
    }

    /// pbrt's `FindInterval` before clamping: `#{i : cdf[i] <= u}`, through the guide.
    #[inline]
    fn entries_at_or_below(&self, u: f64) -> usize {
        let m = self.guide.len();
        // The bucket with bucket_start(k) <= u < bucket_start(k + 1), the last one
        // for any u at or beyond its start (and the first for u < 0).
        let mut k = ((u * m as f64).max(0.0) as usize).min(m - 1);
        if k > 0 && bucket_start(k, m) > u {
            k -= 1;
        } else if k + 1 < m && bucket_start(k + 1, m) <= u {
            k += 1;
        }
        let lo = self.guide[k] as usize;
        let hi = if k + 1 < m { self.guide[k + 1] as usize } else { self.entries.len() };
        lo + self.entries[lo..hi].partition_point(|e| e.cdf <= u)
    }

    pub fn size(&self) -> usize {
        self.n
    }

    /// `func[i]`, the function's value in cell `i` (a search among the cells of
    /// positive weight).
    pub fn func(&self, i: usize) -> f64 {
        let k = self.entries.partition_point(|e| (e.cell as usize) < i);
        self.entries.get(k).filter(|e| e.cell as usize == i).map_or(0.0, |e| e.func)
    }

    /// `integral over [0, 1]` of the function.
    pub fn integral(&self) -> f64 {
        self.func_int
    }

    /// `(x in [0, 1), pdf(x), cell)` for `u` in [0, 1).
    #[inline]
    pub fn sample(&self, u: f64) -> (f64, f64, usize) {
        if self.func_int == 0.0 {
            return self.sample_uniformly(u);
        }
        // The last cdf entry <= u (pbrt's FindInterval), clamped to a valid cell.
        let k = self.entries_at_or_below(u).saturating_sub(1).min(self.entries.len() - 2);
        let (e, next) = (self.entries[k], self.entries[k + 1]);
        let width = next.cdf - e.cdf;
        let du = if width > 0.0 { (u - e.cdf) / width } else { 0.0 };
        (self.position(e.cell as usize, du), e.func / self.func_int, e.cell as usize)
    }

    /// An all-zero function's sample (pdf 0): pbrt's inversion of `cdf[i] = i / n`,
    /// the cell found from `u n` and set right against those entries.
    fn sample_uniformly(&self, u: f64) -> (f64, f64, usize) {
        let n = self.n;
        let cdf = |i: usize| i as f64 / n as f64;
        let mut o = ((u * n as f64).max(0.0) as usize).min(n - 1);
        while o > 0 && cdf(o) > u {
            o -= 1;
        }
        while o + 1 < n && cdf(o + 1) <= u {
            o += 1;
        }
        let du = (u - cdf(o)) / (cdf(o + 1) - cdf(o));
        (self.position(o, du), 0.0, o)
    }

    /// `(o + du) / n`, kept inside cell `o` even when rounding pushes it to its upper edge.
    #[inline]
    fn position(&self, o: usize, du: f64) -> f64 {
        let n = self.n as f64;
        ((o as f64 + du) / n).min((o as f64 + 1.0) / n - f64::EPSILON)
    }
}

/// A piecewise-constant density on [0, 1]^2 over an `nu x nv` grid (pbrt-v4
/// `PiecewiseConstant2D`): a marginal density over rows `v` and one conditional
/// density over `u` per row.
#[derive(Clone, Debug)]
pub struct PiecewiseConstant2D {
    conditional_v: Vec<PiecewiseConstant1D>,
    marginal: PiecewiseConstant1D,
}

impl PiecewiseConstant2D {
    /// `func[v * nu + u]`, row-major like an image.
    pub fn new(func: &[f64], nu: usize, nv: usize) -> Self {
        assert_eq!(func.len(), nu * nv);
        Self::from_rows(nv, |v| func[v * nu..(v + 1) * nu].to_vec())
    }

    /// The density of `nv` rows, row `v` given by `row(v)`: built row by row, so that a
    /// large image's function is never held whole beside the rows' own copies.
    /// The rows are built in parallel (each row's sums are its own, so the result does
    /// not depend on the threads).
    pub fn from_rows(nv: usize, row: impl Fn(usize) -> Vec<f64> + Sync) -> Self {
        let conditional_v: Vec<_> = (0..nv).into_par_iter().map(|v| PiecewiseConstant1D::new(row(v))).collect();
        let marginal = PiecewiseConstant1D::new(conditional_v.iter().map(|c| c.integral()).collect());
        PiecewiseConstant2D { conditional_v, marginal }
    }

    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }

    /// `((u, v), pdf over [0,1]^2, (cell u, cell v))`.
    #[inline]
    pub fn sample(&self, u: [f64; 2]) -> ([f64; 2], f64, (usize, usize)) {
        let (v, pdf_v, iv) = self.marginal.sample(u[1]);
        let (x, pdf_u, iu) = self.conditional_v[iv].sample(u[0]);
        ([x, v], pdf_u * pdf_v, (iu, iv))
    }

    /// Density over `[0,1]^2` in cell `(iu, iv)`.
    pub fn pdf_cell(&self, iu: usize, iv: usize) -> f64 {
        self.pdf_of_weight(self.conditional_v[iv].func(iu))
    }

    /// Density over `[0,1]^2` in a cell of weight `func` (as `row(v)` gave it to
    /// [`PiecewiseConstant2D::from_rows`]): what [`PiecewiseConstant2D::pdf_cell`]
    /// returns, for a caller that has the weights at hand.
    #[inline]
    pub fn pdf_of_weight(&self, func: f64) -> f64 {
        let int = self.marginal.integral();
        if int > 0.0 { func / int } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcg32_matches_reference_stream() {
        // pcg32-global demo output for seed 42, sequence 54 (pcg-random.org, pcg32_srandom_r(42, 54)).
        let mut rng = Pcg32::new(54, 42);
        let got: Vec<u32> = (0..6).map(|_| rng.next_u32()).collect();
        assert_eq!(got, [0xa15c02b7, 0x7b47f409, 0xba1d3330, 0x83d2f293, 0xbfa4784b, 0xcbed606e]);
    }

    #[test]
    fn piecewise_1d_pdf_and_cells() {
        let d = PiecewiseConstant1D::new(vec![0.0, 1.0, 3.0, 0.0]);
        assert!((d.integral() - 1.0).abs() < 1e-15);
        let (x, pdf, o) = d.sample(0.1);
        assert_eq!(o, 1);
        assert!((pdf - 1.0).abs() < 1e-15 && (0.25..0.5).contains(&x));
        let (x, pdf, o) = d.sample(0.999);
        assert_eq!(o, 2);
        assert!((pdf - 3.0).abs() < 1e-15 && (0.5..0.75).contains(&x));
        // Zero-weight cells are never chosen, even at u = 0.
        assert_eq!(d.sample(0.0).2, 1);
    }

    /// pbrt-v4's `PiecewiseConstant1D::Sample` over the full table of `n + 1` CDF
    /// entries, zero-weight cells included (what this module did before keeping only
    /// the support).
    fn full_table_sample(func: &[f64], u: f64) -> (f64, f64, usize) {
        let n = func.len();
        let mut cdf = vec![0.0; n + 1];
        for i in 1..=n {
            cdf[i] = cdf[i - 1] + func[i - 1] / n as f64;
        }
        let func_int = cdf[n];
        if func_int == 0.0 {
            cdf.iter_mut().enumerate().for_each(|(i, c)| *c = i as f64 / n as f64);
        } else {
            cdf.iter_mut().for_each(|c| *c /= func_int);
        }
        let o = cdf.partition_point(|&c| c <= u).saturating_sub(1).min(n - 1);
        let width = cdf[o + 1] - cdf[o];
        let du = if width > 0.0 { (u - cdf[o]) / width } else { 0.0 };
        let pdf = if func_int > 0.0 { func[o] / func_int } else { 0.0 };
        let x = ((o as f64 + du) / n as f64).min((o as f64 + 1.0) / n as f64 - f64::EPSILON);
        (x, pdf, o)
    }

    #[test]
    fn the_support_alone_samples_as_the_full_table_bit_for_bit() {
        // Zero runs at the start, the end and between, single cells, all zero, and u
        // at and beside every CDF entry.
        let mut rng = Pcg32::new(3, 14);
        for n in [1, 2, 3, 5, 17, 300, 3000] {
            let funcs = [
                (0..n).map(|i| if (i * 7 + 3) % 10 < 2 { rng.uniform() * 5.0 } else { 0.0 }).collect::<Vec<_>>(),
                (0..n).map(|i| if i == n - 1 { 2.0 } else { 0.0 }).collect(),
                (0..n).map(|i| if i == 0 { 2.0 } else { 0.0 }).collect(),
                (0..n).map(|_| rng.uniform()).collect(),
                vec![0.0; n],
            ];
            for func in funcs {
                let d = PiecewiseConstant1D::new(func.clone());
                let mut us: Vec<f64> = (0..3000).map(|_| rng.uniform()).collect();
                us.extend(d.entries.iter().flat_map(|e| [e.cdf, e.cdf.next_down(), e.cdf.next_up()]));
                us.extend((0..=n).map(|i| i as f64 / n as f64));
                for u in us.into_iter().filter(|u| (0.0..1.0).contains(u)) {
                    assert_eq!(d.sample(u), full_table_sample(&func, u), "n {n}, u {u}");
                }
                for (i, &f) in func.iter().enumerate() {
                    assert_eq!(d.func(i), f);
                }
            }
        }
    }

    #[test]
    fn guide_table_finds_the_whole_search_interval() {
        // Zero runs (flat CDF), a spike, tiny and huge sizes, and u at and beside
        // every CDF entry and bucket edge: the guided search must be the plain one.
        let mut rng = Pcg32::new(9, 10);
        for n in [1, 2, 3, 4, 5, 7, 64, 1000, 4097] {
            let funcs = [
                (0..n).map(|_| rng.uniform()).collect::<Vec<_>>(),
                (0..n).map(|i| if i % 7 == 3 { 1.0 } else { 0.0 }).collect(),
                (0..n).map(|i| if i == n / 2 { 1e30 } else { 1e-300 * (i % 3) as f64 }).collect(),
                vec![0.0; n],
            ];
            for func in funcs {
                let d = PiecewiseConstant1D::new(func);
                let m = d.guide.len();
                let cdf: Vec<f64> = d.entries.iter().map(|e| e.cdf).collect();
                let mut us: Vec<f64> = cdf.iter().flat_map(|&c| [c, c.next_down(), c.next_up()]).collect();
                us.extend((0..=m).flat_map(|k| {
                    let t = bucket_start(k, m);
                    [t, t.next_down(), t.next_up()]
                }));
                us.extend((0..2000).map(|_| rng.uniform()));
                for u in us.into_iter().filter(|u| (0.0..1.0).contains(u)) {
                    assert_eq!(d.entries_at_or_below(u), cdf.partition_point(|&c| c <= u), "n {n}, u {u}");
                }
            }
        }
    }

    #[test]
    fn piecewise_2d_histogram_matches_function() {
        let func = [1.0, 2.0, 0.0, 5.0, 0.5, 1.5];
        let d = PiecewiseConstant2D::new(&func, 3, 2);
        let total: f64 = func.iter().sum();
        let mut rng = Pcg32::new(1, 2);
        let mut counts = [0usize; 6];
        let n = 200_000;
        for _ in 0..n {
            let (p, pdf, (iu, iv)) = d.sample(rng.uniform2());
            assert_eq!(((p[0] * 3.0) as usize, (p[1] * 2.0) as usize), (iu, iv));
            assert!((pdf - d.pdf_cell(iu, iv)).abs() < 1e-12);
            counts[iv * 3 + iu] += 1;
        }
        for i in 0..6 {
            let expect = func[i] / total;
            assert!((counts[i] as f64 / n as f64 - expect).abs() < 0.005, "cell {i}");
            // pdf over [0,1]^2 times the cell's area is its probability.
            assert!((d.pdf_cell(i % 3, i / 3) / 6.0 - expect).abs() < 1e-12);
        }
    }

    #[test]
    fn sobol_prefixes_are_02_nets_after_scrambling() {
        // Every 2^m-point prefix, for every seed, has one point in each of the 2^m
        // boxes of every shape 2^-a x 2^-(m-a): what makes the estimator's light and
        // BSDF samples even. Random points leave about 37% of such boxes empty.
        for seed in 0..4 {
            let set = OwenSobol2D::new(&mut Pcg32::new(seed, 9));
            for m in 0..=10u32 {
                let n = 1u32 << m;
                for a in 0..=m {
                    let mut seen = vec![false; n as usize];
                    for i in 0..n {
                        let p = set.point(i);
                        assert!(p.iter().all(|v| (0.0..1.0).contains(v)));
                        let (bx, by) = ((p[0] * (1u64 << a) as f64) as u32, (p[1] * (1u64 << (m - a)) as f64) as u32);
                        let cell = (bx << (m - a) | by) as usize;
                        assert!(!seen[cell], "seed {seed}, 2^{m} points, box {a}: a box holds two points");
                        seen[cell] = true;
                    }
                }
            }
        }
    }

    #[test]
    fn sobol_2d_by_supersets_is_the_direction_number_sum() {
        // The definition: the XOR of (1 + x)^k over the set bits k of i.
        let by_bits = |i: u32| {
            let (mut y, mut w) = (0u32, 1u32);
            for k in 0..32 {
                if i >> k & 1 == 1 {
                    y ^= w;
                }
                w ^= w << 1;
            }
            y
        };
        let mut rng = Pcg32::new(1, 2);
        let random = (0..100_000).map(|_| rng.next_u32());
        // Both sides are linear over GF(2), so the 32 single bits alone prove them equal;
        // the rest checks the implementation of that linearity too.
        let single_bits = (0..32).map(|k| 1u32 << k);
        for i in single_bits.chain(0..1 << 16).chain(random).chain([u32::MAX, 0x8000_0001]) {
            assert_eq!(sobol_2d_reversed(i), by_bits(i), "{i:#x}");
        }
    }

    #[test]
    fn sobol_matches_the_published_sequence_and_scrambles_uniformly() {
        // Unscrambled, the first eight points of Sobol's dimensions 1 and 2 (natural order).
        let pts: Vec<(f64, f64)> = (0..8)
            .map(|i: u32| (unit_from_bits(i.reverse_bits()), unit_from_bits(sobol_2d_reversed(i).reverse_bits())))
            .collect();
        let want = [
            (0.0, 0.0),
            (0.5, 0.5),
            (0.25, 0.75),
            (0.75, 0.25),
            (0.125, 0.625),
            (0.625, 0.125),
            (0.375, 0.375),
            (0.875, 0.875),
        ];
        assert_eq!(pts, want);
        // Scrambled, any one point is uniform over seeds: its mean is 1/2 and its
        // variance 1/12 within sampling error (4096 seeds: standard error 0.0045).
        for i in [0u32, 1, 5, 100] {
            let xs: Vec<[f64; 2]> = (0..4096).map(|s| OwenSobol2D::new(&mut Pcg32::new(s, 3)).point(i)).collect();
            for d in 0..2 {
                let mean = xs.iter().map(|p| p[d]).sum::<f64>() / xs.len() as f64;
                let var = xs.iter().map(|p| (p[d] - mean).powi(2)).sum::<f64>() / xs.len() as f64;
                assert!(
                    (mean - 0.5).abs() < 0.02 && (var - 1.0 / 12.0).abs() < 0.01,
                    "point {i}, dim {d}: {mean} {var}"
                );
            }
        }
    }

    #[test]
    fn power_heuristic_limits() {
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 1.0), 0.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-15);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }
}
