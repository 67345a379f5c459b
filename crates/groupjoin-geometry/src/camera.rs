//! A pinhole camera mounted on the robot base: world <-> pixel + depth (the paper's
//! section "Hypothesis Generation": "detections are projected onto the top-down 2D
//! plane using depth and camera intrinsics").
//!
//! Conventions (`scene-format.md`):
//! - the optical frame is OpenCV's: x right, y down, z forward; a depth image stores
//!   the z coordinate in that frame (not the range along the ray);
//! - pixel centres sit on integer coordinates, so `cx = 319.5` is the centre of a
//!   640-pixel-wide image;
//! - the [`Mount`] places the camera on the robot base (x forward, y left, z up). At
//!   zero angles the optical axis points along the base's +x and the image's "down"
//!   along -z. The angles rotate that neutral camera about the *base* axes, roll
//!   about x first, then pitch about y, then yaw about z (`R = Rz(yaw) Ry(pitch)
//!   Rx(roll)`), so a positive pitch tilts the camera down towards the floor;
//! - the robot base stands on the ground plane at the robot's [`Pose2`].

use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};

use crate::error::{GeometryError, Result};
use crate::math::{Isometry3, Point3, Real, Vector3};
use crate::pose::Pose2;

/// Pinhole intrinsics and image size.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: Real,
    /// Focal length along y, pixels.
    pub fy: Real,
    /// Principal point x, pixels.
    pub cx: Real,
    /// Principal point y, pixels.
    pub cy: Real,
}

/// The camera's 6-DoF placement on the robot base (metres and radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct Mount {
    /// Forward offset from the base origin.
    pub x: Real,
    /// Leftward offset.
    pub y: Real,
    /// Height above the ground.
    pub z: Real,
    /// Rotation about the base's x axis (the neutral optical axis).
    pub roll: Real,
    /// Rotation about the base's y axis; positive looks down.
    pub pitch: Real,
    /// Rotation about the base's z axis; positive looks left.
    pub yaw: Real,
}

/// A pixel position with the optical-frame depth of the point seen there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelDepth {
    /// Column coordinate (pixel centres at integers).
    pub u: Real,
    /// Row coordinate.
    pub v: Real,
    /// z in the optical frame, metres (> 0 in front of the camera).
    pub depth: Real,
}

/// A validated pinhole camera on a robot mount.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    intrinsics: Intrinsics,
    mount: Mount,
    base_from_optical: Isometry3,
}

impl Camera {
    /// Builds a camera, rejecting non-positive sizes or focal lengths and non-finite
    /// numbers.
    pub fn try_new(intrinsics: Intrinsics, mount: Mount) -> Result<Self> {
        let Intrinsics { width, height, fx, fy, cx, cy } = intrinsics;
        let bad = |field: &'static str, value: Real| GeometryError::InvalidCamera { field, value };
        if width == 0 {
            return Err(bad("width", 0.0));
        }
        if height == 0 {
            return Err(bad("height", 0.0));
        }
        for (field, value) in [("fx", fx), ("fy", fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value));
            }
        }
        for (field, value) in [
            ("cx", cx),
            ("cy", cy),
            ("mount.x", mount.x),
            ("mount.y", mount.y),
            ("mount.z", mount.z),
            ("mount.roll", mount.roll),
            ("mount.pitch", mount.pitch),
            ("mount.yaw", mount.yaw),
        ] {
            if !value.is_finite() {
                return Err(bad(field, value));
            }
        }
        // Columns are the optical axes (x right, y down, z forward) written in the base
        // frame of a camera at zero angles: right = -y, down = -z, forward = +x.
        let neutral = Rotation3::from_matrix_unchecked(Matrix3::new(
            0.0, 0.0, 1.0, //
            -1.0, 0.0, 0.0, //
            0.0, -1.0, 0.0,
        ));
        let mount_rot = Rotation3::from_euler_angles(mount.roll, mount.pitch, mount.yaw);
        let base_from_optical = Isometry3::from_parts(
            Translation3::new(mount.x, mount.y, mount.z),
            UnitQuaternion::from_rotation_matrix(&(mount_rot * neutral)),
        );
        Ok(Self { intrinsics, mount, base_from_optical })
    }

    /// The intrinsics.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The mount.
    pub fn mount(&self) -> &Mount {
        &self.mount
    }

    /// The transform from the optical frame to the robot base frame.
    pub fn base_from_optical(&self) -> &Isometry3 {
        &self.base_from_optical
    }

    /// The transform from the optical frame to the world, for a robot at `robot`.
    pub fn world_from_optical(&self, robot: &Pose2) -> Isometry3 {
        world_from_base(robot) * self.base_from_optical
    }

    /// Projects a point in the optical frame; `None` behind or on the camera plane.
    pub fn project_optical_point(&self, p: &Point3) -> Option<PixelDepth> {
        (p.z > 0.0).then(|| {
            let k = &self.intrinsics;
            PixelDepth { u: k.fx * p.x / p.z + k.cx, v: k.fy * p.y / p.z + k.cy, depth: p.z }
        })
    }

    /// Back-projects a pixel with its optical-frame depth into the optical frame.
    pub fn unproject_optical(&self, u: Real, v: Real, depth: Real) -> Point3 {
        let k = &self.intrinsics;
        Point3::new((u - k.cx) / k.fx * depth, (v - k.cy) / k.fy * depth, depth)
    }

    /// Projects a world point seen from a robot at `robot`.
    pub fn project_world_point(&self, robot: &Pose2, p: &Point3) -> Option<PixelDepth> {
        let optical = self.world_from_optical(robot).inverse_transform_point(p);
        self.project_optical_point(&optical)
    }

    /// Back-projects a pixel with depth into the world frame.
    pub fn unproject_to_world(&self, robot: &Pose2, u: Real, v: Real, depth: Real) -> Point3 {
        self.world_from_optical(robot) * self.unproject_optical(u, v, depth)
    }

    /// The world-frame ray through a pixel: the camera centre and a unit direction.
    pub fn world_ray(&self, robot: &Pose2, u: Real, v: Real) -> (Point3, Vector3) {
        let iso = self.world_from_optical(robot);
        let dir = iso.rotation * self.unproject_optical(u, v, 1.0).coords;
        (iso * Point3::origin(), dir.normalize())
    }

    /// The optical axis in the world frame (a unit vector); depth is measured along it.
    pub fn world_optical_axis(&self, robot: &Pose2) -> Vector3 {
        self.world_from_optical(robot).rotation * Vector3::z()
    }

    /// True when a pixel coordinate lies on the image (between the outer pixel edges).
    pub fn contains_pixel(&self, u: Real, v: Real) -> bool {
        let k = &self.intrinsics;
        u >= -0.5 && v >= -0.5 && u < Real::from(k.width) - 0.5 && v < Real::from(k.height) - 0.5
    }
}

/// The robot base on the ground plane as a 3-D transform.
pub fn world_from_base(robot: &Pose2) -> Isometry3 {
    Isometry3::from_parts(
        Translation3::new(robot.x, robot.y, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), robot.yaw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn vga() -> Intrinsics {
        Intrinsics { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }
    }

    #[test]
    fn neutral_camera_looks_along_base_x() {
        let cam = Camera::try_new(vga(), Mount { z: 1.2, ..Mount::default() }).unwrap();
        let robot = Pose2::identity();
        // A point straight ahead at camera height hits the principal point.
        let px = cam.project_world_point(&robot, &Point3::new(3.0, 0.0, 1.2)).unwrap();
        assert!((px.u - 319.5).abs() < 1e-9 && (px.v - 239.5).abs() < 1e-9);
        assert!((px.depth - 3.0).abs() < 1e-12);
        // Left of the robot (+y) is left in the image (smaller u); the floor is below.
        let left = cam.project_world_point(&robot, &Point3::new(3.0, 1.0, 1.2)).unwrap();
        assert!(left.u < 319.5);
        let floor = cam.project_world_point(&robot, &Point3::new(3.0, 0.0, 0.0)).unwrap();
        assert!(floor.v > 239.5);
        // Behind the camera is not projected.
        assert!(cam.project_world_point(&robot, &Point3::new(-1.0, 0.0, 1.2)).is_none());
    }

    #[test]
    fn positive_pitch_looks_down() {
        let cam = Camera::try_new(vga(), Mount { z: 1.2, pitch: 0.3, ..Mount::default() }).unwrap();
        let axis = cam.world_optical_axis(&Pose2::identity());
        assert!(axis.z < 0.0 && axis.x > 0.0);
    }

    #[test]
    fn world_pixel_world_round_trip_for_several_mounts() {
        let mounts = [
            Mount { x: 0.1, y: 0.0, z: 1.2, roll: 0.0, pitch: 0.0, yaw: 0.0 },
            Mount { x: 0.0, y: 0.0, z: 0.45, roll: 0.0, pitch: -0.1, yaw: 0.0 },
            Mount { x: 0.2, y: -0.1, z: 1.6, roll: 0.0, pitch: 0.35, yaw: 0.0 },
            Mount { x: -0.05, y: 0.15, z: 1.0, roll: 0.12, pitch: 0.2, yaw: 0.0 },
            Mount { x: 0.1, y: 0.05, z: 1.3, roll: -0.2, pitch: 0.15, yaw: 0.6 },
            Mount { x: 0.3, y: -0.2, z: 2.0, roll: 0.05, pitch: 0.6, yaw: -1.2 },
        ];
        let robots = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(2.5, -1.0, 2.3)];
        for mount in mounts {
            let cam = Camera::try_new(vga(), mount).unwrap();
            for robot in robots {
                // Points in front of this camera: along its optical axis, fanned out.
                let centre = cam.world_from_optical(&robot) * Point3::origin();
                let axis = cam.world_optical_axis(&robot);
                for (i, along) in [1.0, 2.5, 6.0].into_iter().enumerate() {
                    for off in [-0.3, 0.0, 0.4] {
                        let side = Vector3::new(-axis.y, axis.x, 0.0);
                        let p = centre + axis * along + side * off * (i as Real + 1.0) * 0.3 + Vector3::z() * off * 0.5;
                        let px = cam.project_world_point(&robot, &p).expect("in front");
                        let back = cam.unproject_to_world(&robot, px.u, px.v, px.depth);
                        assert!((back - p).norm() < 1e-4, "{mount:?} {robot:?}: {p} -> {back}");
                    }
                }
            }
        }
    }

    #[test]
    fn invalid_intrinsics_are_rejected() {
        let bad = Intrinsics { fx: 0.0, ..vga() };
        assert!(matches!(
            Camera::try_new(bad, Mount::default()),
            Err(GeometryError::InvalidCamera { field: "fx", .. })
        ));
        let bad = Mount { pitch: Real::NAN, ..Mount::default() };
        assert!(matches!(Camera::try_new(vga(), bad), Err(GeometryError::InvalidCamera { field: "mount.pitch", .. })));
    }
}
