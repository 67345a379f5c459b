//! Placing a detected person on the ground plane from a bounding box and a depth image
//! (the paper's section "Hypothesis Generation": detections are projected onto the
//! top-down plane using depth and camera intrinsics).
//!
//! ## The depth statistic
//!
//! A person's box holds three kinds of pixels: the person, holes (value 0, no
//! reading) and whatever is visible beside or through the silhouette, which is
//! almost always *behind* the person. The estimate therefore
//!
//! 1. samples only a torso window of the box (the central [`PlacementParams::torso_cols`]
//!    of its width, rows [`PlacementParams::torso_rows`] of its height), where the
//!    person fills most pixels and the floor is not visible;
//! 2. drops holes;
//! 3. sorts the remaining depths and splits them into clusters wherever two
//!    consecutive depths differ by more than [`PlacementParams::cluster_gap`];
//! 4. takes the **nearest** cluster that holds at least
//!    [`PlacementParams::min_cluster_fraction`] of the valid samples: nearest, because
//!    background is behind the silhouette; a minimum share, so that a few flying
//!    pixels in front of the person do not win;
//! 5. back-projects every pixel of that cluster and takes the per-axis median of the
//!    ground-plane coordinates (robust to a tilted or rolled camera, for which a
//!    single depth does not map to a single row), then moves the point
//!    [`PlacementParams::body_radius`] further along the horizontal viewing ray,
//!    because the camera sees the front of the body, not its centre.
//!
//! A person partly hidden by someone standing in front of them, inside their torso
//! window, is a known limit: the nearer person can win step 4.

use crate::camera::Camera;
use crate::error::{GeometryError, Result};
use crate::math::{DEFAULT_EPSILON, Point2, Point3, Real};
use crate::pose::{PersonId, Pose2};

/// A depth image: `depth_m = value * scale`, 0 means no reading.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    width: u32,
    height: u32,
    data: Vec<u16>,
    scale: Real,
}

impl DepthImage {
    /// Wraps row-major raw values; fails when the buffer does not match the size or the
    /// scale is not a positive finite number.
    pub fn try_new(width: u32, height: u32, data: Vec<u16>, scale: Real) -> Result<Self> {
        let expected = width as usize * height as usize;
        if data.len() != expected {
            return Err(GeometryError::DepthBufferSize { expected, found: data.len() });
        }
        if !(scale.is_finite() && scale > 0.0) {
            return Err(GeometryError::InvalidDepthScale(scale));
        }
        Ok(Self { width, height, data, scale })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Metres per raw unit.
    pub fn scale(&self) -> Real {
        self.scale
    }

    /// Raw row-major values.
    pub fn raw(&self) -> &[u16] {
        &self.data
    }

    /// The depth in metres at a pixel, `None` for a hole or outside the image.
    pub fn depth_at(&self, u: u32, v: u32) -> Option<Real> {
        if u >= self.width || v >= self.height {
            return None;
        }
        match self.data[v as usize * self.width as usize + u as usize] {
            0 => None,
            raw => Some(Real::from(raw) * self.scale),
        }
    }
}

/// A bounding box in pixel coordinates: it covers the pixels with `u0 <= u < u1` and
/// `v0 <= v < v1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BBox {
    /// Left edge.
    pub u0: Real,
    /// Top edge.
    pub v0: Real,
    /// Right edge (exclusive).
    pub u1: Real,
    /// Bottom edge (exclusive).
    pub v1: Real,
}

impl BBox {
    /// A box from `[u0, v0, u1, v1]`.
    pub fn from_array([u0, v0, u1, v1]: [Real; 4]) -> Self {
        Self { u0, v0, u1, v1 }
    }

    /// True when the box is finite, non-empty and inside a `width` x `height` image.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        let finite = [self.u0, self.v0, self.u1, self.v1].iter().all(|c| c.is_finite());
        finite
            && self.u0 >= 0.0
            && self.v0 >= 0.0
            && self.u1 <= Real::from(width)
            && self.v1 <= Real::from(height)
            && self.u1 > self.u0
            && self.v1 > self.v0
    }
}

/// Settings of [`place_person`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacementParams {
    /// Rows of the box sampled, as fractions of its height from the top
    /// (default: `(0.2, 0.6)`, chest to hips: below the head, above the floor).
    pub torso_rows: (Real, Real),
    /// Central fraction of the box width sampled (default: `0.6`).
    pub torso_cols: Real,
    /// Depth gap in metres that separates two clusters (default: `0.25`).
    pub cluster_gap: Real,
    /// Smallest share of the valid samples a cluster needs to be taken (default: `0.2`).
    pub min_cluster_fraction: Real,
    /// Fewest valid samples for an estimate (default: `12`).
    pub min_valid_pixels: usize,
    /// Distance from the visible body surface to the body centre (default: `0.15` m).
    pub body_radius: Real,
}

impl Default for PlacementParams {
    fn default() -> Self {
        Self {
            torso_rows: (0.2, 0.6),
            torso_cols: 0.6,
            cluster_gap: 0.25,
            min_cluster_fraction: 0.2,
            min_valid_pixels: 12,
            body_radius: 0.15,
        }
    }
}

/// Where a person was placed and how much evidence there was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Ground-plane position in the world frame.
    pub position: Point2,
    /// Median optical-frame depth of the chosen cluster, metres.
    pub depth: Real,
    /// Valid (non-hole) samples in the torso window.
    pub valid_pixels: usize,
    /// Samples in the chosen cluster.
    pub cluster_pixels: usize,
}

/// Places person `id` on the ground plane from their box in `depth`, seen by `camera`
/// on a robot at `robot`. See the module docs for the statistic.
///
/// # Errors
/// [`GeometryError::BBoxOutsideImage`] when the box does not fit the depth image,
/// [`GeometryError::DepthSizeMismatch`] when the depth image and camera disagree on the
/// size, [`GeometryError::NoDepth`] when too few usable readings remain.
pub fn place_person(
    id: PersonId,
    bbox: &BBox,
    depth: &DepthImage,
    camera: &Camera,
    robot: &Pose2,
    params: &PlacementParams,
) -> Result<Placement> {
    let k = camera.intrinsics();
    if (k.width, k.height) != (depth.width, depth.height) {
        return Err(GeometryError::DepthSizeMismatch {
            camera: (k.width, k.height),
            depth: (depth.width, depth.height),
        });
    }
    if !bbox.fits(depth.width, depth.height) {
        return Err(GeometryError::BBoxOutsideImage { person: id, bbox: *bbox });
    }
    let w = bbox.u1 - bbox.u0;
    let h = bbox.v1 - bbox.v0;
    let margin = (1.0 - params.torso_cols.clamp(0.0, 1.0)) / 2.0;
    // Pixel indices whose centres fall inside the window; clamp so that a very thin box
    // still samples its middle column or row.
    let span = |lo: Real, hi: Real, limit: u32| {
        let a = (lo - 0.5).ceil().max(0.0) as u32;
        let b = ((hi - 0.5).floor().max(0.0) as u32).min(limit - 1);
        if a > b { (b, b) } else { (a, b) }
    };
    let (ua, ub) = span(bbox.u0 + margin * w, bbox.u1 - margin * w, depth.width);
    let (va, vb) = span(bbox.v0 + params.torso_rows.0 * h, bbox.v0 + params.torso_rows.1 * h, depth.height);

    let mut samples: Vec<(Real, u32, u32)> = Vec::new();
    for v in va..=vb {
        for u in ua..=ub {
            if let Some(d) = depth.depth_at(u, v) {
                samples.push((d, u, v));
            }
        }
    }
    let valid = samples.len();
    if valid < params.min_valid_pixels.max(1) {
        return Err(GeometryError::NoDepth { person: id, valid, needed: params.min_valid_pixels });
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let min_size = ((params.min_cluster_fraction * valid as Real).ceil() as usize).max(1);
    let mut start = 0;
    let mut chosen = None;
    for i in 1..=valid {
        if i == valid || samples[i].0 - samples[i - 1].0 > params.cluster_gap {
            if i - start >= min_size {
                chosen = Some(start..i);
                break;
            }
            start = i;
        }
    }
    let Some(cluster) = chosen else {
        return Err(GeometryError::NoDepth { person: id, valid, needed: params.min_valid_pixels });
    };
    let cluster = &samples[cluster];
    let mut xs = Vec::with_capacity(cluster.len());
    let mut ys = Vec::with_capacity(cluster.len());
    for &(d, u, v) in cluster {
        let p = camera.unproject_to_world(robot, Real::from(u), Real::from(v), d);
        xs.push(p.x);
        ys.push(p.y);
    }
    let surface = Point2::new(median(&mut xs), median(&mut ys));
    let cam = camera.world_from_optical(robot) * Point3::origin();
    let ray = surface - Point2::new(cam.x, cam.y);
    let position = if ray.norm() > DEFAULT_EPSILON { surface + ray.normalize() * params.body_radius } else { surface };
    let depth_m = cluster[cluster.len() / 2].0;
    Ok(Placement { position, depth: depth_m, valid_pixels: valid, cluster_pixels: cluster.len() })
}

fn median(values: &mut [Real]) -> Real {
    values.sort_by(|a, b| a.total_cmp(b));
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}
