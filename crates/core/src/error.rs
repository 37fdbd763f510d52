//! Errors of the perception core.

use thiserror::Error;

/// Everything that can go wrong in the core; each variant names the field and what was expected.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A configuration parameter is out of range.
    #[error("invalid parameter `{field}`: expected {expected}, got {value}")]
    InvalidConfig {
        /// Dotted parameter name, e.g. `prosac.m0`.
        field: &'static str,
        /// What would have been accepted.
        expected: &'static str,
        /// The offending value.
        value: String,
    },
    /// Intrinsics with an unusable value.
    #[error("invalid intrinsics `{field}`: expected {expected}, got {value}")]
    InvalidIntrinsics {
        /// Field name (`fx`, `width`, …).
        field: &'static str,
        /// What would have been accepted.
        expected: &'static str,
        /// The offending value.
        value: String,
    },
    /// Intrinsics for another image size.
    #[error(
        "intrinsics are for a {}x{} image but the depth image is {}x{}",
        intrinsics.0, intrinsics.1, image.0, image.1
    )]
    IntrinsicsSize {
        /// Depth image size.
        image: (u32, u32),
        /// Size the intrinsics describe.
        intrinsics: (u32, u32),
    },
    /// Depth buffer length does not match width × height.
    #[error("depth buffer holds {len} values but a {width}x{height} image needs {}", *width as usize * *height as usize)]
    DepthSize {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Actual buffer length.
        len: usize,
    },
    /// Colour buffer length does not match 3 × width × height (RGB, 8 bits per channel).
    #[error("colour buffer holds {len} bytes but a {width}x{height} RGB image needs {}", 3 * *width as usize * *height as usize)]
    ColorSize {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Actual buffer length, bytes.
        len: usize,
    },
    /// A colour image that is not registered to the depth image it comes with (another size:
    /// resample it onto the depth image's pixel grid first).
    #[error(
        "the colour image is {}x{} but the depth image is {}x{}; expected colour registered to \
         the depth image (same size and pixel grid)",
        color.0, color.1, depth.0, depth.1
    )]
    ColorNotRegistered {
        /// Colour image size.
        color: (u32, u32),
        /// Depth image size.
        depth: (u32, u32),
    },
}
