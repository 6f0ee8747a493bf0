//! Small line and bar plots (Newton convergence like the seed paper's Fig. 2,
//! ADI steps like its Fig. 3b), laid out once as a [`Figure`] of primitives
//! and rendered to SVG or to PNG (text with the embedded DejaVu Sans through
//! ab_glyph, no system fonts needed).

#[cfg(feature = "png")]
mod raster;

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

/// Line plot with a log10 y axis.
pub fn log_figure(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> Figure {
    let (w, h) = (720.0, 420.0);
    let (l, r, t, b) = (70.0, 230.0, 40.0, 50.0);
    let mut f = Figure::new(w, h);
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.1 > 0.0 && p.1.is_finite())
        .collect();
    let xmax = pts.iter().map(|p| p.0).fold(1.0, f64::max);
    let xmin = pts.iter().map(|p| p.0).fold(xmax, f64::min).min(1.0);
    let ymin = pts
        .iter()
        .map(|p| p.1.log10())
        .fold(f64::INFINITY, f64::min);
    let ymax = pts
        .iter()
        .map(|p| p.1.log10())
        .fold(f64::NEG_INFINITY, f64::max);
    let (ylo, yhi) = if pts.is_empty() {
        (-1.0, 0.0)
    } else {
        (ymin.floor(), ymax.ceil().max(ymin.floor() + 1.0))
    };
    let sx = |x: f64| l + (x - xmin) / (xmax - xmin).max(1.0) * (w - l - r);
    let sy = |y: f64| t + (yhi - y) / (yhi - ylo) * (h - t - b);
    f.text((l + w - r) / 2.0, 22.0, title, Anchor::Middle, 14.0);
    let mut e = ylo;
    while e <= yhi + 1e-9 {
        let y = sy(e);
        f.line(l, y, w - r, y, "#ddd", 1.0);
        f.text(
            l - 6.0,
            y + 4.0,
            format!("1e{}", e as i64),
            Anchor::End,
            12.0,
        );
        e += if yhi - ylo > 12.0 { 2.0 } else { 1.0 };
    }
    f.rect(l, t, w - l - r, h - t - b, None, Some("black"), 1.0);
    let xticks = (xmax - xmin).max(1.0) as usize;
    let stepx = (xticks / 10).max(1);
    let mut k = xmin as usize;
    while (k as f64) <= xmax + 1e-9 {
        f.text(
            sx(k as f64),
            h - b + 16.0,
            k.to_string(),
            Anchor::Middle,
            12.0,
        );
        k += stepx;
    }
    f.text((l + w - r) / 2.0, h - 10.0, xlabel, Anchor::Middle, 12.0);
    f.vtext(16.0, (t + h - b) / 2.0, ylabel);
    // earlier series are drawn wider, so curves that coincide show as
    // nested stripes instead of hiding each other
    let ns = series.len().max(2) as f64;
    let width = |i: usize| 1.5 + 3.5 * (ns - 1.0 - i as f64) / (ns - 1.0);
    for (i, ser) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let p: Vec<(f64, f64)> = ser
            .points
            .iter()
            .filter(|p| p.1 > 0.0 && p.1.is_finite())
            .map(|p| (sx(p.0), sy(p.1.log10())))
            .collect();
        if !p.is_empty() {
            for &(x, y) in &p {
                f.shapes.push(Shape::Circle {
                    x,
                    y,
                    r: 1.0 + width(i),
                    color: c,
                });
            }
            f.shapes.push(Shape::Poly {
                points: p,
                color: c,
                width: width(i),
            });
        }
        let ly = t + 16.0 + 18.0 * i as f64;
        f.line(w - r + 10.0, ly, w - r + 30.0, ly, c, width(i));
        f.text(
            w - r + 36.0,
            ly + 4.0,
            ser.label.clone(),
            Anchor::Start,
            12.0,
        );
    }
    f
}

/// Render series as an SVG document with a log10 y axis.
pub fn log_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    log_figure(title, xlabel, ylabel, series).svg()
}

/// "Nice" tick spacing for a range.
fn tick_step(range: f64) -> f64 {
    let raw = (range / 6.0).max(1e-300);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&v| v >= raw)
        .unwrap_or(10.0 * p)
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
    let (w, h) = (720.0, 360.0);
    let (l, r, t, b) = (80.0, 230.0, 40.0, 50.0);
    let mut f = Figure::new(w, h);
    let ty = |y: f64| if log_y { y.log10() } else { y };
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0))
        .map(|p| (p.0, ty(p.1)))
        .collect();
    let fold = |g: fn(&(f64, f64)) -> f64, init: f64, m: fn(f64, f64) -> f64| {
        pts.iter().map(g).fold(init, m)
    };
    let (x0, x1) = (
        fold(|p| p.0, f64::INFINITY, f64::min),
        fold(|p| p.0, f64::NEG_INFINITY, f64::max),
    );
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let (mut y0, mut y1) = (
        fold(|p| p.1, f64::INFINITY, f64::min),
        fold(|p| p.1, f64::NEG_INFINITY, f64::max),
    );
    if !(y0 < y1) {
        let c = if y0.is_finite() { y0 } else { 0.0 };
        (y0, y1) = (c - 1.0, c + 1.0);
    } else if log_y {
        (y0, y1) = (y0.floor(), y1.ceil());
    } else {
        let pad = 0.05 * (y1 - y0);
        (y0, y1) = (y0 - pad, y1 + pad);
    }
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| t + (y1 - y) / (y1 - y0) * (h - t - b);
    f.text((l + w - r) / 2.0, 22.0, title, Anchor::Middle, 14.0);
    let dx = tick_step(x1 - x0);
    let mut x = (x0 / dx).ceil() * dx;
    while x <= x1 + 1e-9 * dx {
        f.line(sx(x), t, sx(x), h - b, "#eee", 1.0);
        f.text(
            sx(x),
            h - b + 16.0,
            format!("{}", (x / dx).round() * dx),
            Anchor::Middle,
            12.0,
        );
        x += dx;
    }
    let dy = if log_y {
        ((y1 - y0) / 8.0).ceil().max(1.0)
    } else {
        tick_step(y1 - y0)
    };
    let mut y = (y0 / dy).ceil() * dy;
    while y <= y1 + 1e-9 * dy {
        f.line(l, sy(y), w - r, sy(y), "#eee", 1.0);
        let label = if log_y {
            format!("1e{}", y.round() as i64)
        } else {
            let digits = (-dy.log10().floor()).max(0.0) as usize;
            format!("{:.*}", digits, (y / dy).round() * dy)
        };
        f.text(l - 6.0, sy(y) + 4.0, label, Anchor::End, 12.0);
        y += dy;
    }
    f.rect(l, t, w - l - r, h - t - b, None, Some("black"), 1.0);
    f.text((l + w - r) / 2.0, h - 10.0, xlabel, Anchor::Middle, 12.0);
    f.vtext(16.0, (t + h - b) / 2.0, ylabel);
    for (i, ser) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let p: Vec<(f64, f64)> = ser
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0))
            .map(|p| (sx(p.0), sy(ty(p.1)).clamp(t, h - b)))
            .collect();
        if p.len() > 1 {
            f.shapes.push(Shape::Poly {
                points: p,
                color: c,
                width: 1.5,
            });
        }
        let ly = t + 16.0 + 18.0 * i as f64;
        f.line(w - r + 10.0, ly, w - r + 30.0, ly, c, 2.0);
        f.text(
            w - r + 36.0,
            ly + 4.0,
            ser.label.clone(),
            Anchor::Start,
            12.0,
        );
    }
    f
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
    let (w, h) = (720.0, 480.0);
    let (l, r, t, b) = (70.0, 230.0, 40.0, 50.0);
    let mut f = Figure::new(w, h);
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let fold = |g: fn(&(f64, f64)) -> f64, init: f64, m: fn(f64, f64) -> f64| {
        pts.iter().map(g).fold(init, m)
    };
    let (mut x0, mut x1) = (fold(|p| p.0, 0.0, f64::min), fold(|p| p.0, 0.0, f64::max));
    let (mut y0, mut y1) = (fold(|p| p.1, 0.0, f64::min), fold(|p| p.1, 0.0, f64::max));
    let padx = 0.08 * (x1 - x0).max(1e-3);
    let pady = 0.08 * (y1 - y0).max(1e-3);
    x0 -= padx;
    x1 += padx;
    y0 -= pady;
    y1 += pady;
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| t + (y1 - y) / (y1 - y0) * (h - t - b);
    f.text((l + w - r) / 2.0, 22.0, title, Anchor::Middle, 14.0);
    let (dx, dy) = (tick_step(x1 - x0), tick_step(y1 - y0));
    let mut x = (x0 / dx).ceil() * dx;
    while x <= x1 {
        f.line(sx(x), t, sx(x), h - b, "#eee", 1.0);
        f.text(
            sx(x),
            h - b + 16.0,
            format!("{}", (x / dx).round() * dx),
            Anchor::Middle,
            12.0,
        );
        x += dx;
    }
    let mut y = (y0 / dy).ceil() * dy;
    while y <= y1 {
        f.line(l, sy(y), w - r, sy(y), "#eee", 1.0);
        f.text(
            l - 6.0,
            sy(y) + 4.0,
            format!("{}", (y / dy).round() * dy),
            Anchor::End,
            12.0,
        );
        y += dy;
    }
    // the imaginary axis: stability boundary
    f.line(sx(0.0), t, sx(0.0), h - b, "black", 1.5);
    f.rect(l, t, w - l - r, h - t - b, None, Some("black"), 1.0);
    f.text((l + w - r) / 2.0, h - 10.0, "Re λ", Anchor::Middle, 12.0);
    f.vtext(16.0, (t + h - b) / 2.0, "Im λ");
    for (i, ser) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        for &(x, y) in &ser.points {
            if x.is_finite() && y.is_finite() {
                f.shapes.push(Shape::Circle {
                    x: sx(x),
                    y: sy(y),
                    r: 3.5,
                    color: c,
                });
            }
        }
        let ly = t + 16.0 + 18.0 * i as f64;
        f.shapes.push(Shape::Circle {
            x: w - r + 20.0,
            y: ly,
            r: 3.5,
            color: c,
        });
        f.text(
            w - r + 36.0,
            ly + 4.0,
            ser.label.clone(),
            Anchor::Start,
            12.0,
        );
    }
    f
}

/// Grouped bar chart (like the seed paper's Fig. 3b): one group per x
/// category, one bar per series; with `averages` each series also gets a
/// wide, light bar at its average behind its share of the chart.
pub fn bar_figure(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    categories: &[String],
    series: &[(String, Vec<f64>)],
    averages: bool,
) -> Figure {
    let (w, h) = (720.0, 420.0);
    let (l, r, t, b) = (70.0, 230.0, 40.0, 50.0);
    let mut f = Figure::new(w, h);
    let ymax = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .fold(1.0, f64::max)
        * 1.1;
    let nice = 10f64.powf(ymax.log10().floor());
    let ymax = (ymax / nice).ceil() * nice;
    let sy = |y: f64| t + (1.0 - y / ymax) * (h - t - b);
    let nc = categories.len().max(1) as f64;
    let gw = (w - l - r) / nc;
    let bw = gw * 0.8 / series.len().max(1) as f64;
    f.text((l + w - r) / 2.0, 22.0, title, Anchor::Middle, 14.0);
    for k in 0..=5 {
        let v = ymax * k as f64 / 5.0;
        let y = sy(v);
        f.line(l, y, w - r, y, "#ddd", 1.0);
        f.text(
            l - 6.0,
            y + 4.0,
            format!("{}", v.round()),
            Anchor::End,
            12.0,
        );
    }
    for (i, (_, v)) in series.iter().enumerate() {
        for (k, &y) in v.iter().enumerate() {
            let x = l + gw * k as f64 + gw * 0.1 + bw * i as f64;
            f.rect(
                x,
                sy(y),
                bw * 0.9,
                sy(0.0) - sy(y),
                Some(COLORS[i % COLORS.len()]),
                None,
                1.0,
            );
        }
    }
    // each series' average as a line across the whole axis, drawn over the
    // bars (a dark edge keeps it visible over bars of its own colour)
    let avg = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    if averages {
        for (i, (_, v)) in series.iter().enumerate() {
            if let Some(a) = avg(v) {
                f.line(l, sy(a), w - r, sy(a), "black", 4.0);
                f.line(l, sy(a), w - r, sy(a), COLORS[i % COLORS.len()], 2.0);
            }
        }
    }
    let step = (categories.len() / 15).max(1);
    for (k, cat) in categories.iter().enumerate().step_by(step) {
        f.text(
            l + gw * (k as f64 + 0.5),
            h - b + 16.0,
            cat.clone(),
            Anchor::Middle,
            12.0,
        );
    }
    f.rect(l, t, w - l - r, h - t - b, None, Some("black"), 1.0);
    f.text((l + w - r) / 2.0, h - 10.0, xlabel, Anchor::Middle, 12.0);
    f.vtext(16.0, (t + h - b) / 2.0, ylabel);
    for (i, (label, _)) in series.iter().enumerate() {
        let ly = t + 16.0 + 18.0 * i as f64;
        f.rect(
            w - r + 10.0,
            ly - 5.0,
            20.0,
            10.0,
            Some(COLORS[i % COLORS.len()]),
            None,
            1.0,
        );
        let label = match (averages, avg(&series[i].1)) {
            (true, Some(a)) => format!("{label} (line: mean {a:.1})"),
            _ => label.clone(),
        };
        f.text(w - r + 36.0, ly + 4.0, label, Anchor::Start, 12.0);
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
