//! Deterministic SVG figures for the paper reproduction.
//!
//! Output depends only on the input: numbers use fixed precision and items are
//! written in input order, so equal inputs give byte-identical files. Non-finite
//! values are skipped, empty panels show a "no data" note and zero-width ranges
//! are padded, so no input makes these functions panic.

use std::fmt::Write;

/// `write!` into a `String`, which cannot fail.
macro_rules! w {
    ($($arg:tt)*) => {{
        let _ = write!($($arg)*);
    }};
}

/// Categorical palette (Tableau 10); a `color` index is taken modulo its length.
const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];
/// Viridis anchor colours at t = 0, 0.25, 0.5, 0.75 and 1.
const VIRIDIS: [u32; 5] = [0x440154, 0x3b528b, 0x21918c, 0x5ec962, 0xfde725];
/// Plot-area margins inside a cell (pixels); heat maps add `BAR` on the right for the colour bar.
const LEFT: f64 = 66.0;
const RIGHT: f64 = 14.0;
const TOP: f64 = 28.0;
const BOTTOM: f64 = 42.0;
const BAR: f64 = 72.0;
/// Height of one legend row (pixels).
const LEGEND_ROW: f64 = 18.0;
/// Data values are clamped to +-LIMIT when computing ranges, so spans stay finite.
const LIMIT: f64 = 1e300;
/// Attribute fragments.
const DASH: &str = " stroke-dasharray=\"6 4\"";
const FONT: &str = "font-family=\"sans-serif\" font-size=\"11\"";
/// Width of one character of FONT, generously (digits are about 6.1 px in DejaVu Sans at 11).
const CHAR_W: f64 = 6.4;
const MID: &str = " text-anchor=\"middle\"";
const END: &str = " text-anchor=\"end\"";
const FRAME: &str = " fill=\"none\" stroke=\"#333333\"";
const SAFE: &str =
    " fill=\"#888888\" fill-opacity=\"0.15\" stroke=\"#555555\" stroke-dasharray=\"4 3\"";
const RING: &str = " fill=\"none\" stroke=\"white\" stroke-width=\"1.5\"";
/// Element specs for `el`: tag name, then the numeric attributes.
const RECT: &str = "rect x y width height";
const LINE: &str = "line x1 y1 x2 y2";
const CIRCLE: &str = "circle cx cy";
const ELLIPSE: &str = "ellipse cx cy rx ry";

/// One curve: mean values y over x, with an optional +- band (standard error), drawn solid or dashed.
///
/// `x`, `y` and `band` are paired index by index (the shortest wins); points
/// with a non-finite coordinate break the line. Empty labels stay out of the legend.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Half-width of a shaded band around y (for example a confidence interval), per point.
    pub band: Option<Vec<f64>>,
    /// Index into the palette.
    pub color: usize,
    /// Drawn dashed.
    pub dashed: bool,
}

/// One plot panel of a grid.
///
/// With `log_y`, values y <= 0 are skipped and a band edge y - e <= 0 is drawn at y.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Label of the x axis (with its unit).
    pub x_label: String,
    /// Label of the y axis (with its unit).
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Logarithmic y axis.
    pub log_y: bool,
}

/// A polyline path in the plane (a trajectory), with markers for start and end.
///
/// The start is a hollow circle, the end a filled dot; non-finite points break the path.
#[derive(Clone, Debug, Default)]
pub struct Path {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// The points (x, y), in order.
    pub points: Vec<[f64; 2]>,
    /// Index into the palette.
    pub color: usize,
    /// Drawn dashed.
    pub dashed: bool,
}

/// A panel of trajectories, with optional circles (centre, radius) e.g. the minimum safe distance, and equal axis scaling.
///
/// `bounds` is the region to show; one axis is widened to keep the scales equal.
#[derive(Clone, Debug, Default)]
pub struct PathPanel {
    /// Title above the panel.
    pub title: String,
    /// The trajectories.
    pub paths: Vec<Path>,
    /// Circles (centre, radius).
    pub circles: Vec<([f64; 2], f64)>,
    /// Goals, drawn as crosses in the palette colour given.
    pub goals: Vec<([f64; 2], usize)>,
    /// The region shown: [xmin, xmax, ymin, ymax] (None: fit the data).
    pub bounds: Option<[f64; 4]>,
}

/// A heat map on a regular grid: `values[row][col]`, row 0 at y_range.0 (bottom); with a colour bar and an optional circle.
///
/// Ranges are `(min, max)` edges of the whole grid; non-finite values leave their cell blank.
#[derive(Clone, Debug, Default)]
pub struct Heatmap {
    /// Title above the panel.
    pub title: String,
    /// (min, max) edges of the grid along x.
    pub x_range: (f64, f64),
    /// (min, max) edges of the grid along y.
    pub y_range: (f64, f64),
    /// `values[row][col]`, row 0 at the bottom.
    pub values: Vec<Vec<f64>>,
    /// A circle (centre, radius) drawn over the map.
    pub circle: Option<([f64; 2], f64)>,
    /// Label of the colour bar (with its unit).
    pub colorbar_label: String,
}

/// An item in a figure grid.
#[derive(Clone, Debug)]
pub enum Cell {
    /// A panel of lines.
    Lines(Panel),
    /// A panel of trajectories.
    Paths(PathPanel),
    /// A heat map.
    Heat(Heatmap),
    /// Nothing (a gap in the grid).
    Empty,
}

/// Lays cells out in a rows x cols grid, each cell `cell_w` x `cell_h` pixels, with a figure title and one shared legend (unique series/path labels with their colour and dash style) at the bottom. Returns the SVG document as a String.
///
/// Cells fill the grid row by row; rows are added if `cells` does not fit.
pub fn figure(
    title: &str,
    rows: usize,
    cols: usize,
    cell_w: f64,
    cell_h: f64,
    cells: &[Cell],
) -> String {
    let cols = cols.max(1);
    let rows = rows.max(cells.len().div_ceil(cols));
    let dim = |v: f64| if v.is_nan() { 40.0 } else { v.clamp(40.0, 1e5) };
    let (cw, ch) = (dim(cell_w), dim(cell_h));
    let top = if title.is_empty() { 8.0 } else { 34.0 };
    let (width, grid_h) = (cw * cols as f64, ch * rows as f64);
    let entries = legend_entries(cells);
    let places = legend_layout(&entries, width);
    let legend_h = places.last().map_or(0.0, |p| p[1] + LEGEND_ROW + 8.0);
    let (fw, fh) = (n(width), n(top + grid_h + legend_h));
    let mut out = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{fw}\" ");
    w!(out, "height=\"{fh}\" viewBox=\"0 0 {fw} {fh}\" {FONT}>\n");
    out.push_str("<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    let bold = format!(
        "{MID} font-size=\"{}\" font-weight=\"bold\"",
        n(fitting_font(15.0, width, title))
    );
    text(&mut out, [width / 2.0, 22.0], &bold, title);
    for (i, cell) in cells.iter().enumerate() {
        let (x, y) = (n((i % cols) as f64 * cw), n(top + (i / cols) as f64 * ch));
        let body = match cell {
            Cell::Lines(p) => lines_cell(p, cw, ch, i),
            Cell::Paths(p) => paths_cell(p, cw, ch, i),
            Cell::Heat(h) => heat_cell(h, cw, ch),
            Cell::Empty => continue,
        };
        w!(out, "<g transform=\"translate({x},{y})\">\n{body}</g>\n");
    }
    for (&(label, color, dashed), &[x, y]) in entries.iter().zip(&places) {
        let y = top + grid_h + 12.0 + y;
        let (c, d) = (pal(color), if dashed { DASH } else { "" });
        let style = format!(" stroke=\"{c}\" stroke-width=\"2\"{d}");
        el(&mut out, LINE, &[x, y, x + 24.0, y], &style);
        text(&mut out, [x + 30.0, y + 4.0], "", label);
    }
    out.push_str("</svg>\n");
    out
}

/// The plot area of a cell (at `LEFT`, `TOP`, size `w` x `h` pixels) and its data ranges.
struct Frame {
    w: f64,
    h: f64,
    xr: (f64, f64),
    yr: (f64, f64),
}

impl Frame {
    fn new(cw: f64, ch: f64, right: f64, xr: (f64, f64), yr: (f64, f64)) -> Frame {
        let (w, h) = area(cw, ch, right);
        Frame { w, h, xr, yr }
    }

    fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.xr.0) / (self.xr.1 - self.xr.0) * self.w
    }

    fn py(&self, y: f64) -> f64 {
        TOP + (self.yr.1 - y) / (self.yr.1 - self.yr.0) * self.h
    }

    /// `"px,py"` of a data point.
    fn pt(&self, [x, y]: [f64; 2]) -> String {
        format!("{},{}", n(self.px(x)), n(self.py(y)))
    }
}

/// Width and height of the plot area of a cell with the given right margin.
fn area(cw: f64, ch: f64, right: f64) -> (f64, f64) {
    ((cw - LEFT - right).max(10.0), (ch - TOP - BOTTOM).max(10.0))
}

/// Whether all values are finite.
fn finite(vs: &[f64]) -> bool {
    vs.iter().all(|v| v.is_finite())
}

/// `(min, max)` of the finite values, `None` if there are none.
fn extent(vs: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let grow = |e: Option<(f64, f64)>, v: f64| e.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v)));
    vs.into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |e, v| Some(grow(e, v)))
}

/// A finite range of positive width: (0, 1) for `None`, padded when zero-width.
fn range(e: Option<(f64, f64)>) -> (f64, f64) {
    let Some((lo, hi)) = e else { return (0.0, 1.0) };
    let (lo, hi) = (lo.max(-LIMIT), hi.min(LIMIT));
    let m = lo.abs().max(hi.abs());
    if hi - lo > (m * 1e-12).max(1e-200) {
        return (lo, hi);
    }
    let d = if m == 0.0 { 1.0 } else { m * 0.1 };
    (lo - d, hi + d)
}

/// A range grown by 5 % on each side.
fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    let d = 0.05 * (hi - lo);
    (lo - d, hi + d)
}

/// A 1-2-5 step giving about five intervals over `span`.
fn nice_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = match f {
        f if f < 1.5 => 1.0,
        f if f < 3.0 => 2.0,
        f if f < 7.0 => 5.0,
        _ => 10.0,
    };
    m * mag
}

/// Multiples of `step` within [lo, hi] (at most 16).
fn ticks_with(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(step.is_finite() && step > 0.0) {
        return Vec::new();
    }
    let first = (lo / step - 1e-9).ceil();
    let ticks = (0..16u8).map(|k| (first + f64::from(k)) * step);
    let ticks = ticks.take_while(|&t| t <= hi + step * 1e-9);
    ticks
        .map(|t| if t.abs() < step * 1e-9 { 0.0 } else { t })
        .collect()
}

/// A range widened outwards to multiples of its nice step.
fn nice_range((lo, hi): (f64, f64)) -> (f64, f64) {
    let s = nice_step(hi - lo);
    ((lo / s + 1e-9).floor() * s, (hi / s - 1e-9).ceil() * s)
}

/// Tick positions (in axis units) with their labels.
type Ticks = [(f64, String)];

/// Nice linear ticks, labelled with a common precision (scientific beyond 1e6 or below 1e-4).
fn lin_ticks((lo, hi): (f64, f64)) -> Vec<(f64, String)> {
    let step = nice_step(hi - lo);
    let (m, e) = (lo.abs().max(hi.abs()), (step.log10() + 1e-9).floor());
    let d = (-e).clamp(0.0, 15.0) as usize;
    let p = (m.log10().floor() - e).clamp(0.0, 15.0) as usize;
    let sci = !(1e-4..1e6).contains(&m);
    let label = |v: f64| {
        if sci {
            format!("{v:.p$e}")
        } else {
            format!("{v:.d$}")
        }
    };
    let ticks = ticks_with(lo, hi, step);
    ticks.into_iter().map(|v| (v, label(v))).collect()
}

/// Integer-exponent ticks of a log10 axis (range given in log10 units), labelled 10^k.
fn log_ticks((lo, hi): (f64, f64)) -> Vec<(f64, String)> {
    let label = |k: f64| {
        if (-3.0..=4.0).contains(&k) {
            let d = (-k).max(0.0) as usize;
            format!("{:.d$}", 10f64.powf(k))
        } else {
            format!("1e{k:.0}")
        }
    };
    let ticks = ticks_with(lo, hi, nice_step(hi - lo).max(1.0).round());
    ticks.into_iter().map(|k| (k, label(k))).collect()
}

/// A value on the y axis: log10 on log axes (NaN, i.e. skipped, for v <= 0).
fn axis_value(v: f64, log: bool) -> f64 {
    match (log, v > 0.0) {
        (false, _) => v,
        (true, true) => v.log10(),
        (true, false) => f64::NAN,
    }
}

/// Splits a sequence of points into maximal runs of all-finite points.
fn runs<const N: usize>(pts: impl Iterator<Item = [f64; N]>) -> Vec<Vec<[f64; N]>> {
    let (mut all, mut cur) = (Vec::new(), Vec::new());
    for p in pts {
        if finite(&p) {
            cur.push(p);
        } else if !cur.is_empty() {
            all.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        all.push(cur);
    }
    all
}

/// Runs `[x, lower, upper]` (in axis units) of the band of a series (none without a band), or
/// with `band == false` of its line, with lower = upper = y.
fn curve(s: &Series, log: bool, band: bool) -> Vec<Vec<[f64; 3]>> {
    let zeros = vec![0.0; s.y.len()];
    let errs = match &s.band {
        Some(b) if band => b,
        None if band => return Vec::new(),
        _ => &zeros,
    };
    runs(s.x.iter().zip(&s.y).zip(errs).map(|((&x, &y), &e)| {
        // min ignores a NaN lower edge (y - e <= 0 on a log axis): the band then starts at y.
        let lo = axis_value(y - e.abs(), log).min(axis_value(y, log));
        [x, lo, axis_value(y + e.abs(), log)]
    }))
}

/// A line panel: all bands first, then all lines on top.
fn lines_cell(p: &Panel, cw: f64, ch: f64, id: usize) -> String {
    let curves = |band: bool| p.series.iter().map(move |s| curve(s, p.log_y, band));
    let (bands, lines): (Vec<_>, Vec<_>) = (curves(true).collect(), curves(false).collect());
    let runs = bands.iter().chain(&lines);
    let all: Vec<[f64; 3]> = runs.flatten().flatten().copied().collect();
    let ex = extent(all.iter().map(|p| p[0]));
    let ey = extent(all.iter().flat_map(|p| [p[1], p[2]]));
    let xr = nice_range(range(ex));
    let (lo, hi) = range(ey);
    let yr = if p.log_y {
        (lo.floor(), hi.ceil())
    } else {
        nice_range((lo, hi))
    };
    let y_ticks = if p.log_y { log_ticks } else { lin_ticks };
    let fr = Frame::new(cw, ch, RIGHT, xr, yr);
    let mut out = axes(
        &fr,
        &lin_ticks(xr),
        &y_ticks(yr),
        [&p.x_label, &p.y_label],
        true,
    );
    heading(&mut out, cw, &p.title);
    if ey.is_none() {
        no_data(&mut out, &fr);
        return out;
    }
    clip_open(&mut out, &fr, id);
    for (s, runs) in p.series.iter().zip(&bands) {
        for run in runs {
            let upper = run.iter().map(|&[x, _, hi]| fr.pt([x, hi]));
            let lower = run.iter().rev().map(|&[x, lo, _]| fr.pt([x, lo]));
            let pts: Vec<String> = upper.chain(lower).collect();
            let (pts, c) = (pts.join(" "), pal(s.color));
            w!(
                out,
                "<polygon points=\"{pts}\" fill=\"{c}\" fill-opacity=\"0.2\"/>\n"
            );
        }
    }
    for (s, runs) in p.series.iter().zip(&lines) {
        for run in runs {
            let run: Vec<[f64; 2]> = run.iter().map(|&[x, y, _]| [x, y]).collect();
            polyline(&mut out, &fr, &run, pal(s.color), s.dashed);
        }
    }
    out + "</g>\n"
}

/// A trajectory panel with equal axis scaling.
fn paths_cell(p: &PathPanel, cw: f64, ch: f64, id: usize) -> String {
    let track = |q: &Path| runs(q.points.iter().copied());
    let tracks: Vec<_> = p.paths.iter().map(track).collect();
    let ok = |c: &&([f64; 2], f64)| finite(&[c.0[0], c.0[1], c.1]);
    let circles: Vec<_> = p.circles.iter().filter(ok).collect();
    let (xr, yr) = if let Some([x0, x1, y0, y1]) = p.bounds {
        (range(extent([x0, x1])), range(extent([y0, y1])))
    } else {
        let pts = tracks.iter().flatten().flatten().copied();
        let disc = |&&([x, y], r): &&([f64; 2], f64)| [[x - r, y - r], [x + r, y + r]];
        let goals = p.goals.iter().map(|g| g.0).filter(|g| finite(g));
        let all: Vec<[f64; 2]> = pts
            .chain(circles.iter().flat_map(disc))
            .chain(goals)
            .collect();
        let axis = |k: usize| widen(range(extent(all.iter().map(|p| p[k]))));
        (axis(0), axis(1))
    };
    let (pw, ph) = area(cw, ch, RIGHT);
    let (xr, yr) = equalize(xr, yr, pw / ph);
    let fr = Frame::new(cw, ch, RIGHT, xr, yr);
    let mut out = axes(
        &fr,
        &lin_ticks(xr),
        &lin_ticks(yr),
        ["x [m]", "y [m]"],
        true,
    );
    heading(&mut out, cw, &p.title);
    if circles.is_empty() && tracks.iter().all(Vec::is_empty) {
        no_data(&mut out, &fr);
        return out;
    }
    clip_open(&mut out, &fr, id);
    for &&(c, r) in &circles {
        ellipse(&mut out, &fr, c, r, SAFE);
    }
    for &([x, y], color) in &p.goals {
        if finite(&[x, y]) {
            let (cx, cy) = (fr.px(x), fr.py(y));
            let style = format!(" stroke=\"{}\" stroke-width=\"2\"", pal(color));
            el(
                &mut out,
                LINE,
                &[cx - 5.0, cy - 5.0, cx + 5.0, cy + 5.0],
                &style,
            );
            el(
                &mut out,
                LINE,
                &[cx - 5.0, cy + 5.0, cx + 5.0, cy - 5.0],
                &style,
            );
        }
    }
    for (q, runs) in p.paths.iter().zip(&tracks) {
        let color = pal(q.color);
        for run in runs {
            polyline(&mut out, &fr, run, color, q.dashed);
        }
        let first = runs.first().and_then(|r| r.first());
        if let (Some(&[sx, sy]), Some(&[ex, ey])) = (first, runs.last().and_then(|r| r.last())) {
            let hollow = format!(" r=\"4\" fill=\"white\" stroke=\"{color}\" stroke-width=\"1.5\"");
            el(&mut out, CIRCLE, &[fr.px(sx), fr.py(sy)], &hollow);
            let filled = format!(" r=\"3.5\" fill=\"{color}\"");
            el(&mut out, CIRCLE, &[fr.px(ex), fr.py(ey)], &filled);
        }
    }
    out + "</g>\n"
}

/// Grows one of two ranges about its centre so both get the same scale on a plot area of
/// the given width/height ratio.
fn equalize(xr: (f64, f64), yr: (f64, f64), aspect: f64) -> ((f64, f64), (f64, f64)) {
    let grow = |r: (f64, f64), s: f64| {
        let m = 0.5 * r.0 + 0.5 * r.1;
        (m - 0.5 * s, m + 0.5 * s)
    };
    let (xs, ys) = (xr.1 - xr.0, yr.1 - yr.0);
    if xs < ys * aspect {
        (grow(xr, ys * aspect), yr)
    } else {
        (xr, grow(yr, xs / aspect))
    }
}

/// A heat map with its colour bar; cells are `<rect class="cell">`.
fn heat_cell(hm: &Heatmap, cw: f64, ch: f64) -> String {
    let xr = range(extent([hm.x_range.0, hm.x_range.1]));
    let yr = range(extent([hm.y_range.0, hm.y_range.1]));
    let fr = Frame::new(cw, ch, RIGHT + BAR, xr, yr);
    let ev = extent(hm.values.iter().flatten().copied());
    let (lo, hi) = range(ev);
    let mut out = String::new();
    if ev.is_some() {
        let ncols = hm.values.iter().map(Vec::len).max().unwrap_or(1);
        let (dw, dh) = (fr.w / ncols as f64, fr.h / hm.values.len() as f64);
        out.push_str("<g shape-rendering=\"crispEdges\">\n");
        for (i, row) in hm.values.iter().enumerate() {
            let y = TOP + fr.h - (i + 1) as f64 * dh;
            for (j, &v) in row.iter().enumerate().filter(|(_, v)| v.is_finite()) {
                let fill = format!(" class=\"cell\" fill=\"{}\"", ramp((v - lo) / (hi - lo)));
                el(&mut out, RECT, &[LEFT + j as f64 * dw, y, dw, dh], &fill);
            }
        }
        out.push_str("</g>\n");
        colorbar(&mut out, &fr, (lo, hi), &hm.colorbar_label);
    }
    out += &axes(
        &fr,
        &lin_ticks(xr),
        &lin_ticks(yr),
        ["x [m]", "y [m]"],
        false,
    );
    heading(&mut out, cw, &hm.title);
    if ev.is_none() {
        no_data(&mut out, &fr);
    }
    if let Some((c, r)) = hm.circle {
        ellipse(&mut out, &fr, c, r, RING);
    }
    out
}

/// Vertical colour bar right of the plot area, labelled with its end values.
fn colorbar(out: &mut String, fr: &Frame, (lo, hi): (f64, f64), label: &str) {
    const STEPS: u8 = 32;
    let (x, dh) = (LEFT + fr.w + 10.0, fr.h / f64::from(STEPS));
    out.push_str("<g shape-rendering=\"crispEdges\">\n");
    for k in 0..STEPS {
        let y = TOP + fr.h - f64::from(k + 1) * dh;
        let fill = ramp((f64::from(k) + 0.5) / f64::from(STEPS));
        el(out, RECT, &[x, y, 12.0, dh], &format!(" fill=\"{fill}\""));
    }
    out.push_str("</g>\n");
    el(out, RECT, &[x, TOP, 12.0, fr.h], FRAME);
    let (top, bottom) = (value_label(hi), value_label(lo));
    text(out, [x + 15.0, TOP + 8.0], "", &top);
    text(out, [x + 15.0, TOP + fr.h], "", &bottom);
    // Past the widest tick label, so that the rotated label never runs into it.
    let widest = top.chars().count().max(bottom.chars().count()) as f64 * CHAR_W;
    let at = [x + 15.0 + widest + 10.0, TOP + fr.h / 2.0];
    text(out, at, &rotate(90, at), label);
}

/// A data value with fixed precision (scientific for very large or small magnitudes).
fn value_label(v: f64) -> String {
    let v = v + 0.0;
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-2) {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

/// Viridis-like colour of t in [0, 1], interpolated linearly between the anchors.
fn ramp(t: f64) -> String {
    let s = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * 4.0;
    let i = (s.floor() as usize).min(3);
    let f = s - i as f64;
    let channel = |c: u32, k: u32| f64::from((c >> (16 - 8 * k)) & 0xff);
    let mix = |k| (channel(VIRIDIS[i], k) * (1.0 - f) + channel(VIRIDIS[i + 1], k) * f).round();
    let [r, g, b] = [0, 1, 2].map(|k| mix(k) as u8);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// Frame, ticks (with grid lines if `grid`), tick labels and axis labels `[x, y]` of a plot area.
fn axes(fr: &Frame, xt: &Ticks, yt: &Ticks, xy: [&str; 2], grid: bool) -> String {
    let (b, r) = (TOP + fr.h, LEFT + fr.w);
    let (mut out, mut lines) = (String::new(), Vec::new());
    for (v, s) in xt {
        let x = fr.px(*v);
        lines.push([x, if grid { TOP } else { b }, x, b + 4.0]);
        text(&mut out, [x, b + 15.0], MID, s);
    }
    for (v, s) in yt {
        let y = fr.py(*v);
        lines.push([LEFT - 4.0, y, if grid { r } else { LEFT }, y]);
        text(&mut out, [LEFT - 6.0, y + 4.0], END, s);
    }
    out.push_str("<g stroke=\"#d0d0d0\">\n");
    for l in &lines {
        el(&mut out, LINE, l, "");
    }
    out.push_str("</g>\n");
    el(&mut out, RECT, &[LEFT, TOP, fr.w, fr.h], FRAME);
    text(&mut out, [LEFT + fr.w / 2.0, b + 33.0], MID, xy[0]);
    // Left of the widest tick label (as wide as the margin allows).
    let widest = yt.iter().map(|(_, s)| s.chars().count()).max().unwrap_or(0) as f64 * CHAR_W;
    let at = [(LEFT - 6.0 - widest - 8.0).max(8.0), TOP + fr.h / 2.0];
    text(&mut out, at, &rotate(-90, at), xy[1]);
    out
}

/// Centred-text attributes rotating by `deg` about `[x, y]`.
fn rotate(deg: i32, [x, y]: [f64; 2]) -> String {
    format!("{MID} transform=\"rotate({deg} {} {})\"", n(x), n(y))
}

/// Opens a group clipped to the plot area; the caller closes it with `</g>`.
fn clip_open(out: &mut String, fr: &Frame, id: usize) {
    w!(out, "<clipPath id=\"clip{id}\">");
    el(out, RECT, &[LEFT, TOP, fr.w, fr.h], "");
    w!(out, "</clipPath>\n<g clip-path=\"url(#clip{id})\">\n");
}

/// A run of points as a polyline, or as a dot when it has a single point.
fn polyline(out: &mut String, fr: &Frame, run: &[[f64; 2]], color: &str, dashed: bool) {
    if let [[x, y]] = run {
        let style = format!(" r=\"2.5\" fill=\"{color}\"");
        el(out, CIRCLE, &[fr.px(*x), fr.py(*y)], &style);
        return;
    }
    let pts: Vec<String> = run.iter().map(|&p| fr.pt(p)).collect();
    let (pts, dash) = (pts.join(" "), if dashed { DASH } else { "" });
    let style = format!(" fill=\"none\" stroke=\"{color}\" stroke-width=\"1.8\"{dash}");
    w!(out, "<polyline points=\"{pts}\"{style}/>\n");
}

/// A data-space circle, drawn as an ellipse in pixels (skipped if not finite).
fn ellipse(out: &mut String, fr: &Frame, [x, y]: [f64; 2], r: f64, attrs: &str) {
    if finite(&[x, y, r]) {
        let (cx, cy) = (fr.px(x), fr.py(y));
        let radii = [(fr.px(x + r) - cx).abs(), (fr.py(y + r) - cy).abs()];
        el(out, ELLIPSE, &[cx, cy, radii[0], radii[1]], attrs);
    }
}

/// Writes `<tag a="v" ...{extra}/>`: `spec` is the tag followed by the names of the numeric
/// attributes whose values are `vals`.
fn el(out: &mut String, spec: &str, vals: &[f64], extra: &str) {
    let (tag, names) = spec.split_once(' ').unwrap_or((spec, ""));
    out.push('<');
    out.push_str(tag);
    for (a, v) in names.split(' ').zip(vals) {
        w!(out, " {a}=\"{}\"", n(*v));
    }
    w!(out, "{extra}/>\n");
}

/// Panel title, centred at the top of a cell.
fn heading(out: &mut String, cw: f64, title: &str) {
    let bold = format!(
        "{MID} font-size=\"{}\" font-weight=\"bold\"",
        n(fitting_font(12.0, cw, title))
    );
    text(out, [cw / 2.0, 18.0], &bold, title);
}

/// Bold sans-serif glyphs average at most about 0.62 em: the largest font size up to `size`
/// at which `title` fits in `width` less a margin (so that no title runs off its figure).
fn fitting_font(size: f64, width: f64, title: &str) -> f64 {
    const EM_PER_CHAR: f64 = 0.62;
    let chars = title.chars().count().max(1) as f64;
    size.min((width - 16.0).max(0.0) / (EM_PER_CHAR * chars))
        .max(6.0)
}

/// The "no data" note in the middle of a plot area.
fn no_data(out: &mut String, fr: &Frame) {
    let grey = format!("{MID} fill=\"#888888\"");
    text(out, [LEFT + fr.w / 2.0, TOP + fr.h / 2.0], &grey, "no data");
}

/// A `<text>` at `[x, y]` with escaped content (nothing for empty text).
fn text(out: &mut String, [x, y]: [f64; 2], attrs: &str, s: &str) {
    if !s.is_empty() {
        let (x, y, s) = (n(x), n(y), esc(s));
        w!(out, "<text x=\"{x}\" y=\"{y}\"{attrs}>{s}</text>\n");
    }
}

/// Unique non-empty (label, colour, dashed) legend entries, in order of first appearance.
fn legend_entries(cells: &[Cell]) -> Vec<(&str, usize, bool)> {
    let mut all = Vec::new();
    for cell in cells {
        match cell {
            Cell::Lines(p) => all.extend(p.series.iter().map(|s| (&s.label, s.color, s.dashed))),
            Cell::Paths(p) => all.extend(p.paths.iter().map(|q| (&q.label, q.color, q.dashed))),
            Cell::Heat(_) | Cell::Empty => {}
        }
    }
    let mut out: Vec<(&str, usize, bool)> = Vec::new();
    for (label, color, dashed) in all {
        if !label.is_empty() && !out.iter().any(|e| e.0 == label) {
            out.push((label, color, dashed));
        }
    }
    out
}

/// Top-left offsets `[x, y]` of legend entries, wrapped into rows that fit `width`.
fn legend_layout(entries: &[(&str, usize, bool)], width: f64) -> Vec<[f64; 2]> {
    let (mut x, mut y) = (16.0, 0.0);
    let place = |e: &(&str, usize, bool)| {
        let iw = 48.0 + 6.5 * e.0.chars().count() as f64;
        if x > 16.0 && x + iw > width - 8.0 {
            (x, y) = (16.0, y + LEGEND_ROW);
        }
        x += iw;
        [x - iw, y]
    };
    entries.iter().map(place).collect()
}

/// Palette colour of an index.
fn pal(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

/// A pixel coordinate with two decimals (clamped to +-1e6; never `NaN` or `-0.00`).
fn n(v: f64) -> String {
    let v = if v.is_nan() { 0.0 } else { v.clamp(-1e6, 1e6) };
    format!("{:.2}", (v * 100.0).round() / 100.0 + 0.0)
}

/// Escapes XML special characters and drops control characters XML cannot hold.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() && c != '\n' && c != '\t' => {}
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(label: &str, x: Vec<f64>, y: Vec<f64>, band: Option<Vec<f64>>) -> Series {
        let label = label.to_string();
        Series {
            label,
            x,
            y,
            band,
            ..Series::default()
        }
    }

    fn heat(values: Vec<Vec<f64>>, x_range: (f64, f64), y_range: (f64, f64)) -> Cell {
        Cell::Heat(Heatmap {
            values,
            x_range,
            y_range,
            ..Heatmap::default()
        })
    }

    fn sample() -> Vec<Cell> {
        let a = series(
            "risk-seeking",
            vec![0.0, 1.0, 2.0],
            vec![1.0, 3.0, 2.0],
            Some(vec![0.1; 3]),
        );
        let mut b = series("averse", vec![0.0, 2.0], vec![0.5, 5.0], None);
        (b.dashed, b.color) = (true, 1);
        let mut panel = Panel {
            series: vec![a, b],
            log_y: true,
            ..Panel::default()
        };
        panel.title = "loss".into();
        let mut paths = PathPanel {
            circles: vec![([1.0, 1.0], 0.5)],
            ..PathPanel::default()
        };
        let points = vec![[0.0, 0.0], [1.0, 2.0]];
        paths.paths.push(Path {
            label: "robot".into(),
            points,
            ..Path::default()
        });
        let grid = heat(vec![vec![0.0, 1.0]; 3], (0.0, 4.0), (0.0, 3.0));
        vec![Cell::Lines(panel), Cell::Paths(paths), grid, Cell::Empty]
    }

    /// Cheap well-formedness check: document framing and balanced container tags.
    fn assert_well_formed(svg: &str) {
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<svg").count(), 1);
        for tag in ["g", "text", "clipPath"] {
            let count = |pat: String| svg.matches(&pat).count();
            let open = count(format!("<{tag} ")) + count(format!("<{tag}>"));
            assert_eq!(open, count(format!("</{tag}>")), "unbalanced <{tag}>");
        }
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    /// A long title gets a smaller font, so that it fits its figure; a short one keeps 15.
    #[test]
    fn titles_fit_their_figure() {
        let long = "x".repeat(100);
        let svg = figure(&long, 1, 1, 400.0, 300.0, &[]);
        let size: f64 = svg
            .split("font-size=\"")
            .nth(2)
            .and_then(|t| t.split('"').next())
            .and_then(|t| t.parse().ok())
            .unwrap();
        assert!(size < 15.0 && size * 0.62 * 100.0 <= 400.0, "font {size}");
        assert_eq!(fitting_font(15.0, 1140.0, "Fig. 3"), 15.0);
    }

    #[test]
    fn figure_is_well_formed_and_deterministic() {
        let svg = figure("Fig. 3", 2, 2, 320.0, 240.0, &sample());
        assert_well_formed(&svg);
        assert_eq!(svg, figure("Fig. 3", 2, 2, 320.0, 240.0, &sample()));
        assert_eq!(svg.matches(DASH).count(), 2); // the dashed series and its legend entry
        for label in ["risk-seeking", "averse", "robot"] {
            assert_eq!(svg.matches(&format!(">{label}</text>")).count(), 1);
        }
        assert_eq!(svg.matches("<polygon").count(), 1);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let (nan, inf) = (f64::NAN, f64::INFINITY);
        let bad = series(
            "bad",
            vec![nan, 1.0, inf, 3.0],
            vec![1.0, -2.0, 3.0, nan],
            Some(vec![nan]),
        );
        let flat = series("flat", vec![2.0; 3], vec![5.0; 3], None);
        let lines = |series, log_y| {
            Cell::Lines(Panel {
                series,
                log_y,
                ..Panel::default()
            })
        };
        let far = Path {
            points: vec![[nan, 0.0], [1e308, -1e308]],
            ..Path::default()
        };
        let mut wild = PathPanel {
            paths: vec![far],
            ..PathPanel::default()
        };
        wild.circles.push(([0.0, 0.0], nan));
        let cells = vec![
            lines(vec![], false),
            lines(vec![bad.clone()], true),
            lines(vec![flat, bad], false),
            Cell::Paths(PathPanel {
                bounds: Some([nan, 1.0, 2.0, 2.0]),
                ..PathPanel::default()
            }),
            Cell::Paths(wild),
            heat(vec![], (0.0, 0.0), (0.0, 0.0)),
            heat(
                vec![vec![7.0], vec![], vec![nan, 7.0]],
                (1.0, 1.0),
                (nan, inf),
            ),
        ];
        let svg = figure("", 0, 0, nan, -5.0, &cells);
        assert_well_formed(&svg);
        assert_eq!(svg.matches(">no data</text>").count(), 4);
        assert_well_formed(&figure("", 3, 3, 100.0, 100.0, &[]));
    }

    #[test]
    fn text_is_escaped() {
        let svg = figure("a<b & \"c\">'", 1, 1, 200.0, 200.0, &[Cell::Empty]);
        assert!(svg.contains(">a&lt;b &amp; &quot;c&quot;&gt;&apos;</text>"));
        assert!(!svg.contains("a<b"));
        assert_eq!(esc("x\u{1}y"), "xy");
    }

    #[test]
    fn nice_ticks_match_hand_values() {
        let t = lin_ticks((0.0, 1.0));
        let want = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
        assert_eq!(t.len(), want.len());
        for ((v, s), w) in t.iter().zip(want) {
            assert!((v - w).abs() < 1e-12);
            assert_eq!(s, &format!("{w:.1}"));
        }
        let labels = |t: Vec<(f64, String)>| t.into_iter().map(|t| t.1).collect::<Vec<_>>();
        assert_eq!(
            labels(lin_ticks((0.0, 100.0))),
            ["0", "20", "40", "60", "80", "100"]
        );
        assert_eq!(labels(log_ticks((-1.0, 2.0))), ["0.1", "1", "10", "100"]);
        assert_eq!(nice_range((0.13, 0.87)), (0.1, 0.9));
        assert_eq!(
            (range(None), range(Some((3.0, 3.0)))),
            ((0.0, 1.0), (2.7, 3.3))
        );
    }

    #[test]
    fn goals_are_crosses_in_their_colour_and_count_in_the_extent() {
        let panel = |goals| PathPanel {
            paths: vec![Path {
                points: vec![[0.0, 0.0], [1.0, 1.0]],
                ..Path::default()
            }],
            goals,
            ..PathPanel::default()
        };
        let count = |svg: &str, color: &str| {
            svg.matches(&format!("stroke=\"{color}\" stroke-width=\"2\""))
                .count()
        };
        let none = paths_cell(&panel(vec![]), 300.0, 300.0, 0);
        let two = paths_cell(
            &panel(vec![([0.5, 0.5], 1), ([9.0, 9.0], 3)]),
            300.0,
            300.0,
            0,
        );
        // Two strokes per cross, in the palette colour of each goal.
        assert_eq!(
            (
                count(&none, pal(1)),
                count(&two, pal(1)),
                count(&two, pal(3))
            ),
            (0, 2, 2)
        );
        // The far goal widens the axes: the tick labels reach 9.
        assert!(!none.contains(">8<") && two.contains(">8<"), "{two}");
    }

    #[test]
    fn points_map_to_hand_computed_pixels() {
        // Plot area: left 66, width 300 - 66 - 14 = 220; top 28, height 200 - 28 - 42 = 130.
        let fr = Frame::new(300.0, 200.0, RIGHT, (0.0, 10.0), (0.0, 1.0));
        assert_eq!(fr.pt([5.0, 0.25]), "176.00,125.50");
        assert_eq!(fr.pt([0.0, 0.0]), "66.00,158.00");
        assert_eq!(n(-0.001), "0.00");
    }

    #[test]
    fn heatmap_has_one_rect_per_value_and_viridis_ends() {
        let row = |i: i32| (0..5).map(|j| f64::from(i * 5 + j)).collect();
        let svg = figure(
            "",
            1,
            1,
            300.0,
            200.0,
            &[heat((0..3).map(row).collect(), (0.0, 1.0), (0.0, 1.0))],
        );
        assert_well_formed(&svg);
        assert_eq!(svg.matches("class=\"cell\"").count(), 15);
        assert!(svg.contains(">0.000</text>") && svg.contains(">14.000</text>"));
        assert_eq!(
            [ramp(0.0), ramp(1.0), ramp(f64::NAN)],
            ["#440154", "#fde725", "#440154"]
        );
    }
}
