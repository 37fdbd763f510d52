//! The librealsense backends (feature `realsense`): a live camera through `realsense-rust`, and
//! librealsense's own playback device for a `.bag` / `.db3` recording.
//!
//! Both are [`CameraBackend`]s driven by [`LiveSource`], so they share its timeouts, duplicate
//! dropping and (for cameras) reconnection. Values are read from librealsense, never assumed:
//! intrinsics from the depth stream profile, the depth unit from the depth sensor's
//! `Depth_Units` option. librealsense keeps both as `f32`; they are widened by their shortest
//! decimal form ([`crate::msg::f32_as_decimal`]: 0.001f32 → 0.001), as the pure-Rust readers do,
//! so both paths give identical [`Intrinsics`].

use std::collections::HashSet;
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::time::Duration;

use exograsp_core::Intrinsics;
use exograsp_io::source::SourceError;
use realsense_rust::base::Rs2Intrinsics;
use realsense_rust::config::Config;
use realsense_rust::context::Context;
use realsense_rust::device::Device;
use realsense_rust::frame::{CompositeFrame, DepthFrame, FrameEx, PixelKind};
use realsense_rust::kind::{Rs2CameraInfo, Rs2Extension, Rs2Format, Rs2Option, Rs2StreamKind};
use realsense_rust::pipeline::{ActivePipeline, FrameWaitError, InactivePipeline};
use realsense_rust::sensor::Sensor;

use super::spec::CameraSpec;
use super::supervisor::{
    CameraBackend, CameraError, LiveSource, RawFrame, ReconnectPolicy, StreamInfo, WallClock,
};
use crate::msg::f32_as_decimal;

/// Opens `realsense[:SERIAL][?…]` as a supervised live source; the camera is opened (or reset)
/// at once, so a missing camera or an unsupported profile is reported here.
pub fn open_camera(spec: CameraSpec) -> Result<LiveSource<RealSenseCamera>, SourceError> {
    let (timeout, rate, reset, policy) = (
        spec.timeout,
        spec.rate_hz,
        spec.hardware_reset,
        spec.reconnect.clone(),
    );
    let camera = RealSenseCamera::new(spec)?;
    let mut source = LiveSource::new(camera, WallClock::default(), timeout, rate, reset, policy);
    source.start()?;
    Ok(source)
}

/// Opens `realsense-bag:FILE`: the recording played by librealsense's playback device, not in
/// real time (every frame, as fast as they are read).
pub fn open_playback(path: &Path) -> Result<LiveSource<Playback>, SourceError> {
    let policy = ReconnectPolicy {
        max_attempts: Some(0),
        ..ReconnectPolicy::default()
    };
    let playback = Playback {
        path: path.to_path_buf(),
        device: None,
        depth_unit_m: 0.001,
    };
    let mut source = LiveSource::new(
        playback,
        WallClock::default(),
        Duration::from_secs(2),
        None,
        false,
        policy,
    );
    source.start()?;
    Ok(source)
}

fn context() -> Result<Context, CameraError> {
    Context::new().map_err(|e| {
        CameraError::Fatal(format!(
            "librealsense cannot start: {e} (is librealsense2 installed? see docs/realsense.md)"
        ))
    })
}

/// A live RealSense camera streaming one depth profile.
pub struct RealSenseCamera {
    spec: CameraSpec,
    context: Context,
    /// The serial actually opened (kept so that a reconnect opens the same camera).
    serial: Option<String>,
    pipeline: Option<ActivePipeline>,
    depth_unit_m: f64,
}

impl RealSenseCamera {
    /// A camera for `spec`, not yet opened.
    pub fn new(spec: CameraSpec) -> Result<Self, SourceError> {
        let origin = spec_origin(spec.serial.as_deref());
        let context = context().map_err(|e| SourceError {
            origin,
            message: e.to_string(),
            recoverable: false,
        })?;
        Ok(Self {
            serial: spec.serial.clone(),
            spec,
            context,
            pipeline: None,
            depth_unit_m: 0.001,
        })
    }

    /// The connected cameras as `(serial, name)`.
    fn connected(&self) -> Vec<(Device, String, String)> {
        self.context
            .query_devices(HashSet::new())
            .into_iter()
            .map(|d| {
                let info = |i| {
                    d.info(i)
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default()
                };
                let (serial, name) = (info(Rs2CameraInfo::SerialNumber), info(Rs2CameraInfo::Name));
                (d, serial, name)
            })
            .collect()
    }

    fn find(&self) -> Result<(Device, String, String), CameraError> {
        let mut devices = self.connected();
        let listing = |devices: &[(Device, String, String)]| {
            if devices.is_empty() {
                "no RealSense camera is connected".to_string()
            } else {
                let list: Vec<String> = devices
                    .iter()
                    .map(|(_, s, n)| format!("{s} ({n})"))
                    .collect();
                format!("connected: {}", list.join(", "))
            }
        };
        let index = match &self.serial {
            Some(wanted) => devices.iter().position(|(_, s, _)| s == wanted),
            None => (!devices.is_empty()).then_some(0),
        };
        match index {
            Some(i) => Ok(devices.swap_remove(i)),
            None => Err(CameraError::NotFound(match &self.serial {
                Some(s) => format!("no camera with serial {s}; {}", listing(&devices)),
                None => listing(&devices),
            })),
        }
    }
}

fn spec_origin(serial: Option<&str>) -> String {
    match serial {
        Some(s) => format!("realsense:{s}"),
        None => "realsense".to_string(),
    }
}

fn depth_sensor(device: &Device) -> Option<Sensor> {
    device
        .sensors()
        .into_iter()
        .find(|s| s.extension() == Rs2Extension::DepthSensor)
}

/// The Z16 depth profiles a sensor offers, as `(width, height, fps)`, sorted.
fn depth_profiles(sensor: &Sensor) -> Vec<(usize, usize, i32)> {
    let mut profiles: Vec<_> = sensor
        .stream_profiles()
        .iter()
        .filter(|p| p.kind() == Rs2StreamKind::Depth && p.format() == Rs2Format::Z16)
        .filter_map(|p| {
            p.intrinsics()
                .ok()
                .map(|k| (k.width(), k.height(), p.framerate()))
        })
        .collect();
    profiles.sort_unstable();
    profiles.dedup();
    profiles
}

/// Intrinsics Φ (eq. 2) from librealsense's `rs2_intrinsics` (`ppx`, `ppy` are c_x, c_y).
pub fn intrinsics_from_rs2(k: &Rs2Intrinsics) -> Result<Intrinsics, String> {
    let to_u32 = |v: usize| u32::try_from(v).map_err(|_| format!("image size {v} out of range"));
    let intrinsics = Intrinsics {
        width: to_u32(k.width())?,
        height: to_u32(k.height())?,
        fx: f32_as_decimal(k.fx()),
        fy: f32_as_decimal(k.fy()),
        cx: f32_as_decimal(k.ppx()),
        cy: f32_as_decimal(k.ppy()),
    };
    intrinsics.validate().map_err(|e| e.to_string())?;
    Ok(intrinsics)
}

/// A librealsense depth frame as a [`RawFrame`] (row-major Z16, stride honoured).
fn raw_frame(frame: &DepthFrame, fallback_unit_m: f64) -> Result<RawFrame, CameraError> {
    let bad = |what: String| CameraError::Disconnected(format!("bad depth frame: {what}"));
    let (w, h) = (frame.width(), frame.height());
    let mut data = Vec::with_capacity(w * h);
    for row in 0..h {
        for col in 0..w {
            match frame.get_unchecked(col, row) {
                PixelKind::Z16 { depth } => data.push(*depth),
                other => return Err(bad(format!("pixel format {other:?}, expected Z16"))),
            }
        }
    }
    let k = frame
        .stream_profile()
        .intrinsics()
        .map_err(|e| bad(format!("no intrinsics: {e}")))?;
    let intrinsics = intrinsics_from_rs2(&k).map_err(bad)?;
    let depth_unit_m = frame
        .depth_units()
        .map(f32_as_decimal)
        .unwrap_or(fallback_unit_m);
    Ok(RawFrame {
        width: intrinsics.width,
        height: intrinsics.height,
        data,
        depth_unit_m,
        intrinsics,
        frame_number: frame.frame_number(),
        timestamp_ms: frame.timestamp(),
    })
}

/// The first depth frame of a frameset.
fn depth_of(frames: CompositeFrame, unit_m: f64) -> Result<RawFrame, CameraError> {
    match frames.frames_of_type::<DepthFrame>().first() {
        Some(depth) => raw_frame(depth, unit_m),
        None => Err(CameraError::Disconnected(
            "frameset without a depth frame".into(),
        )),
    }
}

/// The stream info of a started pipeline.
fn stream_info(
    pipeline: &ActivePipeline,
    serial: String,
    name: String,
    depth_unit_m: f64,
) -> Result<StreamInfo, CameraError> {
    let depth = pipeline
        .profile()
        .streams()
        .iter()
        .find(|p| p.kind() == Rs2StreamKind::Depth)
        .ok_or_else(|| CameraError::Fatal("the started pipeline has no depth stream".into()))?;
    let k = depth
        .intrinsics()
        .map_err(|e| CameraError::Fatal(format!("depth stream without intrinsics: {e}")))?;
    Ok(StreamInfo {
        serial,
        name,
        fps: f64::from(depth.framerate()),
        intrinsics: intrinsics_from_rs2(&k).map_err(CameraError::Fatal)?,
        depth_unit_m,
    })
}

fn wait(pipeline: &mut ActivePipeline, timeout: Duration) -> Result<CompositeFrame, CameraError> {
    pipeline.wait(Some(timeout)).map_err(|e| match e {
        FrameWaitError::DidTimeoutBeforeFrameArrival => CameraError::Timeout,
        other => CameraError::Disconnected(other.to_string()),
    })
}

impl CameraBackend for RealSenseCamera {
    fn open(&mut self) -> Result<StreamInfo, CameraError> {
        self.close();
        let (device, serial, name) = self.find()?;
        let sensor = depth_sensor(&device)
            .ok_or_else(|| CameraError::Fatal(format!("{name} ({serial}) has no depth sensor")))?;
        let (s, w, h, fps) = (&self.spec, self.spec.width, self.spec.height, self.spec.fps);
        let profiles = depth_profiles(&sensor);
        if !profiles
            .iter()
            .any(|&(pw, ph, pf)| (pw, ph) == (w as usize, h as usize) && pf == fps as i32)
        {
            let list: Vec<String> = profiles
                .iter()
                .map(|(pw, ph, pf)| format!("{pw}x{ph}@{pf}"))
                .collect();
            return Err(CameraError::Fatal(format!(
                "{name} ({serial}) has no {} depth profile; it offers {} (for a lower rate \
                 use `rate=`, e.g. `realsense?rate=10` for 10 fps from 30)",
                s.profile_name(),
                list.join(", ")
            )));
        }
        self.depth_unit_m = sensor
            .get_option(Rs2Option::DepthUnits)
            .map(f32_as_decimal)
            .unwrap_or(0.001);
        drop(sensor);
        drop(device);
        let serial_c = CString::new(serial.clone())
            .map_err(|_| CameraError::Fatal(format!("serial {serial:?} contains NUL")))?;
        let mut config = Config::new();
        config
            .enable_device_from_serial(&serial_c)
            .and_then(|c| c.disable_all_streams())
            .and_then(|c| {
                c.enable_stream(
                    Rs2StreamKind::Depth,
                    None,
                    w as usize,
                    h as usize,
                    Rs2Format::Z16,
                    fps as usize,
                )
            })
            .map_err(|e| CameraError::Fatal(format!("cannot configure the stream: {e}")))?;
        let inactive = InactivePipeline::try_from(&self.context)
            .map_err(|e| CameraError::Fatal(format!("cannot create a pipeline: {e}")))?;
        let pipeline = inactive.start(Some(config)).map_err(|e| {
            CameraError::Disconnected(format!(
                "cannot start {} on {name} ({serial}): {e} (is another program using it?)",
                s.profile_name()
            ))
        })?;
        let info = stream_info(&pipeline, serial.clone(), name, self.depth_unit_m)?;
        self.serial = Some(serial);
        self.pipeline = Some(pipeline);
        Ok(info)
    }

    fn wait_frame(&mut self, timeout: Duration) -> Result<RawFrame, CameraError> {
        let pipeline = self
            .pipeline
            .as_mut()
            .ok_or_else(|| CameraError::Disconnected("the stream is not open".into()))?;
        depth_of(wait(pipeline, timeout)?, self.depth_unit_m)
    }

    fn close(&mut self) {
        if let Some(pipeline) = self.pipeline.take() {
            drop(pipeline.stop());
        }
    }

    fn hardware_reset(&mut self) -> Result<(), CameraError> {
        self.close();
        let (device, _, _) = self.find()?;
        device.hardware_reset();
        Ok(())
    }

    fn origin(&self) -> String {
        spec_origin(self.serial.as_deref())
    }
}

/// A recording played through librealsense's playback device, not in real time.
pub struct Playback {
    path: PathBuf,
    device: Option<ffi::PlaybackDevice>,
    depth_unit_m: f64,
}

impl CameraBackend for Playback {
    fn open(&mut self) -> Result<StreamInfo, CameraError> {
        self.device = None;
        let device = ffi::PlaybackDevice::open(&self.path).map_err(|e| {
            let hint = match crate::sniff(&self.path) {
                Ok(crate::Format::Ros2Db3) => {
                    " (a ROS 2 .db3 recording needs librealsense 2.57 or newer; `bag:FILE` reads \
                     it in pure Rust)"
                }
                _ => "",
            };
            CameraError::Fatal(format!("{e}{hint}"))
        })?;
        let depth_unit_m = device.depth_unit_m().map_or(0.001, f32_as_decimal);
        self.depth_unit_m = depth_unit_m;
        let (fps, k) = device.depth_profile().map_err(CameraError::Fatal)?;
        let info = StreamInfo {
            serial: device.serial(),
            name: device.name(),
            fps,
            intrinsics: intrinsics_from_rs2(&k).map_err(CameraError::Fatal)?,
            depth_unit_m,
        };
        self.device = Some(device);
        Ok(info)
    }

    fn wait_frame(&mut self, timeout: Duration) -> Result<RawFrame, CameraError> {
        let device = self
            .device
            .as_mut()
            .ok_or_else(|| CameraError::Disconnected("the playback is not open".into()))?;
        // Wait in slices so that the end of the file is noticed soon after the last frame.
        let slice = Duration::from_millis(50);
        let mut waited = Duration::ZERO;
        loop {
            if let Some(frames) = device.try_wait(slice).map_err(CameraError::Disconnected)? {
                return depth_of(frames, self.depth_unit_m);
            }
            if device.stopped().map_err(CameraError::Disconnected)? {
                return Err(CameraError::EndOfStream);
            }
            waited += slice;
            if waited >= timeout {
                return Err(CameraError::Timeout);
            }
        }
    }

    fn close(&mut self) {
        self.device = None;
    }

    fn hardware_reset(&mut self) -> Result<(), CameraError> {
        Err(CameraError::Fatal(
            "a recording cannot be hardware-reset".into(),
        ))
    }

    fn origin(&self) -> String {
        format!("realsense-bag:{}", self.path.display())
    }
}

/// The few librealsense calls `realsense-rust` 1.3 does not wrap: a pipeline on a playback device
/// whose raw handle is needed for `rs2_playback_device_set_real_time`.
#[allow(unsafe_code)]
mod ffi {
    use std::ffi::{CStr, CString};
    use std::path::Path;
    use std::ptr::{self, NonNull};
    use std::time::Duration;

    use realsense_rust::base::Rs2Intrinsics;
    use realsense_rust::frame::CompositeFrame;
    use realsense_sys as sys;

    /// `Err(message)` if librealsense reported an error, freeing it.
    ///
    /// SAFETY (for callers): `*err` is null or an `rs2_error` librealsense just returned; it is
    /// null again afterwards, ready for the next call.
    unsafe fn check(err: &mut *mut sys::rs2_error, what: &str) -> Result<(), String> {
        if err.is_null() {
            return Ok(());
        }
        let err = std::mem::replace(err, ptr::null_mut());
        // SAFETY: a non-null rs2_error from librealsense has a NUL-terminated message until freed.
        let message = unsafe {
            let m = sys::rs2_get_error_message(err);
            let m = if m.is_null() {
                "unknown error".to_string()
            } else {
                CStr::from_ptr(m).to_string_lossy().into_owned()
            };
            sys::rs2_free_error(err);
            m
        };
        Err(format!("{what}: {message}"))
    }

    fn nonnull<T>(p: *mut T, what: &str) -> Result<NonNull<T>, String> {
        NonNull::new(p).ok_or_else(|| format!("{what}: librealsense returned null"))
    }

    /// A started pipeline playing one file. Dropping it stops and frees everything, in reverse
    /// order of creation.
    pub(super) struct PlaybackDevice {
        context: NonNull<sys::rs2_context>,
        pipeline: Option<NonNull<sys::rs2_pipeline>>,
        profile: Option<NonNull<sys::rs2_pipeline_profile>>,
        device: Option<NonNull<sys::rs2_device>>,
    }

    impl PlaybackDevice {
        /// Starts the depth stream of `path` with real-time playback off.
        pub(super) fn open(path: &Path) -> Result<Self, String> {
            let file = CString::new(path.as_os_str().as_encoded_bytes())
                .map_err(|_| "the path contains a NUL byte".to_string())?;
            if !path.is_file() {
                return Err("no such file".to_string());
            }
            let mut err = ptr::null_mut();
            // SAFETY: each call gets valid handles created above it and a fresh error slot; each
            // handle is owned by `this`, whose Drop frees it exactly once.
            unsafe {
                let ctx = sys::rs2_create_context(sys::RS2_API_VERSION as i32, &mut err);
                check(&mut err, "rs2_create_context")?;
                let mut this = Self {
                    context: nonnull(ctx, "rs2_create_context")?,
                    pipeline: None,
                    profile: None,
                    device: None,
                };
                let pipe = sys::rs2_create_pipeline(this.context.as_ptr(), &mut err);
                check(&mut err, "rs2_create_pipeline")?;
                let pipe = nonnull(pipe, "rs2_create_pipeline")?;
                this.pipeline = Some(pipe);
                let config = nonnull(sys::rs2_create_config(&mut err), "rs2_create_config");
                check(&mut err, "rs2_create_config")?;
                let config = config?;
                let started = (|| {
                    sys::rs2_config_enable_device_from_file_repeat_option(
                        config.as_ptr(),
                        file.as_ptr(),
                        0,
                        &mut err,
                    );
                    check(&mut err, "cannot open the recording")?;
                    sys::rs2_config_enable_stream(
                        config.as_ptr(),
                        sys::rs2_stream_RS2_STREAM_DEPTH,
                        -1,
                        0,
                        0,
                        sys::rs2_format_RS2_FORMAT_Z16,
                        0,
                        &mut err,
                    );
                    check(&mut err, "no Z16 depth stream")?;
                    let profile = sys::rs2_pipeline_start_with_config(
                        pipe.as_ptr(),
                        config.as_ptr(),
                        &mut err,
                    );
                    check(&mut err, "cannot play the recording")?;
                    nonnull(profile, "rs2_pipeline_start_with_config")
                })();
                sys::rs2_delete_config(config.as_ptr());
                let profile = started?;
                this.profile = Some(profile);
                let device = sys::rs2_pipeline_profile_get_device(profile.as_ptr(), &mut err);
                check(&mut err, "rs2_pipeline_profile_get_device")?;
                let device = nonnull(device, "rs2_pipeline_profile_get_device")?;
                this.device = Some(device);
                sys::rs2_playback_device_set_real_time(device.as_ptr(), 0, &mut err);
                check(&mut err, "rs2_playback_device_set_real_time")?;
                Ok(this)
            }
        }

        fn device(&self) -> Result<NonNull<sys::rs2_device>, String> {
            self.device.ok_or_else(|| "not playing".to_string())
        }

        /// The next frameset, `None` if none arrived within `timeout`.
        pub(super) fn try_wait(
            &mut self,
            timeout: Duration,
        ) -> Result<Option<CompositeFrame>, String> {
            let pipe = self.pipeline.ok_or_else(|| "not playing".to_string())?;
            let ms = u32::try_from(timeout.as_millis()).unwrap_or(u32::MAX);
            let mut frame = ptr::null_mut();
            let mut err = ptr::null_mut();
            // SAFETY: `pipe` is a started pipeline owned by self; a returned frame is owned by the
            // CompositeFrame, which releases it.
            unsafe {
                let got =
                    sys::rs2_pipeline_try_wait_for_frames(pipe.as_ptr(), &mut frame, ms, &mut err);
                check(&mut err, "waiting for a frame")?;
                Ok(match (got, NonNull::new(frame)) {
                    (0, _) | (_, None) => None,
                    (_, Some(f)) => Some(CompositeFrame::from(f)),
                })
            }
        }

        /// Whether the playback has reached the end of the file.
        pub(super) fn stopped(&self) -> Result<bool, String> {
            let device = self.device()?;
            let mut err = ptr::null_mut();
            // SAFETY: `device` is the playback device of the started pipeline.
            unsafe {
                let status = sys::rs2_playback_device_get_current_status(device.as_ptr(), &mut err);
                check(&mut err, "playback status")?;
                Ok(status == sys::rs2_playback_status_RS2_PLAYBACK_STATUS_STOPPED)
            }
        }

        /// Frame rate and intrinsics of the active depth stream.
        pub(super) fn depth_profile(&self) -> Result<(f64, Rs2Intrinsics), String> {
            let profile = self.profile.ok_or_else(|| "not playing".to_string())?;
            let mut err = ptr::null_mut();
            // SAFETY: the list and the profiles in it live until rs2_delete_stream_profiles_list;
            // nothing read from them is kept past it.
            unsafe {
                let list = sys::rs2_pipeline_profile_get_streams(profile.as_ptr(), &mut err);
                check(&mut err, "stream list")?;
                let list = nonnull(list, "stream list")?;
                let result = (|| {
                    let n = sys::rs2_get_stream_profiles_count(list.as_ptr(), &mut err);
                    check(&mut err, "stream count")?;
                    for i in 0..n {
                        let p = sys::rs2_get_stream_profile(list.as_ptr(), i, &mut err);
                        check(&mut err, "stream profile")?;
                        let (mut stream, mut format) = (0, 0);
                        let (mut index, mut uid, mut fps) = (0, 0, 0);
                        sys::rs2_get_stream_profile_data(
                            p,
                            &mut stream,
                            &mut format,
                            &mut index,
                            &mut uid,
                            &mut fps,
                            &mut err,
                        );
                        check(&mut err, "stream profile data")?;
                        if stream != sys::rs2_stream_RS2_STREAM_DEPTH {
                            continue;
                        }
                        let mut k = std::mem::zeroed::<sys::rs2_intrinsics>();
                        sys::rs2_get_video_stream_intrinsics(p, &mut k, &mut err);
                        check(&mut err, "depth intrinsics")?;
                        return Ok((f64::from(fps), Rs2Intrinsics(k)));
                    }
                    Err("the recording has no depth stream".to_string())
                })();
                sys::rs2_delete_stream_profiles_list(list.as_ptr());
                result
            }
        }

        /// The depth sensor's `Depth_Units` option, as recorded.
        pub(super) fn depth_unit_m(&self) -> Option<f32> {
            let device = self.device().ok()?;
            let mut err = ptr::null_mut();
            // SAFETY: sensors from the list are deleted before the list; `device` outlives both.
            unsafe {
                let list = sys::rs2_query_sensors(device.as_ptr(), &mut err);
                check(&mut err, "sensors").ok()?;
                let list = NonNull::new(list)?;
                let mut unit = None;
                let n = sys::rs2_get_sensors_count(list.as_ptr(), &mut err);
                if check(&mut err, "sensor count").is_ok() {
                    for i in 0..n {
                        let s = sys::rs2_create_sensor(list.as_ptr(), i, &mut err);
                        if check(&mut err, "sensor").is_err() || s.is_null() {
                            continue;
                        }
                        let option = sys::rs2_option_RS2_OPTION_DEPTH_UNITS;
                        let supported = sys::rs2_supports_option(s as *const _, option, &mut err);
                        if check(&mut err, "supports option").is_ok() && supported != 0 {
                            let v = sys::rs2_get_option(s as *const _, option, &mut err);
                            if check(&mut err, "depth units").is_ok() {
                                unit = Some(v);
                            }
                        }
                        sys::rs2_delete_sensor(s);
                        if unit.is_some() {
                            break;
                        }
                    }
                }
                sys::rs2_delete_sensor_list(list.as_ptr());
                unit
            }
        }

        fn info(&self, what: sys::rs2_camera_info) -> String {
            let Ok(device) = self.device() else {
                return String::new();
            };
            let mut err = ptr::null_mut();
            // SAFETY: the returned string belongs to the device, copied before it can go away.
            unsafe {
                if sys::rs2_supports_device_info(device.as_ptr(), what, &mut err) == 0
                    || check(&mut err, "device info").is_err()
                {
                    return String::new();
                }
                let s = sys::rs2_get_device_info(device.as_ptr(), what, &mut err);
                if check(&mut err, "device info").is_err() || s.is_null() {
                    return String::new();
                }
                CStr::from_ptr(s).to_string_lossy().into_owned()
            }
        }

        /// Serial number of the recorded camera.
        pub(super) fn serial(&self) -> String {
            self.info(sys::rs2_camera_info_RS2_CAMERA_INFO_SERIAL_NUMBER)
        }

        /// Name of the recorded camera.
        pub(super) fn name(&self) -> String {
            self.info(sys::rs2_camera_info_RS2_CAMERA_INFO_NAME)
        }
    }

    impl Drop for PlaybackDevice {
        fn drop(&mut self) {
            let mut err = ptr::null_mut();
            // SAFETY: every handle was created by librealsense in `open` and is freed once here,
            // the pipeline stopped before its profile, device and context go.
            unsafe {
                if let Some(d) = self.device.take() {
                    sys::rs2_delete_device(d.as_ptr());
                }
                if let Some(p) = self.pipeline {
                    if self.profile.is_some() {
                        sys::rs2_pipeline_stop(p.as_ptr(), &mut err);
                        let _ = check(&mut err, "stop");
                    }
                }
                if let Some(p) = self.profile.take() {
                    sys::rs2_delete_pipeline_profile(p.as_ptr());
                }
                if let Some(p) = self.pipeline.take() {
                    sys::rs2_delete_pipeline(p.as_ptr());
                }
                sys::rs2_delete_context(self.context.as_ptr());
            }
        }
    }
}
