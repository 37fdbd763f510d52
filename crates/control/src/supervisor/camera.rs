//! The camera's checks: frame numbers and timestamps, content repeats (frozen, replayed),
//! valid-pixel counts and plausible depth; the depth-stream faults of a step.

use super::machine::Raised;
use super::{Fault, FrameInfo, Supervisor, SupervisorInputs};
use crate::event::{EventKind, StepCtx};

impl Supervisor {
    fn frame_checks(&mut self, fi: &FrameInfo, now: f64, ctx: &mut StepCtx<'_>) {
        let mut bad = None;
        if let Some(last) = self.last_frame {
            if fi.frame == last {
                bad = Some(Fault::FrameRepeated);
            } else if fi.frame < last {
                bad = Some(Fault::FrameOutOfOrder);
            } else if fi.frame > last + 1 {
                ctx.push(EventKind::FramesDropped {
                    count: fi.frame - last - 1,
                });
            }
        }
        if let (Some(t), Some(prev)) = (fi.source_time_s, self.last_source_time_s) {
            if (t < prev || t.is_nan()) && bad.is_none() {
                bad = Some(Fault::FrameOutOfOrder);
            }
        }
        self.last_frame_bad_order = bad;
        if bad.is_some() {
            return;
        }
        self.last_frame = Some(fi.frame);
        if fi.source_time_s.is_some() {
            self.last_source_time_s = fi.source_time_s;
        }
        self.last_frame_s = now;
        let enough = fi.total_pixels > 0
            && fi.valid_pixels as f64 >= self.cfg.min_valid_pixel_fraction * fi.total_pixels as f64;
        self.invalid_run = if enough { 0 } else { self.invalid_run + 1 };
        // Content: only frames with enough valid pixels (blank frames at close range are all
        // alike and are counted as invalid instead).
        self.content_repeat = None;
        if !enough {
            self.frozen_run = 0;
            return;
        }
        if let Some(h) = fi.fingerprint {
            if self.history.last() == Some(&h) {
                self.frozen_run += 1;
            } else {
                self.frozen_run = 0;
                let n = self.history.len();
                self.content_repeat = self.history.iter().rposition(|&x| x == h).map(|i| n - i);
            }
            self.history.push(h);
            let cap = self.cfg.frame_history.max(2) as usize;
            if self.history.len() > cap {
                let excess = self.history.len() - cap;
                self.history.drain(..excess);
            }
        }
        let constant = fi
            .depth_range_mm
            .is_some_and(|(lo, hi)| fi.valid_pixels >= 2 && lo == hi);
        let out_of_range = fi.valid_pixels > 0
            && fi.out_of_range_pixels as f64
                > self.cfg.max_out_of_range_fraction * fi.valid_pixels as f64;
        self.implausible_run = if constant || out_of_range {
            self.implausible_run + 1
        } else {
            0
        };
        if self.implausible_run == 0 && self.frozen_run == 0 && self.content_repeat.is_none() {
            self.last_valid_frame_s = Some(now);
        }
    }

    /// The depth-stream faults of this step (camera modes only): stale, repeated, out of order,
    /// frozen, invalid, implausible.
    pub(super) fn check_depth(
        &mut self,
        inp: &SupervisorInputs<'_>,
        now: f64,
        ctx: &mut StepCtx<'_>,
        raised: &mut Raised,
    ) {
        if let Some(fi) = inp.frame {
            self.frame_checks(&fi, now, ctx);
        }
        if !inp.depth_required {
            return;
        }
        let cfg = &self.cfg;
        let age = now - self.last_frame_s;
        if age > cfg.stale_depth_timeout_s {
            raised.raise(
                Fault::StaleDepth,
                format!(
                    "no new frame for {age:.3} s (timeout {} s)",
                    cfg.stale_depth_timeout_s
                ),
            );
        }
        if let Some(f) = self.last_frame_bad_order {
            let (n, t) = inp
                .frame
                .map(|f| (f.frame, f.source_time_s))
                .unwrap_or((0, None));
            raised.raise(
                f,
                format!(
                    "frame {n} (source time {t:?} s) after frame {} (source time {:?} s)",
                    self.last_frame.unwrap_or_default(),
                    self.last_source_time_s
                ),
            );
        } else if let Some(k) = self.content_repeat {
            raised.raise(
                Fault::FrameOutOfOrder,
                format!(
                    "frame {} has the content of the frame {k} frames back",
                    self.last_frame.unwrap_or_default()
                ),
            );
        }
        if self.frozen_run + 1 >= cfg.frozen_frames_to_fault {
            raised.raise(
                Fault::FrameFrozen,
                format!(
                    "{} consecutive frames with identical content (limit {})",
                    self.frozen_run + 1,
                    cfg.frozen_frames_to_fault
                ),
            );
        }
        if self.invalid_run >= cfg.invalid_frames_to_fault {
            let (v, t) = inp
                .frame
                .map(|f| (f.valid_pixels, f.total_pixels))
                .unwrap_or((0, 0));
            raised.raise(
                Fault::InvalidFrame,
                format!(
                    "{} consecutive frames below {} valid pixels (last: {v} of {t})",
                    self.invalid_run, cfg.min_valid_pixel_fraction
                ),
            );
        }
        if self.implausible_run >= cfg.implausible_frames_to_fault {
            let r = inp.frame.and_then(|f| f.depth_range_mm);
            raised.raise(
                Fault::DepthImplausible,
                format!(
                    "{} consecutive frames with constant depth or depth outside {}..={} mm (last range {r:?} mm)",
                    self.implausible_run,
                    FrameInfo::SENSOR_MIN_DEPTH_MM,
                    FrameInfo::SENSOR_MAX_DEPTH_MM
                ),
            );
        }
    }
}
