//! Minimal SVG line plots on a logarithmic y axis (Newton convergence, like
//! the seed paper's Fig. 2).

/// One curve: label and (x, y) points; non-positive y are skipped.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

const COLORS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Render series as an SVG document with a log10 y axis.
pub fn log_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    let (w, h) = (640.0, 420.0);
    let (l, r, t, b) = (70.0, 170.0, 40.0, 50.0);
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
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n");
    s += &format!("<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n", (l + w - r) / 2.0, esc(title));
    s += &format!(
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
        w - l - r,
        h - t - b
    );
    let mut e = ylo;
    while e <= yhi + 1e-9 {
        let y = sy(e);
        s += &format!("<line x1=\"{l}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{}</text>\n", w - r, l - 6.0, y + 4.0, e as i64);
        e += if yhi - ylo > 12.0 { 2.0 } else { 1.0 };
    }
    let xticks = (xmax - xmin).max(1.0) as usize;
    let stepx = (xticks / 10).max(1);
    let mut k = xmin as usize;
    while (k as f64) <= xmax + 1e-9 {
        let x = sx(k as f64);
        s += &format!(
            "<text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{k}</text>\n",
            h - b + 16.0
        );
        k += stepx;
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
        (l + w - r) / 2.0,
        h - 10.0,
        esc(xlabel)
    );
    s += &format!(
        "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
        (t + h - b) / 2.0,
        esc(ylabel)
    );
    for (i, ser) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let p: Vec<String> = ser
            .points
            .iter()
            .filter(|p| p.1 > 0.0 && p.1.is_finite())
            .map(|p| format!("{:.1},{:.1}", sx(p.0), sy(p.1.log10())))
            .collect();
        if !p.is_empty() {
            s += &format!(
                "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"2\" points=\"{}\"/>\n",
                p.join(" ")
            );
            for q in &p {
                let (x, y) = q.split_once(',').unwrap();
                s += &format!("<circle cx=\"{x}\" cy=\"{y}\" r=\"3\" fill=\"{c}\"/>\n");
            }
        }
        let ly = t + 16.0 + 18.0 * i as f64;
        s += &format!("<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"2\"/><text x=\"{}\" y=\"{}\">{}</text>\n", w - r + 10.0, w - r + 30.0, w - r + 36.0, ly + 4.0, esc(&ser.label));
    }
    s += "</svg>\n";
    s
}

/// Grouped bar chart (like the seed paper's Fig. 3b): one group per x
/// category, one bar per series; each series may add a wide background bar
/// (its average) spanning the whole chart.
pub fn bar_plot(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    categories: &[String],
    series: &[(String, Vec<f64>)],
    averages: bool,
) -> String {
    let (w, h) = (640.0, 420.0);
    let (l, r, t, b) = (70.0, 170.0, 40.0, 50.0);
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
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n");
    s += &format!("<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n", (l + w - r) / 2.0, esc(title));
    for k in 0..=5 {
        let v = ymax * k as f64 / 5.0;
        let y = sy(v);
        s += &format!("<line x1=\"{l}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n", w - r, l - 6.0, y + 4.0, v.round());
    }
    if averages {
        for (i, (_, v)) in series.iter().enumerate() {
            if v.is_empty() {
                continue;
            }
            let avg = v.iter().sum::<f64>() / v.len() as f64;
            let c = COLORS[i % COLORS.len()];
            let x0 = l + (w - l - r) * i as f64 / series.len() as f64;
            let ww = (w - l - r) / series.len() as f64;
            s += &format!("<rect x=\"{x0:.1}\" y=\"{:.1}\" width=\"{ww:.1}\" height=\"{:.1}\" fill=\"{c}\" fill-opacity=\"0.18\"/>\n", sy(avg), sy(0.0) - sy(avg));
        }
    }
    for (i, (_, v)) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        for (k, &y) in v.iter().enumerate() {
            let x = l + gw * k as f64 + gw * 0.1 + bw * i as f64;
            s += &format!(
                "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{c}\"/>\n",
                sy(y),
                bw * 0.9,
                sy(0.0) - sy(y)
            );
        }
    }
    let step = (categories.len() / 15).max(1);
    for (k, cat) in categories.iter().enumerate().step_by(step) {
        s += &format!(
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
            l + gw * (k as f64 + 0.5),
            h - b + 16.0,
            esc(cat)
        );
    }
    s += &format!(
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
        w - l - r,
        h - t - b
    );
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
        (l + w - r) / 2.0,
        h - 10.0,
        esc(xlabel)
    );
    s += &format!(
        "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
        (t + h - b) / 2.0,
        esc(ylabel)
    );
    for (i, (label, _)) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let ly = t + 16.0 + 18.0 * i as f64;
        s += &format!("<rect x=\"{}\" y=\"{}\" width=\"20\" height=\"10\" fill=\"{c}\"/><text x=\"{}\" y=\"{}\">{}</text>\n", w - r + 10.0, ly - 5.0, w - r + 36.0, ly + 4.0, esc(label));
    }
    s += "</svg>\n";
    s
}
