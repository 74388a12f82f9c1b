//! Cameras: perspective (look-at, vertical field of view) and orthographic.

use glam::Vec3;

/// A ray with pbrt-style differentials: how origin and direction change per pixel step in x
/// and y (used to derive texture filter footprints).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct DiffRay {
    /// Origin.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Origin change per pixel in x.
    pub dodx: Vec3,
    /// Origin change per pixel in y.
    pub dody: Vec3,
    /// Direction change per pixel in x.
    pub dddx: Vec3,
    /// Direction change per pixel in y.
    pub dddy: Vec3,
}

/// The projection.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum Projection {
    /// Rays from the eye; `tan_half` is tan(fov/2).
    Perspective {
        /// tan of half the vertical field of view.
        tan_half: f32,
    },
    /// Parallel rays; `half_height` is half the view height in scene units.
    Orthographic {
        /// Half the view height.
        half_height: f32,
    },
}

/// A camera for an image of `width × height` pixels; pixel (0, 0) is the top left.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Camera {
    /// The eye.
    pub position: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit vector to the image's right.
    pub right: Vec3,
    /// Unit vector to the image's top.
    pub up: Vec3,
    /// The projection.
    pub projection: Projection,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    fn frame(position: Vec3, look_at: Vec3, up: Vec3) -> (Vec3, Vec3, Vec3) {
        let forward = (look_at - position).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        (forward, right, up)
    }

    /// A perspective camera with vertical field of view `fov_deg`.
    pub fn perspective(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Camera {
        let (forward, right, up) = Camera::frame(position, look_at, up);
        Camera {
            position,
            forward,
            right,
            up,
            projection: Projection::Perspective {
                tan_half: (fov_deg.to_radians() * 0.5).tan(),
            },
            width,
            height,
        }
    }

    /// An orthographic camera whose view is `view_height` scene units tall.
    pub fn orthographic(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        view_height: f32,
        width: u32,
        height: u32,
    ) -> Camera {
        let (forward, right, up) = Camera::frame(position, look_at, up);
        Camera {
            position,
            forward,
            right,
            up,
            projection: Projection::Orthographic {
                half_height: view_height * 0.5,
            },
            width,
            height,
        }
    }

    /// The same camera for an image of another size (the vertical extent is kept).
    pub fn with_size(mut self, width: u32, height: u32) -> Camera {
        self.width = width;
        self.height = height;
        self
    }

    /// Screen coordinates in [-1, 1]² scaled to the view: x to the right, y up.
    fn screen(&self, x: f32, y: f32) -> (f32, f32) {
        let (w, h) = (self.width as f32, self.height as f32);
        let aspect = w / h;
        ((2.0 * x / w - 1.0) * aspect, 1.0 - 2.0 * y / h)
    }

    /// The ray through image position `(x, y)` in pixels (continuous: pixel `(i, j)` covers
    /// `[i, i+1) × [j, j+1)`).
    pub fn ray(&self, x: f32, y: f32) -> DiffRay {
        let at = |x: f32, y: f32| -> (Vec3, Vec3) {
            let (sx, sy) = self.screen(x, y);
            match self.projection {
                Projection::Perspective { tan_half } => {
                    let d = self.forward + self.right * (sx * tan_half) + self.up * (sy * tan_half);
                    (self.position, d.normalize())
                }
                Projection::Orthographic { half_height } => (
                    self.position + self.right * (sx * half_height) + self.up * (sy * half_height),
                    self.forward,
                ),
            }
        };
        let (o, d) = at(x, y);
        let (ox, dx) = at(x + 1.0, y);
        let (oy, dy) = at(x, y + 1.0);
        DiffRay {
            origin: o,
            dir: d,
            dodx: ox - o,
            dody: oy - o,
            dddx: dx - d,
            dddy: dy - d,
        }
    }

    /// The world-space area one pixel covers on a plane facing an orthographic camera.
    pub fn pixel_area(&self) -> Option<f32> {
        match self.projection {
            Projection::Orthographic { half_height } => {
                let side = 2.0 * half_height / self.height as f32;
                Some(side * side)
            }
            Projection::Perspective { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_forward_and_right_is_right() {
        let c = Camera::perspective(Vec3::ZERO, Vec3::Z, Vec3::Y, 90.0, 100, 100);
        let r = c.ray(50.0, 50.0);
        assert!((r.dir - Vec3::Z).length() < 1e-6);
        // Looking down +z with +y up, the right of the image is -x (right-handed).
        assert!(c.ray(100.0, 50.0).dir.x < -0.5);
        assert!(c.ray(50.0, 0.0).dir.y > 0.5);
    }
}
