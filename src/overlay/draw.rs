//! Hard-edged drawing on an 8-bit image: thick segments, discs and digits.
//!
//! No anti-aliasing on purpose: a debug overlay is read pixel by pixel (and tested
//! that way), and every mark keeps exactly its colour. Shapes are given in
//! continuous image coordinates (pixel `(x, y)` spans `[x, x+1) x [y, y+1)`); a
//! pixel is painted when its centre lies within the shape.

use crate::picture::{self, Picture};
use crate::probe::Layout;

/// An image being drawn on, optionally clipped to an angular map's circle.
pub struct Canvas {
    pub image: Picture,
    /// Paint only pixels that carry light in an angular map (their centre in the circle).
    circle: bool,
}

impl Canvas {
    pub fn new(image: Picture, clip_to_circle: bool) -> Self {
        Canvas { image, circle: clip_to_circle }
    }

    fn paint(&mut self, x: i64, y: i64, c: [u8; 3]) {
        let (w, h) = (self.image.width, self.image.height);
        if !self.image.contains(x, y)
            || self.circle && Layout::Angular.direction_at(x as f64 + 0.5, y as f64 + 0.5, w, h).is_none()
        {
            return;
        }
        self.image.put(x, y, c);
    }

    /// Every pixel whose centre lies within `radius` of the segment `a`-`b`.
    pub fn segment(&mut self, a: (f64, f64), b: (f64, f64), radius: f64, c: [u8; 3]) {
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
    pub fn disc(&mut self, centre: (f64, f64), radius: f64, c: [u8; 3]) {
        self.segment(centre, centre, radius, c);
    }

    /// Decimal digits with their top-left corner at `(x, y)`, each font pixel a
    /// `scale x scale` square, on a dark outline `scale` wide so they read on any
    /// background ([`picture::draw_text`]), clipped like every other mark.
    pub fn digits(&mut self, x: i64, y: i64, text: &str, scale: i64, fg: [u8; 3], outline: [u8; 3]) {
        let digits: String = text.chars().filter(char::is_ascii_digit).collect();
        picture::draw_text(&digits, (x, y), scale, fg, Some(outline), |px, py, c| self.paint(px, py, c));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: [u8; 3] = [255, 0, 0];

    fn blank(w: usize, h: usize, circle: bool) -> Canvas {
        Canvas::new(Picture::new(w, h, [0; 3]), circle)
    }

    fn painted(c: &Canvas) -> Vec<(usize, usize)> {
        let w = c.image.width;
        c.image.data.iter().enumerate().filter(|(_, p)| **p == RED).map(|(i, _)| (i % w, i / w)).collect()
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
    fn labels_keep_only_digits_and_stay_in_the_circle() {
        let label = |text: &str, circle: bool| {
            let mut c = blank(16, 16, circle);
            c.digits(0, 0, text, 2, RED, [1, 1, 1]);
            c.image
        };
        assert_eq!(label("1x2", true), label("12", true));
        assert_eq!(label("12", false).pixel(0, 0), [1, 1, 1], "unclipped, the outline reaches the corner");
        let clipped = label("12", true);
        assert_eq!(clipped.pixel(0, 0), [0; 3]);
        assert!(clipped.data.contains(&RED));
    }
}
