//! OMG CDR (XCDR1, little endian) as ROS 2 serialises messages — what `rmw_zenoh` puts in a
//! sample's payload — for the few messages exograsp publishes: `sensor_msgs/msg/Image`,
//! `sensor_msgs/msg/CameraInfo`, `sensor_msgs/msg/JointState` (with `std_msgs/msg/Header` and
//! `builtin_interfaces/msg/Time`).
//!
//! A payload starts with the 4-byte encapsulation header `00 01 00 00` (CDR, little endian);
//! every primitive is aligned to its own size counted from the end of that header; a string is a
//! `uint32` length that counts its terminating NUL, the bytes and the NUL; a sequence is a
//! `uint32` element count and the elements; a fixed array is its elements alone.

use thiserror::Error;

/// The encapsulation header of a little-endian plain-CDR payload.
pub const ENCAPSULATION_CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A payload that is not the message it should be; `field` names where decoding stopped.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    /// The payload ends before `field`.
    #[error("CDR: the payload ends inside `{field}` (at byte {at} of {len})")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Offset, bytes from the start of the payload.
        at: usize,
        /// Payload length, bytes.
        len: usize,
    },
    /// The encapsulation header is not little-endian plain CDR.
    #[error(
        "CDR: expected the encapsulation header 00 01 00 00 (CDR, little endian), got {0:02x?}"
    )]
    Encapsulation([u8; 4]),
    /// A field holds a value the message cannot have.
    #[error("CDR: `{field}`: {message}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// What was wrong and what was expected.
        message: String,
    },
    /// Bytes left after the message.
    #[error("CDR: {0} bytes after the end of the message")]
    Trailing(usize),
}

/// Writes CDR, little endian, after the encapsulation header.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::with_capacity(64)
    }
}

impl CdrWriter {
    /// An empty message (the encapsulation header only) with room for `capacity` bytes.
    pub fn with_capacity(capacity: usize) -> Self {
        let mut buf = Vec::with_capacity(capacity + 4);
        buf.extend_from_slice(&ENCAPSULATION_CDR_LE);
        Self { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// `uint8` / `bool` / `char`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// `string`: length with the NUL, bytes, NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// `sequence<uint8>` / `uint8[]`.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
    }

    /// `sequence<uint8>` from 16-bit values, each written little endian (a `16UC1` image's
    /// data with `is_bigendian = 0`).
    pub fn bytes_u16_le(&mut self, values: &[u16]) {
        self.u32((values.len() * 2) as u32);
        self.buf.reserve(values.len() * 2);
        for v in values {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// `float64[]` (a sequence).
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        self.f64_array(v);
    }

    /// `float64[N]` (a fixed array, no length).
    pub fn f64_array(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }

    /// `string[]`.
    pub fn string_seq(&mut self, v: &[String]) {
        self.u32(v.len() as u32);
        for s in v {
            self.string(s);
        }
    }

    /// The payload.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads CDR written by [`CdrWriter`] (or by any ROS 2 CDR serialiser, little endian).
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header.
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        let head: [u8; 4] =
            buf.get(..4)
                .and_then(|h| h.try_into().ok())
                .ok_or(CdrError::Truncated {
                    field: "encapsulation header",
                    at: 0,
                    len: buf.len(),
                })?;
        if head != ENCAPSULATION_CDR_LE {
            return Err(CdrError::Encapsulation(head));
        }
        Ok(Self { buf, pos: 4 })
    }

    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }

    fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], CdrError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        let Some(end) = end else {
            return Err(CdrError::Truncated {
                field,
                at: self.pos.min(self.buf.len()),
                len: self.buf.len(),
            });
        };
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    /// `uint8`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrError> {
        Ok(self.take(1, field)?[0])
    }

    /// `uint32`.
    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        self.align(4);
        let b = self.take(4, field)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// `int32`.
    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrError> {
        Ok(self.u32(field)? as i32)
    }

    /// `float64`.
    pub fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        self.align(8);
        let b = self.take(8, field)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }

    /// `string` (must end in its NUL and be UTF-8).
    pub fn string(&mut self, field: &'static str) -> Result<String, CdrError> {
        let n = self.u32(field)? as usize;
        if n == 0 {
            return Err(CdrError::Invalid {
                field,
                message: "a string's length counts its NUL, so it is at least 1; got 0".into(),
            });
        }
        let b = self.take(n, field)?;
        if b[n - 1] != 0 {
            return Err(CdrError::Invalid {
                field,
                message: "the string does not end in a NUL".into(),
            });
        }
        String::from_utf8(b[..n - 1].to_vec()).map_err(|_| CdrError::Invalid {
            field,
            message: "not UTF-8".into(),
        })
    }

    /// `sequence<uint8>`.
    pub fn bytes(&mut self, field: &'static str) -> Result<&'a [u8], CdrError> {
        let n = self.u32(field)? as usize;
        self.take(n, field)
    }

    /// `float64[N]`.
    pub fn f64_array<const N: usize>(&mut self, field: &'static str) -> Result<[f64; N], CdrError> {
        let mut a = [0.0; N];
        for x in &mut a {
            *x = self.f64(field)?;
        }
        Ok(a)
    }

    /// `float64[]`.
    pub fn f64_seq(&mut self, field: &'static str) -> Result<Vec<f64>, CdrError> {
        let n = self.u32(field)? as usize;
        // Each element takes 8 bytes: a count beyond what is left is a broken payload (and no
        // huge allocation is made for it).
        if n > self.buf.len().saturating_sub(self.pos) / 8 + 1 {
            return Err(CdrError::Truncated {
                field,
                at: self.pos,
                len: self.buf.len(),
            });
        }
        (0..n).map(|_| self.f64(field)).collect()
    }

    /// `string[]`.
    pub fn string_seq(&mut self, field: &'static str) -> Result<Vec<String>, CdrError> {
        let n = self.u32(field)? as usize;
        if n > self.buf.len().saturating_sub(self.pos) / 5 + 1 {
            return Err(CdrError::Truncated {
                field,
                at: self.pos,
                len: self.buf.len(),
            });
        }
        (0..n).map(|_| self.string(field)).collect()
    }

    /// Fails if bytes are left beyond CDR's trailing alignment padding (up to 3 bytes).
    pub fn finish(self) -> Result<(), CdrError> {
        let left = self.buf.len() - self.pos;
        if left > 3 {
            return Err(CdrError::Trailing(left));
        }
        Ok(())
    }
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0..10⁹.
    pub nanosec: u32,
}

impl Time {
    /// Seconds → (sec, nanosec), rounded to the nanosecond; negative or non-finite times are 0
    /// and times past 2³¹ s saturate.
    pub fn from_s(t_s: f64) -> Time {
        if !(t_s.is_finite() && t_s > 0.0) {
            return Time::default();
        }
        let ns = (t_s * 1e9).round();
        let sec = (ns / 1e9).floor();
        if sec >= f64::from(i32::MAX) {
            return Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            };
        }
        let nanosec = (ns - sec * 1e9).clamp(0.0, 999_999_999.0) as u32;
        Time {
            sec: sec as i32,
            nanosec,
        }
    }

    /// The time in seconds.
    pub fn as_s(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) / 1e9
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// Capture time.
    pub stamp: Time,
    /// The coordinate frame.
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.stamp.sec);
        w.u32(self.stamp.nanosec);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Header, CdrError> {
        let sec = r.i32("header.stamp.sec")?;
        let nanosec = r.u32("header.stamp.nanosec")?;
        if nanosec >= 1_000_000_000 {
            return Err(CdrError::Invalid {
                field: "header.stamp.nanosec",
                message: format!("expected 0..1000000000, got {nanosec}"),
            });
        }
        Ok(Header {
            stamp: Time { sec, nanosec },
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `sensor_msgs/msg/Image` with `16UC1` depth (little endian): what the camera node publishes
/// for ROS 2; `data` holds the depth values (the ROS convention for `16UC1` depth is
/// millimetres).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthImageMsg {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Row-major depth values.
    pub data: Vec<u16>,
}

/// The `encoding` of 16-bit single-channel images (`sensor_msgs/image_encodings.hpp`).
pub const ENCODING_16UC1: &str = "16UC1";

impl DepthImageMsg {
    /// The CDR payload: header, height, width, `encoding = "16UC1"`, `is_bigendian = 0`,
    /// `step = 2·width`, data.
    pub fn encode(&self) -> Vec<u8> {
        Self::encode_parts(&self.header, self.width, self.height, &self.data)
    }

    /// [`DepthImageMsg::encode`] of borrowed depth values (`width × height` of them).
    pub fn encode_parts(header: &Header, width: u32, height: u32, data: &[u16]) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(64 + data.len() * 2);
        header.write(&mut w);
        w.u32(height);
        w.u32(width);
        w.string(ENCODING_16UC1);
        w.u8(0);
        w.u32(width * 2);
        w.bytes_u16_le(data);
        w.finish()
    }

    /// Decodes a `16UC1` image (either byte order); other encodings, a `step` that is not
    /// `2·width` or a data length that is not `step·height` are errors.
    pub fn decode(payload: &[u8]) -> Result<DepthImageMsg, CdrError> {
        let mut r = CdrReader::new(payload)?;
        let header = Header::read(&mut r)?;
        let height = r.u32("height")?;
        let width = r.u32("width")?;
        let encoding = r.string("encoding")?;
        if encoding != ENCODING_16UC1 {
            return Err(CdrError::Invalid {
                field: "encoding",
                message: format!("expected `{ENCODING_16UC1}` (depth), got `{encoding}`"),
            });
        }
        let big_endian = match r.u8("is_bigendian")? {
            0 => false,
            1 => true,
            v => {
                return Err(CdrError::Invalid {
                    field: "is_bigendian",
                    message: format!("expected 0 or 1, got {v}"),
                })
            }
        };
        let step = r.u32("step")?;
        if u64::from(step) != u64::from(width) * 2 {
            return Err(CdrError::Invalid {
                field: "step",
                message: format!("expected 2·width = {}, got {step}", u64::from(width) * 2),
            });
        }
        let data = r.bytes("data")?;
        let expected = u64::from(step) * u64::from(height);
        if data.len() as u64 != expected {
            return Err(CdrError::Invalid {
                field: "data",
                message: format!(
                    "expected step·height = {expected} bytes, got {}",
                    data.len()
                ),
            });
        }
        let data = data
            .chunks_exact(2)
            .map(|c| {
                if big_endian {
                    u16::from_be_bytes([c[0], c[1]])
                } else {
                    u16::from_le_bytes([c[0], c[1]])
                }
            })
            .collect();
        r.finish()?;
        Ok(DepthImageMsg {
            header,
            height,
            width,
            data,
        })
    }
}

/// `sensor_msgs/msg/CameraInfo` for a pinhole camera without distortion (`plumb_bob`, D = 0):
/// K from the intrinsics Φ (eq. 2), R = I, P = [K | 0], no binning, full ROI.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfoMsg {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `distortion_model`.
    pub distortion_model: String,
    /// D.
    pub d: Vec<f64>,
    /// K, row major.
    pub k: [f64; 9],
    /// R, row major.
    pub r: [f64; 9],
    /// P, row major.
    pub p: [f64; 12],
    /// `binning_x`.
    pub binning_x: u32,
    /// `binning_y`.
    pub binning_y: u32,
    /// ROI: x_offset, y_offset, height, width.
    pub roi: [u32; 4],
    /// ROI `do_rectify`.
    pub roi_do_rectify: bool,
}

impl CameraInfoMsg {
    /// The message of a distortion-free pinhole camera with focal lengths `fx`, `fy` and
    /// principal point `cx`, `cy`, px.
    pub fn pinhole(
        header: Header,
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
    ) -> Self {
        Self {
            header,
            height,
            width,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: [0, 0, 0, 0],
            roi_do_rectify: false,
        }
    }

    /// The CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(400);
        self.header.write(&mut w);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.distortion_model);
        w.f64_seq(&self.d);
        w.f64_array(&self.k);
        w.f64_array(&self.r);
        w.f64_array(&self.p);
        w.u32(self.binning_x);
        w.u32(self.binning_y);
        for v in self.roi {
            w.u32(v);
        }
        w.u8(u8::from(self.roi_do_rectify));
        w.finish()
    }

    /// Decodes the message.
    pub fn decode(payload: &[u8]) -> Result<CameraInfoMsg, CdrError> {
        let mut r = CdrReader::new(payload)?;
        let header = Header::read(&mut r)?;
        let height = r.u32("height")?;
        let width = r.u32("width")?;
        let distortion_model = r.string("distortion_model")?;
        let d = r.f64_seq("d")?;
        let k = r.f64_array::<9>("k")?;
        let rot = r.f64_array::<9>("r")?;
        let p = r.f64_array::<12>("p")?;
        let binning_x = r.u32("binning_x")?;
        let binning_y = r.u32("binning_y")?;
        let roi = [
            r.u32("roi.x_offset")?,
            r.u32("roi.y_offset")?,
            r.u32("roi.height")?,
            r.u32("roi.width")?,
        ];
        let roi_do_rectify = match r.u8("roi.do_rectify")? {
            0 => false,
            1 => true,
            v => {
                return Err(CdrError::Invalid {
                    field: "roi.do_rectify",
                    message: format!("expected a bool (0 or 1), got {v}"),
                })
            }
        };
        r.finish()?;
        Ok(CameraInfoMsg {
            header,
            height,
            width,
            distortion_model,
            d,
            k,
            r: rot,
            p,
            binning_x,
            binning_y,
            roi,
            roi_do_rectify,
        })
    }
}

/// `sensor_msgs/msg/JointState`: the glove's servo as a joint (`position` = the servo
/// command, degrees 0..180 with 90 = stop, as the board takes it).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointStateMsg {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions.
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
    /// Efforts.
    pub effort: Vec<f64>,
}

impl JointStateMsg {
    /// The CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(128);
        self.header.write(&mut w);
        w.string_seq(&self.name);
        w.f64_seq(&self.position);
        w.f64_seq(&self.velocity);
        w.f64_seq(&self.effort);
        w.finish()
    }

    /// Decodes the message.
    pub fn decode(payload: &[u8]) -> Result<JointStateMsg, CdrError> {
        let mut r = CdrReader::new(payload)?;
        let m = JointStateMsg {
            header: Header::read(&mut r)?,
            name: r.string_seq("name")?,
            position: r.f64_seq("position")?,
            velocity: r.f64_seq("velocity")?,
            effort: r.f64_seq("effort")?,
        };
        r.finish()?;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    #[test]
    fn an_image_is_laid_out_as_ros_serialises_it() {
        let m = DepthImageMsg {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "cam".into(),
            },
            height: 1,
            width: 2,
            data: vec![0x0102, 0x0304],
        };
        let b = m.encode();
        let expected: Vec<u8> = [
            &ENCAPSULATION_CDR_LE[..],
            &1i32.to_le_bytes(),
            &2u32.to_le_bytes(),
            &4u32.to_le_bytes(),
            b"cam\0",
            &1u32.to_le_bytes(),
            &2u32.to_le_bytes(),
            &6u32.to_le_bytes(),
            b"16UC1\0",
            &[0u8],              // is_bigendian
            &[0u8],              // padding to 4
            &4u32.to_le_bytes(), // step
            &4u32.to_le_bytes(), // data length
            &[0x02, 0x01, 0x04, 0x03],
        ]
        .concat();
        assert_eq!(b, expected);
        assert_eq!(DepthImageMsg::decode(&b).unwrap(), m);
    }

    #[test]
    fn camera_info_aligns_its_doubles_to_eight() {
        let m = CameraInfoMsg::pinhole(Header::default(), 640, 480, 600.0, 601.0, 320.5, 240.5);
        let b = m.encode();
        // header (4 + 4 + 4 + 1 = 13) → height at 16, width 20, "plumb_bob" 24..38, D count at
        // 40, D at 48.
        assert_eq!(&b[4 + 40..4 + 44], &5u32.to_le_bytes());
        assert_eq!(&b[4 + 48..4 + 56], &0f64.to_le_bytes());
        assert_eq!(CameraInfoMsg::decode(&b).unwrap(), m);
    }

    #[test]
    fn broken_payloads_name_the_field() {
        let m = DepthImageMsg {
            header: Header::default(),
            height: 2,
            width: 2,
            data: vec![1, 2, 3, 4],
        };
        let b = m.encode();
        for cut in [0, 3, 10, b.len() - 1] {
            let e = DepthImageMsg::decode(&b[..cut]).unwrap_err();
            assert!(matches!(e, CdrError::Truncated { .. }), "{cut}: {e}");
        }
        let mut wrong = b.clone();
        wrong[0] = 1;
        assert!(DepthImageMsg::decode(&wrong)
            .unwrap_err()
            .to_string()
            .contains("00 01 00 00"));
        let rgb = {
            let mut w = CdrWriter::default();
            Header::default().write(&mut w);
            w.u32(1);
            w.u32(1);
            w.string("rgb8");
            w.finish()
        };
        assert!(DepthImageMsg::decode(&rgb)
            .unwrap_err()
            .to_string()
            .contains("`rgb8`"));
        let mut long = b.clone();
        long.extend_from_slice(&[0; 8]);
        assert_eq!(
            DepthImageMsg::decode(&long).unwrap_err(),
            CdrError::Trailing(8)
        );
    }

    #[test]
    fn times_round_to_the_nanosecond() {
        assert_eq!(
            Time::from_s(1.5),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(Time::from_s(-1.0), Time::default());
        assert_eq!(Time::from_s(0.123456789).nanosec, 123_456_789);
    }

    proptest! {
        #[test]
        fn images_round_trip(w in 0u32..20, h in 0u32..20, seed in any::<u64>(), sec in any::<i32>(),
                             nanosec in 0u32..1_000_000_000, frame in "[a-z_/]{0,12}") {
            let data: Vec<u16> = (0..w * h).map(|i| (seed.wrapping_mul(u64::from(i) + 7) >> 17) as u16).collect();
            let m = DepthImageMsg { header: Header { stamp: Time { sec, nanosec }, frame_id: frame }, height: h, width: w, data };
            prop_assert_eq!(DepthImageMsg::decode(&m.encode()).unwrap(), m);
        }

        #[test]
        fn camera_info_round_trips(fx in 1.0f64..2000.0, fy in 1.0f64..2000.0, cx in 0.0f64..1000.0,
                                   cy in 0.0f64..1000.0, w in 1u32..4000, h in 1u32..4000, frame in "[a-z]{0,9}") {
            let m = CameraInfoMsg::pinhole(Header { stamp: Time::default(), frame_id: frame }, w, h, fx, fy, cx, cy);
            prop_assert_eq!(CameraInfoMsg::decode(&m.encode()).unwrap(), m);
        }

        #[test]
        fn joint_states_round_trip(names in proptest::collection::vec("[a-z]{1,8}", 0..4),
                                   pos in proptest::collection::vec(-1e6f64..1e6, 0..4)) {
            let m = JointStateMsg { header: Header::default(), name: names, position: pos.clone(), velocity: pos, effort: vec![] };
            prop_assert_eq!(JointStateMsg::decode(&m.encode()).unwrap(), m);
        }

        #[test]
        fn no_payload_panics_the_decoders(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let mut b = ENCAPSULATION_CDR_LE.to_vec();
            b.extend_from_slice(&bytes);
            let _ = DepthImageMsg::decode(&b);
            let _ = CameraInfoMsg::decode(&b);
            let _ = JointStateMsg::decode(&b);
        }
    }
}
