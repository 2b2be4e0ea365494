//! Pixels for 8-bit pictures, shared by the overlays and the renderer's check
//! pictures: the sRGB transfer function and a 3x5 bitmap font for numbers (no
//! font file needed, so nothing depends on the machine's fonts).

/// The sRGB opto-electronic transfer function (IEC 61966-2-1) of a linear value,
/// clamped to [0, 1] (NaN as 0), to 8 bits.
pub fn srgb_encode(linear: f64) -> u8 {
    let v = if linear.is_nan() { 0.0 } else { linear.clamp(0.0, 1.0) };
    let e = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (e * 255.0 + 0.5) as u8
}

/// Glyph size in font pixels.
pub const GLYPH_W: usize = 3;
pub const GLYPH_H: usize = 5;

/// The 3x5 glyph of `c` (digits, `.`, `%`, `-`, `x`; anything else is blank): one
/// row per entry, the most significant of 3 bits leftmost.
pub fn glyph(c: char) -> [u8; GLYPH_H] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b001, 0b001, 0b001],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '%' => [0b101, 0b001, 0b010, 0b100, 0b101],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        'x' => [0b000, 0b101, 0b010, 0b101, 0b000],
        _ => [0; GLYPH_H],
    }
}

/// The font pixels `(column, row)` lit by `text`, glyphs one blank column apart.
pub fn lit_pixels(text: &str) -> impl Iterator<Item = (usize, usize)> + '_ {
    text.chars().enumerate().flat_map(|(i, ch)| {
        let rows = glyph(ch);
        (0..GLYPH_H).flat_map(move |r| {
            (0..GLYPH_W).filter(move |c| rows[r] >> (GLYPH_W - 1 - c) & 1 == 1).map(move |c| (i * (GLYPH_W + 1) + c, r))
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_end_points_and_mid_grey() {
        assert_eq!(srgb_encode(0.0), 0);
        assert_eq!(srgb_encode(1.0), 255);
        assert_eq!(srgb_encode(2.0), 255);
        assert_eq!(srgb_encode(f64::NAN), 0);
        // 18% grey encodes to about 118.
        assert!((117..=119).contains(&srgb_encode(0.18)));
    }

    #[test]
    fn one_is_three_wide_and_five_tall() {
        let px: Vec<_> = lit_pixels("1").collect();
        assert_eq!(px.len(), 8);
        assert!(px.iter().all(|&(c, r)| c < GLYPH_W && r < GLYPH_H));
        assert!(lit_pixels("11").any(|(c, _)| c > GLYPH_W));
    }
}
