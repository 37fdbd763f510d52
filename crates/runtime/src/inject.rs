//! Fault injection (`exograsp run --inject SPEC`, repeatable): faults applied inside the loop,
//! between the frame delivery / actuator and the controller, so that every detection and
//! reaction path of the supervisor can be exercised on any source and actuator, in simulated
//! or real time.
//!
//! `SPEC` is `KIND@WHEN[+DURATION][=VALUE]`:
//!
//! - `WHEN`: a loop time in seconds (`4.5`), or a phase and an offset (`closing`,
//!   `holding+0.5`): the first time the controller is in that phase (`idle`, `armed`, `closing`,
//!   `holding`, `releasing`), plus the offset in seconds.
//! - `DURATION`: how long the fault lasts, in seconds (default 0.6 s: six frames at 10 fps).
//!
//! | kind | what happens | value |
//! |---|---|---|
//! | `freeze` | frames keep coming, with new numbers, but show the last image before the fault (a frozen driver) | — |
//! | `repeat` | the last frame before the fault is delivered again and again, its number too | — |
//! | `back` | one frame from `VALUE` frames earlier is delivered (number and image): the stream jumps back | frames (default 10) |
//! | `blank` | every pixel 0 (no depth) | — |
//! | `constant` | every pixel one depth | mm (default 1000) |
//! | `stall` | no frame is delivered (a camera that stopped) | — |
//! | `fsr` | the FSR reads `VALUE` ADC counts (0 = an open wire, 1023 = a short or the rail) | counts (required) |
//! | `heartbeat` | the actuator's status stops changing (its heartbeat is lost) | — |
//! | `actuator` | the actuator is gone: reading it fails (the board died) | — |
//!
//! Each injection is logged when it starts (`inject` records: `kind`, `time_s`, `until_s`) so
//! that the time from injection to the supervisor's reaction can be read off the log.

use std::collections::VecDeque;

use exograsp_control::Phase;
use exograsp_io::source::Frame;

/// When an injection starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum When {
    /// At this loop time, s.
    At(f64),
    /// This long after the controller first enters the phase, s.
    Phase(Phase, f64),
}

/// What is injected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// New frame numbers, the same image.
    Freeze,
    /// The same frame (number and image) again.
    Repeat,
    /// A frame from this many frames earlier.
    Back(usize),
    /// No depth anywhere.
    Blank,
    /// One depth everywhere, mm.
    Constant(u16),
    /// No frames.
    Stall,
    /// The FSR reads this many ADC counts.
    Fsr(u16),
    /// The actuator's heartbeat counter stops.
    Heartbeat,
    /// Reading the actuator fails.
    Actuator,
}

impl Kind {
    /// The kind's name in a spec and in the log.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Freeze => "freeze",
            Kind::Repeat => "repeat",
            Kind::Back(_) => "back",
            Kind::Blank => "blank",
            Kind::Constant(_) => "constant",
            Kind::Stall => "stall",
            Kind::Fsr(_) => "fsr",
            Kind::Heartbeat => "heartbeat",
            Kind::Actuator => "actuator",
        }
    }
}

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Injection {
    /// What.
    pub kind: Kind,
    /// When it starts.
    pub when: When,
    /// How long it lasts, s.
    pub duration_s: f64,
}

/// Default duration of an injection, s (six frames at the paper's 10 fps).
pub const DEFAULT_DURATION_S: f64 = 0.6;

fn phase_by_name(s: &str) -> Option<Phase> {
    Some(match s {
        "idle" => Phase::Idle,
        "armed" => Phase::Armed,
        "closing" => Phase::Closing,
        "holding" => Phase::Holding,
        "releasing" => Phase::Releasing,
        _ => return None,
    })
}

impl Injection {
    /// Parses `KIND@WHEN[+DURATION][=VALUE]` (see the module documentation); errors name the
    /// flag and what was expected.
    pub fn parse(spec: &str) -> Result<Injection, String> {
        let err = |what: &str| format!("--inject {spec}: {what}");
        let (kind, rest) = spec
            .split_once('@')
            .ok_or_else(|| err("expected KIND@WHEN[+DURATION][=VALUE], e.g. freeze@closing+0.5"))?;
        let (rest, value) = match rest.split_once('=') {
            Some((r, v)) => (r, Some(v)),
            None => (rest, None),
        };
        let mut parts = rest.split('+');
        let at = parts.next().unwrap_or_default();
        let offset = parts.next();
        let duration = parts.next();
        if parts.next().is_some() {
            return Err(err("expected at most WHEN+OFFSET+DURATION"));
        }
        let secs = |s: &str, what: &str| -> Result<f64, String> {
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| err(&format!("{what}: expected seconds >= 0, got `{s}`")))
        };
        let (when, duration_s) = match phase_by_name(at) {
            Some(p) => (
                When::Phase(p, offset.map_or(Ok(0.0), |o| secs(o, "offset"))?),
                duration.map_or(Ok(DEFAULT_DURATION_S), |d| secs(d, "duration"))?,
            ),
            None => {
                if duration.is_some() {
                    return Err(err("expected TIME+DURATION after `@` for a time"));
                }
                let t = secs(
                    at,
                    "WHEN (a time in s, or idle, armed, closing, holding, releasing)",
                )?;
                (
                    When::At(t),
                    offset.map_or(Ok(DEFAULT_DURATION_S), |d| secs(d, "duration"))?,
                )
            }
        };
        let number = |default: Option<u64>, max: u64, what: &str| -> Result<u64, String> {
            match (value, default) {
                (Some(v), _) => v
                    .parse::<u64>()
                    .ok()
                    .filter(|&n| n <= max)
                    .ok_or_else(|| err(&format!("expected {what} (0..={max}), got `{v}`"))),
                (None, Some(d)) => Ok(d),
                (None, None) => Err(err(&format!("needs =VALUE: {what}"))),
            }
        };
        let no_value = |k: Kind| -> Result<Kind, String> {
            match value {
                Some(_) => Err(err(&format!("`{}` takes no =VALUE", k.name()))),
                None => Ok(k),
            }
        };
        let kind = match kind {
            "freeze" => no_value(Kind::Freeze)?,
            "repeat" => no_value(Kind::Repeat)?,
            "back" => Kind::Back(number(Some(10), 1000, "a number of frames")?.max(1) as usize),
            "blank" => no_value(Kind::Blank)?,
            "constant" => Kind::Constant(number(Some(1000), 65_535, "a depth in mm")? as u16),
            "stall" => no_value(Kind::Stall)?,
            "fsr" => Kind::Fsr(number(None, 65_535, "ADC counts")? as u16),
            "heartbeat" => no_value(Kind::Heartbeat)?,
            "actuator" => no_value(Kind::Actuator)?,
            other => {
                return Err(err(&format!(
                    "unknown kind `{other}`; expected freeze, repeat, back, blank, constant, \
                     stall, fsr, heartbeat or actuator"
                )))
            }
        };
        Ok(Injection {
            kind,
            when,
            duration_s,
        })
    }
}

/// An injection's state in a run.
#[derive(Debug, Clone)]
struct Active {
    spec: Injection,
    /// Start and end loop times, once known.
    window: Option<(f64, f64)>,
    /// `back`: already delivered.
    done: bool,
}

/// What started in a step, for the log.
#[derive(Debug, Clone, PartialEq)]
pub struct Started {
    /// The kind's name.
    pub kind: &'static str,
    /// Start, s.
    pub time_s: f64,
    /// End, s.
    pub until_s: f64,
}

/// The injections of a run, applied step by step.
#[derive(Debug, Clone, Default)]
pub struct Injector {
    active: Vec<Active>,
    /// The last frames delivered before any image fault (for `freeze`, `repeat`, `back`).
    history: VecDeque<Frame>,
    depth_limit: usize,
    /// Frame numbers handed on so far: `freeze` continues from the newest.
    last_number: Option<u64>,
    /// Heartbeat value to hold while `heartbeat` is on.
    held_heartbeat: Option<u32>,
}

impl Injector {
    /// The injections of a run.
    pub fn new(injections: &[Injection]) -> Self {
        let depth_limit = injections
            .iter()
            .map(|i| match i.kind {
                Kind::Back(n) => n + 1,
                _ => 1,
            })
            .max()
            .unwrap_or(0);
        Self {
            active: injections
                .iter()
                .map(|&spec| Active {
                    spec,
                    window: None,
                    done: false,
                })
                .collect(),
            history: VecDeque::new(),
            depth_limit,
            last_number: None,
            held_heartbeat: None,
        }
    }

    /// Whether there is anything to inject.
    pub fn is_empty(&self) -> bool {
        self.active.is_empty()
    }

    /// Starts the injections due at `now_s` with the controller in `phase` (its phase after the
    /// previous step), entered at loop time `entered_s`; returns those that started.
    pub fn update(&mut self, now_s: f64, phase: Phase, entered_s: f64) -> Vec<Started> {
        let mut started = Vec::new();
        for a in &mut self.active {
            if a.window.is_some() {
                continue;
            }
            let start = match a.spec.when {
                When::At(t) if now_s >= t - 1e-9 => Some(t.max(0.0)),
                // The offset counts from the step the phase was entered at.
                When::Phase(p, off) if p == phase => Some(entered_s + off),
                _ => None,
            };
            if let Some(t0) = start {
                a.window = Some((t0, t0 + a.spec.duration_s));
                started.push(Started {
                    kind: a.spec.kind.name(),
                    time_s: t0,
                    until_s: t0 + a.spec.duration_s,
                });
            }
        }
        started
    }

    fn on(&self, now_s: f64, pred: impl Fn(Kind) -> bool) -> Option<(usize, Kind)> {
        self.active.iter().enumerate().find_map(|(i, a)| {
            let (t0, t1) = a.window?;
            (pred(a.spec.kind) && now_s >= t0 - 1e-9 && now_s < t1 - 1e-9 && !a.done)
                .then_some((i, a.spec.kind))
        })
    }

    /// Applies the image faults to a delivered frame (`None`: the frame is withheld).
    pub fn frame(&mut self, now_s: f64, frame: Option<Frame>) -> Option<Frame> {
        let frame = frame?;
        let image_fault = |k: Kind| {
            matches!(
                k,
                Kind::Freeze
                    | Kind::Repeat
                    | Kind::Back(_)
                    | Kind::Blank
                    | Kind::Constant(_)
                    | Kind::Stall
            )
        };
        let Some((i, kind)) = self.on(now_s, image_fault) else {
            self.last_number = Some(frame.frame_number);
            self.history.push_back(frame.clone());
            while self.history.len() > self.depth_limit {
                self.history.pop_front();
            }
            return Some(frame);
        };
        let number = self.last_number.map_or(frame.frame_number, |n| n + 1);
        let out = match kind {
            Kind::Stall => None,
            Kind::Freeze => self.history.back().map(|last| Frame {
                frame_number: number,
                timestamp_s: frame.timestamp_s,
                ..last.clone()
            }),
            Kind::Repeat => self.history.back().cloned(),
            Kind::Back(n) => {
                self.active[i].done = true;
                let k = self.history.len().saturating_sub(n);
                self.history.get(k).cloned()
            }
            Kind::Blank | Kind::Constant(_) => {
                let v = match kind {
                    Kind::Constant(mm) => {
                        let unit_mm = frame.depth.depth_unit_m * 1000.0;
                        (f64::from(mm) / unit_mm).round().clamp(1.0, 65_535.0) as u16
                    }
                    _ => 0,
                };
                let mut f = frame;
                f.depth.data.iter_mut().for_each(|d| *d = v);
                f.frame_number = number;
                Some(f)
            }
            _ => Some(frame),
        };
        if let Some(f) = &out {
            self.last_number = Some(
                self.last_number
                    .map_or(f.frame_number, |n| n.max(f.frame_number)),
            );
        }
        out
    }

    /// The FSR reading to use instead of the actuator's, while an `fsr` injection is on.
    pub fn fsr(&self, now_s: f64) -> Option<u16> {
        match self.on(now_s, |k| matches!(k, Kind::Fsr(_))) {
            Some((_, Kind::Fsr(v))) => Some(v),
            _ => None,
        }
    }

    /// The heartbeat counter to report instead of the actuator's, while a `heartbeat`
    /// injection is on (the value it had when the injection started).
    pub fn heartbeat(&mut self, now_s: f64, actual: u32) -> u32 {
        if self.on(now_s, |k| k == Kind::Heartbeat).is_some() {
            *self.held_heartbeat.get_or_insert(actual)
        } else {
            self.held_heartbeat = None;
            actual
        }
    }

    /// Whether reading the actuator fails now.
    pub fn actuator_dead(&self, now_s: f64) -> bool {
        self.on(now_s, |k| k == Kind::Actuator).is_some()
    }
}

#[cfg(test)]
mod tests {
    use exograsp_core::{DepthImage, Intrinsics};

    use super::*;

    fn frame(n: u64, v: u16) -> Frame {
        Frame {
            depth: DepthImage::new(2, 1, 0.001, vec![v, v]).unwrap(),
            intrinsics: Intrinsics {
                width: 2,
                height: 1,
                fx: 1.0,
                fy: 1.0,
                cx: 0.5,
                cy: 0.0,
            },
            color: None,
            frame_number: n,
            timestamp_s: n as f64 / 10.0,
            origin: "test".into(),
        }
    }

    #[test]
    fn specs_parse_and_bad_ones_are_named() {
        let i = Injection::parse("freeze@closing+0.5").unwrap();
        assert_eq!(i.kind, Kind::Freeze);
        assert_eq!(i.when, When::Phase(Phase::Closing, 0.5));
        assert_eq!(i.duration_s, DEFAULT_DURATION_S);
        let i = Injection::parse("constant@3+0.3=800").unwrap();
        assert_eq!(
            (i.kind, i.when, i.duration_s),
            (Kind::Constant(800), When::At(3.0), 0.3)
        );
        let i = Injection::parse("back@holding+0+1=5").unwrap();
        assert_eq!((i.kind, i.duration_s), (Kind::Back(5), 1.0));
        assert_eq!(
            Injection::parse("fsr@2=1023").unwrap().kind,
            Kind::Fsr(1023)
        );
        for (spec, msg) in [
            ("freeze", "expected KIND@WHEN"),
            ("melt@1", "unknown kind `melt`"),
            ("fsr@1", "needs =VALUE"),
            ("freeze@1=3", "takes no =VALUE"),
            ("freeze@soon", "WHEN"),
            ("freeze@-1", "seconds >= 0"),
            ("freeze@1+2+3", "TIME+DURATION"),
            ("back@1=x", "a number of frames"),
        ] {
            let e = Injection::parse(spec).unwrap_err();
            assert!(e.contains(msg) && e.contains(spec), "{spec}: {e}");
        }
    }

    #[test]
    fn a_freeze_keeps_numbering_and_repeats_the_image() {
        let mut inj = Injector::new(&[Injection::parse("freeze@0.25+0.3").unwrap()]);
        let mut out = Vec::new();
        for n in 0..8u64 {
            let t = n as f64 / 10.0;
            inj.update(t, Phase::Idle, 0.0);
            out.push(inj.frame(t, Some(frame(n, 500 + n as u16))).unwrap());
        }
        let numbers: Vec<u64> = out.iter().map(|f| f.frame_number).collect();
        assert_eq!(numbers, vec![0, 1, 2, 3, 4, 5, 6, 7]);
        let values: Vec<u16> = out.iter().map(|f| f.depth.data[0]).collect();
        assert_eq!(values, vec![500, 501, 502, 502, 502, 502, 506, 507]);
    }

    #[test]
    fn repeat_back_blank_constant_and_stall() {
        let run = |spec: &str| {
            let mut inj = Injector::new(&[Injection::parse(spec).unwrap()]);
            (0..6u64)
                .map(|n| {
                    let t = n as f64 / 10.0;
                    inj.update(t, Phase::Idle, 0.0);
                    inj.frame(t, Some(frame(n, 500 + n as u16)))
                        .map(|f| (f.frame_number, f.depth.data[0]))
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(
            run("repeat@0.2+0.2")[2..4],
            [Some((1, 501)), Some((1, 501))]
        );
        assert_eq!(run("back@0.4=3")[4], Some((1, 501)));
        assert_eq!(run("back@0.4=3")[5], Some((5, 505)));
        assert_eq!(run("blank@0.2+0.1")[2], Some((2, 0)));
        assert_eq!(run("constant@0.2+0.1=1000")[2], Some((2, 1000)));
        assert_eq!(run("stall@0.2+0.2")[2..4], [None, None]);
        assert_eq!(run("stall@0.2+0.2")[4], Some((4, 504)));
    }

    #[test]
    fn phase_triggers_fsr_heartbeat_and_actuator() {
        let mut inj = Injector::new(&[
            Injection::parse("fsr@holding+0.1+0.2=0").unwrap(),
            Injection::parse("heartbeat@closing+0+0.5").unwrap(),
            Injection::parse("actuator@5+1").unwrap(),
        ]);
        assert!(inj.update(0.0, Phase::Armed, 0.0).is_empty());
        let s = inj.update(1.01, Phase::Closing, 1.0);
        assert_eq!(s.len(), 1);
        assert_eq!(
            (s[0].kind, s[0].time_s, s[0].until_s),
            ("heartbeat", 1.0, 1.5)
        );
        assert_eq!(inj.heartbeat(1.0, 7), 7);
        assert_eq!(inj.heartbeat(1.2, 9), 7);
        assert_eq!(inj.heartbeat(1.6, 12), 12);
        inj.update(2.0, Phase::Holding, 2.0);
        assert_eq!(inj.fsr(2.05), None);
        assert_eq!(inj.fsr(2.15), Some(0));
        assert_eq!(inj.fsr(2.35), None);
        assert!(!inj.actuator_dead(4.9));
        inj.update(5.0, Phase::Holding, 2.0);
        assert!(inj.actuator_dead(5.5));
        assert!(!inj.actuator_dead(6.1));
    }
}
