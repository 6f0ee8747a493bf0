//! Small line and bar plots (Newton convergence like the seed paper's Fig. 2,
//! ADI steps like its Fig. 3b), laid out once as a [`Figure`] of primitives
//! and rendered to SVG or to PNG (text with the embedded DejaVu Sans through
//! ab_glyph, no system fonts needed).

mod axes;
#[cfg(feature = "png")]
mod raster;

use axes::{color, Axis, Frame, Swatch, Ticks};

/// One curve: label and (x, y) points; non-positive y are skipped on log axes.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// Horizontal anchor of a text.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Anchor {
    Start,
    Middle,
    End,
}

/// Drawing primitives in pixel coordinates.
#[derive(Clone, Debug)]
pub enum Shape {
    Line {
        x1: f64,
        y1: f64,
        x2: f64,
        y2: f64,
        color: &'static str,
        width: f64,
    },
    Poly {
        points: Vec<(f64, f64)>,
        color: &'static str,
        width: f64,
    },
    Circle {
        x: f64,
        y: f64,
        r: f64,
        color: &'static str,
    },
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<&'static str>,
        stroke: Option<&'static str>,
        opacity: f64,
    },
    Text {
        x: f64,
        y: f64,
        text: String,
        anchor: Anchor,
        size: f64,
        vertical: bool,
    },
}

/// A laid-out figure.
#[derive(Clone, Debug)]
pub struct Figure {
    pub width: f64,
    pub height: f64,
    pub shapes: Vec<Shape>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Figure {
    fn new(width: f64, height: f64) -> Figure {
        let mut f = Figure {
            width,
            height,
            shapes: Vec::new(),
        };
        f.rect(0.0, 0.0, width, height, Some("white"), None, 1.0);
        f
    }
    fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, color: &'static str, width: f64) {
        self.shapes.push(Shape::Line {
            x1,
            y1,
            x2,
            y2,
            color,
            width,
        });
    }
    #[allow(clippy::too_many_arguments)]
    fn rect(
        &mut self,
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<&'static str>,
        stroke: Option<&'static str>,
        opacity: f64,
    ) {
        self.shapes.push(Shape::Rect {
            x,
            y,
            w,
            h,
            fill,
            stroke,
            opacity,
        });
    }
    fn text(&mut self, x: f64, y: f64, text: impl Into<String>, anchor: Anchor, size: f64) {
        self.shapes.push(Shape::Text {
            x,
            y,
            text: text.into(),
            anchor,
            size,
            vertical: false,
        });
    }
    fn vtext(&mut self, x: f64, y: f64, text: impl Into<String>) {
        self.shapes.push(Shape::Text {
            x,
            y,
            text: text.into(),
            anchor: Anchor::Middle,
            size: 12.0,
            vertical: true,
        });
    }

    /// The figure as an SVG document.
    pub fn svg(&self) -> String {
        let (w, h) = (self.width, self.height);
        let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n");
        for sh in &self.shapes {
            s += &match sh {
                Shape::Line { x1, y1, x2, y2, color, width } => {
                    format!("<line x1=\"{x1:.1}\" y1=\"{y1:.1}\" x2=\"{x2:.1}\" y2=\"{y2:.1}\" stroke=\"{color}\" stroke-width=\"{width}\"/>\n")
                }
                Shape::Poly { points, color, width } => {
                    let p: Vec<String> = points.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
                    format!("<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"{width}\" points=\"{}\"/>\n", p.join(" "))
                }
                Shape::Circle { x, y, r, color } => format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{r}\" fill=\"{color}\"/>\n"),
                Shape::Rect { x, y, w, h, fill, stroke, opacity } => format!(
                    "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"{}\"{}{}/>\n",
                    fill.unwrap_or("none"),
                    stroke.map(|c| format!(" stroke=\"{c}\"")).unwrap_or_default(),
                    if *opacity < 1.0 { format!(" fill-opacity=\"{opacity}\"") } else { String::new() }
                ),
                Shape::Text { x, y, text, anchor, size, vertical } => {
                    let a = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    if *vertical {
                        format!("<text transform=\"translate({x:.1} {y:.1}) rotate(-90)\" text-anchor=\"{a}\">{}</text>\n", esc(text))
                    } else {
                        let fs = if *size != 12.0 { format!(" font-size=\"{size}\"") } else { String::new() };
                        format!("<text x=\"{x:.1}\" y=\"{y:.1}\" text-anchor=\"{a}\"{fs}>{}</text>\n", esc(text))
                    }
                }
            };
        }
        s + "</svg>\n"
    }
}

/// Line plot over whole-numbered steps with a log10 y axis (the seed
/// paper's Fig. 2); non-positive y are skipped.
pub fn log_figure(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> Figure {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.1 > 0.0 && p.1.is_finite())
        .collect();
    let xmax = pts.iter().map(|p| p.0).fold(1.0, f64::max);
    let xmin = pts.iter().map(|p| p.0).fold(xmax, f64::min).min(1.0);
    let (ymin, ymax) = pts
        .iter()
        .map(|p| p.1.log10())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
    let (ylo, yhi) = if pts.is_empty() {
        (-1.0, 0.0)
    } else {
        (ymin.floor(), ymax.ceil().max(ymin.floor() + 1.0))
    };
    let fr = Frame::new(
        720.0,
        420.0,
        70.0,
        Axis::new(xmin, xmax.max(xmin + 1.0), Ticks::Integers),
        Axis::new(ylo, yhi, Ticks::Decades),
    );
    let mut f = fr.figure(title, xlabel, ylabel);
    // earlier series are drawn wider, so curves that coincide show as
    // nested stripes instead of hiding each other
    let ns = series.len().max(2) as f64;
    let width = |i: usize| 1.5 + 3.5 * (ns - 1.0 - i as f64) / (ns - 1.0);
    for (i, ser) in series.iter().enumerate() {
        let p: Vec<(f64, f64)> = ser
            .points
            .iter()
            .filter(|p| p.1 > 0.0 && p.1.is_finite())
            .map(|p| (fr.sx(p.0), fr.sy(p.1.log10())))
            .collect();
        if !p.is_empty() {
            for &(x, y) in &p {
                f.shapes.push(Shape::Circle {
                    x,
                    y,
                    r: 1.0 + width(i),
                    color: color(i),
                });
            }
            f.shapes.push(Shape::Poly {
                points: p,
                color: color(i),
                width: width(i),
            });
        }
        fr.legend(&mut f, i, Swatch::Line(width(i)), &ser.label);
    }
    f
}

/// Render series as an SVG document with a log10 y axis.
pub fn log_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    log_figure(title, xlabel, ylabel, series).svg()
}

/// Curves over time (simulations): linear `x`, linear or log10 `y` (then
/// non-positive values are skipped), nice ticks, no markers.
pub fn time_figure(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    log_y: bool,
) -> Figure {
    let ty = |y: f64| if log_y { y.log10() } else { y };
    let usable = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0);
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(usable)
        .map(|p| (p.0, ty(p.1)))
        .collect();
    let (x0, x1) = range(pts.iter().map(|p| p.0));
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let (mut y0, mut y1) = range(pts.iter().map(|p| p.1));
    if !(y0 < y1) {
        let c = if y0.is_finite() { y0 } else { 0.0 };
        (y0, y1) = (c - 1.0, c + 1.0);
    } else if log_y {
        (y0, y1) = (y0.floor(), y1.ceil());
    } else {
        let pad = 0.05 * (y1 - y0);
        (y0, y1) = (y0 - pad, y1 + pad);
    }
    let ticks = if log_y { Ticks::Decades } else { Ticks::Nice };
    let fr = Frame::new(
        720.0,
        360.0,
        80.0,
        Axis::new(x0, x1, Ticks::Nice),
        Axis::new(y0, y1, ticks),
    );
    let mut f = fr.figure(title, xlabel, ylabel);
    for (i, ser) in series.iter().enumerate() {
        let p: Vec<(f64, f64)> = ser
            .points
            .iter()
            .filter(|p| usable(p))
            .map(|p| (fr.sx(p.0), fr.sy_clamped(ty(p.1))))
            .collect();
        if p.len() > 1 {
            f.shapes.push(Shape::Poly {
                points: p,
                color: color(i),
                width: 1.5,
            });
        }
        fr.legend(&mut f, i, Swatch::Line(2.0), &ser.label);
    }
    f
}

/// The least and the largest of `values` (`(inf, -inf)` when empty).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// Figures one above the other, as one figure.
pub fn stack(figures: Vec<Figure>) -> Figure {
    let width = figures.iter().map(|f| f.width).fold(0.0, f64::max);
    let mut out = Figure::new(width, 0.0);
    out.shapes.clear();
    let mut dy = 0.0;
    for f in figures {
        for s in f.shapes {
            out.shapes.push(match s {
                Shape::Line {
                    x1,
                    y1,
                    x2,
                    y2,
                    color,
                    width,
                } => Shape::Line {
                    x1,
                    y1: y1 + dy,
                    x2,
                    y2: y2 + dy,
                    color,
                    width,
                },
                Shape::Poly {
                    points,
                    color,
                    width,
                } => Shape::Poly {
                    points: points.into_iter().map(|(x, y)| (x, y + dy)).collect(),
                    color,
                    width,
                },
                Shape::Circle { x, y, r, color } => Shape::Circle {
                    x,
                    y: y + dy,
                    r,
                    color,
                },
                Shape::Rect {
                    x,
                    y,
                    w,
                    h,
                    fill,
                    stroke,
                    opacity,
                } => Shape::Rect {
                    x,
                    y: y + dy,
                    w,
                    h,
                    fill,
                    stroke,
                    opacity,
                },
                Shape::Text {
                    x,
                    y,
                    text,
                    anchor,
                    size,
                    vertical,
                } => Shape::Text {
                    x,
                    y: y + dy,
                    text,
                    anchor,
                    size,
                    vertical,
                },
            });
        }
        dy += f.height;
    }
    out.height = dy;
    out
}

/// Points in the complex plane (eigenvalues) on linear axes, one marker
/// colour per series, with the imaginary axis drawn: `Re λ` across, `Im λ` up.
pub fn scatter_figure(title: &str, series: &[Series]) -> Figure {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    // the origin is always in view: the imaginary axis is the point
    let (x0, x1) = range(pts.iter().map(|p| p.0).chain([0.0]));
    let (y0, y1) = range(pts.iter().map(|p| p.1).chain([0.0]));
    let padx = 0.08 * (x1 - x0).max(1e-3);
    let pady = 0.08 * (y1 - y0).max(1e-3);
    let fr = Frame::new(
        720.0,
        480.0,
        70.0,
        Axis::new(x0 - padx, x1 + padx, Ticks::Nice),
        Axis::new(y0 - pady, y1 + pady, Ticks::Nice),
    );
    let mut f = fr.figure(title, "Re λ", "Im λ");
    // the imaginary axis: stability boundary
    f.line(
        fr.sx(0.0),
        fr.sy(fr.y.hi),
        fr.sx(0.0),
        fr.y_end(),
        "black",
        1.5,
    );
    for (i, ser) in series.iter().enumerate() {
        for &(x, y) in &ser.points {
            if x.is_finite() && y.is_finite() {
                f.shapes.push(Shape::Circle {
                    x: fr.sx(x),
                    y: fr.sy(y),
                    r: 3.5,
                    color: color(i),
                });
            }
        }
        fr.legend(&mut f, i, Swatch::Marker, &ser.label);
    }
    f
}

/// Grouped bar chart (like the seed paper's Fig. 3b): one group per x
/// category, one bar per series; with `averages` each series also gets a
/// line at its average across the chart.
pub fn bar_figure(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    categories: &[String],
    series: &[(String, Vec<f64>)],
    averages: bool,
) -> Figure {
    let ymax = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .fold(1.0, f64::max)
        * 1.1;
    let nice = 10f64.powf(ymax.log10().floor());
    let ymax = (ymax / nice).ceil() * nice;
    let nc = categories.len().max(1) as f64;
    let fr = Frame::new(
        720.0,
        420.0,
        70.0,
        Axis::new(0.0, nc, Ticks::Categories(categories.to_vec())),
        Axis::new(0.0, ymax, Ticks::Nice),
    );
    let mut f = fr.figure(title, xlabel, ylabel);
    let gw = fr.sx(1.0) - fr.sx(0.0);
    let bw = gw * 0.8 / series.len().max(1) as f64;
    for (i, (_, v)) in series.iter().enumerate() {
        for (k, &y) in v.iter().enumerate() {
            let x = fr.sx(k as f64 + 0.1) + bw * i as f64;
            let (top, base) = (fr.sy(y), fr.sy(0.0));
            f.rect(x, top, bw * 0.9, base - top, Some(color(i)), None, 1.0);
        }
    }
    // each series' average as a line across the whole axis, drawn over the
    // bars (a dark edge keeps it visible over bars of its own colour)
    let avg = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    if averages {
        for (i, (_, v)) in series.iter().enumerate() {
            if let Some(a) = avg(v) {
                let (l, r, y) = (fr.sx(0.0), fr.x_end(), fr.sy(a));
                f.line(l, y, r, y, "black", 4.0);
                f.line(l, y, r, y, color(i), 2.0);
            }
        }
    }
    for (i, (label, v)) in series.iter().enumerate() {
        let label = match (averages, avg(v)) {
            (true, Some(a)) => format!("{label} (line: mean {a:.1})"),
            _ => label.clone(),
        };
        fr.legend(&mut f, i, Swatch::Box, &label);
    }
    f
}

/// [`bar_figure`] as SVG.
pub fn bar_plot(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    categories: &[String],
    series: &[(String, Vec<f64>)],
    averages: bool,
) -> String {
    bar_figure(title, xlabel, ylabel, categories, series, averages).svg()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bars: one per category and series (their heights in proportion to
    /// the values), a legend box per series, the average lines on request.
    #[test]
    fn bar_figure_draws_a_bar_per_value_and_the_averages() {
        let cats: Vec<String> = ["1e-5", "1e-7", "1e-9"].map(String::from).to_vec();
        let series = [
            ("a".to_string(), vec![2.0, 4.0, 8.0]),
            ("b".to_string(), vec![1.0, 1.0, 1.0]),
        ];
        let f = bar_figure("t", "tol", "steps", &cats, &series, true);
        let bars = |c: &str| -> Vec<f64> {
            f.shapes
                .iter()
                .filter_map(|s| match s {
                    Shape::Rect {
                        h,
                        fill: Some(fill),
                        ..
                    } if *fill == c => Some(*h),
                    _ => None,
                })
                .collect()
        };
        let (a, b) = (bars(COLORS[0]), bars(COLORS[1]));
        // three bars and the legend box (height 10) each
        assert_eq!((a.len(), b.len()), (4, 4));
        assert!((a[1] / a[0] - 2.0).abs() < 1e-9 && (a[2] / a[0] - 4.0).abs() < 1e-9);
        assert!((a[0] / b[0] - 2.0).abs() < 1e-9);
        let svg = f.svg();
        assert!(
            svg.contains("mean 4.7") && svg.contains("mean 1.0"),
            "{svg}"
        );
        for c in &cats {
            assert!(svg.contains(&format!(">{c}</text>")));
        }
        let plain = bar_figure("t", "tol", "steps", &cats, &series, false).svg();
        assert!(!plain.contains("mean"));
    }

    #[test]
    #[cfg(feature = "png")]
    fn png_is_a_valid_image_with_drawn_pixels() {
        let f = log_figure(
            "t",
            "x",
            "y",
            &[Series {
                label: "a".into(),
                points: vec![(1.0, 1.0), (2.0, 1e-3), (3.0, 1e-8)],
            }],
        );
        let png = f.png();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let dec = png::Decoder::new(std::io::Cursor::new(png));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (1440, 840));
        // the curve's colour appears, and most of the image is white
        let px: Vec<&[u8]> = buf.chunks(3).collect();
        let blue = px
            .iter()
            .filter(|p| p[0] == 0x1f && p[1] == 0x77 && p[2] == 0xb4)
            .count();
        let white = px.iter().filter(|p| p.iter().all(|&v| v == 255)).count();
        assert!(blue > 500, "{blue} curve pixels");
        assert!(white > px.len() / 2);
        assert!(f.svg().contains("<polyline"));
    }
}
