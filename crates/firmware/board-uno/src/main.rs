//! exograsp glove firmware for an Arduino Uno (ATmega328P at 16 MHz), the paper's board.
//!
//! Pins (Arduino names; change them here for another wiring):
//! - D9 (PB1, OC1A): servo signal, Timer1 fast PWM at 50 Hz, 0.5 µs resolution.
//! - A0 (ADC0): FSR divider output (AVcc = 5 V reference, 10-bit readings), the paper's
//!   10 kΩ R_M from 5 V.
//! - D2 (PD2): grasp button, D3 (PD3): release / e-stop button (to ground, internal pull-ups).
//! - D0/D1 (USART0): host link at 115 200 baud, 8N1 — the Uno's USB serial port
//!   (`/dev/ttyACM0` on Linux).
//!
//! Timer0 ticks the millisecond clock (compare-match interrupt); the USART receive interrupt
//! queues bytes in a ring buffer so that nothing is lost while a frame is being sent. The main
//! loop runs the firmware core every millisecond (and at once when bytes arrived); all safety
//! rules live in `exograsp_firmware::GloveCore`. The hardware watchdog (250 ms) resets the chip
//! if the loop ever stops; after a reset Timer1 is off, so the servo gets no pulses (stops), and
//! the core starts disarmed and released.
#![no_std]
#![no_main]
#![feature(abi_avr_interrupt)]

use core::cell::{Cell, RefCell};
use core::convert::Infallible;

use avr_device::atmega328p::{Peripherals, ADC, PORTD, TC1, USART0};
use avr_device::interrupt::{self, Mutex};
use embedded_hal::digital::InputPin;
use embedded_hal::pwm::SetDutyCycle;
use exograsp_firmware::hal::{Board, FsrAdc, ServoPwm, ServoTiming};
use exograsp_firmware::{FirmwareConfig, FrameSink, GloveCore};
use exograsp_protocol::board_id;

/// CPU clock, Hz.
const F_CPU_HZ: u32 = 16_000_000;
/// Host link baud rate (the host's default).
const BAUD: u32 = 115_200;
/// Timer1 ticks per servo period: 20 ms at 16 MHz / 8.
const SERVO_PERIOD_TICKS: u16 = 40_000;
/// Receive ring buffer size (a power of two). At 115 200 baud a byte arrives every 87 µs; the
/// longest the loop is away is one status frame sent (≈ 40 bytes, 3.5 ms).
const RX_RING: usize = 128;

static MILLIS: Mutex<Cell<u32>> = Mutex::new(Cell::new(0));

struct Ring {
    buf: [u8; RX_RING],
    head: u8,
    tail: u8,
}

static RX: Mutex<RefCell<Ring>> = Mutex::new(RefCell::new(Ring {
    buf: [0; RX_RING],
    head: 0,
    tail: 0,
}));

#[avr_device::interrupt(atmega328p)]
fn TIMER0_COMPA() {
    interrupt::free(|cs| {
        let m = MILLIS.borrow(cs);
        m.set(m.get().wrapping_add(1));
    });
}

#[avr_device::interrupt(atmega328p)]
fn USART_RX() {
    // SAFETY: `USART0::ptr()` is the chip's fixed USART0 register block, valid for the whole
    // program; a shared reference to it only reads and writes volatile registers. The interrupt
    // only reads UDR0, which reads the receive buffer; the main loop's writes to UDR0 go to the
    // separate transmit buffer, so the two never race on one register.
    let usart = unsafe { &*USART0::ptr() };
    let byte = usart.udr0().read().bits();
    interrupt::free(|cs| {
        let mut r = RX.borrow(cs).borrow_mut();
        let next = r.head.wrapping_add(1) % RX_RING as u8;
        // A full ring drops the byte: the frame it belonged to fails its CRC and is counted.
        if next != r.tail {
            let h = r.head as usize;
            r.buf[h] = byte;
            r.head = next;
        }
    });
}

fn millis() -> u32 {
    interrupt::free(|cs| MILLIS.borrow(cs).get())
}

/// Moves the received bytes into `out`; returns how many.
fn take_rx(out: &mut [u8]) -> usize {
    interrupt::free(|cs| {
        let mut r = RX.borrow(cs).borrow_mut();
        let mut n = 0;
        while n < out.len() && r.tail != r.head {
            out[n] = r.buf[r.tail as usize];
            r.tail = r.tail.wrapping_add(1) % RX_RING as u8;
            n += 1;
        }
        n
    })
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // Stop the servo pulses at once, then let the watchdog reset the chip (the core starts
    // disarmed and released after reset).
    interrupt::disable();
    // SAFETY: `TC1::ptr()` is the chip's fixed Timer1 register block; interrupts are off and the
    // main loop never runs again, so this is the only code touching Timer1 from here on.
    let tc1 = unsafe { &*TC1::ptr() };
    // SAFETY: 0 is TCCR1A's reset value: OC1A/OC1B disconnected from the pins (D9 stops
    // pulsing), WGM11:10 = 0; every bit of the register is defined.
    tc1.tccr1a().write(|w| unsafe { w.bits(0) });
    loop {}
}

/// Timer1 channel A as the servo's PWM output.
struct Timer1Pwm(TC1);

impl embedded_hal::pwm::ErrorType for Timer1Pwm {
    type Error = Infallible;
}

impl SetDutyCycle for Timer1Pwm {
    fn max_duty_cycle(&self) -> u16 {
        SERVO_PERIOD_TICKS
    }

    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        let ocr = duty.min(SERVO_PERIOD_TICKS - 1);
        // SAFETY: OCR1A is a plain 16-bit compare value (every value is defined); `ocr` is below
        // TOP (ICR1 = SERVO_PERIOD_TICKS - 1), so the pulse ends inside the period.
        self.0.ocr1a().write(|w| unsafe { w.bits(ocr) });
        Ok(())
    }
}

/// One-shot conversions of ADC0 (A0).
struct Fsr(ADC);

impl FsrAdc for Fsr {
    type Error = Infallible;

    fn read_fsr(&mut self) -> Result<u16, Infallible> {
        // ADSC starts a conversion (13 ADC clocks of 125 kHz, ≈ 104 µs) and clears when done.
        self.0
            .adcsra()
            // SAFETY: sets ADSC (bit 6, start conversion) and writes the other bits back as read
            // (ADEN and the /128 prescaler stay; ADIF, written back as read, is only cleared, and
            // its interrupt is off); every bit pattern of ADCSRA is defined.
            .modify(|r, w| unsafe { w.bits(r.bits() | 1 << 6) });
        while self.0.adcsra().read().bits() & 1 << 6 != 0 {}
        Ok(self.0.adc().read().bits() & 0x3ff)
    }
}

/// A button on port D (internal pull-up, pressed = low).
struct ButtonD(u8);

impl embedded_hal::digital::ErrorType for ButtonD {
    type Error = Infallible;
}

impl InputPin for ButtonD {
    fn is_high(&mut self) -> Result<bool, Infallible> {
        // SAFETY: `PORTD::ptr()` is the chip's fixed port D register block; only PIND (the pins'
        // input levels) is read through it, and nothing writes PIND (a write would toggle PORTD).
        let portd = unsafe { &*PORTD::ptr() };
        Ok(portd.pind().read().bits() & 1 << self.0 != 0)
    }

    fn is_low(&mut self) -> Result<bool, Infallible> {
        self.is_high().map(|h| !h)
    }
}

/// Blocking transmit on USART0.
struct Uart(USART0);

impl FrameSink for Uart {
    fn send_frame(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // UDRE0: the data register is empty.
            while self.0.ucsr0a().read().bits() & 1 << 5 == 0 {}
            // SAFETY: UDR0 takes any byte; UDRE0 was just seen set, so the transmit buffer is
            // free and the write is not lost.
            self.0.udr0().write(|w| unsafe { w.bits(b) });
        }
    }
}

fn watchdog_250ms(dp: &Peripherals) {
    // A watchdog reset leaves the watchdog on at 16 ms: clear WDRF, then the timed sequence
    // (WDCE|WDE, then the new setting within 4 cycles): reset mode, WDP = 0100 (250 ms).
    avr_device::asm::wdr();
    dp.CPU
        .mcusr()
        // SAFETY: clears WDRF (bit 3; the flags clear on writing 0) and writes the other reset
        // flags back as read (writing 1 leaves a flag as it is); every bit pattern is defined.
        .modify(|r, w| unsafe { w.bits(r.bits() & !(1 << 3)) });
    interrupt::free(|_| {
        dp.WDT
            .wdtcsr()
            // SAFETY: WDCE | WDE, the first half of the timed sequence that allows changing the
            // watchdog (datasheet §10.9.2); interrupts are off, so the second write follows
            // within the 4 cycles it requires.
            .write(|w| unsafe { w.bits(1 << 4 | 1 << 3) });
        dp.WDT
            .wdtcsr()
            // SAFETY: WDE | WDP2: system-reset mode, prescaler 0100 (250 ms at 128 kHz), a
            // defined setting, written within the timed sequence.
            .write(|w| unsafe { w.bits(1 << 3 | 1 << 2) });
    });
}

#[avr_device::entry]
fn main() -> ! {
    let Some(dp) = Peripherals::take() else {
        loop {}
    };
    watchdog_250ms(&dp);

    // Timer0: CTC, /64, OCR0A = 249 → 1 kHz compare-match interrupt.
    // SAFETY: TCCR0A = WGM01: CTC mode (2), OC0A/OC0B disconnected; a defined setting.
    dp.TC0.tccr0a().write(|w| unsafe { w.bits(1 << 1) });
    // SAFETY: OCR0A is a plain 8-bit compare value; 249 gives 250 counts per period.
    dp.TC0.ocr0a().write(|w| unsafe { w.bits(249) });
    // SAFETY: TCCR0B = CS01 | CS00: clock / 64, WGM02 = 0 (CTC with TOP = OCR0A); defined.
    dp.TC0.tccr0b().write(|w| unsafe { w.bits(0b011) });
    // SAFETY: TIMSK0 = OCIE0A: the compare-match A interrupt, whose handler (TIMER0_COMPA)
    // exists; the other interrupts stay off.
    dp.TC0.timsk0().write(|w| unsafe { w.bits(1 << 1) });

    // Timer1: fast PWM with TOP = ICR1 (mode 14), /8 → 0.5 µs ticks, 20 ms period; OC1A
    // non-inverting on PB1 (D9).
    dp.TC1
        .icr1()
        // SAFETY: ICR1 is a plain 16-bit value, here TOP: 40 000 ticks of 0.5 µs = 20 ms.
        .write(|w| unsafe { w.bits(SERVO_PERIOD_TICKS - 1) });
    // SAFETY: OCR1A is a plain 16-bit compare value: 3000 ticks = 1.5 ms, the stop pulse.
    dp.TC1.ocr1a().write(|w| unsafe { w.bits(3000) });
    dp.TC1
        .tccr1a()
        // SAFETY: COM1A1 | WGM11: OC1A non-inverting, the low WGM bits of mode 14; defined.
        .write(|w| unsafe { w.bits(1 << 7 | 1 << 1) });
    dp.TC1
        .tccr1b()
        // SAFETY: WGM13 | WGM12 | CS11: fast PWM with TOP = ICR1 (mode 14), clock / 8; defined.
        .write(|w| unsafe { w.bits(1 << 4 | 1 << 3 | 0b010) });
    dp.PORTB
        .ddrb()
        // SAFETY: sets DDB1 (PB1 = D9 an output for OC1A), the other pins as they were.
        .modify(|r, w| unsafe { w.bits(r.bits() | 1 << 1) });

    // ADC: AVcc reference, channel 0, enabled, /128 (125 kHz).
    // SAFETY: ADMUX = REFS0: AVcc reference, right-adjusted, channel ADC0; defined.
    dp.ADC.admux().write(|w| unsafe { w.bits(1 << 6) });
    // SAFETY: ADCSRA = ADEN | ADPS2:0: enabled, clock / 128, no auto-trigger or interrupt.
    dp.ADC.adcsra().write(|w| unsafe { w.bits(1 << 7 | 0b111) });
    // SAFETY: DIDR0 = ADC0D: the digital input buffer of A0 off (an analogue pin); defined.
    dp.ADC.didr0().write(|w| unsafe { w.bits(1) });

    // Buttons: PD2, PD3 inputs with pull-ups.
    dp.PORTD
        .ddrd()
        // SAFETY: clears DDD2 and DDD3 (inputs), the other pins as they were; defined.
        .modify(|r, w| unsafe { w.bits(r.bits() & !(1 << 2 | 1 << 3)) });
    dp.PORTD
        .portd()
        // SAFETY: sets PORTD2 and PORTD3 (pull-ups of the two inputs), the others as they were.
        .modify(|r, w| unsafe { w.bits(r.bits() | 1 << 2 | 1 << 3) });

    // USART0: double speed, UBRR = F_CPU / (8 · baud) − 1 = 16 (115 200 baud, +2.1 %), 8N1,
    // receiver with its interrupt, transmitter.
    let ubrr = (F_CPU_HZ / (8 * BAUD) - 1) as u16;
    // SAFETY: UCSR0A = U2X0: double speed; the flag bits written 0 are read-only or cleared.
    dp.USART0.ucsr0a().write(|w| unsafe { w.bits(1 << 1) });
    // SAFETY: UBRR0 is a 12-bit divider; `ubrr` = 16 fits.
    dp.USART0.ubrr0().write(|w| unsafe { w.bits(ubrr) });
    // SAFETY: UCSR0C = UCSZ01 | UCSZ00: asynchronous, 8 data bits, no parity, 1 stop bit.
    dp.USART0.ucsr0c().write(|w| unsafe { w.bits(0b11 << 1) });
    dp.USART0
        .ucsr0b()
        // SAFETY: RXCIE0 | RXEN0 | TXEN0: receiver with its interrupt (USART_RX exists) and
        // transmitter on, 8-bit frames; a defined setting.
        .write(|w| unsafe { w.bits(1 << 7 | 1 << 4 | 1 << 3) });

    let core = GloveCore::new(FirmwareConfig {
        adc_bits: 10,
        board_id: board_id::ARDUINO_UNO,
        // The defaults are the paper's Uno circuit: 10 kΩ R_M from 5 V, 10-bit ADC.
        ..FirmwareConfig::default()
    });
    let servo = ServoPwm::new(Timer1Pwm(dp.TC1), ServoTiming::default());
    let mut tx = Uart(dp.USART0);
    let Ok(mut board) = Board::new(core, servo, Fsr(dp.ADC), ButtonD(2), ButtonD(3), true);

    // SAFETY: the state the interrupts share with the main loop (MILLIS, RX) is only ever
    // accessed inside `interrupt::free` critical sections, and both handlers are set up above,
    // so enabling interrupts cannot start a data race.
    unsafe { interrupt::enable() };

    // The 32-bit tick wraps after 49 days; the core's clock is 64-bit and monotonic.
    let mut tick_ms = millis();
    let mut now_ms = u64::from(tick_ms);
    let mut stepped_ms = u64::MAX;
    let mut buf = [0u8; 32];
    loop {
        avr_device::asm::wdr();
        let n = take_rx(&mut buf);
        let t = millis();
        now_ms += u64::from(t.wrapping_sub(tick_ms));
        tick_ms = t;
        if n > 0 || now_ms != stepped_ms {
            stepped_ms = now_ms;
            let Ok(_) = board.poll(now_ms, &buf[..n], &mut tx);
        }
    }
}
