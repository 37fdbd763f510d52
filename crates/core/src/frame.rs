//! Depth frames and pinhole intrinsics (eq. 2).

use serde::{Deserialize, Serialize};

use crate::error::CoreError;

/// Pinhole camera intrinsics Φ (eq. 2), in pixels, for an image of `width` × `height`.
///
/// Distortion is not modelled: RealSense depth streams are rectified (their model is
/// `brown_conrady` with zero coefficients or `none`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u coordinate (RealSense `ppx`), pixels.
    pub cx: f64,
    /// Principal point v coordinate (RealSense `ppy`), pixels.
    pub cy: f64,
}

impl Intrinsics {
    /// Checks that the values describe a usable camera: positive size, finite positive focal lengths,
    /// finite principal point.
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = |field: &'static str, expected: &'static str, value: String| {
            Err(CoreError::InvalidIntrinsics {
                field,
                expected,
                value,
            })
        };
        if self.width == 0 || self.height == 0 {
            return bad(
                "width/height",
                "both > 0",
                format!("{}x{}", self.width, self.height),
            );
        }
        if !(self.fx.is_finite() && self.fx > 0.0) {
            return bad("fx", "a finite value > 0", self.fx.to_string());
        }
        if !(self.fy.is_finite() && self.fy > 0.0) {
            return bad("fy", "a finite value > 0", self.fy.to_string());
        }
        if !self.cx.is_finite() {
            return bad("cx", "a finite value", self.cx.to_string());
        }
        if !self.cy.is_finite() {
            return bad("cy", "a finite value", self.cy.to_string());
        }
        Ok(())
    }

    /// Nominal intrinsics of an Intel RealSense D415 depth stream at 640×480: the datasheet's
    /// depth field of view is 65° × 40° at 16:9; the 4:3 mode keeps the 40° vertical field, so
    /// f = 240 / tan 20° ≈ 659.4 px (square pixels, centred principal point). Real units differ by a
    /// few percent: use the device's own calibration when there is one.
    pub fn d415_640x480() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 659.3946,
            fy: 659.3946,
            cx: 319.5,
            cy: 239.5,
        }
    }

    /// The same camera at another resolution (intrinsics scaled with the image size).
    pub fn scaled_to(&self, width: u32, height: u32) -> Self {
        let sx = f64::from(width) / f64::from(self.width);
        let sy = f64::from(height) / f64::from(self.height);
        Self {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }
}

/// A depth image M_t(u, v): row-major `u16` values, `0` = no depth, scaled by `depth_unit_m`
/// metres per unit (RealSense default 0.001; ARC 2017 0.0001; TUM 0.0002).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Metres per depth unit.
    pub depth_unit_m: f64,
    /// Row-major depth values, `width * height` long; 0 = invalid / unknown.
    pub data: Vec<u16>,
}

impl DepthImage {
    /// Wraps row-major depth data, checking its length and the depth unit.
    pub fn new(
        width: u32,
        height: u32,
        depth_unit_m: f64,
        data: Vec<u16>,
    ) -> Result<Self, CoreError> {
        check_size_and_unit(width, height, depth_unit_m, data.len())?;
        Ok(Self {
            width,
            height,
            depth_unit_m,
            data,
        })
    }

    /// Depth at pixel (u, v) in raw units.
    #[inline]
    pub fn at(&self, u: u32, v: u32) -> u16 {
        self.view().at(u, v)
    }

    /// Number of pixels with a depth value (non-zero).
    pub fn valid_pixels(&self) -> usize {
        self.data.iter().filter(|&&d| d != 0).count()
    }

    /// Checks that `intrinsics` describe an image of this size.
    pub fn check_intrinsics(&self, intrinsics: &Intrinsics) -> Result<(), CoreError> {
        self.view().check_intrinsics(intrinsics)
    }

    /// The image as a borrowed [`DepthView`].
    pub fn view(&self) -> DepthView<'_> {
        DepthView {
            width: self.width,
            height: self.height,
            depth_unit_m: self.depth_unit_m,
            data: &self.data,
        }
    }
}

/// A depth image M_t(u, v) borrowed from memory the caller owns (e.g. a NumPy array or a camera
/// buffer): the same as [`DepthImage`] without owning its row-major `u16` values, so a frame is
/// read where it lies. Every function of the core that reads a frame takes one; a `&DepthImage`
/// converts to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthView<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Metres per depth unit.
    pub depth_unit_m: f64,
    /// Row-major depth values, `width * height` long; 0 = invalid / unknown.
    pub data: &'a [u16],
}

impl<'a> From<&'a DepthImage> for DepthView<'a> {
    fn from(image: &'a DepthImage) -> Self {
        image.view()
    }
}

impl<'a> DepthView<'a> {
    /// Borrows row-major depth data, checking its length and the depth unit as
    /// [`DepthImage::new`] does.
    pub fn new(
        width: u32,
        height: u32,
        depth_unit_m: f64,
        data: &'a [u16],
    ) -> Result<Self, CoreError> {
        check_size_and_unit(width, height, depth_unit_m, data.len())?;
        Ok(Self {
            width,
            height,
            depth_unit_m,
            data,
        })
    }

    /// Depth at pixel (u, v) in raw units.
    #[inline]
    pub fn at(&self, u: u32, v: u32) -> u16 {
        self.data[v as usize * self.width as usize + u as usize]
    }

    /// Checks that `intrinsics` describe an image of this size.
    pub fn check_intrinsics(&self, intrinsics: &Intrinsics) -> Result<(), CoreError> {
        intrinsics.validate()?;
        if intrinsics.width != self.width || intrinsics.height != self.height {
            return Err(CoreError::IntrinsicsSize {
                image: (self.width, self.height),
                intrinsics: (intrinsics.width, intrinsics.height),
            });
        }
        Ok(())
    }
}

/// A colour image registered to a depth image: row-major RGB, 8 bits per channel, `3 · width ·
/// height` bytes. *Registered* means its pixel (u, v) sees the point the depth image's pixel
/// (u, v) measures: same size, same pixel grid (a camera's colour stream aligned to its depth
/// stream, or a dataset's colour image beside its aligned depth).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColorImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major `[r, g, b]` triples.
    pub data: Vec<u8>,
}

impl ColorImage {
    /// Wraps row-major RGB bytes, checking their length.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self, CoreError> {
        check_color_size(width, height, data.len())?;
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// The image as a borrowed [`ColorView`].
    pub fn view(&self) -> ColorView<'_> {
        ColorView {
            width: self.width,
            height: self.height,
            data: &self.data,
        }
    }

    /// Colour at pixel (u, v).
    #[inline]
    pub fn at(&self, u: u32, v: u32) -> [u8; 3] {
        self.view().at(u, v)
    }
}

/// A registered colour image borrowed from memory the caller owns (a NumPy array, a camera
/// buffer): [`ColorImage`] without owning its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColorView<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major `[r, g, b]` triples, `3 · width · height` bytes.
    pub data: &'a [u8],
}

impl<'a> From<&'a ColorImage> for ColorView<'a> {
    fn from(image: &'a ColorImage) -> Self {
        image.view()
    }
}

impl<'a> ColorView<'a> {
    /// Borrows row-major RGB bytes, checking their length.
    pub fn new(width: u32, height: u32, data: &'a [u8]) -> Result<Self, CoreError> {
        check_color_size(width, height, data.len())?;
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Colour at pixel (u, v).
    #[inline]
    pub fn at(&self, u: u32, v: u32) -> [u8; 3] {
        let i = 3 * (v as usize * self.width as usize + u as usize);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Checks that this colour image is registered to (has the size of) `depth` and that its
    /// buffer holds 3 · width · height bytes.
    pub fn check_registered(&self, depth: &DepthView<'_>) -> Result<(), CoreError> {
        check_color_size(self.width, self.height, self.data.len())?;
        if (self.width, self.height) != (depth.width, depth.height) {
            return Err(CoreError::ColorNotRegistered {
                color: (self.width, self.height),
                depth: (depth.width, depth.height),
            });
        }
        Ok(())
    }
}

fn check_color_size(width: u32, height: u32, len: usize) -> Result<(), CoreError> {
    if Some(len) != (width as usize * height as usize).checked_mul(3) {
        return Err(CoreError::ColorSize { width, height, len });
    }
    Ok(())
}

/// The checks of [`DepthImage::new`] and [`DepthView::new`]: `len` = width × height values and a
/// finite, positive depth unit.
fn check_size_and_unit(
    width: u32,
    height: u32,
    depth_unit_m: f64,
    len: usize,
) -> Result<(), CoreError> {
    if len != width as usize * height as usize {
        return Err(CoreError::DepthSize { width, height, len });
    }
    if !(depth_unit_m.is_finite() && depth_unit_m > 0.0) {
        return Err(CoreError::InvalidConfig {
            field: "depth_unit_m",
            expected: "a finite value > 0 (metres per depth unit)",
            value: depth_unit_m.to_string(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_color_view_checks_its_length_and_registration() {
        let rgb: Vec<u8> = (0..18).collect();
        let c = ColorImage::new(3, 2, rgb.clone()).unwrap();
        assert_eq!(c.at(1, 1), [12, 13, 14]);
        assert_eq!(ColorView::new(3, 2, &rgb).unwrap(), c.view());
        assert!(matches!(
            ColorView::new(3, 2, &rgb[..17]),
            Err(CoreError::ColorSize { len: 17, .. })
        ));
        let depth = vec![0u16; 6];
        let d = DepthView::new(3, 2, 0.001, &depth).unwrap();
        c.view().check_registered(&d).unwrap();
        let d = DepthView::new(2, 3, 0.001, &depth).unwrap();
        let e = c.view().check_registered(&d).unwrap_err();
        assert!(
            e.to_string().contains("3x2") && e.to_string().contains("2x3"),
            "{e}"
        );
    }

    #[test]
    fn a_view_checks_what_an_image_checks() {
        let data = vec![0u16; 6];
        assert_eq!(
            DepthView::new(3, 2, 0.001, &data).unwrap(),
            DepthImage::new(3, 2, 0.001, data.clone()).unwrap().view()
        );
        assert!(matches!(
            DepthView::new(4, 2, 0.001, &data),
            Err(CoreError::DepthSize { len: 6, .. })
        ));
        assert!(matches!(
            DepthView::new(3, 2, f64::NAN, &data),
            Err(CoreError::InvalidConfig {
                field: "depth_unit_m",
                ..
            })
        ));
        let view = DepthView::new(3, 2, 0.001, &data).unwrap();
        let bad = Intrinsics {
            width: 4,
            ..Intrinsics::d415_640x480().scaled_to(3, 2)
        };
        assert!(matches!(
            view.check_intrinsics(&bad),
            Err(CoreError::IntrinsicsSize { .. })
        ));
    }
}
