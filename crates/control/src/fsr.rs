//! The fingertip force-sensing resistor (FSR) in a voltage divider, read by an ADC.
//!
//! Circuit (Section II-B "Hardware design" and II-D "Force-sensing control mode"): the FSR in
//! series with R_M from V+ to ground, the ADC reading the voltage across R_M:
//!
//! ```text
//! V_out = V+ · R_M / (R_M + R_FSR)                 (voltage divider; V_out rises with force)
//! ADC   = round(V_out / V_ref · (2^bits − 1))      (clamped to 0..=2^bits − 1)
//! R_FSR = k · F^(−α)                               (power-law FSR model, F in N)
//! ```
//!
//! and the inverse `F = (k / R_FSR)^(1/α)` with `R_FSR = R_M · (V+ − V_out) / V_out`.
//!
//! **Sensor model.** The paper cites the Seeed Studio 101020553 datasheet (Grove round force
//! sensor, an Interlink FSR 402). Read off that datasheet's resistance-vs-force curve (log-log,
//! roughly 30 kΩ at 0.2 N, 6 kΩ at 1 N, 1 kΩ at 10 N), a power law with k ≈ 6 kΩ (resistance at
//! 1 N) and α ≈ 0.8 fits within about ±30 %: **approximate**, as FSRs are (the datasheet itself
//! quotes ±25 % part-to-part). Below its ≈0.2 N turn-on force a real FSR is nearly open; the
//! model keeps the power law down to 0 N (where R → ∞, V_out → 0). For force values that matter,
//! measure a [`CalibrationPoint`] table with the actual sensor; when given it replaces the model.
//!
//! **R_M.** The paper gives two values: 10 kΩ with V+ = 5 V in "Hardware design" (the glove's
//! Arduino Uno, 10-bit ADC) and 3 kΩ with V+ = 5 V read by an ESP32 in "Force-sensing control
//! mode". The default is the Hardware-design circuit ([`FsrConfig::paper_hardware_design`]):
//! it is the microcontroller the glove was built with, its 5 V ADC reference matches V+ so the
//! whole 0–5 V swing is usable, and 10 kΩ gives the larger sensitivity at light touch, which is
//! what a contact trigger needs. The other preset ([`FsrConfig::paper_force_sensing_mode`]) is
//! provided as the paper states it; note that a 5 V divider read by the ESP32's 3.3 V ADC
//! saturates when V_out > 3.3 V, i.e. above ≈5.5 N with the model above (the paper writes "32-bit
//! Register ADC of an ESP32": 32 bits is the register width, the converter is 12-bit).

use serde::{Deserialize, Serialize};

use crate::error::{check_range, check_range_u32, ControlError};

/// R_M of the paper's "Hardware design" section, Ω.
pub const R_M_HARDWARE_DESIGN_OHM: f64 = 10_000.0;
/// R_M of the paper's "Force-sensing control mode" section, Ω.
pub const R_M_FORCE_SENSING_MODE_OHM: f64 = 3_000.0;

/// The analog-to-digital converter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdcConfig {
    /// Resolution, bits (1..=16).
    pub bits: u8,
    /// Full-scale reference voltage, V.
    pub v_ref_v: f64,
}

impl AdcConfig {
    /// Arduino Uno (ATmega328P): 10-bit, 5 V reference (AVcc).
    pub const ARDUINO_UNO: AdcConfig = AdcConfig {
        bits: 10,
        v_ref_v: 5.0,
    };
    /// ESP32: 12-bit SAR ADC, ≈3.3 V full scale (11 dB attenuation; about 3.1 V in practice).
    pub const ESP32: AdcConfig = AdcConfig {
        bits: 12,
        v_ref_v: 3.3,
    };

    /// Largest count, 2^bits − 1 (bits clamped to 1..=16).
    pub fn max_count(&self) -> u16 {
        let b = self.bits.clamp(1, 16) as u32;
        ((1u32 << b) - 1) as u16
    }

    /// ADC = round(V / V_ref · (2^bits − 1)), clamped to the converter's range.
    pub fn counts_from_voltage(&self, v_v: f64) -> u16 {
        let max = self.max_count() as f64;
        if !v_v.is_finite() || v_v <= 0.0 {
            return 0;
        }
        (v_v / self.v_ref_v * max).round().clamp(0.0, max) as u16
    }

    /// Voltage of a count (the centre of its quantisation step), V.
    pub fn voltage_from_counts(&self, counts: u16) -> f64 {
        counts.min(self.max_count()) as f64 / self.max_count() as f64 * self.v_ref_v
    }
}

/// The divider: V+ and R_M.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DividerConfig {
    /// Supply V+, V. Paper: 5 V.
    pub v_plus_v: f64,
    /// Measuring resistor R_M, Ω. Paper: 10 kΩ (Hardware design) or 3 kΩ (Force-sensing mode).
    pub r_m_ohm: f64,
}

/// Power-law FSR model R_FSR = k · F^(−α).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PowerLawFsr {
    /// k: resistance at 1 N, Ω. Default 6 kΩ (FSR 402 datasheet curve, approximate).
    pub k_ohm: f64,
    /// α, dimensionless. Default 0.8 (FSR 402 datasheet curve, approximate).
    pub alpha: f64,
}

impl Default for PowerLawFsr {
    fn default() -> Self {
        Self {
            k_ohm: 6_000.0,
            alpha: 0.8,
        }
    }
}

impl PowerLawFsr {
    /// R_FSR = k · F^(−α), Ω; infinite at F ≤ 0.
    pub fn resistance_ohm(&self, force_n: f64) -> f64 {
        if force_n.is_nan() || force_n <= 0.0 {
            return f64::INFINITY;
        }
        self.k_ohm * force_n.powf(-self.alpha)
    }

    /// F = (k / R)^(1/α), N; 0 for infinite resistance.
    pub fn force_n(&self, resistance_ohm: f64) -> f64 {
        if !resistance_ohm.is_finite() {
            return 0.0;
        }
        (self.k_ohm / resistance_ohm.max(1e-3)).powf(1.0 / self.alpha)
    }
}

/// One measured row of a user calibration: an ADC reading and the force that produced it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationPoint {
    /// ADC reading, counts.
    pub adc: u16,
    /// Applied force, N.
    pub force_n: f64,
}

/// Sensor, divider, ADC and optional calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FsrConfig {
    /// The converter. Default Arduino Uno (10-bit, 5 V).
    pub adc: AdcConfig,
    /// The divider. Default V+ = 5 V, R_M = 10 kΩ.
    pub divider: DividerConfig,
    /// Power-law sensor model, used when `calibration` is empty.
    pub model: PowerLawFsr,
    /// Measured (adc, force_n) rows, strictly increasing in both; piecewise-linear
    /// interpolation between rows, end values held outside (no extrapolation). Empty = use
    /// `model`.
    pub calibration: Vec<CalibrationPoint>,
}

impl Default for FsrConfig {
    fn default() -> Self {
        Self::paper_hardware_design()
    }
}

impl FsrConfig {
    /// "Hardware design": R_M = 10 kΩ, V+ = 5 V, Arduino Uno 10-bit ADC (the default).
    pub fn paper_hardware_design() -> Self {
        Self {
            adc: AdcConfig::ARDUINO_UNO,
            divider: DividerConfig {
                v_plus_v: 5.0,
                r_m_ohm: R_M_HARDWARE_DESIGN_OHM,
            },
            model: PowerLawFsr::default(),
            calibration: Vec::new(),
        }
    }

    /// "Force-sensing control mode": R_M = 3 kΩ, V+ = 5 V, ESP32 12-bit ADC (3.3 V full scale,
    /// so readings saturate above ≈5.5 N with the default model).
    pub fn paper_force_sensing_mode() -> Self {
        Self {
            adc: AdcConfig::ESP32,
            divider: DividerConfig {
                v_plus_v: 5.0,
                r_m_ohm: R_M_FORCE_SENSING_MODE_OHM,
            },
            model: PowerLawFsr::default(),
            calibration: Vec::new(),
        }
    }

    /// Checks every field against its safe range; `field` is the path of this value in the
    /// configuration. Ranges: `adc.bits` 8..=16, `adc.v_ref_v` 0.5..=12 V,
    /// `divider.v_plus_v` 0.5..=24 V, `divider.r_m_ohm` 100..=1e6 Ω, `model.k_ohm` 10..=1e7 Ω,
    /// `model.alpha` 0.1..=5; the calibration table as [`validate_calibration`].
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        check_range_u32(
            &format!("{field}.adc.bits"),
            u32::from(self.adc.bits),
            8,
            16,
        )?;
        for (n, v, lo, hi, unit) in [
            ("adc.v_ref_v", self.adc.v_ref_v, 0.5, 12.0, "V"),
            ("divider.v_plus_v", self.divider.v_plus_v, 0.5, 24.0, "V"),
            ("divider.r_m_ohm", self.divider.r_m_ohm, 100.0, 1e6, "Ω"),
            ("model.k_ohm", self.model.k_ohm, 10.0, 1e7, "Ω"),
            ("model.alpha", self.model.alpha, 0.1, 5.0, ""),
        ] {
            check_range(&format!("{field}.{n}"), v, lo, hi, unit)?;
        }
        validate_calibration(&self.calibration, self.adc.max_count())
    }

    /// V_out = V+ · R_M / (R_M + R_FSR), V (0 for an open sensor).
    pub fn v_out_v(&self, r_fsr_ohm: f64) -> f64 {
        if !r_fsr_ohm.is_finite() {
            return 0.0;
        }
        let d = &self.divider;
        d.v_plus_v * d.r_m_ohm / (d.r_m_ohm + r_fsr_ohm.max(0.0))
    }

    /// The ADC reading a force produces: the calibration table inverted if given, else the
    /// model through the divider and the ADC.
    pub fn adc_from_force_n(&self, force_n: f64) -> u16 {
        if !self.calibration.is_empty() {
            return interp_inverse(&self.calibration, force_n);
        }
        self.adc
            .counts_from_voltage(self.v_out_v(self.model.resistance_ohm(force_n)))
    }

    /// The force of an ADC reading, N: the calibration table if given, else the inverse model
    /// (R_FSR = R_M (V+ − V_out)/V_out, F = (k/R_FSR)^(1/α)). 0 N for a reading of 0.
    pub fn force_n_from_adc(&self, adc: u16) -> f64 {
        if !self.calibration.is_empty() {
            return interp(&self.calibration, adc);
        }
        let v = self.adc.voltage_from_counts(adc);
        if v <= 0.0 {
            return 0.0;
        }
        let d = &self.divider;
        let r = d.r_m_ohm * (d.v_plus_v - v) / v;
        self.model.force_n(r.max(1.0))
    }
}

/// Checks a calibration table: ≥ 2 rows, ADC strictly increasing and within the converter,
/// force finite, ≥ 0 and strictly increasing (so the table is invertible). Empty is accepted.
pub fn validate_calibration(
    table: &[CalibrationPoint],
    max_count: u16,
) -> Result<(), ControlError> {
    if table.is_empty() {
        return Ok(());
    }
    if table.len() < 2 {
        return Err(ControlError::Calibration {
            row: 0,
            message: "a table needs at least 2 rows".into(),
        });
    }
    for (i, p) in table.iter().enumerate() {
        if p.adc > max_count {
            return Err(ControlError::Calibration {
                row: i,
                message: format!("adc {} exceeds the converter's maximum {max_count}", p.adc),
            });
        }
        if !(p.force_n.is_finite() && p.force_n >= 0.0) {
            return Err(ControlError::Calibration {
                row: i,
                message: format!("force_n must be finite and >= 0, got {}", p.force_n),
            });
        }
        if i > 0 {
            let q = table[i - 1];
            if p.adc <= q.adc || p.force_n <= q.force_n {
                return Err(ControlError::Calibration {
                    row: i,
                    message: format!(
                        "rows must be strictly increasing in adc and force_n: ({}, {}) follows ({}, {})",
                        p.adc, p.force_n, q.adc, q.force_n
                    ),
                });
            }
        }
    }
    Ok(())
}

fn interp(t: &[CalibrationPoint], adc: u16) -> f64 {
    let first = t[0];
    let last = t[t.len() - 1];
    if adc <= first.adc {
        return first.force_n;
    }
    if adc >= last.adc {
        return last.force_n;
    }
    for w in t.windows(2) {
        if adc <= w[1].adc {
            let f = (adc - w[0].adc) as f64 / (w[1].adc - w[0].adc) as f64;
            return w[0].force_n + f * (w[1].force_n - w[0].force_n);
        }
    }
    last.force_n
}

fn interp_inverse(t: &[CalibrationPoint], force_n: f64) -> u16 {
    let first = t[0];
    let last = t[t.len() - 1];
    if force_n.is_nan() || force_n <= first.force_n {
        return first.adc;
    }
    if force_n >= last.force_n {
        return last.adc;
    }
    for w in t.windows(2) {
        if force_n <= w[1].force_n {
            let f = (force_n - w[0].force_n) / (w[1].force_n - w[0].force_n);
            return (w[0].adc as f64 + f * (w[1].adc - w[0].adc) as f64).round() as u16;
        }
    }
    last.adc
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn divider_and_adc_formulas() {
        let c = FsrConfig::paper_hardware_design();
        // R_FSR = R_M → V_out = V+/2 → 1023/2 = 511.5 → 512.
        assert!((c.v_out_v(10_000.0) - 2.5).abs() < 1e-12);
        assert_eq!(c.adc.counts_from_voltage(2.5), 512);
        assert_eq!(c.adc.counts_from_voltage(-1.0), 0);
        assert_eq!(c.adc.counts_from_voltage(99.0), 1023);
        assert_eq!(AdcConfig::ESP32.max_count(), 4095);
        assert_eq!(c.adc_from_force_n(0.0), 0, "no load reads 0");
        // 1 N → 6 kΩ → 5·10/16 V = 3.125 V → 639 counts.
        assert_eq!(c.adc_from_force_n(1.0), 639);
    }

    #[test]
    fn model_matches_datasheet_points_within_30_percent() {
        let m = PowerLawFsr::default();
        for (f, r) in [(0.2, 30_000.0), (1.0, 6_000.0), (10.0, 1_000.0)] {
            let rel = (m.resistance_ohm(f) - r).abs() / r;
            assert!(rel < 0.3, "F={f}: {} vs {r}", m.resistance_ohm(f));
        }
    }

    #[test]
    fn esp32_preset_saturates_near_5_5_n() {
        let c = FsrConfig::paper_force_sensing_mode();
        assert!(c.adc_from_force_n(5.0) < 4095);
        assert_eq!(c.adc_from_force_n(6.0), 4095);
    }

    #[test]
    fn calibration_table_interpolates_and_validates() {
        let mut c = FsrConfig {
            calibration: vec![
                CalibrationPoint {
                    adc: 0,
                    force_n: 0.0,
                },
                CalibrationPoint {
                    adc: 400,
                    force_n: 1.0,
                },
                CalibrationPoint {
                    adc: 800,
                    force_n: 5.0,
                },
            ],
            ..FsrConfig::default()
        };
        c.validate("fsr").unwrap();
        assert!((c.force_n_from_adc(200) - 0.5).abs() < 1e-12);
        assert!((c.force_n_from_adc(600) - 3.0).abs() < 1e-12);
        assert_eq!(c.force_n_from_adc(1000), 5.0, "held beyond the table");
        assert_eq!(c.adc_from_force_n(3.0), 600);
        c.calibration[2].force_n = 0.5;
        let e = c.validate("fsr").unwrap_err();
        assert!(matches!(e, ControlError::Calibration { row: 2, .. }), "{e}");
        c.calibration[2] = CalibrationPoint {
            adc: 2000,
            force_n: 9.0,
        };
        assert!(matches!(
            c.validate("fsr"),
            Err(ControlError::Calibration { row: 2, .. })
        ));
        c.calibration.truncate(1);
        assert!(c.validate("fsr").is_err());
    }

    proptest! {
        #[test]
        fn adc_force_round_trip(u in 0.0f64..1.0, esp in any::<bool>()) {
            let c = if esp { FsrConfig::paper_force_sensing_mode() } else { FsrConfig::paper_hardware_design() };
            // Forces in 0.05–20 N that the converter reads inside its range (1 ..= max − 1),
            // drawn in that range directly rather than rejected.
            let f_lo = c.force_n_from_adc(1).max(0.05);
            let f_hi = c.force_n_from_adc(c.adc.max_count() - 1).min(20.0);
            let f = f_lo + u * (f_hi - f_lo);
            let adc = c.adc_from_force_n(f);
            prop_assume!(adc > 0 && adc < c.adc.max_count());
            let back = c.force_n_from_adc(adc);
            // One count of quantisation; relative error bounded by the local slope.
            let lo = c.force_n_from_adc(adc - 1);
            let hi = c.force_n_from_adc(adc + 1);
            prop_assert!(lo <= f && f <= hi, "f={f} adc={adc} back={back} [{lo},{hi}]");
        }

        #[test]
        fn adc_monotone_in_force(a in 0.0f64..30.0, b in 0.0f64..30.0) {
            let c = FsrConfig::default();
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            prop_assert!(c.adc_from_force_n(lo) <= c.adc_from_force_n(hi));
        }
    }
}
