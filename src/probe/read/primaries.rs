//! RGB primaries: converting pixels stored with another set of primaries (an
//! OpenEXR `chromaticities` attribute) to linear Rec.709/sRGB, the primaries the
//! luminance weights and every output assume (CONVENTIONS section 2).
//!
//! RGB -> XYZ is the standard construction (SMPTE RP 177; Lindbloom, "RGB/XYZ
//! Matrices"): the primaries' xyY with Y = 1 as columns, each scaled so that
//! R = G = B = 1 gives the white point's XYZ with Y = 1. The file's white is then
//! adapted to D65 with the Bradford transform (Lam 1985, as in ICC.1 and ACES):
//! the file's author meant R = G = B as white, and without the adaptation a D50
//! file's grey sky turns warm in Rec.709 (which is what other decoders were seen
//! to do). Bradford rather than XYZ scaling because it adapts in a cone-like space,
//! which is what the ICC profile connection and OpenColorIO's defaults use.

use exr::meta::attribute::Chromaticities;
use glam::{DMat3, DVec3};

/// Chromaticities as `[red, green, blue, white]` xy pairs.
pub(super) type Xy = [[f64; 2]; 4];

/// Rec.709 / sRGB primaries with D65 white (ITU-R BT.709-6, table 1, item 3).
pub(super) const REC709: Xy = [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]];

/// How far (in x or y) chromaticities may stray from Rec.709's and still be taken
/// as Rec.709: writers store rounded values (0.3127 as 0.31270 or 0.312713) in f32.
const SAME_XY: f64 = 1e-3;

/// Bradford's cone-response matrix (rows), as in Lindbloom's "Chromatic Adaptation".
const BRADFORD: [[f64; 3]; 3] = [[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]];

pub(super) fn from_exr(c: &Chromaticities) -> Xy {
    let xy = |v: exr::math::Vec2<f32>| [v.x() as f64, v.y() as f64];
    [xy(c.red), xy(c.green), xy(c.blue), xy(c.white)]
}

/// What to do with pixels stored in `file` chromaticities.
pub(super) enum Conversion {
    /// They are Rec.709 with D65 white already.
    None,
    /// Multiply every pixel by this matrix (file RGB -> linear Rec.709).
    Matrix(DMat3),
    /// The chromaticities describe no usable RGB space (collinear primaries, y = 0).
    Degenerate,
}

pub(super) fn to_rec709(file: &Xy) -> Conversion {
    let same = file.iter().flatten().zip(REC709.iter().flatten()).all(|(a, b)| (a - b).abs() <= SAME_XY);
    if same {
        return Conversion::None;
    }
    let (Some(from), Some(to)) = (rgb_to_xyz(file), rgb_to_xyz(&REC709)) else {
        return Conversion::Degenerate;
    };
    let m = to.inverse() * bradford(white_xyz(file[3]), white_xyz(REC709[3])) * from;
    if m.to_cols_array().iter().all(|v| v.is_finite()) { Conversion::Matrix(m) } else { Conversion::Degenerate }
}

/// CIE XYZ with an equal-energy white (Radiance's XYZE, x = y = 1/3) -> linear
/// Rec.709: the E white adapted to D65 (Bradford), then XYZ -> Rec.709, so that
/// grey XYZ (X = Y = Z) stays grey.
pub(super) fn xyz_e_to_rec709() -> DMat3 {
    let to = rgb_to_xyz(&REC709).expect("Rec.709 primaries are not degenerate");
    let e = DVec3::ONE;
    to.inverse() * bradford(e, white_xyz(REC709[3]))
}

/// XYZ (Y = 1) of chromaticity `xy`.
fn white_xyz([x, y]: [f64; 2]) -> DVec3 {
    DVec3::new(x / y, 1.0, (1.0 - x - y) / y)
}

/// The RGB -> XYZ matrix of primaries and white `c`, `None` when degenerate.
fn rgb_to_xyz(c: &Xy) -> Option<DMat3> {
    if c.iter().any(|&[x, y]| !(x.is_finite() && y.is_finite() && y > 0.0)) {
        return None;
    }
    let primaries = DMat3::from_cols(white_xyz(c[0]), white_xyz(c[1]), white_xyz(c[2]));
    if primaries.determinant().abs() < 1e-9 {
        return None;
    }
    let scale = primaries.inverse() * white_xyz(c[3]);
    (scale.min_element() > 0.0).then(|| primaries * DMat3::from_diagonal(scale))
}

/// XYZ -> XYZ adapting white `from` to white `to` (Bradford: von Kries scaling of
/// the cone-like responses).
fn bradford(from: DVec3, to: DVec3) -> DMat3 {
    let cone = DMat3::from_cols_array_2d(&BRADFORD).transpose();
    let (s, d) = (cone * from, cone * to);
    cone.inverse() * DMat3::from_diagonal(d / s) * cone
}

/// Apply `m` to every pixel.
pub(super) fn convert(pixels: &mut [[f32; 3]], m: DMat3) {
    use rayon::prelude::*;
    pixels.par_iter_mut().for_each(|p| {
        let v = m * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        *p = [v.x as f32, v.y as f32, v.z as f32];
    });
}

/// `R(0.7347, 0.2653) G(...) B(...) white (0.3457, 0.3585)`, for a note.
pub(super) fn describe(c: &Xy) -> String {
    let [r, g, b, w] = c.map(|[x, y]| format!("({x:.4}, {y:.4})"));
    format!("R{r} G{g} B{b} white {w}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The construction reproduces the published sRGB matrix (IEC 61966-2-1, to its 4 decimals).
    #[test]
    fn rec709_to_xyz_is_the_published_matrix() {
        let m = rgb_to_xyz(&REC709).unwrap();
        let published = [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]];
        for (r, row) in published.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                assert!((m.row(r)[c] - v).abs() < 6e-5, "({r}, {c}): {} vs {v}", m.row(r)[c]);
            }
        }
    }

    /// Bradford maps the source white onto the destination white exactly, and is
    /// the identity between equal whites.
    #[test]
    fn bradford_maps_white_to_white() {
        let d50 = white_xyz([0.3457, 0.3585]);
        let d65 = white_xyz(REC709[3]);
        assert!((bradford(d50, d65) * d50 - d65).length() < 1e-12);
        assert!((bradford(d65, d65) - DMat3::IDENTITY).to_cols_array().iter().all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn rec709_is_left_alone_and_nonsense_is_degenerate() {
        let rounded = [[0.64, 0.33], [0.3, 0.6], [0.15, 0.06], [0.31271, 0.32902]];
        assert!(matches!(to_rec709(&rounded), Conversion::None));
        let collinear = [[0.2, 0.2], [0.3, 0.3], [0.4, 0.4], [0.3127, 0.329]];
        assert!(matches!(to_rec709(&collinear), Conversion::Degenerate));
        let zero_y = [[0.64, 0.0], [0.3, 0.6], [0.15, 0.06], [0.3127, 0.329]];
        assert!(matches!(to_rec709(&zero_y), Conversion::Degenerate));
    }
}
