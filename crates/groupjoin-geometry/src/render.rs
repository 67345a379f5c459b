//! A small ray caster that renders RGB-D views of people (upright cylinders) and walls
//! over the ground plane. It exists so that the depth-based placement can be tested
//! against known truth and so that simulated scenes can carry real RGB-D images; it is
//! not a photo-realistic renderer.
//!
//! Depth is written the way an RGB-D sensor writes it: the optical-frame z of the first
//! surface hit, quantised to the depth scale, 0 where nothing is hit within
//! [`RenderScene::max_range`].

use crate::camera::Camera;
use crate::depth::{BBox, DepthImage};
use crate::error::Result;
use crate::math::{Point2, Point3, Real, Vector3};
use crate::pose::Pose2;

/// An upright cylinder: a person's body standing on the ground, a pillar, or, lifted
/// off the ground by `base`, something a person holds up (an open umbrella's canopy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// Axis position on the ground plane.
    pub center: Point2,
    /// Radius in metres.
    pub radius: Real,
    /// Height of its bottom above the ground, metres (`0` for what stands on the floor).
    pub base: Real,
    /// Height in metres, from `base` up.
    pub height: Real,
    /// Colour in the RGB image.
    pub color: [u8; 3],
}

/// A vertical wall from `a` to `b`, from the floor up to `height`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// One end on the ground plane.
    pub a: Point2,
    /// The other end.
    pub b: Point2,
    /// Height in metres.
    pub height: Real,
    /// Colour in the RGB image.
    pub color: [u8; 3],
}

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderScene {
    /// People.
    pub cylinders: Vec<Cylinder>,
    /// Walls and other vertical planes.
    pub walls: Vec<Wall>,
    /// Colour of the floor.
    pub floor_color: [u8; 3],
    /// Colour where nothing is hit.
    pub sky_color: [u8; 3],
    /// Farthest range the sensor reads, metres (default-like value: 8).
    pub max_range: Real,
}

/// An RGB image as row-major `[r, g, b]` triples, with the depth image of the same view.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdFrame {
    /// Row-major RGB pixels, `width * height` of them.
    pub rgb: Vec<[u8; 3]>,
    /// The depth image.
    pub depth: DepthImage,
}

/// Renders the scene from `camera` on a robot at `robot`, writing depth at `depth_scale`
/// metres per unit.
pub fn render_rgbd(scene: &RenderScene, camera: &Camera, robot: &Pose2, depth_scale: Real) -> Result<RgbdFrame> {
    let k = *camera.intrinsics();
    let axis = camera.world_optical_axis(robot);
    let (w, h) = (k.width as usize, k.height as usize);
    let mut rgb = vec![scene.sky_color; w * h];
    let mut raw = vec![0u16; w * h];
    for v in 0..h {
        for u in 0..w {
            let (o, d) = camera.world_ray(robot, u as Real, v as Real);
            let mut best: Option<(Real, [u8; 3])> = None;
            let mut consider = |t: Real, color: [u8; 3]| {
                if t > 1e-6 && best.is_none_or(|(bt, _)| t < bt) {
                    best = Some((t, color));
                }
            };
            if d.z < 0.0 {
                consider(-o.z / d.z, scene.floor_color);
            }
            for c in &scene.cylinders {
                if let Some(t) = hit_cylinder(&o, &d, c) {
                    consider(t, c.color);
                }
            }
            for wall in &scene.walls {
                if let Some(t) = hit_wall(&o, &d, wall) {
                    consider(t, wall.color);
                }
            }
            if let Some((t, color)) = best.filter(|(t, _)| *t <= scene.max_range) {
                let i = v * w + u;
                rgb[i] = shade(color, t);
                let z = t * d.dot(&axis);
                raw[i] = (z / depth_scale).round().clamp(1.0, Real::from(u16::MAX)) as u16;
            }
        }
    }
    Ok(RgbdFrame { rgb, depth: DepthImage::try_new(k.width, k.height, raw, depth_scale)? })
}

/// The image box of a cylinder (its silhouette's extent, padded by `pad` pixels and
/// clipped to the image); `None` when it is not fully in front of the camera.
pub fn cylinder_bbox(camera: &Camera, robot: &Pose2, c: &Cylinder, pad: Real) -> Option<BBox> {
    let k = camera.intrinsics();
    let (mut u0, mut v0, mut u1, mut v1) = (Real::INFINITY, Real::INFINITY, Real::NEG_INFINITY, Real::NEG_INFINITY);
    for i in 0..32 {
        let a = i as Real / 32.0 * std::f64::consts::TAU;
        for z in [c.base, c.base + c.height] {
            let p = Point3::new(c.center.x + c.radius * a.cos(), c.center.y + c.radius * a.sin(), z);
            let px = camera.project_world_point(robot, &p)?;
            u0 = u0.min(px.u);
            v0 = v0.min(px.v);
            u1 = u1.max(px.u);
            v1 = v1.max(px.v);
        }
    }
    let bbox = BBox {
        u0: (u0 - pad).floor().max(0.0),
        v0: (v0 - pad).floor().max(0.0),
        u1: (u1 + pad).ceil().min(Real::from(k.width)),
        v1: (v1 + pad).ceil().min(Real::from(k.height)),
    };
    bbox.fits(k.width, k.height).then_some(bbox)
}

fn hit_cylinder(o: &Point3, d: &Vector3, c: &Cylinder) -> Option<Real> {
    let (ox, oy) = (o.x - c.center.x, o.y - c.center.y);
    let a = d.x * d.x + d.y * d.y;
    if a < 1e-12 {
        return None;
    }
    let b = 2.0 * (ox * d.x + oy * d.y);
    let cc = ox * ox + oy * oy - c.radius * c.radius;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / (2.0 * a);
    let z = o.z + t * d.z;
    let top = c.base + c.height;
    let side = (t > 0.0 && (c.base..=top).contains(&z)).then_some(t);
    if c.base <= 0.0 {
        // Standing on the floor: its top is only seen from above its height, which no
        // mounted camera is, and leaving the caps out keeps every earlier frame as it was.
        return side;
    }
    // Lifted: seen from below, its underside (and from above its top) is what a ray meets.
    let cap = |z_cap: Real| {
        let t = (z_cap - o.z) / d.z;
        let (x, y) = (ox + t * d.x, oy + t * d.y);
        (d.z.abs() > 1e-12 && t > 0.0 && x * x + y * y <= c.radius * c.radius).then_some(t)
    };
    [side, cap(c.base), cap(top)].into_iter().flatten().reduce(Real::min)
}

fn hit_wall(o: &Point3, d: &Vector3, w: &Wall) -> Option<Real> {
    let e = w.b - w.a;
    // Solve o.xy + t d.xy = a + s e.
    let det = d.x * (-e.y) - d.y * (-e.x);
    if det.abs() < 1e-12 {
        return None;
    }
    let (rx, ry) = (w.a.x - o.x, w.a.y - o.y);
    let t = (rx * (-e.y) - ry * (-e.x)) / det;
    let s = (d.x * ry - d.y * rx) / det;
    let z = o.z + t * d.z;
    (t > 0.0 && (0.0..=1.0).contains(&s) && (0.0..=w.height).contains(&z)).then_some(t)
}

/// Darkens with distance so that overlapping people stay distinguishable in the RGB.
fn shade(c: [u8; 3], t: Real) -> [u8; 3] {
    let f = (1.0 - 0.06 * t).clamp(0.45, 1.0);
    c.map(|x| (Real::from(x) * f).round() as u8)
}
