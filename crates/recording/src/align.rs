//! Colour aligned to depth with a recording's intrinsics and extrinsics, as librealsense's
//! `rs2::align` to the depth stream does:
//!
//! 1. each depth pixel (x, y) with a depth z ≠ 0 is deprojected at its top-left corner
//!    (x − ½, y − ½), at depth z, in the depth camera (`rs2_deproject_pixel_to_point`); when the
//!    colour image is smaller than the depth image both ways, also at its bottom-right corner
//!    (x + ½, y + ½);
//! 2. the points are moved into the colour camera by the depth → colour extrinsics
//!    (p' = R p + t, R stored column-major) and projected into the colour image
//!    (`rs2_project_point_to_pixel`);
//! 3. a corner at colour coordinates (u, v) falls in pixel ((int)(u + ½), (int)(v + ½)),
//!    truncated ([`Rounding::Truncate`]); the depth pixel takes the colour of the last pixel, in
//!    row order, of the rectangle between its corners' pixels clipped to the colour image — its
//!    bottom-right one (librealsense copies each pixel of the rectangle in turn, skipping those
//!    outside the image; the last copy stays) — or, without a bottom-right corner, the top-left
//!    corner's pixel.
//!
//! Depth pixels without depth, or whose rectangle lies outside the colour image, stay black
//! (0, 0, 0), as in librealsense's output. Arithmetic is single precision in librealsense's order
//! of operations (R p + t summed right to left), and the extrinsics are composed as its
//! extrinsics graph composes them ([`crate::color::depth_to_color`]): the result is
//! librealsense's pixel for pixel — every depth pixel of the three frames of
//! `fixtures/recordings/uois_lab_tabletop_color_3frames.{bag,db3}` against `rs.align` of
//! pyrealsense2 2.59.1 (`crates/recording/tests/color.rs`). librealsense 2.56.5 on x86 rounds the
//! corners to nearest instead ([`Rounding::NearestEven`]; equal to its output too, pixel for
//! pixel), which picks a pixel one column and/or row further right/down for about two thirds of
//! the depth pixels of those frames.
//!
//! The rule is librealsense's, bias included: with a smaller colour image the bottom-right
//! corner's pixel lies up to one colour pixel right of and below the one nearest to the depth
//! pixel's centre. At a D4xx's resolutions that is ~1–3 mrad, below the colour cue's scale; it
//! is kept so that the colour equals librealsense's.
//!
//! Distortion: a depth stream's `Inverse Brown Conrady` coefficients are undone when
//! deprojecting, and a colour stream's `Modified Brown Conrady` or `Brown Conrady` ones applied
//! when projecting, with librealsense's formulas; an `Inverse Brown Conrady` colour stream is
//! projected without distortion. D4xx depth and colour streams are rectified (zero
//! coefficients), where the model makes no difference; only zero coefficients were checked
//! against librealsense. Other models with non-zero coefficients (F-Theta, Kannala-Brandt) are
//! refused.

/// A distortion model as librealsense names it, with its five coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distortion {
    /// Rectilinear (or coefficients that are all zero).
    None,
    /// `Modified Brown Conrady`: tangential distortion applied to radially distorted points.
    ModifiedBrownConrady([f32; 5]),
    /// `Inverse Brown Conrady`: the coefficients undistort (a stream that can be deprojected,
    /// not projected into).
    InverseBrownConrady([f32; 5]),
    /// `Brown Conrady` (OpenCV's `plumb_bob`).
    BrownConrady([f32; 5]),
}

impl Distortion {
    /// The model named `name` (as librealsense or ROS write it) with `coeffs` (up to five;
    /// missing ones are 0). All-zero coefficients are [`Distortion::None`] whatever the name.
    pub fn parse(name: &str, coeffs: &[f64]) -> Result<Distortion, String> {
        let mut c = [0f32; 5];
        for (i, v) in coeffs.iter().take(5).enumerate() {
            c[i] = *v as f32;
        }
        if coeffs.len() > 5 && coeffs[5..].iter().any(|&v| v != 0.0) {
            return Err(format!(
                "distortion `{name}` has {} coefficients; expected at most 5 non-zero",
                coeffs.len()
            ));
        }
        if c.iter().all(|&v| v == 0.0) {
            return Ok(Distortion::None);
        }
        let key: String = name
            .chars()
            .filter(|ch| ch.is_ascii_alphanumeric())
            .collect::<String>()
            .to_ascii_lowercase();
        match key.as_str() {
            "modifiedbrownconrady" => Ok(Distortion::ModifiedBrownConrady(c)),
            "inversebrownconrady" => Ok(Distortion::InverseBrownConrady(c)),
            "brownconrady" | "plumbbob" => Ok(Distortion::BrownConrady(c)),
            _ => Err(format!(
                "distortion model `{name}` with non-zero coefficients {coeffs:?} is not supported \
                 for alignment; expected none, Brown Conrady, Modified Brown Conrady or Inverse \
                 Brown Conrady"
            )),
        }
    }
}

/// A stream's intrinsics as librealsense keeps them (`rs2_intrinsics`, single precision).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamIntrinsics {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels.
    pub ppx: f32,
    /// Principal point y, pixels.
    pub ppy: f32,
    /// Distortion.
    pub model: Distortion,
}

/// A rigid transform from one stream's camera to another's (`rs2_extrinsics`): p' = R p + t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrinsics {
    /// R, column-major (librealsense's order): `rotation[3 * col + row]`.
    pub rotation: [f32; 9],
    /// t, metres.
    pub translation: [f32; 3],
}

impl Extrinsics {
    /// The identity.
    pub const IDENTITY: Extrinsics = Extrinsics {
        rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        translation: [0.0; 3],
    };

    /// The transform of a unit quaternion (x, y, z, w; Hamilton convention, as
    /// `geometry_msgs/Quaternion`) and a translation in metres, computed in double precision and
    /// stored as librealsense stores it. Refuses a quaternion far from unit length.
    pub fn from_quaternion(q: [f64; 4], t_m: [f64; 3]) -> Result<Extrinsics, String> {
        let [x, y, z, w] = q;
        let n2 = x * x + y * y + z * z + w * w;
        if !(n2.is_finite() && (n2 - 1.0).abs() < 1e-3) {
            return Err(format!(
                "rotation quaternion {q:?} has squared norm {n2}; expected a unit quaternion"
            ));
        }
        if !t_m.iter().all(|v| v.is_finite()) {
            return Err(format!("translation {t_m:?} m; expected finite values"));
        }
        let r = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        let mut rotation = [0f32; 9];
        for col in 0..3 {
            for row in 0..3 {
                rotation[3 * col + row] = r[row][col] as f32;
            }
        }
        Ok(Extrinsics {
            rotation,
            translation: t_m.map(|v| v as f32),
        })
    }

    /// The inverse transform (Rᵀ, −Rᵀ t).
    pub fn inverse(&self) -> Extrinsics {
        let r = &self.rotation;
        let t = &self.translation;
        let mut rotation = [0f32; 9];
        for col in 0..3 {
            for row in 0..3 {
                rotation[3 * col + row] = r[3 * row + col];
            }
        }
        let mut translation = [0f32; 3];
        for (i, out) in translation.iter_mut().enumerate() {
            // Row i of Rᵀ is column i of R.
            *out = -(r[3 * i] * t[0] + r[3 * i + 1] * t[1] + r[3 * i + 2] * t[2]);
        }
        Extrinsics {
            rotation,
            translation,
        }
    }

    /// `self` after `first`: the transform p ↦ self(first(p)).
    pub fn after(&self, first: &Extrinsics) -> Extrinsics {
        let (a, b) = (&self.rotation, &first.rotation);
        let mut rotation = [0f32; 9];
        for col in 0..3 {
            for row in 0..3 {
                rotation[3 * col + row] = (0..3).map(|k| a[3 * k + row] * b[3 * col + k]).sum();
            }
        }
        let p = self.apply(first.translation);
        Extrinsics {
            rotation,
            translation: p,
        }
    }

    /// p' = R p + t, in librealsense's order of operations.
    #[inline]
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = &self.rotation;
        let t = &self.translation;
        [
            r[0] * p[0] + (r[3] * p[1] + (r[6] * p[2] + t[0])),
            r[1] * p[0] + (r[4] * p[1] + (r[7] * p[2] + t[1])),
            r[2] * p[0] + (r[5] * p[1] + (r[8] * p[2] + t[2])),
        ]
    }
}

/// The point at `pixel` and depth `depth_m` in a camera (`rs2_deproject_pixel_to_point`).
#[inline]
pub fn deproject(k: &StreamIntrinsics, pixel: [f32; 2], depth_m: f32) -> [f32; 3] {
    let mut x = (pixel[0] - k.ppx) / k.fx;
    let mut y = (pixel[1] - k.ppy) / k.fy;
    match k.model {
        Distortion::InverseBrownConrady(c) => {
            let r2 = x * x + y * y;
            let f = 1.0 + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2;
            let ux = x * f + 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
            let uy = y * f + 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
            x = ux;
            y = uy;
        }
        Distortion::BrownConrady(c) => {
            // Undistortion by fixed-point iteration, as librealsense does (10 rounds).
            let (x0, y0) = (x, y);
            for _ in 0..10 {
                let r2 = x * x + y * y;
                let icdist = 1.0 / (1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2);
                let dx = 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
                let dy = 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
                x = (x0 - dx) * icdist;
                y = (y0 - dy) * icdist;
            }
        }
        Distortion::None | Distortion::ModifiedBrownConrady(_) => {}
    }
    [depth_m * x, depth_m * y, depth_m]
}

/// The pixel a point projects to (`rs2_project_point_to_pixel`).
#[inline]
pub fn project(k: &StreamIntrinsics, p: [f32; 3]) -> [f32; 2] {
    let mut x = p[0] / p[2];
    let mut y = p[1] / p[2];
    match k.model {
        Distortion::ModifiedBrownConrady(c) => {
            let r2 = x * x + y * y;
            let f = 1.0 + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2;
            x *= f;
            y *= f;
            let dx = x + 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
            let dy = y + 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
            x = dx;
            y = dy;
        }
        Distortion::BrownConrady(c) => {
            let r2 = x * x + y * y;
            let f = 1.0 + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2;
            let xf = x * f;
            let yf = y * f;
            let dx = xf + 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
            let dy = yf + 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
            x = dx;
            y = dy;
        }
        Distortion::None | Distortion::InverseBrownConrady(_) => {}
    }
    [x * k.fx + k.ppx, y * k.fy + k.ppy]
}

/// How a corner's colour coordinate becomes a pixel index: (int)(u + ½) truncated, or rounded
/// to nearest (ties to even).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Rounding {
    /// librealsense 2.59 (and its portable code): truncation towards zero.
    #[default]
    Truncate,
    /// librealsense 2.56 on x86 (its SSE code, `_mm_cvtps_epi32`): to nearest, ties to even.
    NearestEven,
}

/// The colour pixel (column, row) depth pixel (`x`, `y`) at depth `depth_m` takes, if any
/// (steps 1–3 of the module documentation).
#[inline]
pub fn source_pixel(
    depth: &StreamIntrinsics,
    color: &StreamIntrinsics,
    depth_to_color: &Extrinsics,
    x: u32,
    y: u32,
    depth_m: f32,
) -> Option<(u32, u32)> {
    source_pixel_rounded(
        depth,
        color,
        depth_to_color,
        x,
        y,
        depth_m,
        Rounding::Truncate,
    )
}

/// [`source_pixel`] with the corners' pixels found by `rounding`.
#[inline]
pub fn source_pixel_rounded(
    depth: &StreamIntrinsics,
    color: &StreamIntrinsics,
    depth_to_color: &Extrinsics,
    x: u32,
    y: u32,
    depth_m: f32,
    rounding: Rounding,
) -> Option<(u32, u32)> {
    let corner = |dx: f32| {
        let p = deproject(depth, [x as f32 + dx, y as f32 + dx], depth_m);
        let q = project(color, depth_to_color.apply(p));
        let (u, v) = (q[0] + 0.5, q[1] + 0.5);
        match rounding {
            // C's static_cast<int>: truncation towards zero (NaN and overflow saturate here).
            Rounding::Truncate => (u as i32, v as i32),
            Rounding::NearestEven => (u.round_ties_even() as i32, v.round_ties_even() as i32),
        }
    };
    let (x0, y0) = corner(-0.5);
    // Only a colour image smaller than the depth image (both ways) gets a rectangle; otherwise
    // the top-left corner's pixel is the one.
    let (x1, y1) = if color.width < depth.width && color.height < depth.height {
        corner(0.5)
    } else {
        (x0, y0)
    };
    // The rectangle clipped to the image (librealsense skips its pixels outside), and its last
    // pixel in row order.
    let (w, h) = (color.width as i32, color.height as i32);
    let (x0, y0, x1, y1) = (x0.max(0), y0.max(0), x1.min(w - 1), y1.min(h - 1));
    if x1 < x0 || y1 < y0 {
        return None;
    }
    Some((x1 as u32, y1 as u32))
}

/// Aligns an RGB colour image (`color_rgb`, row-major, `3 · width` bytes per row) to a depth
/// image (`depth`, raw units of `depth_unit_m` metres, `depth_k`'s size) into `out` (RGB on the
/// depth image's grid, resized to 3 · width · height; black where no colour applies).
pub fn align_color_to_depth(
    depth: &[u16],
    depth_unit_m: f32,
    depth_k: &StreamIntrinsics,
    color_rgb: &[u8],
    color_k: &StreamIntrinsics,
    depth_to_color: &Extrinsics,
    out: &mut Vec<u8>,
) {
    let (w, h) = (depth_k.width, depth_k.height);
    out.clear();
    out.resize(3 * w as usize * h as usize, 0);
    let cw = color_k.width as usize;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let Some(&d) = depth.get(i) else { return };
            if d == 0 {
                continue;
            }
            let z = depth_unit_m * f32::from(d);
            if let Some((u, v)) = source_pixel(depth_k, color_k, depth_to_color, x, y, z) {
                let s = 3 * (v as usize * cw + u as usize);
                if let Some(px) = color_rgb.get(s..s + 3) {
                    out[3 * i..3 * i + 3].copy_from_slice(px);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k(w: u32, h: u32, f: f32) -> StreamIntrinsics {
        StreamIntrinsics {
            width: w,
            height: h,
            fx: f,
            fy: f,
            ppx: (w as f32 - 1.0) / 2.0,
            ppy: (h as f32 - 1.0) / 2.0,
            model: Distortion::None,
        }
    }

    #[test]
    fn the_same_camera_maps_each_pixel_onto_itself() {
        // Not smaller than the depth image: the top-left corner's pixel, (int)(x − ½ + ½) = x.
        let kk = k(8, 6, 10.0);
        for (x, y) in [(0, 0), (3, 2), (7, 5)] {
            assert_eq!(
                source_pixel(&kk, &kk, &Extrinsics::IDENTITY, x, y, 1.0),
                Some((x, y))
            );
        }
    }

    #[test]
    fn a_smaller_colour_image_takes_the_bottom_right_corner() {
        // Half the resolution: depth pixel (x, y)'s bottom-right corner (x + ½, y + ½) is at
        // colour ((x + ½) / 2 − ¼), i.e. colour pixel (int)((x + 1) / 2), clipped to the image.
        let d = k(8, 6, 10.0);
        let c = StreamIntrinsics {
            width: 4,
            height: 3,
            fx: 5.0,
            fy: 5.0,
            ppx: 1.5,
            ppy: 1.0,
            model: Distortion::None,
        };
        let e = Extrinsics::IDENTITY;
        assert_eq!(source_pixel(&d, &c, &e, 0, 0, 1.0), Some((0, 0)));
        assert_eq!(source_pixel(&d, &c, &e, 1, 1, 1.0), Some((1, 1)));
        assert_eq!(source_pixel(&d, &c, &e, 2, 3, 1.0), Some((1, 2)));
        // The last column's rectangle is clipped to the image's last column.
        assert_eq!(source_pixel(&d, &c, &e, 7, 5, 1.0), Some((3, 2)));
    }

    #[test]
    fn a_sideways_colour_camera_shifts_by_the_parallax() {
        // 10 px focal length, colour camera 0.1 m to the right of the depth camera (a point
        // moves 0.1 m left in its frame): a point 1 m away appears f · t / z = 1 px further
        // left in the colour image, one 0.5 m away 2 px.
        let kk = k(8, 6, 10.0);
        let e = Extrinsics {
            translation: [-0.1, 0.0, 0.0],
            ..Extrinsics::IDENTITY
        };
        assert_eq!(source_pixel(&kk, &kk, &e, 4, 3, 1.0), Some((3, 3)));
        assert_eq!(source_pixel(&kk, &kk, &e, 4, 3, 0.5), Some((2, 3)));
        // Off the image: no colour.
        assert_eq!(source_pixel(&kk, &kk, &e, 0, 3, 1.0), None);
        let depth = vec![1000u16; 48];
        let rgb: Vec<u8> = (0..48).flat_map(|i| [i as u8, 0, 7]).collect();
        let mut out = Vec::new();
        align_color_to_depth(&depth, 0.001, &kk, &rgb, &kk, &e, &mut out);
        assert_eq!(&out[3 * (3 * 8 + 4)..3 * (3 * 8 + 4) + 3], &[27, 0, 7]);
        assert_eq!(&out[3 * (3 * 8)..3 * (3 * 8) + 3], &[0, 0, 0]);
    }

    #[test]
    fn quaternions_inverses_and_compositions() {
        // 90° about z: x → y.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let e = Extrinsics::from_quaternion([0.0, 0.0, h, h], [1.0, 2.0, 3.0]).unwrap();
        let p = e.apply([1.0, 0.0, 0.0]);
        assert!(
            (p[0] - 1.0).abs() < 1e-6 && (p[1] - 3.0).abs() < 1e-6 && (p[2] - 3.0).abs() < 1e-6
        );
        let back = e.inverse().apply(p);
        assert!((back[0] - 1.0).abs() < 1e-6 && back[1].abs() < 1e-6 && back[2].abs() < 1e-6);
        let id = e.inverse().after(&e);
        for (a, b) in id.rotation.iter().zip(Extrinsics::IDENTITY.rotation) {
            assert!((a - b).abs() < 1e-6);
        }
        assert!(id.translation.iter().all(|t| t.abs() < 1e-6));
        assert!(Extrinsics::from_quaternion([0.0, 0.0, 0.0, 2.0], [0.0; 3]).is_err());
        assert!(Extrinsics::from_quaternion([0.0, 0.0, 0.0, 1.0], [f64::NAN, 0.0, 0.0]).is_err());
    }

    #[test]
    fn distortion_models_by_name() {
        assert_eq!(
            Distortion::parse("Inverse Brown Conrady", &[0.0; 5]).unwrap(),
            Distortion::None
        );
        assert!(matches!(
            Distortion::parse("Modified Brown Conrady", &[0.1, 0.0, 0.0, 0.0, 0.0]).unwrap(),
            Distortion::ModifiedBrownConrady(_)
        ));
        assert!(matches!(
            Distortion::parse("plumb_bob", &[0.1]).unwrap(),
            Distortion::BrownConrady(_)
        ));
        assert!(Distortion::parse("Kannala Brandt4", &[0.1, 0.0, 0.0, 0.0]).is_err());
        // Deprojecting an inverse-distorted pixel and projecting with the same coefficients as a
        // forward model give back the pixel to within the models' approximation.
        let c = [0.05, -0.01, 0.001, -0.001, 0.0];
        let inv = StreamIntrinsics {
            model: Distortion::InverseBrownConrady(c),
            ..k(64, 48, 50.0)
        };
        let p = deproject(&inv, [10.0, 40.0], 1.0);
        let bc = StreamIntrinsics {
            model: Distortion::BrownConrady(c),
            ..inv
        };
        let q = deproject(&bc, project(&bc, p), 1.0);
        assert!(
            (q[0] - p[0]).abs() < 1e-4 && (q[1] - p[1]).abs() < 1e-4,
            "{p:?} {q:?}"
        );
    }
}
