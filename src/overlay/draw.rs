//! Hard-edged drawing on an 8-bit image: thick segments, discs and digits.
//!
//! No anti-aliasing on purpose: a debug overlay is read pixel by pixel (and tested
//! that way), and every mark keeps exactly its colour. Shapes are given in
//! continuous image coordinates (pixel `(x, y)` spans `[x, x+1) x [y, y+1)`); a
//! pixel is painted when its centre lies within the shape.

use crate::glyphs;
use crate::probe::Layout;
use image::{Rgb, RgbImage};

/// An image being drawn on, optionally clipped to an angular map's circle.
pub struct Canvas {
    pub image: RgbImage,
    /// Paint only pixels that carry light in an angular map (their centre in the circle).
    circle: bool,
}

impl Canvas {
    pub fn new(image: RgbImage, clip_to_circle: bool) -> Self {
        Canvas { image, circle: clip_to_circle }
    }

    fn paint(&mut self, x: i64, y: i64, c: Rgb<u8>) {
        let (w, h) = self.image.dimensions();
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            return;
        }
        let (x, y) = (x as u32, y as u32);
        if self.circle && Layout::Angular.direction_at(x as f64 + 0.5, y as f64 + 0.5, w as usize, h as usize).is_none()
        {
            return;
        }
        self.image.put_pixel(x, y, c);
    }

    /// Every pixel whose centre lies within `radius` of the segment `a`-`b`.
    pub fn segment(&mut self, a: (f64, f64), b: (f64, f64), radius: f64, c: Rgb<u8>) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let x0 = (a.0.min(b.0) - radius).floor() as i64;
        let x1 = (a.0.max(b.0) + radius).ceil() as i64;
        let y0 = (a.1.min(b.1) - radius).floor() as i64;
        let y1 = (a.1.max(b.1) + radius).ceil() as i64;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 { (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let (ex, ey) = (px - (a.0 + t * dx), py - (a.1 + t * dy));
                if ex * ex + ey * ey <= radius * radius {
                    self.paint(x, y, c);
                }
            }
        }
    }

    /// A filled disc.
    pub fn disc(&mut self, centre: (f64, f64), radius: f64, c: Rgb<u8>) {
        self.segment(centre, centre, radius, c);
    }

    /// Decimal digits with their top-left corner at `(x, y)`, each font pixel a
    /// `scale x scale` square, on a dark outline `scale` wide so they read on any
    /// background.
    pub fn digits(&mut self, x: i64, y: i64, text: &str, scale: i64, fg: Rgb<u8>, outline: Rgb<u8>) {
        let digits: String = text.chars().filter(char::is_ascii_digit).collect();
        let lit: Vec<(i64, i64)> = glyphs::lit_pixels(&digits).map(|(c, r)| (c as i64, r as i64)).collect();
        for (colour, grow) in [(outline, scale), (fg, 0)] {
            for &(c, r) in &lit {
                let (px, py) = (x + c * scale, y + r * scale);
                for yy in py - grow..py + scale + grow {
                    for xx in px - grow..px + scale + grow {
                        self.paint(xx, yy, colour);
                    }
                }
            }
        }
    }
}

/// Font size in font pixels.
pub const GLYPH_W: i64 = glyphs::GLYPH_W as i64;
pub const GLYPH_H: i64 = glyphs::GLYPH_H as i64;

/// Width in image pixels of `n` digits drawn at `scale` (without the outline).
pub fn text_width(n: usize, scale: i64) -> i64 {
    (n as i64 * (GLYPH_W + 1) - 1) * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: Rgb<u8> = Rgb([255, 0, 0]);

    fn blank(w: u32, h: u32, circle: bool) -> Canvas {
        Canvas::new(RgbImage::new(w, h), circle)
    }

    fn painted(c: &Canvas) -> Vec<(u32, u32)> {
        c.image.enumerate_pixels().filter(|(_, _, p)| **p == RED).map(|(x, y, _)| (x, y)).collect()
    }

    #[test]
    fn a_half_pixel_radius_through_centres_is_one_pixel_wide() {
        let mut c = blank(10, 10, false);
        c.segment((2.5, 4.5), (7.5, 4.5), 0.5, RED);
        assert_eq!(painted(&c), (2..=7).map(|x| (x, 4)).collect::<Vec<_>>());
    }

    #[test]
    fn a_diagonal_is_connected() {
        let mut c = blank(20, 20, false);
        c.segment((1.2, 0.7), (18.9, 13.3), 0.5, RED);
        let p = painted(&c);
        // Every column the segment spans has a painted pixel.
        for x in 1..=18 {
            assert!(p.iter().any(|&(px, _)| px == x), "column {x}");
        }
    }

    #[test]
    fn the_circle_clip_leaves_the_corners_alone() {
        let mut c = blank(16, 16, true);
        c.segment((0.0, 0.0), (16.0, 16.0), 1.0, RED);
        let p = painted(&c);
        assert!(!p.is_empty());
        assert!(!p.contains(&(0, 0)) && !p.contains(&(15, 15)));
        assert!(p.contains(&(8, 8)));
    }

    #[test]
    fn digits_render_with_an_outline() {
        let mut c = blank(20, 10, false);
        c.digits(2, 2, "10", 1, RED, Rgb([1, 1, 1]));
        // "1" has its stem at font column 1; "0" starts at image column 2 + 4.
        assert_eq!(*c.image.get_pixel(3, 2), RED);
        assert_eq!(*c.image.get_pixel(6, 4), RED);
        assert_eq!(*c.image.get_pixel(7, 4), Rgb([1, 1, 1]), "inside the 0 is outline");
        assert_eq!(text_width(2, 1), 7);
    }
}
