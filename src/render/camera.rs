//! The pinhole camera.

use glam::DVec3;

use crate::scene::Camera;

/// Primary-ray generator of a camera.
#[derive(Clone, Copy, Debug)]
pub struct PinholeCamera {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    aspect: f64,
    width: u32,
    height: u32,
}

impl PinholeCamera {
    /// The camera of a scene description (validated by the loader: look_at != eye, up
    /// not parallel to the view direction).
    pub fn new(c: &Camera) -> Self {
        let forward = (c.look_at - c.eye).normalize();
        let right = forward.cross(c.up).normalize();
        let up = right.cross(forward);
        PinholeCamera {
            eye: c.eye,
            forward,
            right,
            up,
            tan_half: (0.5 * c.fov_deg.to_radians()).tan(),
            aspect: c.width as f64 / c.height as f64,
            width: c.width,
            height: c.height,
        }
    }

    /// Eye position.
    pub fn eye(&self) -> DVec3 {
        self.eye
    }

    /// Unit direction through image point (px + jx, py + jy), pixel (0, 0) at the top left,
    /// jx, jy in [0, 1) within the pixel.
    pub fn direction(&self, px: f64, py: f64) -> DVec3 {
        let u = (2.0 * px / self.width as f64 - 1.0) * self.aspect * self.tan_half;
        let v = (1.0 - 2.0 * py / self.height as f64) * self.tan_half;
        (self.forward + u * self.right + v * self.up).normalize()
    }
}
