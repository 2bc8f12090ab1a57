//! Line charts as PNG and SVG, with the bundled DejaVu Sans font (no system
//! font libraries needed).
//!
//! What every chart gets: axes over the full range of every series
//! (reference lines and bands included), lines clipped to the plotting
//! area, tick labels with only the digits the range needs (never `-0`), a
//! legend in a corner with no data (or in headroom added above the data),
//! and ten distinguishable colours. Many runs are drawn as a [`Band`]
//! (their percentiles), not as one line each.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() -> Result<(), String> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the bundled font is invalid".to_string());
    });
    result
}

/// One line of a chart.
pub(crate) struct Series<'a> {
    /// Legend label (empty: not in the legend).
    pub(crate) label: &'a str,
    /// Points `(x, y)`; NaN points are skipped (gaps).
    pub(crate) points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub(crate) color: usize,
    /// Dashed (reference lines: truth, bounds).
    pub(crate) dashed: bool,
}

/// A filled band between two curves on the same x values (a spread of
/// many runs).
pub(crate) struct Band<'a> {
    /// Legend label.
    pub(crate) label: &'a str,
    /// `(x, lower, upper)`; NaN entries are skipped.
    pub(crate) points: Vec<(f64, f64, f64)>,
    /// Colour index into the palette.
    pub(crate) color: usize,
}

/// A chart.
pub(crate) struct Chart<'a> {
    /// Title.
    pub(crate) title: &'a str,
    /// X axis label, with units.
    pub(crate) x_label: &'a str,
    /// Y axis label, with units.
    pub(crate) y_label: &'a str,
    /// The lines.
    pub(crate) series: Vec<Series<'a>>,
    /// The bands, drawn under the lines.
    pub(crate) bands: Vec<Band<'a>>,
}

/// Tableau's ten categorical colours: distinguishable, and in this order
/// the first two (blue, orange) are the main comparison.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(90, 90, 90),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Most series a chart draws as separate lines; more runs than this are
/// drawn as a band.
pub(crate) const MAX_LINES: usize = PALETTE.len();

fn color(i: usize) -> RGBColor {
    PALETTE.get(i % PALETTE.len()).copied().unwrap_or(BLACK)
}

const SIZE: (u32, u32) = (1000, 560);
const MARGIN: u32 = 14;
const CAPTION: u32 = 24;
const X_LABELS: u32 = 44;
const Y_LABELS: u32 = 78;
/// Height of one legend entry and the legend's padding, px.
const LEGEND_ROW: f64 = 20.0;
const LEGEND_PAD: f64 = 16.0;

/// A tick label: as many decimals as the axis's span needs, trailing
/// zeros removed, and no negative zero.
pub(crate) fn tick(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (2.0 - span.log10().floor()).clamp(0.0, 9.0) as usize
    } else {
        3
    };
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if s == "-0" { "0".to_string() } else { s }
}

/// The part of the segment `a`–`b` inside the rectangle (Liang–Barsky).
fn clip(
    a: (f64, f64),
    b: (f64, f64),
    r: ((f64, f64), (f64, f64)),
) -> Option<((f64, f64), (f64, f64))> {
    let ((x0, x1), (y0, y1)) = r;
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some({
        (
            (a.0 + t0 * dx, a.1 + t0 * dy),
            (a.0 + t1 * dx, a.1 + t1 * dy),
        )
    })
}

/// A polyline cut into the pieces inside the rectangle, gaps at NaNs.
fn clipped(points: &[(f64, f64)], r: ((f64, f64), (f64, f64))) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    for w in points.windows(2) {
        let [a, b] = [w[0], w[1]];
        match (finite(&a) && finite(&b)).then(|| clip(a, b, r)).flatten() {
            Some((p, q)) => {
                if current.last() != Some(&p) {
                    if !current.is_empty() {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.push(p);
                }
                current.push(q);
            }
            None => {
                if !current.is_empty() {
                    pieces.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        pieces.push(current);
    }
    pieces
}

/// Which corner the legend goes in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

impl Corner {
    const ALL: [Self; 4] = [
        Self::UpperRight,
        Self::UpperLeft,
        Self::LowerRight,
        Self::LowerLeft,
    ];

    fn position(self) -> SeriesLabelPosition {
        match self {
            Self::UpperRight => SeriesLabelPosition::UpperRight,
            Self::UpperLeft => SeriesLabelPosition::UpperLeft,
            Self::LowerRight => SeriesLabelPosition::LowerRight,
            Self::LowerLeft => SeriesLabelPosition::LowerLeft,
        }
    }

    /// Whether `(fx, fy)` (fractions of the plotting area, y up) is inside
    /// a legend of `w × h` (fractions) in this corner.
    fn covers(self, (fx, fy): (f64, f64), (w, h): (f64, f64)) -> bool {
        let right = matches!(self, Self::UpperRight | Self::LowerRight);
        let upper = matches!(self, Self::UpperRight | Self::UpperLeft);
        let in_x = if right { fx >= 1.0 - w } else { fx <= w };
        let in_y = if upper { fy >= 1.0 - h } else { fy <= h };
        in_x && in_y
    }
}

impl Chart<'_> {
    /// Writes `stem.png` and `stem.svg`.
    ///
    /// # Errors
    /// A message if the font, a file or the drawing fails.
    pub(crate) fn save(&self, stem: &Path) -> Result<(), String> {
        register_font()?;
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        self.draw(&BitMapBackend::new(&png, SIZE).into_drawing_area())
            .map_err(|e| format!("{}: {e}", png.display()))?;
        self.draw(&SVGBackend::new(&svg, SIZE).into_drawing_area())
            .map_err(|e| format!("{}: {e}", svg.display()))?;
        Ok(())
    }

    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let lines = self.series.iter().flat_map(|s| s.points.iter().copied());
        let bands = self
            .bands
            .iter()
            .flat_map(|b| b.points.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]));
        lines
            .chain(bands)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    }

    /// The data's range, padded by 5 % in y (a flat line gets a range
    /// around it).
    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in self.points() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !x0.is_finite() {
            return ((0.0, 1.0), (0.0, 1.0));
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        let span = y1 - y0;
        let pad = if span > 1e-9 * y1.abs().max(y0.abs()).max(1e-9) {
            0.05 * span
        } else {
            0.5 * (1e-3 * y1.abs()).max(1e-6)
        };
        ((x0, x1), (y0 - pad, y1 + pad))
    }

    fn labels(&self) -> Vec<&str> {
        self.bands
            .iter()
            .map(|b| b.label)
            .chain(self.series.iter().map(|s| s.label))
            .filter(|l| !l.is_empty())
            .collect()
    }

    /// The legend's corner and the y range with any headroom it needs.
    fn legend_layout(&self, x: (f64, f64), y: (f64, f64)) -> (Corner, (f64, f64)) {
        let labels = self.labels();
        let plot_w = f64::from(SIZE.0 - 2 * MARGIN - Y_LABELS);
        let plot_h = f64::from(SIZE.1 - 2 * MARGIN - CAPTION - X_LABELS);
        let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
        #[allow(clippy::cast_precision_loss)]
        let h = (labels.len() as f64 * LEGEND_ROW + LEGEND_PAD) / plot_h;
        let w = (longest * 8.0 + 50.0) / plot_w;
        let frac = |(px, py): (f64, f64), y: (f64, f64)| {
            ((px - x.0) / (x.1 - x.0), (py - y.0) / (y.1 - y.0))
        };
        let free = |y: (f64, f64)| {
            Corner::ALL
                .into_iter()
                .find(|c| !self.points().any(|p| c.covers(frac(p, y), (w, h))))
        };
        if let Some(c) = free(y) {
            return (c, y);
        }
        // Headroom above the data, as tall as the legend.
        let room = (h * 1.15).min(0.8);
        let top = y.1 + (y.1 - y.0) * room / (1.0 - room);
        (free((y.0, top)).unwrap_or(Corner::UpperRight), (y.0, top))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let (x, y) = self.bounds();
        let (corner, y) = self.legend_layout(x, y);
        let range = (x, y);
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", CAPTION))
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(err)?;
        let (x_span, y_span) = (x.1 - x.0, y.1 - y.0);
        let x_fmt = move |v: &f64| tick(*v, x_span);
        let y_fmt = move |v: &f64| tick(*v, y_span);
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for b in &self.bands {
            let c = color(b.color);
            let pts: Vec<_> = b
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
                .collect();
            let outline: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.0, p.2))
                .chain(pts.iter().rev().map(|p| (p.0, p.1)))
                .collect();
            if outline.len() >= 3 {
                let fill = c.mix(0.25).filled();
                chart
                    .draw_series(std::iter::once(Polygon::new(outline, fill)))
                    .map_err(err)?
                    .label(b.label)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], fill));
            }
        }
        for s in &self.series {
            let style = ShapeStyle::from(color(s.color)).stroke_width(2);
            let mut first = true;
            for piece in clipped(&s.points, range) {
                let pts = piece.into_iter();
                let drawn = if s.dashed {
                    chart.draw_series(DashedLineSeries::new(pts, 8, 5, style))
                } else {
                    chart.draw_series(LineSeries::new(pts, style))
                }
                .map_err(err)?;
                if first && !s.label.is_empty() {
                    drawn
                        .label(s.label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
                    first = false;
                }
            }
        }
        if !self.labels().is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(corner.position())
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_have_the_digits_the_span_needs_and_no_negative_zero() {
        assert_eq!(tick(-0.0, 10.0), "0");
        assert_eq!(tick(-0.0001, 10.0), "0");
        assert_eq!(tick(5.0, 20.0), "5");
        assert_eq!(tick(1.0025, 0.004), "1.0025");
        assert_eq!(tick(2500.0, 4000.0), "2500");
    }

    #[test]
    fn lines_are_clipped_to_the_plotting_area() {
        let r = ((0.0, 10.0), (0.0, 1.0));
        // A segment leaving through the top ends on the top edge.
        let pieces = clipped(&[(0.0, 0.5), (10.0, 1.5)], r);
        assert_eq!(pieces.len(), 1);
        let end = pieces[0][1];
        assert!(
            (end.1 - 1.0).abs() < 1e-12 && (end.0 - 5.0).abs() < 1e-12,
            "{end:?}"
        );
        // Out and back in: two pieces; entirely outside: none.
        let pieces = clipped(&[(0.0, 0.5), (5.0, 3.0), (10.0, 0.5)], r);
        assert_eq!(pieces.len(), 2);
        assert!(clipped(&[(0.0, 2.0), (10.0, 3.0)], r).is_empty());
        // NaN is a gap.
        assert_eq!(
            clipped(
                &[
                    (0.0, 0.1),
                    (1.0, 0.2),
                    (2.0, f64::NAN),
                    (3.0, 0.1),
                    (4.0, 0.2)
                ],
                r
            )
            .len(),
            2
        );
    }

    fn chart(points: Vec<(f64, f64)>) -> Chart<'static> {
        Chart {
            title: "",
            x_label: "",
            y_label: "",
            series: vec![Series {
                label: "run",
                points,
                color: 0,
                dashed: false,
            }],
            bands: vec![],
        }
    }

    #[test]
    fn the_legend_goes_where_there_is_no_data() {
        let rising = chart((0..=100).map(|i| (f64::from(i), f64::from(i))).collect());
        let (x, y) = rising.bounds();
        let (corner, y2) = rising.legend_layout(x, y);
        // A line from lower left to upper right leaves the other corners free.
        assert!(
            matches!(corner, Corner::UpperLeft | Corner::LowerRight),
            "{corner:?}"
        );
        assert_eq!(y2, y);
        // Data in every corner: headroom is added above it.
        let corners = chart(vec![(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)]);
        let (x, y) = corners.bounds();
        let (_, y2) = corners.legend_layout(x, y);
        assert!(y2.1 > y.1);
    }
}
