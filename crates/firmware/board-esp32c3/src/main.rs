//! exograsp glove firmware for an ESP32-C3 board.
//!
//! Pins (change them here for another board):
//! - GPIO4: servo signal, LEDC low-speed channel 0 at 50 Hz (14-bit duty).
//! - GPIO2: FSR divider output (ADC1, 11 dB attenuation, 12-bit readings).
//! - GPIO5: grasp button, GPIO6: release / e-stop button (to ground, internal pull-ups).
//! - Host link: the chip's USB Serial/JTAG port (`/dev/ttyACM0` on Linux).
//!
//! The loop runs the firmware core every millisecond; all safety rules live in
//! `exograsp_firmware::GloveCore`.
#![no_std]
#![no_main]

use esp_hal::analog::adc::{Adc, AdcConfig, Attenuation};
use esp_hal::gpio::{DriveMode, Input, InputConfig, Pull};
use esp_hal::ledc::channel::{self, ChannelIFace};
use esp_hal::ledc::timer::{self, TimerIFace};
use esp_hal::ledc::{LSGlobalClkSource, Ledc, LowSpeed};
use esp_hal::time::{Instant, Rate};
use esp_hal::usb::usb_serial_jtag::UsbSerialJtag;
use exograsp_firmware::hal::{Board, FsrAdc, ServoPwm, ServoTiming};
use exograsp_firmware::{FirmwareConfig, FrameSink, GloveCore};
use exograsp_protocol::board_id;

esp_bootloader_esp_idf::esp_app_desc!();

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // A panic stops the loop; the servo keeps its last pulse, so reset at once (the core starts
    // disarmed and released after reset).
    esp_hal::system::software_reset()
}

struct Fsr<'d, P> {
    adc: Adc<'d, esp_hal::peripherals::ADC1<'d>, esp_hal::Blocking>,
    pin: esp_hal::analog::adc::AdcPin<P, esp_hal::peripherals::ADC1<'d>>,
}

impl<P: esp_hal::analog::adc::AdcChannel> FsrAdc for Fsr<'_, P> {
    type Error = ();
    fn read_fsr(&mut self) -> Result<u16, ()> {
        nb::block!(self.adc.read_oneshot(&mut self.pin)).map_err(|_| ())
    }
}

struct Usb<'d>(esp_hal::usb::usb_serial_jtag::UsbSerialJtagTx<'d, esp_hal::Blocking>);

impl FrameSink for Usb<'_> {
    fn send_frame(&mut self, bytes: &[u8]) {
        let _ = self.0.write(bytes);
    }
}

#[esp_hal::main]
fn main() -> ! {
    let p = esp_hal::init(esp_hal::Config::default());

    let mut ledc = Ledc::new(p.LEDC);
    ledc.set_global_slow_clock(LSGlobalClkSource::APBClk);
    let mut servo_timer = ledc.timer::<LowSpeed>(timer::Number::Timer0);
    let timer_ok = servo_timer.configure(timer::config::Config {
        duty: timer::config::Duty::Duty14Bit,
        clock_source: timer::LSClockSource::APBClk,
        frequency: Rate::from_hz(50),
    });
    let mut servo_channel = ledc.channel(channel::Number::Channel0, p.GPIO4);
    let channel_ok = servo_channel.configure(channel::config::Config {
        timer: &servo_timer,
        duty_pct: 0,
        drive_mode: DriveMode::PushPull,
    });
    if timer_ok.is_err() || channel_ok.is_err() {
        esp_hal::system::software_reset();
    }

    let mut adc_config = AdcConfig::new();
    let fsr_pin = adc_config.enable_pin(p.GPIO2, Attenuation::_11dB);
    let fsr = Fsr {
        adc: Adc::new(p.ADC1, adc_config),
        pin: fsr_pin,
    };

    let pull_up = InputConfig::default().with_pull(Pull::Up);
    let grasp = Input::new(p.GPIO5, pull_up);
    let release = Input::new(p.GPIO6, pull_up);

    let (mut rx, tx) = UsbSerialJtag::new(p.USB_DEVICE).split();
    let mut tx = Usb(tx);

    let core = GloveCore::new(FirmwareConfig {
        adc_bits: 12,
        board_id: board_id::ESP32C3,
        // The default force limit is in 10-bit counts. With the paper's force-sensing circuit
        // (3 kΩ, 5 V, 12-bit ADC at 3.3 V full scale) and the FSR 402 model the ADC saturates
        // near 5.5 N: limit at 5 N = 3935 counts, slowed from 2.5 N = 3162 counts. Measure and
        // set these for the sensor actually fitted.
        fsr_limit_adc: 3935,
        fsr_slow_band_adc: 773,
        ..FirmwareConfig::default()
    });
    let servo = ServoPwm::new(servo_channel, ServoTiming::default());
    let Ok(mut board) = Board::new(core, servo, fsr, grasp, release, true) else {
        esp_hal::system::software_reset()
    };

    let start = Instant::now();
    let mut next_ms = 0u64;
    let mut buf = [0u8; 64];
    loop {
        let mut n = 0;
        while n < buf.len() {
            match rx.read_byte() {
                Ok(b) => {
                    buf[n] = b;
                    n += 1;
                }
                Err(_) => break,
            }
        }
        let now_ms = start.elapsed().as_millis();
        if now_ms >= next_ms || n > 0 {
            next_ms = now_ms + 1;
            let _ = board.poll(now_ms, &buf[..n], &mut tx);
        }
    }
}
