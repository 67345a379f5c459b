//! A person's clothing colour from an RGB-D frame: the offline appearance cue of the
//! ranker (issue 15; the paper's section "Hypothesis Ranking" lets the image tower see
//! each hypothesis, and this is the cue that works without SigLIP2 weights).
//!
//! The colour is the mean of the box's torso pixels whose depth is the person's own, so
//! that the floor, the background and a nearer person who occludes part of the box do
//! not leak into it.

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
    let body = Cylinder { center: position, radius: BODY_RADIUS, height: BODY_HEIGHT, color: [0; 3] };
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
    let (mut sum, mut n) = ([0.0f64; 3], 0usize);
    for &(u, v, d) in &window {
        if d >= centre - params.nearer && d <= centre + params.farther {
            let px = rgb[v as usize * w as usize + u as usize];
            sum.iter_mut().zip(px).for_each(|(s, c)| *s += f64::from(c));
            n += 1;
        }
    }
    (n >= params.min_pixels.max(1)).then(|| sum.map(|s| (s / n as f64 / 255.0) as f32))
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
}
