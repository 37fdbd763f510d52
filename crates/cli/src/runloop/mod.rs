//! The real-time loop of `exograsp run` / `exograsp demo`: newest depth frame → Algorithm 1
//! ([`exograsp_core::Detector`]) → [`exograsp_control::Controller`] (mode, grasp cycle, PID,
//! safety supervisor) → actuator, at a fixed tick rate between frames so that timers (the 3 s
//! delay, watchdogs) advance.
//!
//! Per step, in order: poll the inbox (the newest frame, if one arrived) → detect → read the
//! actuator → script / user commands → `Controller::step` → send the servo command → stamp the
//! latency → log. Every exit (end of stream, script end, `--duration-s`, stop, source failure,
//! any error) goes through [`Actuator::release`], then the log is flushed.
//!
//! Latency budget (frame → command): at the paper's 10 fps a frame is due every 100 ms; at 90
//! fps every 11.1 ms. The loop keeps up while detect + controller + command stays below the frame
//! period (the controller and the simulated glove take microseconds; the detector's total is the
//! budget). Frames that arrive faster than that overwrite each other in the single-slot mailbox
//! and are counted as dropped — never queued.

pub mod actuator;
pub mod inbox;
pub mod log;
pub mod source;
pub mod stats;
pub mod timeline;
pub mod viz;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use exograsp_control::script::{Script, ScriptPlayer};
use exograsp_control::{
    Controller, ControllerConfig, DepthInput, EventKind, FrameInfo, Inputs, ModeKind, Phase,
    SupervisorState, UserCommands,
};
use exograsp_core::{Clock, DetectConfig, Detection, Detector};
use serde_json::{json, Value};

use actuator::{Actuator, Released, DEFAULT_OBJECT_EXTENT_MM};
use inbox::Inbox;
use stats::{Stats, Summary};
use timeline::{StepView, Timeline};

/// Loop parameters.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// The controller (mode, delay, cycle, supervisor).
    pub controller: ControllerConfig,
    /// Algorithm 1.
    pub detect: DetectConfig,
    /// Control ticks per second (also between frames). Default 100.
    pub tick_hz: f64,
    /// Simulated time: advances by one tick per step, no sleeping (deterministic).
    pub virtual_time: bool,
    /// Stop after this much loop time, s.
    pub duration_s: Option<f64>,
    /// Without a depth source: run this long after the script's last event, s.
    pub tail_s: f64,
    /// Print the stats line every this many seconds of loop time.
    pub stats_every_s: Option<f64>,
    /// Scripted inputs.
    pub script: Option<Script>,
    /// For the log's start line.
    pub source_label: String,
}

/// Requests from outside the loop (stdin, a signal handler): each flag is taken once.
#[derive(Debug, Default)]
pub struct Requests {
    /// End the run (released state, log flushed).
    pub stop: AtomicBool,
    /// Print the stats line now.
    pub stats: AtomicBool,
    /// Release the grasp.
    pub release: AtomicBool,
    /// Arm / re-arm.
    pub arm: AtomicBool,
}

/// Why the loop ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EndReason {
    /// The depth source has no more frames.
    EndOfStream,
    /// No depth source, and the script (plus the tail) is over.
    ScriptEnd,
    /// `--duration-s` reached.
    Duration,
    /// A stop request (stdin `q`, Ctrl-C).
    Stopped,
    /// The depth source failed.
    SourceFailed(String),
    /// Another error (actuator, detector, log).
    Error(String),
}

impl EndReason {
    fn code(&self) -> &'static str {
        match self {
            EndReason::EndOfStream => "end_of_stream",
            EndReason::ScriptEnd => "script_end",
            EndReason::Duration => "duration",
            EndReason::Stopped => "stopped",
            EndReason::SourceFailed(_) => "source_failed",
            EndReason::Error(_) => "error",
        }
    }
    fn detail(&self) -> Option<&str> {
        match self {
            EndReason::SourceFailed(s) | EndReason::Error(s) => Some(s),
            _ => None,
        }
    }
    fn text(&self) -> String {
        match self {
            EndReason::EndOfStream => "end of stream".into(),
            EndReason::ScriptEnd => "end of script".into(),
            EndReason::Duration => "duration reached".into(),
            EndReason::Stopped => "stopped".into(),
            EndReason::SourceFailed(s) => format!("source failed: {s}"),
            EndReason::Error(s) => format!("error: {s}"),
        }
    }
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Why it ended.
    pub end: EndReason,
    /// The shutdown release (`Err` = it failed, in words).
    pub released: Result<Released, String>,
    /// The supervisor faulted at some point.
    pub faulted: bool,
    /// Grasps started (transitions into Closing).
    pub closes: u64,
    /// Statistics.
    pub summary: Summary,
    /// What the visualisation logged (`Err`: it failed), if it was on; set by the caller that
    /// owns it.
    pub viz: Option<Result<String, String>>,
}

struct Wall(Instant);

impl Clock for Wall {
    fn now_ns(&mut self) -> u64 {
        self.0.elapsed().as_nanos() as u64
    }
}

fn phase_name(p: Phase) -> Value {
    serde_json::to_value(p).unwrap_or(Value::Null)
}

fn sup_name(s: SupervisorState) -> Value {
    serde_json::to_value(s).unwrap_or(Value::Null)
}

/// Output sinks of a run.
pub struct Sinks<'a> {
    /// The JSON-lines log.
    pub log: Option<&'a mut log::EventLog>,
    /// Timeline lines (human-readable), as they happen.
    pub timeline: &'a mut dyn FnMut(&str),
    /// Stats lines (on request and every `stats_every_s`).
    pub stats: &'a mut dyn FnMut(&str),
    /// Visualisation (`--rerun`, `--rerun-save`): every processed frame after its servo
    /// command, and every tick.
    pub viz: Option<&'a mut dyn viz::Visualiser>,
}

impl Sinks<'_> {
    fn log(&mut self, v: Value) -> anyhow::Result<()> {
        match self.log.as_deref_mut() {
            Some(l) => l.write(&v),
            None => Ok(()),
        }
    }
    fn flush(&mut self) -> anyhow::Result<()> {
        match self.log.as_deref_mut() {
            Some(l) => l.flush(),
            None => Ok(()),
        }
    }
}

/// Runs the loop until its end, then releases the glove and flushes the log. Errors inside the
/// loop end it through the release path and are reported in [`Outcome::end`]; only a failure
/// to build the controller or the detector is returned as `Err` (nothing has moved yet).
pub fn run_loop(
    cfg: &LoopConfig,
    mut inbox: Option<Box<dyn Inbox>>,
    actuator: &mut dyn Actuator,
    sinks: &mut Sinks<'_>,
    requests: &Requests,
) -> anyhow::Result<Outcome> {
    anyhow::ensure!(
        cfg.tick_hz.is_finite() && (1.0..=10_000.0).contains(&cfg.tick_hz),
        "--tick-hz: expected 1..=10000 ticks per second, got {}",
        cfg.tick_hz
    );
    let mut controller = Controller::new(cfg.controller.clone())?;
    let mut detector = Detector::new(cfg.detect.clone())?;
    let mode = cfg.controller.mode;
    anyhow::ensure!(
        mode != ModeKind::Vision || inbox.is_some(),
        "--mode vision needs a depth source (--source)"
    );
    anyhow::ensure!(
        !(cfg.virtual_time && actuator.needs_real_time()),
        "--actuator {} runs in real time; drop --fast",
        actuator.describe()
    );
    sinks.log(json!({
        "type": "start",
        "source": cfg.source_label,
        "actuator": actuator.describe(),
        "mode": mode,
        "time": if cfg.virtual_time { "virtual" } else { "real" },
        "tick_hz": cfg.tick_hz,
        "control": cfg.controller,
    }))?;
    let mut st = LoopState {
        stats: Stats::default(),
        timeline: Timeline::new(),
        last_extent_mm: None,
        faulted: false,
        closes: 0,
        now_s: 0.0,
        next_stats_s: cfg.stats_every_s,
    };
    let mut player = cfg
        .script
        .as_ref()
        .map(|s| ScriptPlayer::new(s, cfg.controller.fsr.clone()));
    let start = Instant::now();
    let wall = Instant::now();
    let mut clock = Wall(wall);
    let period = 1.0 / cfg.tick_hz;
    let mut k: u64 = 0;
    let end = loop {
        let now_s = if cfg.virtual_time {
            k as f64 * period
        } else {
            start.elapsed().as_secs_f64()
        };
        st.now_s = now_s;
        match step(
            cfg,
            &mut st,
            now_s,
            inbox.as_deref_mut(),
            actuator,
            &mut controller,
            &mut detector,
            &mut clock,
            player.as_mut(),
            sinks,
            requests,
        ) {
            Ok(None) => {}
            Ok(Some(end)) => break end,
            Err(e) => break EndReason::Error(format!("{e:#}")),
        }
        k += 1;
        if !cfg.virtual_time {
            // Next tick on the fixed grid; wake early when a frame arrives.
            let elapsed = start.elapsed().as_secs_f64();
            let next = ((elapsed / period).floor() + 1.0) * period;
            let deadline = start + Duration::from_secs_f64(next);
            match inbox.as_deref_mut() {
                Some(i) => i.wait(deadline),
                None => {
                    let now = Instant::now();
                    if deadline > now {
                        std::thread::sleep(deadline - now);
                    }
                }
            }
        }
    };
    let now_s = st.now_s;
    // Shutdown: stop the frame producer, release, flush.
    let delivery = inbox.as_ref().map(|i| i.stats()).unwrap_or_default();
    drop(inbox);
    let released = actuator.release(now_s).map_err(|e| format!("{e:#}"));
    let mut log_result = sinks.log(json!({
        "type": "shutdown",
        "time_s": now_s,
        "reason": end.code(),
        "detail": end.detail(),
    }));
    let rel_text = match &released {
        Ok(r) => {
            let _ = sinks.log(json!({
                "type": "released",
                "time_s": now_s + r.took_s,
                "open": r.open,
                "closure": r.closure,
                "took_s": r.took_s,
            }));
            format!(
                "{}{} in {:.1} s",
                if r.open {
                    "glove open"
                } else {
                    "glove NOT confirmed open"
                },
                r.closure
                    .map_or_else(String::new, |c| format!(" (closure {c:.2})")),
                r.took_s
            )
        }
        Err(e) => {
            let _ =
                sinks.log(json!({"type": "released", "time_s": now_s, "open": false, "error": e}));
            format!("release FAILED: {e}")
        }
    };
    (sinks.timeline)(&timeline::line(
        now_s,
        None,
        &format!("{} — {rel_text}", end.text()),
    ));
    let summary = st.stats.summary(delivery, now_s);
    if log_result.is_ok() {
        log_result = sinks.log(json!({
            "type": "end",
            "closes": st.closes,
            "faulted": st.faulted,
            "summary": summary,
        }));
    }
    let flushed = sinks.flush();
    let end = match (end, log_result.and(flushed)) {
        (EndReason::Error(e), _) => EndReason::Error(e),
        (_, Err(e)) => EndReason::Error(format!("{e:#}")),
        (e, Ok(())) => e,
    };
    Ok(Outcome {
        end,
        released,
        faulted: st.faulted,
        closes: st.closes,
        summary,
        viz: None,
    })
}

struct LoopState {
    stats: Stats,
    timeline: Timeline,
    last_extent_mm: Option<[f64; 3]>,
    faulted: bool,
    closes: u64,
    now_s: f64,
    next_stats_s: Option<f64>,
}

#[allow(clippy::too_many_arguments)]
fn step(
    cfg: &LoopConfig,
    st: &mut LoopState,
    now_s: f64,
    inbox: Option<&mut (dyn Inbox + 'static)>,
    actuator: &mut dyn Actuator,
    controller: &mut Controller,
    detector: &mut Detector,
    clock: &mut Wall,
    player: Option<&mut ScriptPlayer<'_>>,
    sinks: &mut Sinks<'_>,
    requests: &Requests,
) -> anyhow::Result<Option<EndReason>> {
    if requests.stop.swap(false, Ordering::SeqCst) {
        return Ok(Some(EndReason::Stopped));
    }
    if cfg.duration_s.is_some_and(|d| now_s >= d - 1e-9) {
        return Ok(Some(EndReason::Duration));
    }
    // 1. The newest frame.
    let has_source = inbox.is_some();
    let mut delivery = inbox::InboxStats::default();
    let mut frame = None;
    if let Some(inbox) = inbox {
        let poll = inbox.poll(now_s);
        for e in &poll.errors {
            sinks.log(json!({"type": "source_error", "time_s": now_s, "message": e}))?;
            (sinks.timeline)(&timeline::line(now_s, None, &format!("source error: {e}")));
        }
        match poll.ended {
            Some(Ok(())) => return Ok(Some(EndReason::EndOfStream)),
            Some(Err(e)) => return Ok(Some(EndReason::SourceFailed(e))),
            None => {}
        }
        frame = poll.frame;
        delivery = inbox.stats();
    }
    let picked = Instant::now();
    let script_over = player.as_ref().is_none_or(|p| p.finished());
    if !has_source
        && script_over
        && now_s >= cfg.script.as_ref().map_or(0.0, |s| s.duration_s()) + cfg.tail_s - 1e-9
    {
        return Ok(Some(EndReason::ScriptEnd));
    }
    // 2. Algorithm 1.
    let mut detection: Option<(Detection, FrameInfo)> = None;
    if let Some(d) = &frame {
        let f = &d.frame.frame;
        match detector.detect(&f.depth, &f.intrinsics, clock) {
            Ok(det) => {
                let info = FrameInfo::from_depth(f.frame_number, &f.depth);
                if let Some(t) = det.target {
                    st.last_extent_mm = det
                        .clusters
                        .iter()
                        .find(|c| c.id == t.id)
                        .map(|c| c.extent_mm);
                }
                detection = Some((det, info));
            }
            Err(e) => {
                let msg = format!("{}: {e}", f.origin);
                sinks.log(json!({"type": "source_error", "time_s": now_s, "message": msg}))?;
                (sinks.timeline)(&timeline::line(now_s, Some(f.frame_number), &msg));
            }
        }
    }
    // 3. Actuator, script, user requests.
    let reading = actuator.sense(now_s)?;
    let tick = player.map(|p| p.advance(now_s)).unwrap_or_default();
    let fsr: Option<u16> = tick.fsr_adc.or(reading.fsr_adc);
    let fsr_slice = fsr.as_slice();
    let commands = UserCommands {
        arm: tick.commands.arm || requests.arm.swap(false, Ordering::SeqCst),
        disarm: tick.commands.disarm,
        release: tick.commands.release || requests.release.swap(false, Ordering::SeqCst),
    };
    let inputs = Inputs {
        depth: detection.as_ref().map(|(det, info)| DepthInput {
            info: *info,
            detection: det,
        }),
        fsr_adc: fsr_slice,
        buttons: tick.buttons,
        actuator: reading.status,
        estop: tick.estop,
        commands,
    };
    // 4. Control.
    let out = controller.step(&inputs, now_s);
    for ev in &out.events {
        if let EventKind::Mode { to, .. } = ev.kind {
            match to {
                Phase::Closing => {
                    st.closes += 1;
                    actuator
                        .set_object(Some(st.last_extent_mm.unwrap_or(DEFAULT_OBJECT_EXTENT_MM)));
                }
                Phase::Idle => actuator.set_object(None),
                _ => {}
            }
        }
    }
    // 5. Command.
    actuator.actuate(out.servo_command, now_s)?;
    let latency_ms = frame
        .as_ref()
        .map(|d| d.arrived.elapsed().as_secs_f64() * 1000.0);
    let processing_ms = picked.elapsed().as_secs_f64() * 1000.0;
    if out.state.supervisor == SupervisorState::Faulted {
        st.faulted = true;
    }
    let force_n = reading.contact_force_n.or(out.state.force_n);
    // 6. Visualisation, after the command went out (hands over, never waits in real time).
    if let Some(v) = sinks.viz.as_deref_mut() {
        let t0 = Instant::now();
        if let (Some(d), Some((det, _))) = (&frame, &detection) {
            let f = &d.frame.frame;
            v.frame(
                now_s,
                f.frame_number,
                detector,
                &f.depth,
                &f.intrinsics,
                det,
                out.state.tau_mm,
            );
            st.stats.viz_handoff(t0.elapsed().as_secs_f64() * 1000.0);
        }
        v.tick(&viz::Tick {
            now_s,
            servo_command: out.servo_command,
            phase: out.state.mode.phase,
            supervisor: out.state.supervisor,
            closure: out.state.closure,
            force_n,
        });
    }
    // 7. Log and timeline.
    let view = StepView {
        command: out.servo_command,
        closure: out.state.closure,
        force_n,
        delay_s: cfg.controller.vision.delay_s,
        truth: frame
            .as_ref()
            .and_then(|d| d.frame.truth.as_ref())
            .map(|t| timeline::truth_note(Some(t))),
    };
    let is_sup = |e: &&exograsp_control::Event| matches!(e.kind, EventKind::Supervisor { .. });
    for ev in out.events.iter().filter(is_sup) {
        if let Some(l) = st.timeline.event(ev, &view) {
            (sinks.timeline)(&l);
        }
    }
    if let (Some(d), Some((det, _))) = (&frame, &detection) {
        st.stats.frame(
            now_s,
            latency_ms.unwrap_or(0.0),
            processing_ms,
            Some(&det.timing_ms),
        );
        if let Some(l) = st.timeline.frame(
            now_s,
            d.frame.frame.frame_number,
            det,
            out.state.target_distance_mm,
            out.state.tau_mm,
            d.frame.truth.as_ref(),
        ) {
            (sinks.timeline)(&l);
        }
        sinks.log(json!({
            "type": "frame",
            "time_s": now_s,
            "frame": d.frame.frame.frame_number,
            "status": det.status,
            "target_distance_mm": out.state.target_distance_mm,
            "tau_mm": out.state.tau_mm,
            "phase": phase_name(out.state.mode.phase),
            "supervisor": sup_name(out.state.supervisor),
            "command": out.servo_command,
            "closure": out.state.closure,
            "force_n": force_n,
            "latency_ms": latency_ms,
            "processing_ms": processing_ms,
            "truth": d.frame.truth,
        }))?;
    }
    for ev in &out.events {
        let kind = serde_json::to_value(&ev.kind)?;
        sinks.log(json!({
            "type": "event",
            "time_s": ev.time_s,
            "frame": ev.frame,
            "phase": phase_name(out.state.mode.phase),
            "supervisor": sup_name(out.state.supervisor),
            "command": out.servo_command,
            "target_distance_mm": out.state.target_distance_mm,
            "event": kind,
        }))?;
        if is_sup(&ev) {
            continue;
        }
        if let Some(l) = st.timeline.event(ev, &view) {
            (sinks.timeline)(&l);
        }
    }
    if frame.is_some() || !out.events.is_empty() {
        sinks.flush()?;
    }
    // 8. Stats on demand.
    let due = st.next_stats_s.is_some_and(|t| now_s >= t - 1e-9);
    if due || requests.stats.swap(false, Ordering::SeqCst) {
        if let (Some(t), Some(every)) = (st.next_stats_s, cfg.stats_every_s) {
            if due {
                st.next_stats_s = Some(t + every);
            }
        }
        for l in st.stats.summary(delivery, now_s).lines() {
            (sinks.stats)(&format!("t={now_s:.1} s  {l}"));
        }
    }
    Ok(None)
}
