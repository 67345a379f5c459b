//! A person's clothing colour from an RGB-D frame: the offline appearance cue of the
//! ranker (issue 15; the paper's section "Hypothesis Ranking" lets the image tower see
//! each hypothesis, and this is the cue that works without SigLIP2 weights).
//!
//! The colour is the mean of the box's torso pixels whose depth is the person's own, so
//! that the floor, the background and a nearer person who occludes part of the box do
//! not leak into it.
//!
//! [`person_look`] also reads what a person carries, in two places where a carried
//! thing shows apart from the body: **overhead** (an open umbrella held above the head)
//! and **beside** them, low (a suitcase or bag on the floor at their side). Each is the
//! share of that window filled by something at the person's own depth, and its mean
//! colour: "the group with the yellow umbrella" is told by a colour seen over a head.

use crate::camera::Camera;
use crate::depth::{BBox, DepthImage};
use crate::math::{Point2, Point3, Real};
use crate::pose::Pose2;
use crate::render::{Cylinder, cylinder_bbox};

/// The body a person is taken to be where only their ground position is known: an
/// upright cylinder of this radius, metres.
pub const BODY_RADIUS: Real = 0.22;
/// ... and this height, metres.
pub const BODY_HEIGHT: Real = 1.7;

/// The image box of a person standing at `position` (a [`BODY_RADIUS`] by
/// [`BODY_HEIGHT`] cylinder), padded by a pixel, and the optical depth of the body's axis
/// at 1 m above the ground; `None` unless the whole body is in view.
pub fn body_box(camera: &Camera, robot: &Pose2, position: Point2) -> Option<(BBox, Real)> {
    let body = Cylinder { center: position, radius: BODY_RADIUS, base: 0.0, height: BODY_HEIGHT, color: [0; 3] };
    let bbox = cylinder_bbox(camera, robot, &body, 1.0)?;
    let axis = camera.project_world_point(robot, &Point3::new(position.x, position.y, 1.0))?;
    Some((bbox, axis.depth))
}

/// Which part of a person's box is read, and how the person's own pixels are told apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourParams {
    /// Share of the box's width left out on each side (default `0.25`): arms and the
    /// background beside a narrow silhouette.
    pub side_margin: Real,
    /// Share of the box's height left out at the top (default `0.15`): the head.
    pub top_margin: Real,
    /// Share of the box's height left out at the bottom (default `0.3`): legs and floor.
    pub bottom_margin: Real,
    /// How much nearer than the expected depth a pixel may be, metres (default `0.45`):
    /// the body's front surface is nearer than its axis.
    pub nearer: Real,
    /// How much farther, metres (default `0.2`).
    pub farther: Real,
    /// Fewest pixels that make a colour (default `6`); fewer gives `None`.
    pub min_pixels: usize,
}

impl Default for ColourParams {
    fn default() -> Self {
        Self { side_margin: 0.25, top_margin: 0.15, bottom_margin: 0.3, nearer: 0.45, farther: 0.2, min_pixels: 6 }
    }
}

/// The mean colour, each channel in `[0, 1]`, of the person in `bbox`: the torso window
/// of the box, pixels whose depth lies within `params`' window around `expected_depth`
/// (the optical-frame depth of the person's axis, from their placement). Without an
/// expected depth the nearest fifth of the window's depths stands for it. `None` when
/// the box does not fit the image, `rgb` is not `depth`'s size, or too few pixels are the
/// person's (an occluded or far person).
pub fn person_colour(
    rgb: &[[u8; 3]],
    depth: &DepthImage,
    bbox: &BBox,
    expected_depth: Option<Real>,
    params: &ColourParams,
) -> Option<[f32; 3]> {
    let (w, h) = (depth.width(), depth.height());
    if rgb.len() != w as usize * h as usize || !bbox.fits(w, h) {
        return None;
    }
    let (bw, bh) = (bbox.u1 - bbox.u0, bbox.v1 - bbox.v0);
    let u0 = (bbox.u0 + params.side_margin * bw).floor() as u32;
    let u1 = ((bbox.u1 - params.side_margin * bw).ceil() as u32).max(u0 + 1).min(w);
    let v0 = (bbox.v0 + params.top_margin * bh).floor() as u32;
    let v1 = ((bbox.v1 - params.bottom_margin * bh).ceil() as u32).max(v0 + 1).min(h);
    let window: Vec<(u32, u32, Real)> = (v0..v1)
        .flat_map(|v| (u0..u1).map(move |u| (u, v)))
        .filter_map(|(u, v)| Some((u, v, depth.depth_at(u, v)?)))
        .collect();
    let centre = match expected_depth {
        Some(d) if d.is_finite() => d,
        _ => {
            let mut ds: Vec<Real> = window.iter().map(|w| w.2).collect();
            ds.sort_by(Real::total_cmp);
            // The front surface is the nearest thing in a box; the axis lies behind it.
            *ds.get(ds.len() / 5)? + 0.25
        }
    };
    let own: Vec<[u8; 3]> = window
        .iter()
        .filter(|&&(_, _, d)| d >= centre - params.nearer && d <= centre + params.farther)
        .map(|&(u, v, _)| rgb[v as usize * w as usize + u as usize])
        .collect();
    (own.len() >= params.min_pixels.max(1)).then(|| mean_colour(&own))
}

/// What a person is seen to carry in one place ([`Look::overhead`], [`Look::beside`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Carried {
    /// Mean colour of the thing's pixels, channels in `[0, 1]`.
    pub colour: [f32; 3],
    /// How much of the place it fills, in `[0, 1]` (about 1 for an open umbrella over the
    /// head, or a suitcase's width beside the legs).
    pub fill: f32,
}

/// What the frame shows of one person: their clothing colour ([`person_colour`]) and
/// anything they carry overhead or beside them (`None` where nothing is seen there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// The torso's colour, channels in `[0, 1]`.
    pub clothing: [f32; 3],
    /// Something held above the head: an open umbrella.
    pub overhead: Option<Carried>,
    /// Something low at their side: a suitcase or a bag on the floor.
    pub beside: Option<Carried>,
}

impl Look {
    /// A look with the clothing colour alone (nothing carried), as a caller that reads
    /// colours only gives it.
    pub fn clothing(colour: [f32; 3]) -> Self {
        Self { clothing: colour, overhead: None, beside: None }
    }
}

/// Where [`person_look`] looks for carried things, in metres around the person's
/// position. Each pixel is lifted back to the world by its depth, so the floor (at
/// height zero), the background and the person's own body (within [`BODY_RADIUS`] of
/// their axis) are told apart by where they are, not by their colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarriedParams {
    /// Farthest an overhead thing reaches from the body's axis (default `0.6`).
    pub overhead_radius: Real,
    /// Heights of the overhead window (default `1.75` to `2.4`): above the head.
    pub overhead_rows: (Real, Real),
    /// Distances from the body's axis where a thing beside them stands (default `0.27`
    /// to `0.75`): clear of the body, within arm's reach.
    pub beside_reach: (Real, Real),
    /// Heights of the low window (default `0.08` to `0.6`): a suitcase's, below the
    /// torso, above the floor.
    pub beside_rows: (Real, Real),
    /// The band above it where a neighbour's body, unlike a suitcase, also shows
    /// (default `0.65` to `1.4`), and how far from the axis such a body is looked for
    /// (default `1.1`).
    pub body_band: (Real, Real),
    /// See `body_band`.
    pub body_reach: Real,
    /// Width of a carried thing beside the body (default `0.36`): the fill's unit.
    pub beside_width: Real,
    /// Fill below which nothing is taken to be there (default `0.08`).
    pub min_fill: f32,
}

impl Default for CarriedParams {
    fn default() -> Self {
        Self {
            overhead_radius: 0.6,
            overhead_rows: (1.75, 2.4),
            beside_reach: (0.27, 0.75),
            beside_rows: (0.08, 0.6),
            body_band: (0.65, 1.4),
            body_reach: 1.1,
            beside_width: 0.36,
            min_fill: 0.08,
        }
    }
}

/// The view of one person that [`person_look`] reads: the colour and depth images, the
/// camera on the robot, and where the person stands.
#[derive(Debug, Clone, Copy)]
pub struct PersonView<'a> {
    /// Row-major colour image, the depth image's size.
    pub rgb: &'a [[u8; 3]],
    /// The depth image.
    pub depth: &'a DepthImage,
    /// The camera.
    pub camera: &'a Camera,
    /// The robot carrying it.
    pub robot: &'a Pose2,
    /// The person's ground position.
    pub position: Point2,
}

/// What `view` shows of the person in `bbox` (their box; `None`: the box their body
/// projects to, [`body_box`]): the clothing colour by [`person_colour`] at the depth of
/// their position, and what they carry overhead and beside them. `None` when the
/// clothing cannot be read (out of view, hidden).
pub fn person_look(
    view: &PersonView<'_>,
    bbox: Option<BBox>,
    colour: &ColourParams,
    carried: &CarriedParams,
) -> Option<Look> {
    let (bbox, axis_depth) = located(view, bbox)?;
    let clothing = person_colour(view.rgb, view.depth, &bbox, Some(axis_depth), colour)?;
    let px_per_m = view.camera.intrinsics().fx / axis_depth.max(0.3);
    Some(Look {
        clothing,
        overhead: overhead(view, &bbox, px_per_m, carried),
        beside: beside(view, &bbox, (axis_depth, px_per_m), carried),
    })
}

/// The clothing colour alone of the person in `view`, as [`person_look`] reads it,
/// without looking for carried things.
pub fn person_clothing(view: &PersonView<'_>, bbox: Option<BBox>, colour: &ColourParams) -> Option<[f32; 3]> {
    let (bbox, axis_depth) = located(view, bbox)?;
    person_colour(view.rgb, view.depth, &bbox, Some(axis_depth), colour)
}

/// The person's box (`bbox`, or the one their body projects to) and the optical depth
/// of their axis at 1 m; `None` when either is not in view.
fn located(view: &PersonView<'_>, bbox: Option<BBox>) -> Option<(BBox, Real)> {
    match bbox {
        Some(b) => {
            let axis = Point3::new(view.position.x, view.position.y, 1.0);
            Some((b, view.camera.project_world_point(view.robot, &axis)?.depth))
        }
        None => body_box(view.camera, view.robot, view.position),
    }
}

/// The image rows `[v0, v1)` between heights `low` and `high` above the ground at
/// `position`, clipped to the image; `None` when either is behind the camera.
fn rows(view: &PersonView<'_>, (low, high): (Real, Real)) -> Option<(u32, u32)> {
    let h = view.depth.height();
    let at = |z: Real| view.camera.project_world_point(view.robot, &Point3::new(view.position.x, view.position.y, z));
    let (top, bottom) = (at(high)?.v, at(low)?.v);
    let clip = |v: Real| v.round().clamp(0.0, Real::from(h)) as u32;
    Some((clip(top.min(bottom)), clip(top.max(bottom))))
}

/// The image columns within `reach` metres of the body box's sides, clipped.
fn columns(view: &PersonView<'_>, body: &BBox, reach: Real) -> std::ops::Range<u32> {
    let w = view.depth.width();
    ((body.u0 - reach).floor().max(0.0) as u32)..((body.u1 + reach).ceil().max(0.0) as u32).min(w)
}

/// A pixel lifted back to the world by its depth.
#[derive(Debug, Clone, Copy)]
struct Lifted {
    colour: [u8; 3],
    /// Distance from the person's axis on the ground plane, metres.
    r: Real,
    /// Height above the ground.
    z: Real,
    /// Optical-frame depth.
    depth: Real,
}

/// The pixel at `(u, v)` lifted; `None` where nothing was hit.
fn lifted(view: &PersonView<'_>, u: u32, v: u32) -> Option<Lifted> {
    let depth = view.depth.depth_at(u, v)?;
    let p = view.camera.unproject_to_world(view.robot, Real::from(u), Real::from(v), depth);
    let r = (p.x - view.position.x).hypot(p.y - view.position.y);
    Some(Lifted { colour: view.rgb[v as usize * view.depth.width() as usize + u as usize], r, z: p.z, depth })
}

fn mean_colour(pixels: &[[u8; 3]]) -> [f32; 3] {
    let mut sum = [0.0f64; 3];
    pixels.iter().for_each(|p| sum.iter_mut().zip(p).for_each(|(s, &c)| *s += f64::from(c)));
    sum.map(|s| (s / pixels.len().max(1) as f64 / 255.0) as f32)
}

/// Something held over the head: pixels that lie above the body's height within
/// `overhead_radius` of its axis, over the window's area.
fn overhead(view: &PersonView<'_>, body: &BBox, px_per_m: Real, p: &CarriedParams) -> Option<Carried> {
    let (v0, v1) = rows(view, p.overhead_rows)?;
    let cols = columns(view, body, (p.overhead_radius - BODY_RADIUS) * px_per_m);
    let area = (v1.saturating_sub(v0) * cols.len() as u32) as f32;
    let z = p.overhead_rows;
    let pixels: Vec<[u8; 3]> = (v0..v1)
        .flat_map(|v| cols.clone().map(move |u| (u, v)))
        .filter_map(|(u, v)| lifted(view, u, v))
        .filter(|l| l.r <= p.overhead_radius && l.z >= z.0 && l.z <= z.1)
        .map(|l| l.colour)
        .collect();
    let fill = pixels.len() as f32 / area.max(1.0);
    (fill >= p.min_fill).then(|| Carried { colour: mean_colour(&pixels), fill })
}

/// Something low at the person's side: columns with pixels within `beside_reach` of the
/// body's axis below the torso, but none in the body band up to `body_reach` (where a
/// neighbour's body would show too). Where the band shows the person's own body, only
/// what stands in front of them counts: a neighbour behind peeks out below a body whose
/// silhouette the camera's pitch narrows.
fn beside(
    view: &PersonView<'_>,
    body: &BBox,
    (axis_depth, px_per_m): (Real, Real),
    p: &CarriedParams,
) -> Option<Carried> {
    let (low0, low1) = rows(view, p.beside_rows)?;
    let (band0, band1) = rows(view, p.body_band)?;
    let (near, far) = p.beside_reach;
    let (z0, z1) = p.beside_rows;
    let (mut pixels, mut count) = (Vec::new(), 0usize);
    for u in columns(view, body, (far - BODY_RADIUS) * px_per_m) {
        let band: Vec<Lifted> = (band0..band1).filter_map(|v| lifted(view, u, v)).collect();
        if band.iter().any(|l| l.r >= near && l.r <= p.body_reach) {
            continue;
        }
        let own = band.iter().any(|l| l.r < near);
        let low: Vec<[u8; 3]> = (low0..low1)
            .filter_map(|v| lifted(view, u, v))
            .filter(|l| l.r >= near && l.r <= far && l.z >= z0 && l.z <= z1 && (!own || l.depth < axis_depth))
            .map(|l| l.colour)
            .collect();
        if low.len() >= 2 {
            count += 1;
            pixels.extend(low);
        }
    }
    let fill = (count as Real / (p.beside_width * px_per_m).max(1.0)).min(1.0) as f32;
    (fill >= p.min_fill).then(|| Carried { colour: mean_colour(&pixels), fill })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20 x 20 frame: a red person at 3 m in columns 5..15, a blue occluder at 1.5 m in
    /// columns 5..9, grey floor at 6 m elsewhere.
    fn frame() -> (Vec<[u8; 3]>, DepthImage) {
        let (mut rgb, mut raw) = (vec![[90, 90, 90]; 400], vec![6000u16; 400]);
        for v in 0..20 {
            for u in 5..15 {
                let (c, d) = if u < 9 { ([20, 30, 200], 1500) } else { ([200, 20, 20], 3000) };
                rgb[v * 20 + u] = c;
                raw[v * 20 + u] = d;
            }
        }
        (rgb, DepthImage::try_new(20, 20, raw, 0.001).unwrap())
    }

    #[test]
    fn reads_the_persons_own_pixels_only() {
        let (rgb, depth) = frame();
        let bbox = BBox { u0: 3.0, v0: 0.0, u1: 17.0, v1: 20.0 };
        let c = person_colour(&rgb, &depth, &bbox, Some(3.1), &ColourParams::default()).unwrap();
        assert!((c[0] - 200.0 / 255.0).abs() < 1e-6 && c[2] < 0.1, "{c:?}");
        // Without the expected depth, the nearest surface (the occluder) is what is read.
        let near = person_colour(&rgb, &depth, &bbox, None, &ColourParams::default()).unwrap();
        assert!(near[2] > 0.7, "{near:?}");
    }

    #[test]
    fn refuses_what_it_cannot_read() {
        let (rgb, depth) = frame();
        let p = ColourParams::default();
        let outside = BBox { u0: 10.0, v0: 0.0, u1: 25.0, v1: 20.0 };
        assert_eq!(person_colour(&rgb, &depth, &outside, Some(3.0), &p), None);
        let bbox = BBox { u0: 3.0, v0: 0.0, u1: 17.0, v1: 20.0 };
        assert_eq!(person_colour(&rgb, &depth, &bbox, Some(10.0), &p), None, "nobody at 10 m");
        assert_eq!(person_colour(&rgb[1..], &depth, &bbox, Some(3.0), &p), None, "size mismatch");
    }

    #[test]
    fn reads_what_people_carry_overhead_and_beside() {
        use crate::camera::{Intrinsics, Mount};
        use crate::render::{RenderScene, render_rgbd};
        let k = Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 159.5, cy: 119.5 };
        let camera = Camera::try_new(k, Mount { z: 1.3, pitch: 0.05, ..Mount::default() }).unwrap();
        let robot = Pose2::new(0.0, 0.0, 0.0);
        let body = |x: Real, y: Real, color| Cylinder {
            center: Point2::new(x, y),
            radius: BODY_RADIUS,
            base: 0.0,
            height: BODY_HEIGHT,
            color,
        };
        let (umbrella, suitcase) = ([230, 210, 40], [40, 60, 200]);
        let cylinders = vec![
            body(4.0, 1.2, [200, 30, 30]),
            Cylinder { center: Point2::new(4.0, 1.2), radius: 0.45, base: 1.9, height: 0.22, color: umbrella },
            body(4.0, -0.2, [30, 160, 60]),
            Cylinder { center: Point2::new(4.0, -0.62), radius: 0.18, base: 0.0, height: 0.5, color: suitcase },
            body(5.0, -1.6, [240, 240, 235]),
        ];
        let world = RenderScene {
            cylinders,
            walls: Vec::new(),
            floor_color: [150, 140, 125],
            sky_color: [200, 210, 225],
            max_range: 20.0,
        };
        let frame = render_rgbd(&world, &camera, &robot, 0.001).unwrap();
        let look = |x, y| {
            let view = PersonView {
                rgb: &frame.rgb,
                depth: &frame.depth,
                camera: &camera,
                robot: &robot,
                position: Point2::new(x, y),
            };
            person_look(&view, None, &ColourParams::default(), &CarriedParams::default()).unwrap()
        };
        let hue = |c: [f32; 3], rgb: [u8; 3]| {
            let argmax = |v: [f32; 3]| (0..3).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
            argmax(c) == argmax(rgb.map(f32::from))
        };
        let holder = look(4.0, 1.2);
        let over = holder.overhead.expect("the umbrella is seen");
        assert!(over.fill > 0.3 && hue(over.colour, umbrella) && over.colour[2] < 0.3, "{over:?}");
        assert!(holder.beside.is_none() && hue(holder.clothing, [200, 30, 30]));
        let with_case = look(4.0, -0.2);
        let beside = with_case.beside.expect("the suitcase is seen");
        assert!(beside.fill > 0.5 && hue(beside.colour, suitcase), "{beside:?}");
        assert!(with_case.overhead.is_none() && hue(with_case.clothing, [30, 160, 60]));
        let empty = look(5.0, -1.6);
        assert_eq!((empty.overhead, empty.beside), (None, None), "the floor and the background are not carried");
    }
}
