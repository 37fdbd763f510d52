//! A virtual board: the real firmware core ([`GloveCore`]) on a pseudo-terminal, so the host
//! talks to it exactly as to a board on a USB serial port.
//!
//! The board runs on its own thread at a 1 ms tick, with a simulated glove: the FSR reading rises
//! once the closure estimate passes the object's contact point, and the buttons can be pressed
//! from the host process ([`VirtualBoard::set_release_button`]). The firmware's own rules apply
//! as on a board: the force limit on the FSR reading (`FirmwareConfig::fsr_limit_adc`), FSR
//! faults (a forced rail reading, [`VirtualBoard::set_fsr_override`], disarms on a short), and a
//! board thread that was frozen (e.g. `SIGSTOP`) ends its session when it resumes instead of
//! executing the commands queued meanwhile.

use std::io::{ErrorKind, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use exograsp_firmware::{FirmwareConfig, FrameSink, GloveCore, Inputs};
use exograsp_protocol::{faults, flags, Status};
use serialport::{SerialPort, TTYPort};

use crate::error::LinkError;

/// The simulated glove and sensors of a [`VirtualBoard`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualBoardConfig {
    /// The firmware configuration (its `board` field is the power-up run-time config).
    pub firmware: FirmwareConfig,
    /// Closure (per-mille) at which the fingertip touches the object; `None` = no object.
    pub contact_permille: Option<u16>,
    /// Simulated FSR reading with no contact (an unloaded FSR in the paper's divider reads a few
    /// counts; keep it within the firmware's `fsr_rest_adc + fsr_dead_zone`).
    pub fsr_rest_adc: u16,
    /// FSR counts per per-mille of closure past contact.
    pub fsr_gain_adc_per_permille: f32,
}

impl Default for VirtualBoardConfig {
    fn default() -> Self {
        Self {
            firmware: FirmwareConfig::default(),
            contact_permille: Some(600),
            fsr_rest_adc: 3,
            fsr_gain_adc_per_permille: 4.0,
        }
    }
}

/// A change of the board's state, for logs and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardEvent {
    /// Board time of the change (ms since start).
    pub t_ms: u64,
    /// The status after the change.
    pub status: Status,
}

#[derive(Default)]
struct Controls {
    grasp: bool,
    release: bool,
    fsr_override: Option<u16>,
    frozen_until: Option<Instant>,
}

struct Shared {
    stop: AtomicBool,
    controls: Mutex<Controls>,
    status: Mutex<Status>,
}

/// A running virtual board. Stops when dropped.
pub struct VirtualBoard {
    path: String,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    events: Option<mpsc::Receiver<BoardEvent>>,
}

struct PortSink<'a>(&'a mut TTYPort);

impl FrameSink for PortSink<'_> {
    fn send_frame(&mut self, bytes: &[u8]) {
        // A host that does not read lets the pty buffer fill; drop the frame rather than block
        // the control loop (a UART would drop it too).
        let _ = self.0.write_all(bytes);
    }
}

/// The state bits whose change is a [`BoardEvent`].
const EVENT_FLAGS: u16 = flags::CONNECTED
    | flags::ARMED
    | flags::RELEASING
    | flags::OPEN
    | flags::GRASP_BUTTON
    | flags::RELEASE_BUTTON
    | flags::FSR_CONTACT
    | flags::AT_CLOSE_LIMIT;

impl VirtualBoard {
    /// Creates a pseudo-terminal pair and starts the board on its master side; the host opens
    /// [`VirtualBoard::path`].
    pub fn spawn(config: VirtualBoardConfig) -> Result<Self, LinkError> {
        let (mut master, slave) = TTYPort::pair().map_err(LinkError::Pty)?;
        let path = slave.name().ok_or_else(|| {
            LinkError::Pty(serialport::Error::new(
                serialport::ErrorKind::Unknown,
                "pty has no name",
            ))
        })?;
        master
            .set_timeout(Duration::from_millis(1))
            .map_err(LinkError::Pty)?;
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            controls: Mutex::new(Controls::default()),
            status: Mutex::new(Status::default()),
        });
        let (tx, rx) = mpsc::channel();
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("exograsp-virtual-board".into())
            .spawn(move || {
                // Keep our slave end open so the master never sees a hang-up while no host is
                // attached.
                let _slave = slave;
                run(&thread_shared, master, config, &tx);
            })
            .map_err(|e| LinkError::Pty(e.into()))?;
        Ok(Self {
            path,
            shared,
            thread: Some(thread),
            events: Some(rx),
        })
    }

    /// The pseudo-terminal path the host opens (e.g. `/dev/pts/3`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Presses or lets go of the release / e-stop button.
    pub fn set_release_button(&self, down: bool) {
        self.controls().release = down;
    }

    /// Presses or lets go of the grasp button.
    pub fn set_grasp_button(&self, down: bool) {
        self.controls().grasp = down;
    }

    /// Forces the FSR reading (`None` = back to the simulated glove), e.g. a rail to fake a fault.
    pub fn set_fsr_override(&self, adc: Option<u16>) {
        self.controls().fsr_override = adc;
    }

    /// Fault injection: the board neither reads nor steps for `d` (a hung microcontroller);
    /// the host's bytes queue up in the pseudo-terminal meanwhile.
    pub fn freeze_for(&self, d: Duration) {
        self.controls().frozen_until = Some(Instant::now() + d);
    }

    fn controls(&self) -> std::sync::MutexGuard<'_, Controls> {
        self.shared
            .controls
            .lock()
            .unwrap_or_else(|e| e.into_inner())
    }

    /// The board's status as of its last tick (read directly, not over the link).
    pub fn snapshot(&self) -> Status {
        *self.shared.status.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Takes the receiver of [`BoardEvent`]s (state changes); `None` if already taken.
    pub fn take_events(&mut self) -> Option<mpsc::Receiver<BoardEvent>> {
        self.events.take()
    }

    /// Stops the board thread.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for VirtualBoard {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn run(
    shared: &Shared,
    mut master: TTYPort,
    config: VirtualBoardConfig,
    events: &mpsc::Sender<BoardEvent>,
) {
    let mut core = GloveCore::new(config.firmware);
    let start = Instant::now();
    let mut buf = [0u8; 512];
    let mut last_event: Option<(u16, u16)> = None;
    let full_scale = config.firmware.adc_full_scale();
    while !shared.stop.load(Ordering::SeqCst) {
        let frozen = {
            let mut c = shared.controls.lock().unwrap_or_else(|e| e.into_inner());
            match c.frozen_until {
                Some(t) if Instant::now() < t => true,
                Some(_) => {
                    c.frozen_until = None;
                    false
                }
                None => false,
            }
        };
        if frozen {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        }
        let now_ms = start.elapsed().as_millis() as u64;
        match master.read(&mut buf) {
            Ok(n) => core.receive(&buf[..n], now_ms, &mut PortSink(&mut master)),
            Err(e) if e.kind() == ErrorKind::TimedOut => {}
            // No host attached (EIO on some kernels): wait for one.
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
        let now_ms = start.elapsed().as_millis() as u64;
        let inputs = {
            let c = shared.controls.lock().unwrap_or_else(|e| e.into_inner());
            let closure = core.closure_permille();
            let simulated = match config.contact_permille {
                Some(contact) if closure > contact => {
                    let press = f32::from(closure - contact) * config.fsr_gain_adc_per_permille;
                    // A loaded FSR's resistance never reaches 0: the reading stays below the
                    // rail band the firmware takes for a short.
                    let top = full_scale
                        .saturating_sub(config.firmware.fsr_high_rail_margin_adc)
                        .saturating_sub(1);
                    (f32::from(config.fsr_rest_adc) + press).min(f32::from(top)) as u16
                }
                _ => config.fsr_rest_adc,
            };
            Inputs {
                fsr_adc: c.fsr_override.unwrap_or(simulated),
                grasp_button: c.grasp,
                release_button: c.release,
            }
        };
        core.step(now_ms, &inputs, &mut PortSink(&mut master));
        let status = core.status();
        *shared.status.lock().unwrap_or_else(|e| e.into_inner()) = status;
        let key = (
            status.flags & EVENT_FLAGS,
            status.faults
                & (faults::HEARTBEAT_LOST | faults::ESTOP | faults::FSR_OPEN | faults::FSR_SHORT),
        );
        if last_event != Some(key) {
            last_event = Some(key);
            let _ = events.send(BoardEvent {
                t_ms: now_ms,
                status,
            });
        }
    }
}
