//! # exograsp-firmware
//!
//! The glove microcontroller's firmware core (`no_std`, no allocation): the paper's Arduino Uno /
//! ESP32 drives the servo by PWM, reads the fingertip FSR through its ADC and the grasp/release
//! buttons, and takes commands from the host. Everything that must stay safe without the host
//! lives here — see [`GloveCore`] for the rules.
//!
//! - [`GloveCore`] — the pure state machine: bytes in, sensor samples in, servo command out, time
//!   as an argument.
//! - [`hal`] — the thin board layer over `embedded-hal` 1.0 traits (PWM servo, button pins) and
//!   an [`hal::FsrAdc`] trait (embedded-hal 1.0 has no ADC trait).
//! - Board binaries live outside the workspace (they build for their chips' targets; see their
//!   READMEs): `crates/firmware/board-uno` for the paper's Arduino Uno (avr-device, run in
//!   simavr by the end-to-end tests) and `crates/firmware/board-esp32c3` (esp-hal).
//!   `scripts/ci/firmware.sh` builds both, and this crate for `riscv32imc-unknown-none-elf`.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]

mod config;
mod core;
pub mod debounce;
pub mod fsr;
pub mod hal;

pub use crate::config::{FirmwareConfig, FIRMWARE_VERSION};
pub use crate::core::{FrameSink, GloveCore, Inputs};
