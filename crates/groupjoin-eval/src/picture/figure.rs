//! A top-down figure in world metres, drawn once into a display list and rendered to
//! PNG or SVG with `plotters`: the map area at equal scale, a title, a side panel with
//! the legend and an optional colour bar, and a metre scale bar.
//!
//! Recording first keeps the picture code free of the backend's generic type, and lets
//! the layout (pixels per metre) follow from the whole scene before anything is drawn.

use std::path::Path;
use std::sync::Once;

use groupjoin_geometry::math::Point2;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{EvalError, Result};

/// The long side of the map area, pixels: pictures are at least this wide or tall.
const MAP_PX: f64 = 900.0;
/// Width of the side panel (legend, colour bar), pixels.
const PANEL_PX: i32 = 300;
/// Height of the title band, pixels.
const TITLE_PX: i32 = 64;
/// Margin around the map area, pixels.
const MARGIN_PX: i32 = 16;
/// The family the shipped font is registered under.
const FONT: &str = "sans-serif";

/// The DejaVu Sans font shipped with the crate (licence in `assets/LICENSE-DejaVu.txt`),
/// so PNG text needs no system font library.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType file compiled in; a failure would show in
        // every picture test.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

/// An RGBA colour.
pub(crate) type Colour = RGBAColor;

/// An opaque colour from its sRGB bytes.
pub(crate) const fn rgb(r: u8, g: u8, b: u8) -> Colour {
    RGBAColor(r, g, b, 1.0)
}

/// A stroke: colour and width in pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stroke(pub Colour, pub u32);

/// One recorded item, in world metres unless said otherwise.
#[derive(Debug, Clone)]
enum Item {
    Polygon { points: Vec<Point2>, fill: Option<Colour>, stroke: Option<Stroke> },
    Circle { center: Point2, radius_m: f64, min_px: f64, fill: Option<Colour>, stroke: Option<Stroke> },
    Path { points: Vec<Point2>, stroke: Stroke },
    Arrow { from: Point2, to: Point2, stroke: Stroke },
    Text { at: Point2, text: String, size_px: f64, colour: Colour, centred: bool, halo: bool },
}

/// What a legend entry's swatch looks like.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A filled disc with an outline.
    Disc(Colour, Colour),
    /// A filled square.
    Square(Colour),
    /// A line.
    Line(Colour),
    /// An outline only.
    Ring(Colour),
}

/// A colour bar: the colour map's range and its label.
#[derive(Debug, Clone)]
pub(crate) struct ColourBar {
    pub lo: f64,
    pub hi: f64,
    pub label: String,
    pub colour_of: fn(f64) -> Colour,
}

/// The figure being drawn.
#[derive(Debug)]
pub(crate) struct Figure {
    lo: Point2,
    hi: Point2,
    px_per_m: f64,
    items: Vec<Item>,
    title: String,
    subtitle: String,
    legend: Vec<(Swatch, String)>,
    colour_bar: Option<ColourBar>,
}

impl Figure {
    /// A figure over the smallest window holding `points`, widened by `margin` metres.
    pub(crate) fn around(points: &[Point2], margin: f64) -> Self {
        let finite = points.iter().filter(|p| p.x.is_finite() && p.y.is_finite());
        let (mut lo, mut hi) =
            (Point2::new(f64::INFINITY, f64::INFINITY), Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
        for p in finite {
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        if !lo.x.is_finite() {
            (lo, hi) = (Point2::new(-1.0, -1.0), Point2::new(1.0, 1.0));
        }
        let (lo, hi) = (Point2::new(lo.x - margin, lo.y - margin), Point2::new(hi.x + margin, hi.y + margin));
        let px_per_m = MAP_PX / (hi.x - lo.x).max(hi.y - lo.y).max(1e-3);
        Self {
            lo,
            hi,
            px_per_m,
            items: Vec::new(),
            title: String::new(),
            subtitle: String::new(),
            legend: Vec::new(),
            colour_bar: None,
        }
    }

    /// The map area's world window, `(lo, hi)` corners, the margin included.
    pub(crate) fn window(&self) -> (Point2, Point2) {
        (self.lo, self.hi)
    }

    /// Pixels per world metre of the map area.
    pub(crate) fn px_per_m(&self) -> f64 {
        self.px_per_m
    }

    /// The title (large) and a subtitle below it.
    pub(crate) fn title(&mut self, title: impl Into<String>, subtitle: impl Into<String>) {
        self.title = title.into();
        self.subtitle = subtitle.into();
    }

    /// Adds a legend entry, once per text.
    pub(crate) fn legend(&mut self, swatch: Swatch, text: impl Into<String>) {
        let text = text.into();
        if !self.legend.iter().any(|(_, t)| *t == text) {
            self.legend.push((swatch, text));
        }
    }

    /// Shows a colour bar in the side panel.
    pub(crate) fn colour_bar(&mut self, bar: ColourBar) {
        self.colour_bar = Some(bar);
    }

    /// A polygon.
    pub(crate) fn polygon(&mut self, points: Vec<Point2>, fill: Option<Colour>, stroke: Option<Stroke>) {
        self.items.push(Item::Polygon { points, fill, stroke });
    }

    /// A circle of `radius` metres, drawn at least `min_px` pixels wide in radius.
    pub(crate) fn circle(
        &mut self,
        center: Point2,
        radius: f64,
        min_px: f64,
        fill: Option<Colour>,
        stroke: Option<Stroke>,
    ) {
        self.items.push(Item::Circle { center, radius_m: radius, min_px, fill, stroke });
    }

    /// A polyline.
    pub(crate) fn path(&mut self, points: Vec<Point2>, stroke: Stroke) {
        self.items.push(Item::Path { points, stroke });
    }

    /// An arrow from `from` to `to`, its head scaled with the stroke.
    pub(crate) fn arrow(&mut self, from: Point2, to: Point2, stroke: Stroke) {
        self.items.push(Item::Arrow { from, to, stroke });
    }

    /// Text at a world point: centred on it, or starting just right of it.
    pub(crate) fn text(&mut self, at: Point2, text: impl Into<String>, size_px: f64, colour: Colour, centred: bool) {
        self.items.push(Item::Text { at, text: text.into(), size_px, colour, centred, halo: false });
    }

    /// A centred label on a light box, readable over anything.
    pub(crate) fn label(&mut self, at: Point2, text: impl Into<String>, size_px: f64, colour: Colour) {
        self.items.push(Item::Text { at, text: text.into(), size_px, colour, centred: true, halo: true });
    }

    /// The map area's size in pixels.
    fn map_px(&self) -> (i32, i32) {
        let w = ((self.hi.x - self.lo.x) * self.px_per_m).ceil() as i32;
        let h = ((self.hi.y - self.lo.y) * self.px_per_m).ceil() as i32;
        (w.max(1), h.max(1))
    }

    /// The whole picture's size in pixels.
    pub(crate) fn size(&self) -> (u32, u32) {
        let (w, h) = self.map_px();
        let legend_h = 40 + 24 * self.legend.len() as i32 + if self.colour_bar.is_some() { 330 } else { 0 };
        ((w + 2 * MARGIN_PX + PANEL_PX) as u32, (TITLE_PX + h.max(legend_h) + 2 * MARGIN_PX) as u32)
    }

    /// Writes the figure: SVG when the file name ends in `.svg`, PNG otherwise.
    pub(crate) fn save(&self, path: &Path) -> Result<()> {
        register_font();
        let fail =
            |source: Box<dyn std::error::Error + Send + Sync>| EvalError::Picture { file: path.to_owned(), source };
        let (w, h) = self.size();
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg")) {
            let root = SVGBackend::new(path, (w, h)).into_drawing_area();
            self.render(&root).map_err(|e| fail(e.to_string().into()))?;
            root.present().map_err(|e| fail(e.to_string().into()))
        } else {
            let mut buffer = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
                self.render(&root).map_err(|e| fail(e.to_string().into()))?;
                root.present().map_err(|e| fail(e.to_string().into()))?;
            }
            let image = image::RgbImage::from_raw(w, h, buffer).expect("the buffer holds w * h pixels");
            image.save(path).map_err(|e| fail(Box::new(e)))
        }
    }

    /// World metres to pixels of the whole picture.
    fn to_px(&self, p: &Point2) -> (i32, i32) {
        let x = MARGIN_PX as f64 + (p.x - self.lo.x) * self.px_per_m;
        let y = (TITLE_PX + MARGIN_PX) as f64 + (self.hi.y - p.y) * self.px_per_m;
        (x.round() as i32, y.round() as i32)
    }

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let (w, h) = self.map_px();
        let (x0, y0) = (MARGIN_PX, TITLE_PX + MARGIN_PX);
        let map = root.clone().shrink((x0, y0), (w as u32, h as u32));
        for item in &self.items {
            self.draw_item(&map, item, (x0, y0))?;
        }
        root.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], Stroke(rgb(60, 60, 60), 1).style()))?;
        self.draw_scale_bar(root)?;
        self.draw_title(root)?;
        self.draw_panel(root, x0 + w + MARGIN_PX)
    }

    /// One item, clipped to the map area (`map` is offset by `origin` in the picture).
    fn draw_item<DB: DrawingBackend>(
        &self,
        map: &DrawingArea<DB, Shift>,
        item: &Item,
        origin: (i32, i32),
    ) -> DrawResult<DB> {
        let px = |p: &Point2| {
            let (x, y) = self.to_px(p);
            (x - origin.0, y - origin.1)
        };
        match item {
            Item::Polygon { points, fill, stroke } => {
                let pts: Vec<(i32, i32)> = points.iter().map(px).collect();
                if let Some(c) = fill {
                    map.draw(&Polygon::new(pts.clone(), c.filled()))?;
                }
                if let Some(s) = stroke {
                    let mut closed = pts;
                    closed.push(closed[0]);
                    map.draw(&PathElement::new(closed, s.style()))?;
                }
            }
            Item::Circle { center, radius_m, min_px, fill, stroke } => {
                let r = (radius_m * self.px_per_m).max(*min_px).round() as i32;
                if let Some(c) = fill {
                    map.draw(&Circle::new(px(center), r, c.filled()))?;
                }
                if let Some(s) = stroke {
                    map.draw(&Circle::new(px(center), r, s.style()))?;
                }
            }
            Item::Path { points, stroke } => {
                map.draw(&PathElement::new(points.iter().map(px).collect::<Vec<_>>(), stroke.style()))?
            }
            Item::Arrow { from, to, stroke } => draw_arrow(map, px(from), px(to), *stroke)?,
            Item::Text { at, text, size_px, colour, centred, halo } => {
                let (x, y) = px(at);
                let pos =
                    if *centred { Pos::new(HPos::Center, VPos::Center) } else { Pos::new(HPos::Left, VPos::Center) };
                let x = if *centred { x } else { x + 4 };
                let style = font(*size_px, *colour);
                if *halo {
                    let (w, h) = map.estimate_text_size(text, &style)?;
                    let (w, h) = (w as i32 / 2 + 3, h as i32 / 2 + 2);
                    map.draw(&Rectangle::new(
                        [(x - w, y - h), (x + w, y + h)],
                        RGBAColor(255, 255, 255, 0.85).filled(),
                    ))?;
                }
                map.draw(&Text::new(text.clone(), (x, y), style.pos(pos)))?;
            }
        }
        Ok(())
    }

    fn draw_title<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.draw(&Text::new(self.title.clone(), (MARGIN_PX, 8), font(24.0, rgb(20, 20, 20))))?;
        root.draw(&Text::new(self.subtitle.clone(), (MARGIN_PX, 38), font(16.0, rgb(70, 70, 70))))?;
        Ok(())
    }

    /// A bar of a round number of metres near the map's bottom left corner.
    fn draw_scale_bar<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let metres = nice_length((self.hi.x - self.lo.x) * 0.18);
        let len = (metres * self.px_per_m).round() as i32;
        let (_, h) = self.map_px();
        let (x, y) = (MARGIN_PX + 14, TITLE_PX + MARGIN_PX + h - 18);
        root.draw(&Rectangle::new([(x - 6, y - 26), (x + len + 6, y + 8)], RGBAColor(255, 255, 255, 0.8).filled()))?;
        let black = Stroke(rgb(0, 0, 0), 3);
        root.draw(&PathElement::new(vec![(x, y), (x + len, y)], black.style()))?;
        for tick in [x, x + len] {
            root.draw(&PathElement::new(vec![(tick, y - 6), (tick, y + 4)], Stroke(rgb(0, 0, 0), 2).style()))?;
        }
        let label = if metres >= 1.0 { format!("{metres:.0} m") } else { format!("{:.0} cm", metres * 100.0) };
        root.draw(&Text::new(
            label,
            (x + len / 2, y - 14),
            font(14.0, rgb(0, 0, 0)).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        Ok(())
    }

    /// The legend, then the colour bar, in the panel starting at pixel column `x0`.
    fn draw_panel<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, x0: i32) -> DrawResult<DB> {
        let mut y = TITLE_PX + MARGIN_PX + 4;
        root.draw(&Text::new("legend", (x0, y), font(16.0, rgb(20, 20, 20))))?;
        y += 28;
        for (swatch, text) in &self.legend {
            draw_swatch(root, (x0 + 10, y + 8), *swatch)?;
            root.draw(&Text::new(text.clone(), (x0 + 28, y), font(14.0, rgb(30, 30, 30))))?;
            y += 24;
        }
        if let Some(bar) = &self.colour_bar {
            draw_colour_bar(root, x0, y + 20, bar)?;
        }
        Ok(())
    }
}

type DrawResult<DB> = std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

impl Stroke {
    fn style(self) -> ShapeStyle {
        self.0.stroke_width(self.1)
    }
}

fn font(size_px: f64, colour: Colour) -> TextStyle<'static> {
    (FONT, size_px).into_font().color(&colour)
}

/// A line with a filled triangular head at `to`.
fn draw_arrow<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    from: (i32, i32),
    to: (i32, i32),
    stroke: Stroke,
) -> DrawResult<DB> {
    let (dx, dy) = (f64::from(to.0 - from.0), f64::from(to.1 - from.1));
    let len = dx.hypot(dy);
    if len < 1.0 {
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = (3.0 * f64::from(stroke.1) + 4.0).min(len * 0.6);
    let base = (f64::from(to.0) - ux * head, f64::from(to.1) - uy * head);
    area.draw(&PathElement::new(vec![from, (base.0.round() as i32, base.1.round() as i32)], stroke.style()))?;
    let side = head * 0.55;
    let tri = vec![
        to,
        ((base.0 - uy * side).round() as i32, (base.1 + ux * side).round() as i32),
        ((base.0 + uy * side).round() as i32, (base.1 - ux * side).round() as i32),
    ];
    area.draw(&Polygon::new(tri, stroke.0.filled()))?;
    Ok(())
}

fn draw_swatch<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    swatch: Swatch,
) -> DrawResult<DB> {
    match swatch {
        Swatch::Disc(fill, edge) => {
            root.draw(&Circle::new((x, y), 7, fill.filled()))?;
            root.draw(&Circle::new((x, y), 7, edge.stroke_width(2)))?;
        }
        Swatch::Square(fill) => {
            root.draw(&Rectangle::new([(x - 8, y - 7), (x + 8, y + 7)], fill.filled()))?;
            root.draw(&Rectangle::new([(x - 8, y - 7), (x + 8, y + 7)], rgb(120, 120, 120).stroke_width(1)))?;
        }
        Swatch::Line(c) => root.draw(&PathElement::new(vec![(x - 9, y), (x + 9, y)], c.stroke_width(3)))?,
        Swatch::Ring(c) => root.draw(&Rectangle::new([(x - 8, y - 7), (x + 8, y + 7)], c.stroke_width(3)))?,
    }
    Ok(())
}

/// A vertical colour bar, low values at the bottom, with five labelled ticks.
fn draw_colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    x0: i32,
    y0: i32,
    bar: &ColourBar,
) -> DrawResult<DB> {
    root.draw(&Text::new(bar.label.clone(), (x0, y0), font(14.0, rgb(20, 20, 20))))?;
    let (top, height, width) = (y0 + 26, 260, 24);
    for k in 0..height {
        let t = 1.0 - f64::from(k) / f64::from(height - 1);
        let c = (bar.colour_of)(t);
        root.draw(&Rectangle::new([(x0 + 10, top + k), (x0 + 10 + width, top + k + 1)], c.filled()))?;
    }
    root.draw(&Rectangle::new([(x0 + 10, top), (x0 + 10 + width, top + height)], rgb(60, 60, 60).stroke_width(1)))?;
    for k in 0..5 {
        let t = f64::from(k) / 4.0;
        let y = top + ((1.0 - t) * f64::from(height - 1)).round() as i32;
        let value = bar.lo + t * (bar.hi - bar.lo);
        root.draw(&PathElement::new(
            vec![(x0 + 10 + width, y), (x0 + 16 + width, y)],
            rgb(60, 60, 60).stroke_width(1),
        ))?;
        let label = format!("{value:+.2}");
        root.draw(&Text::new(
            label,
            (x0 + 20 + width, y),
            font(13.0, rgb(30, 30, 30)).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// The largest of 1, 2 or 5 times a power of ten not above `x` (at least 1 cm).
fn nice_length(x: f64) -> f64 {
    let x = x.max(0.01);
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0].into_iter().map(|m| m * p).find(|&v| v <= x).unwrap_or(p)
}

/// The viridis colour of `t` in [0, 1] (perceptually uniform, dark purple at 0).
pub(crate) fn viridis(t: f64) -> Colour {
    let c = ViridisRGB::get_color(t.clamp(0.0, 1.0) as f32);
    RGBAColor(c.0, c.1, c.2, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_lengths_are_round() {
        assert_eq!(nice_length(1.7), 1.0);
        assert_eq!(nice_length(2.4), 2.0);
        assert_eq!(nice_length(7.0), 5.0);
        assert_eq!(nice_length(0.3), 0.2);
    }

    #[test]
    fn the_long_side_is_at_least_800_px() {
        let f = Figure::around(&[Point2::new(0.0, 0.0), Point2::new(3.0, 1.0)], 0.5);
        let (w, h) = f.size();
        assert!(w.max(h) >= 800, "{w} x {h}");
        let f = Figure::around(&[Point2::new(0.0, 0.0), Point2::new(1.0, 30.0)], 0.5);
        let (w, h) = f.size();
        assert!(w.max(h) >= 800, "{w} x {h}");
    }
}
