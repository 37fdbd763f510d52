//! Board-fixed configuration (what the host cannot change over the link).

use exograsp_protocol::{board_id, BoardConfig};

/// Firmware version reported in the handshake (major, minor, patch).
pub const FIRMWARE_VERSION: [u8; 3] = [0, 1, 0];

/// Configuration fixed when the firmware is built or started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FirmwareConfig {
    /// Run-time configuration in force at power-up (the host may replace it with `SetConfig`).
    pub board: BoardConfig,
    /// ADC resolution of the FSR input in bits: 10 on an Arduino Uno, 12 on an ESP32.
    pub adc_bits: u8,
    /// Board identifier reported in the handshake ([`board_id`]).
    pub board_id: u8,
    /// A reading at a rail must persist this long before it is a sensor fault.
    pub fsr_fault_ms: u16,
    /// Readings at or below this are at the low rail (FSR open / disconnected).
    ///
    /// In the paper's divider (FSR between V+ and the ADC pin, R_M to ground) an unloaded FSR
    /// (> 1 MΩ) already reads within a few counts of 0, so open detection needs the reading to
    /// sit exactly on the rail; set [`Self::fsr_open_detect`] to `false` if a board's unloaded
    /// sensor reads 0.
    pub fsr_low_rail_adc: u16,
    /// Whether low-rail (open sensor) detection is on.
    pub fsr_open_detect: bool,
    /// Readings at or above `full scale − this` are at the high rail (FSR shorted). Default 2
    /// (1021..=1023 on a 10-bit ADC).
    pub fsr_high_rail_margin_adc: u16,
    /// A reading at the high rail must persist this long before it is `FSR_SHORT` (which
    /// disarms and releases). Default 2 ms: two samples at the 1 kHz tick.
    pub fsr_short_ms: u16,
    /// Two consecutive readings further apart than this are `FSR_IMPLAUSIBLE`, counts.
    /// Default 400 (the glove adds ≈2 counts per ms at full speed).
    pub fsr_max_jump_adc: u16,
    /// A reading above rest + dead zone that does not change by a single count while the
    /// closure estimate moves this far is `FSR_STUCK`, per-mille. Default 100.
    pub fsr_stuck_travel_permille: u16,
    /// Force limit on the FSR reading, counts: closing stops when the predicted reading
    /// reaches it (0 = off). Default 934 (10 N with the paper's 10 kΩ divider, 5 V, 10-bit ADC
    /// and the FSR 402 power law — the host's default `servo.force_limit_n`).
    pub fsr_limit_adc: u16,
    /// Below the limit, closing slows down linearly over this many counts. Default 62
    /// (5 N → 10 N with the same circuit: the last 50 % of the force).
    pub fsr_slow_band_adc: u16,
    /// The reading is predicted this far ahead from its rate (servo lag), ms. Default 60.
    pub fsr_lead_ms: u16,
}

impl Default for FirmwareConfig {
    fn default() -> Self {
        Self {
            board: BoardConfig::default(),
            adc_bits: 10,
            board_id: board_id::VIRTUAL,
            fsr_fault_ms: 250,
            fsr_low_rail_adc: 0,
            fsr_open_detect: true,
            fsr_high_rail_margin_adc: 2,
            fsr_short_ms: 2,
            fsr_max_jump_adc: 400,
            fsr_stuck_travel_permille: 100,
            fsr_limit_adc: 934,
            fsr_slow_band_adc: 62,
            fsr_lead_ms: 60,
        }
    }
}

impl FirmwareConfig {
    /// Largest ADC reading (`2^adc_bits − 1`), capped at 16 bits.
    pub fn adc_full_scale(&self) -> u16 {
        let bits = u32::from(self.adc_bits.clamp(1, 16));
        ((1u32 << bits) - 1) as u16
    }
}
