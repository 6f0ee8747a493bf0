//! The PNG back end of [`Figure`] (feature `png`, on by default): the
//! primitives rasterized with coverage anti-aliasing, text with the embedded
//! DejaVu Sans through `ab_glyph`. A library user who needs no bitmaps
//! builds `flowlqr` with `default-features = false` and compiles neither
//! the font nor the PNG encoder.

use super::*;

impl Figure {
    /// The figure as a PNG image, drawn at twice the SVG's size.
    pub fn png(&self) -> Vec<u8> {
        let sc = 2.0;
        let (w, h) = ((self.width * sc) as usize, (self.height * sc) as usize);
        let mut c = Canvas {
            w,
            h,
            px: vec![255; w * h * 3],
        };
        for sh in &self.shapes {
            match sh {
                Shape::Line {
                    x1,
                    y1,
                    x2,
                    y2,
                    color,
                    width,
                } => c.segment(
                    x1 * sc,
                    y1 * sc,
                    x2 * sc,
                    y2 * sc,
                    rgb(color),
                    (width * sc).max(1.0),
                ),
                Shape::Poly {
                    points,
                    color,
                    width,
                } => {
                    for p in points.windows(2) {
                        c.segment(
                            p[0].0 * sc,
                            p[0].1 * sc,
                            p[1].0 * sc,
                            p[1].1 * sc,
                            rgb(color),
                            width * sc,
                        );
                    }
                }
                Shape::Circle { x, y, r, color } => c.disc(x * sc, y * sc, r * sc, rgb(color), 1.0),
                Shape::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                    opacity,
                } => {
                    if let Some(f) = fill {
                        c.fill(x * sc, y * sc, w * sc, h * sc, rgb(f), *opacity);
                    }
                    if let Some(s) = stroke {
                        let (x0, y0, x1, y1) = (x * sc, y * sc, (x + w) * sc, (y + h) * sc);
                        for (a, b, cc, d) in [
                            (x0, y0, x1, y0),
                            (x1, y0, x1, y1),
                            (x1, y1, x0, y1),
                            (x0, y1, x0, y0),
                        ] {
                            c.segment(a, b, cc, d, rgb(s), sc);
                        }
                    }
                }
                Shape::Text {
                    x,
                    y,
                    text,
                    anchor,
                    size,
                    vertical,
                } => c.text(x * sc, y * sc, text, *anchor, size * sc, *vertical),
            }
        }
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().expect("png header");
            wr.write_image_data(&c.px).expect("png data");
        }
        out
    }
}

fn rgb(c: &str) -> [u8; 3] {
    match c {
        "white" => [255; 3],
        "black" => [0; 3],
        _ => {
            let h = c.trim_start_matches('#');
            let v: Vec<u8> = if h.len() == 3 {
                h.chars()
                    .map(|ch| (ch.to_digit(16).unwrap_or(0) * 17) as u8)
                    .collect()
            } else {
                (0..3)
                    .map(|i| {
                        u8::from_str_radix(h.get(2 * i..2 * i + 2).unwrap_or("00"), 16).unwrap_or(0)
                    })
                    .collect()
            };
            [v[0], v[1], v[2]]
        }
    }
}

struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3], a: f64) {
        if x < 0 || y < 0 || x as usize >= self.w || y as usize >= self.h || a <= 0.0 {
            return;
        }
        let i = (y as usize * self.w + x as usize) * 3;
        blend(&mut self.px[i..i + 3], c, a);
    }
    /// The pixels of `0..n` that `[lo, hi)`, rounded to pixels, covers.
    fn span(lo: f64, hi: f64, n: usize) -> std::ops::Range<usize> {
        let clamp = |v: f64| (v.round().max(0.0) as usize).min(n);
        clamp(lo)..clamp(hi)
    }
    fn fill(&mut self, x: f64, y: f64, w: f64, h: f64, c: [u8; 3], a: f64) {
        if a <= 0.0 {
            return;
        }
        let (xs, ys) = (Self::span(x, x + w, self.w), Self::span(y, y + h, self.h));
        if xs.is_empty() {
            return;
        }
        for yy in ys {
            let row = &mut self.px[(yy * self.w + xs.start) * 3..(yy * self.w + xs.end) * 3];
            for p in row.chunks_exact_mut(3) {
                blend(p, c, a);
            }
        }
    }
    fn disc(&mut self, x: f64, y: f64, r: f64, c: [u8; 3], a: f64) {
        let r = r.max(0.5);
        for yy in (y - r).floor() as i64..=(y + r).ceil() as i64 {
            let dy2 = (yy as f64 - y).powi(2);
            for xx in (x - r).floor() as i64..=(x + r).ceil() as i64 {
                if (xx as f64 - x).powi(2) + dy2 <= r * r {
                    self.put(xx, yy, c, a);
                }
            }
        }
    }
    fn segment(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, c: [u8; 3], width: f64) {
        let len = ((x2 - x1).powi(2) + (y2 - y1).powi(2)).sqrt();
        let n = (len / 0.5).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            self.disc(x1 + t * (x2 - x1), y1 + t * (y2 - y1), width / 2.0, c, 1.0);
        }
    }
    /// Text in DejaVu Sans (embedded, so the PNG looks like the SVG's
    /// sans-serif on any machine), `px` pixels high, baseline at `y`;
    /// `vertical` reads bottom to top.
    fn text(&mut self, x: f64, y: f64, s: &str, anchor: Anchor, px: f64, vertical: bool) {
        use ab_glyph::{Font, FontRef, ScaleFont};
        let Ok(font) = FontRef::try_from_slice(FONT) else {
            return;
        };
        let sf = font.as_scaled(px as f32);
        // advance widths with kerning: the text's length for the anchor
        let ids: Vec<_> = s.chars().map(|c| font.glyph_id(c)).collect();
        let mut pos = Vec::with_capacity(ids.len());
        let mut pen = 0.0f32;
        for (k, &id) in ids.iter().enumerate() {
            if k > 0 {
                pen += sf.kern(ids[k - 1], id);
            }
            pos.push(pen);
            pen += sf.h_advance(id);
        }
        let start = match anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => -pen / 2.0,
            Anchor::End => -pen,
        };
        for (&id, &p) in ids.iter().zip(&pos) {
            let g = id.with_scale_and_position(sf.scale(), ab_glyph::point(start + p, 0.0));
            let Some(outline) = font.outline_glyph(g) else {
                continue;
            };
            let bb = outline.px_bounds();
            outline.draw(|gx, gy, cov| {
                // (u, v): along the text and down from the baseline
                let (u, v) = (bb.min.x as f64 + gx as f64, bb.min.y as f64 + gy as f64);
                let (px_, py_) = if vertical {
                    (x + v, y - u)
                } else {
                    (x + u, y + v)
                };
                self.put(
                    px_.round() as i64,
                    py_.round() as i64,
                    [0; 3],
                    cov.clamp(0.0, 1.0) as f64,
                );
            });
        }
    }
}

/// The pixel `p` (RGB) covered by colour `c` with opacity `a` (0 < a):
/// `p (1 - a) + c a`, rounded.
fn blend(p: &mut [u8], c: [u8; 3], a: f64) {
    if a >= 1.0 {
        p.copy_from_slice(&c);
        return;
    }
    for k in 0..3 {
        // (non-negative, so + 0.5 and truncation round as `round` does)
        p[k] = (p[k] as f64 * (1.0 - a) + c[k] as f64 * a + 0.5) as u8;
    }
}

/// DejaVu Sans (Bitstream Vera license, `fonts/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
