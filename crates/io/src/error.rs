//! Errors of this crate. Every variant that concerns a file names it and says what was expected.

use std::path::PathBuf;

/// Why bytes could not be decoded as (or an image encoded to) a depth or label image. Carries no
/// file name: the in-memory decoders ([`crate::depth::decode_png_depth`],
/// [`crate::depth::decode_npy_depth`]) return it, and the file readers wrap it in
/// [`IoError::Format`] with the path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatError {
    /// Not a PNG, or a PNG that is truncated or corrupt (bad CRC, bad zlib stream, missing chunks).
    #[error("not a readable PNG (truncated or corrupt?): {0}")]
    Png(String),
    /// A PNG whose pixel format is not the one expected.
    #[error("expected {expected}, got {got}")]
    PngFormat {
        /// What the reader accepts, e.g. "a 16-bit single-channel depth PNG".
        expected: &'static str,
        /// What the file holds, e.g. "8-bit RGB".
        got: String,
    },
    /// An image with no pixels.
    #[error("image has zero size ({width}x{height}); expected at least 1x1 pixels")]
    ZeroSize {
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
    },
    /// An image too large to decode (its size would exceed the decoder's memory limit).
    #[error("image of {width}x{height} is too large (limit {limit_bytes} bytes of pixel data)")]
    TooLarge {
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
        /// The limit.
        limit_bytes: usize,
    },
    /// A malformed `.npy` header or data block.
    #[error("invalid .npy file: {0}")]
    Npy(String),
    /// A `.npy` array whose dtype, layout or shape is not supported.
    #[error("unsupported .npy array: {got}; expected {expected}")]
    NpyUnsupported {
        /// What is accepted.
        expected: &'static str,
        /// What the file holds.
        got: String,
    },
    /// Float depth (metres) that does not fit into 16-bit units.
    #[error(
        "float depth up to {max_m} m does not fit into 16 bits at {unit_m} m per unit \
         (max {limit_m} m); expected depth in metres"
    )]
    DepthRange {
        /// Largest finite positive depth in the array, metres.
        max_m: f64,
        /// The unit tried, metres per unit.
        unit_m: f64,
        /// Largest representable depth, metres.
        limit_m: f64,
    },
    /// A depth unit that is not a finite positive number of metres per unit (given, or stored in
    /// a PNG's `depth_unit_m` text chunk).
    #[error("invalid depth unit {0}; expected a finite number of metres per unit > 0")]
    DepthUnit(String),
    /// A file that is not the colour image expected (a greyscale image, another format).
    #[error("expected a colour (RGB) image (PNG or JPEG), got {got}")]
    ColorFormat {
        /// What the bytes hold.
        got: String,
    },
    /// A JPEG that is truncated or corrupt.
    #[error("not a readable JPEG (truncated or corrupt?): {0}")]
    Jpeg(String),
    /// A colour image whose aspect ratio differs from its depth image's: it cannot be the same
    /// view at another resolution, so it cannot be registered by scaling.
    #[error(
        "colour image is {}x{} but the depth image is {}x{} (another aspect ratio); expected \
         colour registered to the depth image: the same size, or the same view at another \
         resolution (same aspect ratio)",
        color.0, color.1, depth.0, depth.1
    )]
    ColorAspect {
        /// Colour image size.
        color: (u32, u32),
        /// Depth image size.
        depth: (u32, u32),
    },
    /// The PNG encoder failed.
    #[error("cannot encode PNG: {0}")]
    Encode(String),
    /// Pixel data whose length does not match the image size.
    #[error("pixel data has {len} values, expected {width}x{height} = {expected}")]
    DataLength {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Number of values given.
        len: usize,
        /// `width * height`.
        expected: usize,
    },
}

/// An error of a file operation of this crate.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The output file exists and overwriting was not asked for.
    #[error("{path}: already exists; refusing to overwrite it (ask for overwriting explicitly)")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// The file's contents could not be decoded.
    #[error("{path}: {source}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        source: FormatError,
    },
    /// A file name extension this crate does not read.
    #[error("{path}: unsupported depth file type; expected a .png (16-bit) or .npy file")]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
    },
    /// A file that is not valid JSON.
    #[error("{path}: not valid JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error (with line and column).
        source: serde_json::Error,
    },
    /// An intrinsics file with a missing, mistyped or out-of-range field.
    #[error("{path}: {location}field `{field}`: expected {expected}, got {got}")]
    IntrinsicsField {
        /// The file.
        path: PathBuf,
        /// `"entry 2: "` for the array form, empty otherwise.
        location: String,
        /// The field.
        field: String,
        /// What was expected.
        expected: String,
        /// What the file holds (`missing` if absent).
        got: String,
    },
    /// An intrinsics file in none of the known forms.
    #[error(
        "{path}: unknown intrinsics form ({got}); expected a RealSense object \
         {{width, height, fx, fy, ppx, ppy}}, an object with cx/cy, an Open3D \
         PinholeCameraIntrinsic {{width, height, intrinsic_matrix}}, or an array of \
         {{files, width, height, fx, fy, cx, cy, mm_per_unit}} entries"
    )]
    IntrinsicsForm {
        /// The file.
        path: PathBuf,
        /// A short description of what was found.
        got: String,
    },
    /// No entry of an intrinsics file of the array form matches a frame.
    #[error("no entry of {path} matches frame {frame}; entries: {entries}")]
    NoMatchingEntry {
        /// The intrinsics file.
        path: PathBuf,
        /// The frame's file name.
        frame: String,
        /// The entries' `files` patterns.
        entries: String,
    },
    /// No intrinsics file found beside a frame.
    #[error(
        "no intrinsics for {frame}: looked for {looked_for}; pass an intrinsics file explicitly"
    )]
    NoIntrinsicsFile {
        /// The frame.
        frame: PathBuf,
        /// The candidate files tried.
        looked_for: String,
    },
    /// A directory or argument that yields no depth frames.
    #[error("{path}: {message}")]
    Frames {
        /// The directory or argument.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A malformed `timestamps.txt`.
    #[error("{path}:{line}: {message}")]
    Timestamps {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 for the whole file).
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
}

impl IoError {
    /// Wraps a format error with the file it came from.
    pub fn format(path: impl Into<PathBuf>, source: FormatError) -> Self {
        IoError::Format {
            path: path.into(),
            source,
        }
    }
}
