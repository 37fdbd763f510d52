//! FSR sampling: dead zone, sensor-fault detection and the force-limit prediction.
//!
//! The paper's sensing module puts the FSR in a voltage divider with R_M (10 kΩ or 3 kΩ) from
//! V+ = 5 V, so V_out — and the ADC reading — rises with force. Contact is a reading more than the
//! dead zone (Δ5 ADC counts in the paper) above the rest reading. Sensor faults, during which no
//! contact is reported:
//! - at the low rail for `fsr_fault_ms` (open / disconnected);
//! - at the high rail (`full scale − fsr_high_rail_margin_adc` and above) for `fsr_short_ms`
//!   (shorted);
//! - stuck: a reading above rest + dead zone unchanged while the closure estimate moved by
//!   `fsr_stuck_travel_permille` during a close;
//! - an impossible jump of more than `fsr_max_jump_adc` between two samples (reported for that
//!   sample; the core latches it).

use crate::config::FirmwareConfig;

/// Which rail a faulty reading sits at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rail {
    /// Low rail: sensor open / disconnected.
    Low,
    /// High rail: sensor shorted.
    High,
}

/// FSR state between samples.
#[derive(Debug, Clone, Copy, Default)]
pub struct FsrMonitor {
    at_rail_since: Option<(Rail, u64)>,
    fault: Option<Rail>,
    contact: bool,
    last_adc: u16,
    prev_adc: Option<u16>,
    jump: bool,
    stuck_ref: Option<(u16, u16)>,
    stuck: bool,
    rate_ref: Option<(u16, u64)>,
    rate_milli_per_ms: i64,
}

impl FsrMonitor {
    /// Feeds one reading; `closing` says whether the servo is closing now and
    /// `closure_permille` is the closure estimate (for the stuck check).
    pub fn update(
        &mut self,
        adc: u16,
        now_ms: u64,
        cfg: &FirmwareConfig,
        closing: bool,
        closure_permille: u16,
    ) {
        self.jump = self
            .prev_adc
            .is_some_and(|p| p.abs_diff(adc) > cfg.fsr_max_jump_adc);
        self.prev_adc = Some(adc);
        self.last_adc = adc;
        let full = cfg.adc_full_scale();
        let rail = if adc >= full.saturating_sub(cfg.fsr_high_rail_margin_adc) {
            Some(Rail::High)
        } else if cfg.fsr_open_detect && adc <= cfg.fsr_low_rail_adc {
            Some(Rail::Low)
        } else {
            None
        };
        let persist = |r: Rail| match r {
            Rail::High => u64::from(cfg.fsr_short_ms),
            Rail::Low => u64::from(cfg.fsr_fault_ms),
        };
        match (rail, self.at_rail_since) {
            (None, _) => {
                self.at_rail_since = None;
                self.fault = None;
            }
            (Some(r), Some((prev, since))) if prev == r => {
                if now_ms.saturating_sub(since) + 1 >= persist(r) {
                    self.fault = Some(r);
                }
            }
            (Some(r), _) => {
                self.at_rail_since = Some((r, now_ms));
                self.fault = None;
                if persist(r) <= 1 {
                    self.fault = Some(r);
                }
            }
        }
        let threshold = u32::from(cfg.board.fsr_rest_adc) + u32::from(cfg.board.fsr_dead_zone);
        let above = u32::from(adc) > threshold;
        // Stuck: latched until the reading changes (stopping the close must not clear it).
        if above && rail.is_none() {
            match self.stuck_ref {
                Some((a, c0)) if a == adc => {
                    if closing && closure_permille.abs_diff(c0) >= cfg.fsr_stuck_travel_permille {
                        self.stuck = true;
                    }
                }
                _ => {
                    self.stuck_ref = closing.then_some((adc, closure_permille));
                    self.stuck = false;
                }
            }
        } else {
            self.stuck_ref = None;
            self.stuck = false;
        }
        // Rate over ≥ 10 ms windows, for the prediction.
        match self.rate_ref {
            Some((a, t)) if now_ms.saturating_sub(t) >= 10 => {
                let dt = now_ms.saturating_sub(t) as i64;
                self.rate_milli_per_ms = (i64::from(adc) - i64::from(a)) * 1000 / dt;
                self.rate_ref = Some((adc, now_ms));
            }
            Some(_) => {}
            None => self.rate_ref = Some((adc, now_ms)),
        }
        self.contact = self.fault.is_none() && rail.is_none() && above;
    }

    /// The current rail fault, if any.
    pub fn fault(&self) -> Option<Rail> {
        self.fault
    }

    /// Whether the last reading jumped by more than `fsr_max_jump_adc` from the one before.
    pub fn jumped(&self) -> bool {
        self.jump
    }

    /// Whether the reading is stuck while the glove closes.
    pub fn stuck(&self) -> bool {
        self.stuck
    }

    /// Whether the fingertip is in contact (reading above rest + dead zone, sensor healthy).
    pub fn contact(&self) -> bool {
        self.contact
    }

    /// The last raw reading.
    pub fn adc(&self) -> u16 {
        self.last_adc
    }

    /// The reading `lead_ms` ahead at the current rate of rise (never below the reading).
    pub fn predicted_adc(&self, lead_ms: u16) -> u32 {
        let rise = (self.rate_milli_per_ms.max(0) * i64::from(lead_ms) / 1000) as u32;
        u32::from(self.last_adc) + rise
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use exograsp_protocol::BoardConfig;

    fn cfg() -> FirmwareConfig {
        FirmwareConfig {
            board: BoardConfig {
                fsr_rest_adc: 10,
                fsr_dead_zone: 5,
                ..BoardConfig::default()
            },
            ..FirmwareConfig::default()
        }
    }

    impl FsrMonitor {
        fn update_at(&mut self, adc: u16, now_ms: u64, cfg: &FirmwareConfig) {
            self.update(adc, now_ms, cfg, false, 0);
        }
    }

    #[test]
    fn dead_zone_of_five_counts() {
        let c = cfg();
        let mut m = FsrMonitor::default();
        m.update_at(15, 0, &c);
        assert!(!m.contact(), "rest + dead zone is still no contact");
        m.update_at(16, 1, &c);
        assert!(m.contact());
    }

    #[test]
    fn rails_become_faults_after_persisting() {
        let c = cfg();
        let mut m = FsrMonitor::default();
        m.update_at(1021, 0, &c);
        assert_eq!(m.fault(), None);
        assert!(!m.contact(), "a rail reading is never contact");
        m.update_at(1022, 1, &c);
        assert_eq!(
            m.fault(),
            Some(Rail::High),
            "two samples at 1021..=1023: short"
        );
        m.update_at(500, 260, &c);
        assert_eq!(m.fault(), None);
        assert!(m.contact());
        m.update_at(0, 300, &c);
        m.update_at(0, 550, &c);
        assert_eq!(m.fault(), Some(Rail::Low));
        let no_open = FirmwareConfig {
            fsr_open_detect: false,
            ..c
        };
        m.update_at(0, 600, &no_open);
        assert_eq!(m.fault(), None);
    }

    #[test]
    fn twelve_bit_full_scale() {
        let c = FirmwareConfig {
            adc_bits: 12,
            ..cfg()
        };
        assert_eq!(c.adc_full_scale(), 4095);
        let mut m = FsrMonitor::default();
        m.update_at(1023, 0, &c);
        m.update_at(1023, 1000, &c);
        assert_eq!(m.fault(), None, "1023 is mid-scale on a 12-bit ADC");
    }

    #[test]
    fn jumps_stuck_readings_and_prediction() {
        let c = cfg();
        let mut m = FsrMonitor::default();
        m.update_at(100, 0, &c);
        m.update_at(600, 1, &c);
        assert!(m.jumped());
        m.update_at(610, 2, &c);
        assert!(!m.jumped());
        // Stuck: 300 counts while the closure moves 0 → 100 ‰ during a close.
        let mut m = FsrMonitor::default();
        for k in 0..=100u16 {
            m.update(300, u64::from(k), &c, true, k);
        }
        assert!(m.stuck());
        m.update(301, 101, &c, true, 101);
        assert!(!m.stuck(), "a changing reading is not stuck");
        // Not closing: no stuck check.
        let mut m = FsrMonitor::default();
        for k in 0..=200u16 {
            m.update(300, u64::from(k), &c, false, k);
        }
        assert!(!m.stuck());
        // Prediction: rising 2 counts per ms, 60 ms ahead → +120.
        let mut m = FsrMonitor::default();
        for k in 0..=40u16 {
            m.update_at(100 + 2 * k, u64::from(k), &c);
        }
        assert_eq!(m.predicted_adc(60), 180 + 120);
    }
}
