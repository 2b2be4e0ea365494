//! Choosing the count: the fewest lights, within a budget, whose noise-free
//! irradiance error is under a bound (`--max-error`, issue 12, item 5).
//!
//! The error is the irradiance check's (`render::check::IrradianceTarget`): the
//! lights' irradiance against the map's on a set of normals spread over the
//! sphere, relative RMS. It falls with the count but not strictly (a new cut can
//! move a light the wrong way for a while), so the search doubles the count until
//! the error is under the bound, then bisects between the last count over it and
//! the first under it: `2 log2(N)` conversions instead of `N`.

use crate::fit::{Options, convert};
use crate::lights::{Conversion, Intensity};
use crate::partition::EnergyGrid;
use crate::render::check::{IrradianceError, IrradianceTarget};

/// Normals of the irradiance check (`render::check` compares on as many).
pub const CHECK_NORMALS: usize = 300;

/// What the search found.
#[derive(Clone, Debug)]
pub struct Chosen {
    /// The count chosen (the conversion's requested count).
    pub n: usize,
    pub conversion: Conversion,
    pub error: IrradianceError,
    /// Whether the error is under the bound (false: even the budget `max_n` is not enough).
    pub met: bool,
    /// How many conversions the search made.
    pub tried: usize,
}

/// The fewest lights `n <= max_n` (as the search finds them) whose relative RMS
/// irradiance error on `normals` directions is below `max_error`; `max_n` itself
/// if none is.
pub fn fewest_lights(
    grid: &EnergyGrid,
    max_n: usize,
    intensity: Intensity,
    options: &Options,
    max_error: f64,
    normals: usize,
) -> Chosen {
    let max_n = max_n.max(1);
    let (probe, _) = grid.probe();
    let target = IrradianceTarget::new(probe, normals, grid.domain);
    let mut tried = 0;
    let mut measure = |n: usize| {
        tried += 1;
        let conversion = convert(grid, n, intensity, options);
        let error = target.error(&conversion.lights);
        (conversion, error)
    };
    // Doubling: the first power of two (or max_n) under the bound.
    let mut over = 0; // the largest count known to be over the bound (0: none yet)
    let mut n = 1;
    let (mut hi, mut best) = loop {
        let (c, e) = measure(n);
        if e.rel_rms < max_error {
            break (n, (c, e));
        }
        if n == max_n {
            return Chosen { n, conversion: c, error: e, met: false, tried };
        }
        over = n;
        n = (n * 2).min(max_n);
    };
    // Bisection in (over, hi]: hi is under the bound, over is not.
    while hi - over > 1 {
        let mid = over + (hi - over) / 2;
        let (c, e) = measure(mid);
        if e.rel_rms < max_error {
            (hi, best) = (mid, (c, e));
        } else {
            over = mid;
        }
    }
    let (conversion, error) = best;
    Chosen { n: hi, conversion, error, met: true, tried }
}
