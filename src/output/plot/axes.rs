//! One axis system for every figure: the plot area of a [`Figure`], how data
//! map to its pixels, and its frame (title, grid, ticks, tick labels, axis
//! labels, box) and legend, drawn the same way for line, time, scatter and
//! bar figures.

use super::{Anchor, Figure, Shape, COLORS};

/// How an axis places and labels its ticks.
#[derive(Clone, Debug)]
pub(crate) enum Ticks {
    /// "Nice" steps (1, 2, 5 times a power of ten), decimals as the step needs.
    Nice,
    /// Whole numbers (step counts), at most about ten labels.
    Integers,
    /// The values are `log10` of the data: a label `1e{k}` per decade (every
    /// second one, or fewer, over a wide range).
    Decades,
    /// Named categories at `0.5, 1.5, ...` (bars), at most about fifteen
    /// labels.
    Categories(Vec<String>),
}

/// One axis: its range in data units and its ticks.
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Ticks,
}

impl Axis {
    pub fn new(lo: f64, hi: f64, ticks: Ticks) -> Axis {
        let (lo, hi) = if lo < hi && lo.is_finite() && hi.is_finite() {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 1.0, lo + 1.0)
        } else {
            (0.0, 1.0)
        };
        Axis { lo, hi, ticks }
    }

    /// The tick positions (data units) and their labels.
    fn marks(&self) -> Vec<(f64, String)> {
        let (lo, hi) = (self.lo, self.hi);
        let range = hi - lo;
        let every = |start: f64, step: f64, label: &dyn Fn(f64) -> String| {
            let mut out = Vec::new();
            let mut v = (start / step).ceil() * step;
            while v <= hi + 1e-9 * step && out.len() < 200 {
                out.push((v, label(v)));
                v += step;
            }
            out
        };
        match &self.ticks {
            Ticks::Nice => {
                let step = tick_step(range);
                let digits = (-step.log10().floor()).max(0.0) as usize;
                every(lo, step, &|v| {
                    format!("{:.*}", digits, (v / step).round() * step)
                })
            }
            Ticks::Integers => {
                // about ten labels at multiples of 1, 2 or 5 times a power of ten
                let raw = (range / 10.0).max(1.0);
                let p = 10f64.powf(raw.log10().floor());
                let step = [1.0, 2.0, 5.0, 10.0]
                    .iter()
                    .map(|m| m * p)
                    .find(|&v| v >= raw)
                    .unwrap_or(10.0 * p);
                every(lo, step, &|v| format!("{}", v.round() as i64))
            }
            Ticks::Decades => {
                let step = if range > 12.0 {
                    (range / 8.0).ceil()
                } else {
                    1.0
                };
                every(lo.ceil(), step, &|v| format!("1e{}", v.round() as i64))
            }
            Ticks::Categories(names) => {
                let step = (names.len() / 15).max(1);
                names
                    .iter()
                    .enumerate()
                    .step_by(step)
                    .map(|(k, s)| (k as f64 + 0.5, s.clone()))
                    .collect()
            }
        }
    }
}

/// "Nice" tick spacing for a range: about six steps of 1, 2 or 5 times a
/// power of ten.
pub(crate) fn tick_step(range: f64) -> f64 {
    let raw = (range / 6.0).max(1e-300);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&v| v >= raw)
        .unwrap_or(10.0 * p)
}

/// What a legend entry shows beside its label.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Swatch {
    /// A line of this width.
    Line(f64),
    /// A round marker.
    Marker,
    /// A filled box (bars).
    Box,
}

/// The plot area of a figure of `width x height` pixels: margins left,
/// right (room for the legend), top (the title), bottom (tick labels and the
/// x label), and the two axes.
pub(crate) struct Frame {
    pub width: f64,
    pub height: f64,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    pub x: Axis,
    pub y: Axis,
}

impl Frame {
    /// The standard layout: `left` pixels for the y tick labels, 230 for the
    /// legend, 40 for the title, 50 for the x axis.
    pub fn new(width: f64, height: f64, left: f64, x: Axis, y: Axis) -> Frame {
        Frame {
            width,
            height,
            left,
            right: 230.0,
            top: 40.0,
            bottom: 50.0,
            x,
            y,
        }
    }

    /// Pixel column of the data value `x`.
    pub fn sx(&self, x: f64) -> f64 {
        self.left + (x - self.x.lo) / (self.x.hi - self.x.lo) * (self.x_end() - self.left)
    }

    /// Pixel row of the data value `y` (up is larger).
    pub fn sy(&self, y: f64) -> f64 {
        self.top + (self.y.hi - y) / (self.y.hi - self.y.lo) * (self.y_end() - self.top)
    }

    /// The right end of the plot area.
    pub fn x_end(&self) -> f64 {
        self.width - self.right
    }

    /// The bottom of the plot area.
    pub fn y_end(&self) -> f64 {
        self.height - self.bottom
    }

    /// Pixel row of `y`, kept inside the plot area.
    pub fn sy_clamped(&self, y: f64) -> f64 {
        self.sy(y).clamp(self.top, self.y_end())
    }

    /// A new figure with this frame drawn: title, grid lines and tick
    /// labels of both axes, the box, the axis labels.
    pub fn figure(&self, title: &str, xlabel: &str, ylabel: &str) -> Figure {
        let mut f = Figure::new(self.width, self.height);
        let (l, r, t, b) = (self.left, self.x_end(), self.top, self.y_end());
        let mid = (l + r) / 2.0;
        f.text(mid, 22.0, title, Anchor::Middle, 14.0);
        let categories = matches!(self.x.ticks, Ticks::Categories(_));
        for (v, label) in self.x.marks() {
            let x = self.sx(v);
            if !categories {
                f.line(x, t, x, b, GRID, 1.0);
            }
            f.text(x, b + 16.0, label, Anchor::Middle, 12.0);
        }
        for (v, label) in self.y.marks() {
            let y = self.sy(v);
            f.line(l, y, r, y, GRID, 1.0);
            f.text(l - 6.0, y + 4.0, label, Anchor::End, 12.0);
        }
        f.rect(l, t, r - l, b - t, None, Some("black"), 1.0);
        f.text(mid, self.height - 10.0, xlabel, Anchor::Middle, 12.0);
        f.vtext(16.0, (t + b) / 2.0, ylabel);
        f
    }

    /// Legend entry `i` (colour `i` of the palette) with its `label`.
    pub fn legend(&self, f: &mut Figure, i: usize, swatch: Swatch, label: &str) {
        let c = color(i);
        let (x, y) = (self.x_end(), self.top + 16.0 + 18.0 * i as f64);
        match swatch {
            Swatch::Line(width) => f.line(x + 10.0, y, x + 30.0, y, c, width),
            Swatch::Marker => f.shapes.push(Shape::Circle {
                x: x + 20.0,
                y,
                r: 3.5,
                color: c,
            }),
            Swatch::Box => f.rect(x + 10.0, y - 5.0, 20.0, 10.0, Some(c), None, 1.0),
        }
        f.text(x + 36.0, y + 4.0, label, Anchor::Start, 12.0);
    }
}

/// The colour of series `i`.
pub(crate) fn color(i: usize) -> &'static str {
    COLORS[i % COLORS.len()]
}

/// Grid lines.
const GRID: &str = "#e6e6e6";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_whole_or_decades_and_stay_in_the_range() {
        let nice = Axis::new(-0.13, 0.41, Ticks::Nice).marks();
        let labels: Vec<&str> = nice.iter().map(|m| m.1.as_str()).collect();
        assert_eq!(labels, ["-0.1", "0.0", "0.1", "0.2", "0.3", "0.4"]);
        let steps = Axis::new(1.0, 35.0, Ticks::Integers).marks();
        let labels: Vec<&str> = steps.iter().map(|m| m.1.as_str()).collect();
        assert_eq!(labels, ["5", "10", "15", "20", "25", "30", "35"]);
        let few = Axis::new(1.0, 4.0, Ticks::Integers).marks();
        assert_eq!(
            few.iter().map(|m| m.1.as_str()).collect::<Vec<_>>(),
            ["1", "2", "3", "4"]
        );
        let dec = Axis::new(-12.0, 0.0, Ticks::Decades).marks();
        assert_eq!(dec.len(), 13);
        assert_eq!((dec[0].1.as_str(), dec[12].1.as_str()), ("1e-12", "1e0"));
        // a wide range thins the decades out
        assert!(Axis::new(-30.0, 2.0, Ticks::Decades).marks().len() <= 9);
        // an empty range becomes a unit one around the value
        let a = Axis::new(3.0, 3.0, Ticks::Nice);
        assert_eq!((a.lo, a.hi), (2.0, 4.0));
    }

    #[test]
    fn data_map_into_the_plot_area_with_up_as_larger() {
        let fr = Frame::new(
            720.0,
            420.0,
            70.0,
            Axis::new(0.0, 10.0, Ticks::Nice),
            Axis::new(-1.0, 1.0, Ticks::Nice),
        );
        assert_eq!(fr.sx(0.0), 70.0);
        assert_eq!(fr.sx(10.0), 720.0 - 230.0);
        assert_eq!(fr.sy(1.0), 40.0);
        assert_eq!(fr.sy(-1.0), 420.0 - 50.0);
        assert!(fr.sy(0.5) < fr.sy(0.0));
        assert_eq!(fr.sy_clamped(5.0), 40.0);
    }
}
