//! What is done around the cut (issue 12): the cut method, the horizon cut
//! first, the seam rolled away, and Lloyd relaxation after the cut. The default
//! ([`Options::DEFAULT`]) is variance cuts, the horizon cut and 16 Lloyd
//! iterations (docs/fidelity.md). All off ([`Options::MEDIAN_CUT`]) is Debevec's
//! partition, and [`convert`] then gives the same lights, bit for bit, as
//! `lights::convert_with`.

pub mod refine;
pub mod seam;

use crate::lights::{self, Conversion, Intensity};
use crate::partition::horizon::{horizon_row, partition_at_horizon};
use crate::partition::{EnergyGrid, Method, partition};

/// How a probe is partitioned into lights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Options {
    /// How a region is cut in two.
    pub method: Method,
    /// Cut the sphere at the horizon (`y = 0`, probe frame) before anything else,
    /// so that no light sits on the other side of it from its energy
    /// (`partition::horizon`).
    pub horizon: bool,
    /// Partition a lat-long map rolled so that its seam falls on its darkest
    /// column (`fit::seam`); no effect on an angular map's resampled grid.
    pub seam: bool,
    /// Lloyd iterations after the cut (`fit::refine`); 0 for none. With
    /// `horizon`, a pixel only joins a light on its own side.
    pub lloyd: u32,
}

impl Default for Options {
    fn default() -> Self {
        Options::DEFAULT
    }
}

impl Options {
    /// Debevec's median cut with nothing around it.
    pub const MEDIAN_CUT: Options = Options { method: Method::MedianCut, horizon: false, seam: false, lloyd: 0 };

    /// The default: variance cuts with the horizon cut first, on a lat-long map rolled
    /// so that its seam falls on its darkest column where the seam holds light
    /// ([`seam::roll_needed`]), then Lloyd relaxation (the options that met issue 12's
    /// error targets, sun-on-seam's one light included: docs/fidelity.md).
    pub const DEFAULT: Options =
        Options { method: Method::Variance, horizon: true, seam: true, lloyd: refine::DEFAULT_ITERATIONS };

    /// The options in words: the method's name, then `+horizon`, `+seam`, `+lloydK`.
    pub fn label(&self) -> String {
        let mut s = self.method.name().to_string();
        if self.horizon {
            s.push_str("+horizon");
        }
        if self.seam {
            s.push_str("+seam");
        }
        if self.lloyd > 0 {
            s.push_str(&format!("+lloyd{}", self.lloyd));
        }
        s
    }
}

/// Partition `grid` into `n >= 1` lights as `options` say, with exact books:
/// the lights plus what the domain left out sum to the probe.
pub fn convert(grid: &EnergyGrid, n: usize, intensity: Intensity, options: &Options) -> Conversion {
    if options.seam
        && let Some(k) = seam::roll_needed(grid)
    {
        let (probe, _) = grid.probe();
        let rolled = seam::rolled(probe, k);
        let rolled_grid = grid.like(&rolled, seam::rolled_domain(grid.domain, k, grid.width));
        let mut conversion = convert_unrolled(&rolled_grid, n, intensity, options);
        seam::unroll(&mut conversion, k, grid.width);
        // The books in the probe's own frame (the same sums, summed in the probe's order).
        conversion.left_out = lights::left_out_of(grid);
        conversion.probe_power = crate::color::add(grid.domain_power(), grid.outside_power());
        conversion.refresh_totals();
        return conversion;
    }
    convert_unrolled(grid, n, intensity, options)
}

/// [`convert`] on the map as it is (no roll).
fn convert_unrolled(grid: &EnergyGrid, n: usize, intensity: Intensity, options: &Options) -> Conversion {
    let partition = if options.horizon {
        partition_at_horizon(grid, n, options.method)
    } else {
        partition(grid, n, options.method)
    };
    let cut = lights::conversion_of(grid, partition, intensity);
    if options.lloyd == 0 || cut.lights.len() < 2 {
        return cut;
    }
    // Lloyd from the cut's lights; each cell keeps the box its light started from.
    let start: Vec<_> = cut.lights.iter().map(|l| l.direction).collect();
    let boxes: Vec<_> = cut.lights.iter().map(|l| l.region).collect();
    let row = horizon_row(grid);
    let upper: Option<Vec<bool>> = options.horizon.then(|| boxes.iter().map(|b| b.y1 <= row).collect());
    let relaxed = refine::relax(grid, &start, upper.as_deref(), options.lloyd);
    let mut conversion = lights::conversion_from_sums(grid, cut.partition, &boxes, &relaxed.sums, intensity);
    conversion.cells = Some(relaxed.cells);
    conversion
}
