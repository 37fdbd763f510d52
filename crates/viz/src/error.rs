//! Errors of the visualisation crate.

/// What can go wrong while rendering or reading/writing visualisation files.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// Two inputs that must describe the same image do not.
    #[error("size mismatch: {what}: expected {expected}, got {got}")]
    Size {
        /// Which input.
        what: &'static str,
        /// Expected length or size.
        expected: String,
        /// Actual length or size.
        got: String,
    },
    /// PNG encoding failed.
    #[error("PNG encoding: {0}")]
    Png(#[from] png::EncodingError),
    /// A PNG could not be decoded (or is not 8-bit RGB/RGBA).
    #[error("PNG decoding: {0}")]
    PngDecode(String),
    /// A PLY file could not be parsed.
    #[error("PLY: {0}")]
    Ply(String),
    /// Logging to Rerun failed (feature `rerun`), or an `.rrd` file could not be read.
    #[error("Rerun: {0}")]
    Rerun(String),
}
