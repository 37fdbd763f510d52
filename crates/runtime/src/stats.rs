//! Run statistics: per-frame latency (frame arrival → servo command), processing rate, detector
//! stage times.

use exograsp_core::scene::StageTimes;
use serde::Serialize;

use crate::inbox::InboxStats;

pub use exograsp_core::quantiles::{percentile, Quantiles};

/// Accumulates per-frame measurements in constant memory.
#[derive(Debug, Default)]
pub struct Stats {
    latency_ms: Quantiles,
    processing_ms: Quantiles,
    stages: [Quantiles; 7],
    viz_ms: Quantiles,
    frames: u64,
    first_frame_s: Option<f64>,
    last_frame_s: Option<f64>,
}

/// Medians of the detector's stages, ms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct StageMedians {
    /// Step 1.
    pub cloud: f64,
    /// Step 2.
    pub density: f64,
    /// Step 3.
    pub prosac: f64,
    /// Step 4.
    pub residual: f64,
    /// Step 5.
    pub dbscan: f64,
    /// Steps 6–7.
    pub scene: f64,
    /// All.
    pub total: f64,
}

/// The run summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Summary {
    /// Frames processed (detected and fed to the controller).
    pub frames_processed: u64,
    /// Delivery counters.
    pub delivery: InboxStats,
    /// Frames per second of loop time between the first and the last processed frame.
    pub processing_fps: Option<f64>,
    /// Latency frame arrival → servo command, p50, ms.
    pub latency_p50_ms: Option<f64>,
    /// p99, ms.
    pub latency_p99_ms: Option<f64>,
    /// Maximum, ms.
    pub latency_max_ms: Option<f64>,
    /// Processing only (the loop taking the frame → servo command), p50, ms.
    pub processing_p50_ms: Option<f64>,
    /// p99, ms.
    pub processing_p99_ms: Option<f64>,
    /// Detector stage medians, ms.
    pub stage_median_ms: Option<StageMedians>,
    /// With visualisation on: what handing a frame to it cost the loop (snapshot + hand-off,
    /// after the servo command), p50, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viz_handoff_p50_ms: Option<f64>,
    /// p99, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viz_handoff_p99_ms: Option<f64>,
    /// Loop time at the end, s.
    pub duration_s: f64,
}

impl Stats {
    /// Records a processed frame at loop time `now_s`: `latency_ms` from its arrival in the
    /// mailbox to the servo command, `processing_ms` from the loop taking it to the command.
    pub fn frame(
        &mut self,
        now_s: f64,
        latency_ms: f64,
        processing_ms: f64,
        times: Option<&StageTimes>,
    ) {
        self.frames += 1;
        self.processing_ms.push(processing_ms);
        self.first_frame_s.get_or_insert(now_s);
        self.last_frame_s = Some(now_s);
        self.latency_ms.push(latency_ms);
        if let Some(t) = times {
            for (v, x) in self.stages.iter_mut().zip([
                t.cloud, t.density, t.prosac, t.residual, t.dbscan, t.scene, t.total,
            ]) {
                v.push(x);
            }
        }
    }

    /// Records what handing a processed frame to the visualisation cost the loop, ms.
    pub fn viz_handoff(&mut self, ms: f64) {
        self.viz_ms.push(ms);
    }

    /// The summary so far.
    pub fn summary(&self, delivery: InboxStats, duration_s: f64) -> Summary {
        let med = |i: usize| self.stages[i].quantile(0.5).unwrap_or(0.0);
        let processing_fps = match (self.first_frame_s, self.last_frame_s) {
            (Some(a), Some(b)) if b > a && self.frames > 1 => {
                Some((self.frames - 1) as f64 / (b - a))
            }
            _ => None,
        };
        Summary {
            frames_processed: self.frames,
            delivery,
            processing_fps,
            latency_p50_ms: self.latency_ms.quantile(0.5),
            latency_p99_ms: self.latency_ms.quantile(0.99),
            latency_max_ms: self.latency_ms.quantile(1.0),
            processing_p50_ms: self.processing_ms.quantile(0.5),
            processing_p99_ms: self.processing_ms.quantile(0.99),
            stage_median_ms: (!self.stages[6].is_empty()).then(|| StageMedians {
                cloud: med(0),
                density: med(1),
                prosac: med(2),
                residual: med(3),
                dbscan: med(4),
                scene: med(5),
                total: med(6),
            }),
            viz_handoff_p50_ms: self.viz_ms.quantile(0.5),
            viz_handoff_p99_ms: self.viz_ms.quantile(0.99),
            duration_s,
        }
    }
}

fn ms(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.2} ms"))
}

impl Summary {
    /// The human-readable report (one line per topic).
    pub fn lines(&self) -> Vec<String> {
        let d = &self.delivery;
        let mut out = vec![format!(
            "frames: {} processed, {} dropped (newer frame arrived first), {} withheld by stall \
             injection, {} source errors; {} over {:.1} s of loop time",
            self.frames_processed,
            d.dropped,
            d.stalled,
            d.source_errors,
            self.processing_fps
                .map_or_else(|| "- fps".into(), |f| format!("{f:.1} fps")),
            self.duration_s
        )];
        out.push(format!(
            "latency frame -> servo command: p50 {}, p99 {}, max {} (of which processing: p50 \
             {}, p99 {})",
            ms(self.latency_p50_ms),
            ms(self.latency_p99_ms),
            ms(self.latency_max_ms),
            ms(self.processing_p50_ms),
            ms(self.processing_p99_ms)
        ));
        if let Some(c) = &d.camera {
            out.push(format!(
                "camera: {} frames handed on, {} duplicates dropped, {} missing (frame-number \
                 gaps), {} skipped for the rate, {} timeouts, {} disconnects, {} reconnects ({} \
                 failed reopens)",
                c.delivered,
                c.duplicates,
                c.gaps,
                c.rate_skipped,
                c.timeouts,
                c.disconnects,
                c.reconnects,
                c.failed_reopens
            ));
        }
        if let Some(s) = &self.stage_median_ms {
            out.push(format!(
                "detector stage medians: cloud {:.2}, density {:.2}, prosac {:.2}, residual {:.2}, \
                 dbscan {:.2}, scene {:.2}, total {:.2} ms",
                s.cloud, s.density, s.prosac, s.residual, s.dbscan, s.scene, s.total
            ));
        }
        if self.viz_handoff_p50_ms.is_some() {
            out.push(format!(
                "visualisation hand-off per frame (after the command): p50 {}, p99 {}",
                ms(self.viz_handoff_p50_ms),
                ms(self.viz_handoff_p99_ms)
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn processing_rate_from_first_to_last_frame() {
        let mut s = Stats::default();
        for i in 0..11 {
            s.frame(1.0 + i as f64 * 0.1, 2.0, 1.0, None);
        }
        let sum = s.summary(InboxStats::default(), 3.0);
        assert!((sum.processing_fps.unwrap() - 10.0).abs() < 1e-9);
        assert_eq!(sum.frames_processed, 11);
        assert!(sum.stage_median_ms.is_none());
        assert!(!sum.lines().iter().any(|l| l.starts_with("camera:")));
        // A live camera's counters get their own line.
        let camera = exograsp_io::source::StreamStats {
            delivered: 290,
            duplicates: 4,
            timeouts: 3,
            disconnects: 1,
            reconnects: 1,
            ..Default::default()
        };
        let sum = s.summary(
            InboxStats {
                camera: Some(camera),
                ..InboxStats::default()
            },
            3.0,
        );
        let line = sum
            .lines()
            .into_iter()
            .find(|l| l.starts_with("camera:"))
            .expect("camera line");
        assert!(
            line.contains("290 frames handed on")
                && line.contains("4 duplicates")
                && line.contains("3 timeouts")
                && line.contains("1 reconnects"),
            "{line}"
        );
    }
}
