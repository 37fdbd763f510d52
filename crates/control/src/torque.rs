//! Constant-torque actuation: the paper's servo, pulley and cable (Sec. II-B, II-D).
//!
//! The paper's actuator is a hobby servo rated 24 kgcm at 4.8 V driving a 30 mm diameter pulley
//! that winds the actuation cable. In the force-sensing and push-button modes "the motor received
//! a grip command to rotate forward and output a constant torque of 24 kgcm (≈ 2.35 N m)", and "a
//! PID controller adjusted the phase currents to maintain these parameters".
//!
//! **That PID is the servo's own.** The digital servo's electronics regulate the motor towards
//! the speed the pulse width asks for, adjusting the motor (phase) current, up to the current
//! that gives the rated stall torque; nothing of that loop is reachable from the Arduino or the
//! host. What the host controls is the pulse width alone, i.e. the command S (0..=180,
//! 90 = stop): the free closing speed (in proportion to (S − 90)/90), and when the motor pushes
//! at all. What it cannot control: the torque level — any closing command that meets a load the
//! motor cannot move ends at the stall torque (that is the paper's "constant torque of
//! 24 kgcm") —, the current, the gains of that loop, its thermal and current cut-outs, and the
//! stall torque's dependence on the supply voltage (eq. T1). It measures no torque or current
//! either: the fingertip FSR is its only force feedback.
//!
//! Model (speed loop saturating at the stall current; linear torque–speed line of the motor):
//!
//! ```text
//! τ_stall = τ_rated · V / V_rated                                      (T1, N m)
//! T_cable = τ / r,  r = d_pulley / 2                                   (T2, cable tension, N)
//! F_tip   = η · T_cable                                                (T3, fingertip force, N)
//! v       = v_max · u · max(0, 1 − F / F_stall),  u = (S − 90)/90      (T4, closing speed)
//! ```
//!
//! where `F_stall = η τ_stall / r` is the fingertip force at which the motor stalls: a constant
//! closing command closes until the contact force equals the stall torque's force and holds it
//! there while the command stays. At full command (u = 1) eq. T4 is the motor's linear
//! torque–speed line; a slower command scales that line's speed, and stalls at the same torque. η (fingertip force per newton of cable tension: tendon–sheath
//! friction and the finger joints' moment arms) is not given in the paper; its default makes the
//! stall force at 24 kgcm the paper's 15 N bound for daily grasps.

use serde::{Deserialize, Serialize};

use crate::error::{check, check_range, ControlError};
use crate::servo::{SERVO_MAX, SERVO_STOP};

/// Standard gravity, m/s², for kgf·cm → N m.
const G_M_PER_S2: f64 = 9.806_65;

/// The servo, pulley and cable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServoTorqueModel {
    /// Rated stall torque, kgf·cm. Default 24 (the paper's servo).
    pub stall_torque_kgcm: f64,
    /// Supply voltage at which the rated torque holds, V. Default 4.8.
    pub rated_voltage_v: f64,
    /// Actual supply voltage, V. Default 4.8 (the paper's power system).
    pub supply_voltage_v: f64,
    /// Pulley diameter, mm. Default 30.
    pub pulley_diameter_mm: f64,
    /// Fingertip force per newton of cable tension (η of eq. T3). Default 0.0956, so that the
    /// full stall torque gives ≈ 15 N at the fingertip (assumed; the paper gives no figure).
    pub fingertip_force_per_tension: f64,
}

impl Default for ServoTorqueModel {
    fn default() -> Self {
        Self {
            stall_torque_kgcm: 24.0,
            rated_voltage_v: 4.8,
            supply_voltage_v: 4.8,
            pulley_diameter_mm: 30.0,
            fingertip_force_per_tension: 0.0956,
        }
    }
}

/// Converts kgf·cm to N m.
pub fn nm_from_kgcm(kgcm: f64) -> f64 {
    kgcm * G_M_PER_S2 * 0.01
}

impl ServoTorqueModel {
    /// Checks the fields; `field` is the path of this value in the configuration. Ranges:
    /// `stall_torque_kgcm` 0.1..=200, both voltages 1..=24 V, `pulley_diameter_mm` 2..=200,
    /// `fingertip_force_per_tension` 0.001..=1.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        for (n, v, lo, hi, unit) in [
            (
                "stall_torque_kgcm",
                self.stall_torque_kgcm,
                0.1,
                200.0,
                "kgcm",
            ),
            ("rated_voltage_v", self.rated_voltage_v, 1.0, 24.0, "V"),
            ("supply_voltage_v", self.supply_voltage_v, 1.0, 24.0, "V"),
            (
                "pulley_diameter_mm",
                self.pulley_diameter_mm,
                2.0,
                200.0,
                "mm",
            ),
            (
                "fingertip_force_per_tension",
                self.fingertip_force_per_tension,
                0.001,
                1.0,
                "",
            ),
        ] {
            check_range(&f(n), v, lo, hi, unit)?;
        }
        Ok(())
    }

    /// Stall torque at the supply voltage, N m (eq. T1).
    pub fn stall_torque_nm(&self) -> f64 {
        nm_from_kgcm(self.stall_torque_kgcm) * self.supply_voltage_v / self.rated_voltage_v
    }

    /// Pulley radius, m.
    pub fn pulley_radius_m(&self) -> f64 {
        self.pulley_diameter_mm * 0.5e-3
    }

    /// Cable tension for a torque, N (eq. T2).
    pub fn cable_tension_n(&self, torque_nm: f64) -> f64 {
        torque_nm / self.pulley_radius_m()
    }

    /// Fingertip force for a torque, N (eqs. T2, T3).
    pub fn fingertip_force_n(&self, torque_nm: f64) -> f64 {
        self.fingertip_force_per_tension * self.cable_tension_n(torque_nm)
    }

    /// Fingertip force at which the full command stalls, N (`F_stall` of eq. T4).
    pub fn stall_force_n(&self) -> f64 {
        self.fingertip_force_n(self.stall_torque_nm())
    }

    /// Closing speed under command `command` against a fingertip force `force_n` (eq. T4), with
    /// `v_max_per_s` the no-load speed at full command. Only the closing side is modelled here
    /// (0 for a command at or below 90).
    pub fn closing_velocity_per_s(&self, v_max_per_s: f64, command: u8, force_n: f64) -> f64 {
        let u = ((f64::from(command.min(SERVO_MAX)) - f64::from(SERVO_STOP)) / 90.0).max(0.0);
        let f_stall = self.stall_force_n();
        let load = if f_stall > 0.0 {
            force_n.max(0.0) / f_stall
        } else {
            f64::INFINITY
        };
        v_max_per_s * u * (1.0 - load).max(0.0)
    }
}

/// How a mode's grasp drives the servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Actuation {
    /// The velocity PID on the measured closure, with the host's force limit
    /// (`servo.force_limit_n`) — the vision mode's actuation.
    VelocityPid,
    /// The paper's constant torque: while closing and holding, the constant command
    /// `torque.close_command` whatever the closure does; the grasp stops where the contact force
    /// meets the stall torque (eq. T4) and is held there by it.
    ConstantTorque,
}

/// Constant-torque actuation and which mode uses which actuation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorqueConfig {
    /// The servo, pulley and cable.
    pub servo: ServoTorqueModel,
    /// The closing command of the constant-torque grasp, 91..=180. Default 180: full speed until
    /// contact, then the stall torque.
    pub close_command: u8,
    /// Safety cap of the constant-torque grasp on the measured fingertip force, N: no closing
    /// torque at or above it. Default 16 N (above the ≈ 15 N the default servo stalls at).
    pub force_cap_n: f64,
    /// Actuation of the force-sensing mode. Default constant torque (the paper).
    pub force_mode: Actuation,
    /// Actuation of the push-button mode. Default constant torque (the paper).
    pub button_mode: Actuation,
    /// Actuation of the vision mode. Default the velocity PID.
    pub vision_mode: Actuation,
}

impl Default for TorqueConfig {
    fn default() -> Self {
        Self {
            servo: ServoTorqueModel::default(),
            close_command: SERVO_MAX,
            force_cap_n: 16.0,
            force_mode: Actuation::ConstantTorque,
            button_mode: Actuation::ConstantTorque,
            vision_mode: Actuation::VelocityPid,
        }
    }
}

impl TorqueConfig {
    /// Checks the fields; `field` is the path of this value in the configuration.
    /// `close_command` must be in 91..=180, `force_cap_n` in 0.5..=30 N.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        self.servo.validate(&format!("{field}.servo"))?;
        check(
            (SERVO_STOP + 1..=SERVO_MAX).contains(&self.close_command),
            &format!("{field}.close_command"),
            "a closing command 91..=180",
            self.close_command,
        )?;
        check_range(
            &format!("{field}.force_cap_n"),
            self.force_cap_n,
            0.5,
            30.0,
            "N",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_servo_pulley_and_cable() {
        let m = ServoTorqueModel::default();
        // 24 kgcm ≈ 2.35 N m (the paper's figure).
        assert!((m.stall_torque_nm() - 2.3536).abs() < 1e-3);
        // 30 mm pulley: r = 15 mm, T = 2.3536 / 0.015 ≈ 156.9 N of cable tension.
        assert!((m.cable_tension_n(m.stall_torque_nm()) - 156.9).abs() < 0.1);
        assert!(
            (m.stall_force_n() - 15.0).abs() < 0.01,
            "{}",
            m.stall_force_n()
        );
        // Half the supply, half the stall torque.
        let low = ServoTorqueModel {
            supply_voltage_v: 2.4,
            ..m.clone()
        };
        assert!((low.stall_force_n() - 7.5).abs() < 0.01);
    }

    #[test]
    fn torque_speed_line() {
        let m = ServoTorqueModel::default();
        let f_stall = m.stall_force_n();
        assert!((m.closing_velocity_per_s(0.7, 180, 0.0) - 0.7).abs() < 1e-12);
        assert!((m.closing_velocity_per_s(0.7, 180, f_stall / 2.0) - 0.35).abs() < 1e-9);
        assert_eq!(m.closing_velocity_per_s(0.7, 180, f_stall), 0.0);
        assert_eq!(m.closing_velocity_per_s(0.7, 180, 2.0 * f_stall), 0.0);
        // A slower command scales the line and stalls at the same torque: the servo's loop
        // spends up to the stall current on any closing command.
        assert!((m.closing_velocity_per_s(0.7, 135, 0.0) - 0.35).abs() < 1e-9);
        assert!((m.closing_velocity_per_s(0.7, 135, f_stall / 2.0) - 0.175).abs() < 1e-9);
        assert_eq!(m.closing_velocity_per_s(0.7, 135, f_stall), 0.0);
        assert_eq!(m.closing_velocity_per_s(0.7, 60, 0.0), 0.0);
    }

    #[test]
    fn config_validation_names_the_field() {
        let mut c = TorqueConfig::default();
        assert!(c.validate("torque").is_ok());
        c.close_command = 90;
        let e = c.validate("torque").unwrap_err().to_string();
        assert!(e.contains("torque.close_command"), "{e}");
        c.close_command = 135;
        c.force_cap_n = f64::NAN;
        let e = c.validate("torque").unwrap_err().to_string();
        assert!(e.contains("torque.force_cap_n"), "{e}");
        c.force_cap_n = 16.0;
        c.servo.pulley_diameter_mm = 0.0;
        let e = c.validate("torque").unwrap_err().to_string();
        assert!(e.contains("torque.servo.pulley_diameter_mm"), "{e}");
    }
}
