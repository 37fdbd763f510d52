//! Debounced buttons and the push-button mode.
//!
//! A [`Debouncer`] samples a raw level at the caller's step times and accepts a new level only
//! after it has been seen *continuously* for `debounce_ms`; shorter bounces are ignored. Each
//! accepted change is an edge.
//!
//! Push-button mode (Section II-D, after Alicea et al.): a grasp-button press starts closing
//! (from Idle, or from Releasing to re-grasp); a release-button press opens (handled for every
//! mode by the controller). If both presses land in the same step, release wins.

use serde::{Deserialize, Serialize};

use crate::cycle::GraspCycle;
use crate::error::{check_range, ControlError};
use crate::event::{Phase, Reason, StepCtx};

/// Debounce time of the buttons.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ButtonConfig {
    /// A level must be stable this long to count, ms. Default 30 ms.
    pub debounce_ms: f64,
}

impl Default for ButtonConfig {
    fn default() -> Self {
        Self { debounce_ms: 30.0 }
    }
}

impl ButtonConfig {
    /// Checks every field against its safe range (`debounce_ms` 0..=200 ms); `field` is the
    /// path of this value in the configuration.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        check_range(
            &format!("{field}.debounce_ms"),
            self.debounce_ms,
            0.0,
            200.0,
            "ms",
        )
    }
}

/// An accepted level change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    /// Released → pressed.
    Pressed,
    /// Pressed → released.
    Released,
}

/// Time-based debouncer of one button (starts released).
#[derive(Debug, Clone, PartialEq)]
pub struct Debouncer {
    debounce_s: f64,
    stable: bool,
    candidate: bool,
    candidate_since_s: f64,
}

impl Debouncer {
    /// A released button with the given debounce time, ms.
    pub fn new(debounce_ms: f64) -> Self {
        Self {
            debounce_s: debounce_ms.max(0.0) / 1000.0,
            stable: false,
            candidate: false,
            candidate_since_s: 0.0,
        }
    }

    /// The debounced level.
    pub fn pressed(&self) -> bool {
        self.stable
    }

    /// Samples the raw level at `now_s`; returns the edge if the debounced level changed.
    pub fn update(&mut self, raw: bool, now_s: f64) -> Option<Edge> {
        if raw != self.candidate {
            self.candidate = raw;
            self.candidate_since_s = now_s;
        }
        if self.candidate != self.stable
            && now_s - self.candidate_since_s >= self.debounce_s - crate::TIME_EPS_S
        {
            self.stable = self.candidate;
            return Some(if self.stable {
                Edge::Pressed
            } else {
                Edge::Released
            });
        }
        None
    }
}

/// Push-button mode trigger: a debounced grasp press closes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PushButtonMode;

impl PushButtonMode {
    /// Applies a grasp press (`grasp_pressed` = a [`Edge::Pressed`] of the grasp button this
    /// step) when `motor_state` is true: Idle or Releasing → Closing.
    pub fn step(
        &mut self,
        grasp_pressed: bool,
        motor_state: bool,
        cycle: &mut GraspCycle,
        ctx: &mut StepCtx<'_>,
    ) {
        if grasp_pressed && motor_state && matches!(cycle.phase(), Phase::Idle | Phase::Releasing) {
            cycle.transition(Phase::Closing, Reason::GraspButton, ctx);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn bounce_shorter_than_debounce_is_ignored() {
        let mut d = Debouncer::new(30.0);
        // 10 ms bounces at 1 kHz sampling.
        let mut t = 0.0;
        for k in 0..100 {
            let raw = (k / 10) % 2 == 1; // toggles every 10 ms
            assert_eq!(d.update(raw, t), None, "t={t}");
            t += 0.001;
        }
        assert!(!d.pressed());
    }

    #[test]
    fn press_is_accepted_after_exactly_the_debounce_time() {
        let mut d = Debouncer::new(30.0);
        assert_eq!(d.update(false, 0.0), None);
        assert_eq!(d.update(true, 0.100), None);
        assert_eq!(d.update(true, 0.129), None);
        assert_eq!(d.update(true, 0.130), Some(Edge::Pressed));
        assert_eq!(d.update(true, 0.200), None, "one edge per change");
        assert_eq!(d.update(false, 0.300), None);
        assert_eq!(d.update(true, 0.310), None, "release bounce ignored");
        assert_eq!(d.update(false, 0.320), None);
        assert_eq!(d.update(false, 0.349), None);
        assert_eq!(d.update(false, 0.350), Some(Edge::Released));
    }

    proptest! {
        /// Edges alternate, and no edge follows a raw change by less than the debounce time.
        #[test]
        fn edges_alternate_and_respect_debounce(levels in proptest::collection::vec(any::<bool>(), 1..300)) {
            let mut d = Debouncer::new(20.0);
            let mut last_change = 0.0;
            let mut prev_raw = false;
            let mut expect = Edge::Pressed;
            for (i, raw) in levels.into_iter().enumerate() {
                let t = i as f64 * 0.005;
                if raw != prev_raw { last_change = t; prev_raw = raw; }
                if let Some(e) = d.update(raw, t) {
                    prop_assert_eq!(e, expect);
                    prop_assert!(t - last_change >= 0.020 - 1e-9);
                    expect = if e == Edge::Pressed { Edge::Released } else { Edge::Pressed };
                }
            }
        }
    }
}
