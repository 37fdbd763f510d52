//! Closed-loop grasp scoring (`exograsp eval grasp SET...`): every sequence of an approach set
//! is played through the whole run loop (`exograsp-runtime`: detector, vision mode, supervisor,
//! simulated glove) in simulated time, and what the glove did is compared with the ground truth.
//!
//! Per sequence (its protocol from the ground truth, `exograsp sim approach --protocol`):
//!
//! - **closes**: transitions into Closing. A close is *on* an object when the grasp was locked on
//!   it — the true object nearest to the locked target's centroid (its visible centroid, else its
//!   centre, camera frame; within `identity_gate_mm`) in the first frame of the lock that shows
//!   the target (the paper's rule, which has no lock: the last frame before the close that
//!   shows it); no true object there: on air. (The hand goes where the sequence takes it: to the
//!   approached object in a `grasp` sequence.)
//! - **grasp** (`grasp` sequences): the first close is on the approached object, the glove
//!   reaches Holding (contact), is still holding in the last frame the hand holds the object
//!   (palm-down), and the hold ends by the system's release (the hold time, or the end of the
//!   sequence, whose last phase is the release) or the wearer's, not by a fault — *held to the
//!   release*. A hold ended by a fault is *dropped*.
//! - **unwanted closes**: every close of a `withdraw`, `pass-by` or `rest` sequence; in a
//!   `grasp` sequence every close after the first, and a first close on another object or air.
//!   `approach` sequences (which stop short of contact) are scored for neither.
//! - true camera–object distances at the lock, the close and the contact (the approached
//!   object's, `camera_to_object_mm` of that frame's ground truth).
//!
//! The paper's RSR (eq. 16) is [`crate::rsr`]; this is the end-to-end counterpart.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use exograsp_control::{EventKind, Phase, Reason};
use exograsp_core::quantiles::percentile_sorted;
use exograsp_runtime::log::Records;
use exograsp_runtime::record::{FrameRecord, Record};
use exograsp_runtime::source::SourceSpec;
use exograsp_runtime::{RunLoop, RunOptions, Sinks};
use exograsp_sim::truth::SequenceTruth;
use exograsp_sim::{Category, GroundTruth, Protocol};
use serde::Serialize;

use crate::error::EvalError;

/// How sequences are run and scored.
#[derive(Debug, Clone)]
pub struct GraspEvalConfig {
    /// The run (controller, detector); its source, time and script are set per sequence.
    pub run: RunOptions,
    /// A close is on the true object nearest the locked centroid if nearer than this, mm.
    /// Default 100.
    pub identity_gate_mm: f64,
}

/// What happened in one sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SequenceOutcome {
    /// Sequence name (its directory).
    pub sequence: String,
    /// The protocol.
    pub protocol: Protocol,
    /// The approached object's name (`pass-by`, `rest`: none).
    pub object: Option<String>,
    /// Its group.
    pub category: Option<Category>,
    /// Other objects on the table.
    pub distractors: usize,
    /// Whether a grasp is expected.
    pub grasp_expected: bool,
    /// Locks (transitions into Armed).
    pub locks: u32,
    /// Pending grasps cancelled.
    pub cancels: u32,
    /// Closes (transitions into Closing).
    pub closes: u32,
    /// What the first close was on: an object's name, or `air`.
    pub first_close_on: Option<String>,
    /// The first close was on the approached object.
    pub closed_on_approached: bool,
    /// The glove reached Holding after the first close.
    pub contact: bool,
    /// The hold ended by the system's or the wearer's release, not a fault.
    pub held_to_release: bool,
    /// The hold ended by a fault.
    pub dropped: bool,
    /// Grasp sequences: the approached object grasped and held to the release.
    pub grasped: bool,
    /// Closes that should not have happened (see the module documentation).
    pub unwanted_closes: u32,
    /// True camera–object distance at the first lock, mm.
    pub lock_distance_mm: Option<f64>,
    /// At the first close, mm.
    pub close_distance_mm: Option<f64>,
    /// At contact (Holding), mm.
    pub contact_distance_mm: Option<f64>,
    /// Supervisor faults during the run.
    pub faults: Vec<String>,
    /// The scene's source set: `sim`, or a real capture's set (`mosd_learn`).
    pub source_set: String,
    /// A real capture's set and frame (`mosd_learn/learn05`).
    pub source: Option<String>,
    /// The approached (pass-by, rest: nearest) object's size: length, width, height, mm.
    pub extent_mm: Option<[f64; 3]>,
    /// Its size band ([`size_band`]).
    pub size_band: Option<String>,
    /// True camera → nearest surface of the approached object at the first lock, mm.
    pub lock_near_mm: Option<f64>,
    /// At the first close, mm.
    pub close_near_mm: Option<f64>,
    /// At contact, mm.
    pub contact_near_mm: Option<f64>,
}

/// The size bands, by the object's largest extent, in order; an object lower than
/// [`FLAT_HEIGHT_MM`] is `flat` whatever its length.
pub const SIZE_BANDS: [&str; 6] = [
    "flat (< 4 cm high)",
    "< 8 cm",
    "8-15 cm",
    "15-22 cm",
    "22-30 cm",
    ">= 30 cm",
];

/// An object lower than this is flat, mm.
pub const FLAT_HEIGHT_MM: f64 = 40.0;

/// The size band of an object of extent `[length, width, height]` (mm).
pub fn size_band(extent_mm: [f64; 3]) -> &'static str {
    let largest = extent_mm.iter().copied().fold(0.0, f64::max);
    if extent_mm[2] < FLAT_HEIGHT_MM {
        SIZE_BANDS[0]
    } else if largest < 80.0 {
        SIZE_BANDS[1]
    } else if largest < 150.0 {
        SIZE_BANDS[2]
    } else if largest < 220.0 {
        SIZE_BANDS[3]
    } else if largest < 300.0 {
        SIZE_BANDS[4]
    } else {
        SIZE_BANDS[5]
    }
}

/// Counts of a group of sequences.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GroupCounts {
    /// Sequences.
    pub sequences: u32,
    /// Of those, grasp sequences.
    pub grasp_sequences: u32,
    /// Grasp sequences grasped and held to the release.
    pub grasped: u32,
    /// Sequences where no grasp is expected (`withdraw`, `pass-by`, `rest`).
    pub no_grasp_sequences: u32,
    /// Unwanted closes in all sequences of the group.
    pub unwanted_closes: u32,
    /// Sequences with at least one unwanted close.
    pub sequences_with_unwanted_closes: u32,
}

impl GroupCounts {
    fn add(&mut self, o: &SequenceOutcome) {
        self.sequences += 1;
        if o.protocol == Protocol::Grasp {
            self.grasp_sequences += 1;
            self.grasped += u32::from(o.grasped);
        } else if o.protocol != Protocol::Approach {
            self.no_grasp_sequences += 1;
        }
        self.unwanted_closes += o.unwanted_closes;
        self.sequences_with_unwanted_closes += u32::from(o.unwanted_closes > 0);
    }

    /// Grasped / grasp sequences.
    pub fn grasp_rate(&self) -> Option<f64> {
        (self.grasp_sequences > 0)
            .then(|| f64::from(self.grasped) / f64::from(self.grasp_sequences))
    }
}

/// The report over every sequence.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GraspReport {
    /// Every sequence, in order.
    pub sequences: Vec<SequenceOutcome>,
    /// All together.
    pub total: GroupCounts,
    /// By protocol.
    pub by_protocol: BTreeMap<String, GroupCounts>,
    /// By approached object.
    pub by_object: BTreeMap<String, GroupCounts>,
    /// By seen / unseen.
    pub by_category: BTreeMap<String, GroupCounts>,
    /// By the number of distractors.
    pub by_distractors: BTreeMap<usize, GroupCounts>,
    /// By source set (`sim`, or a real capture set).
    pub by_source: BTreeMap<String, GroupCounts>,
    /// By the object's size band (sequences whose truth gives its extent).
    pub by_size: BTreeMap<String, GroupCounts>,
}

impl GraspReport {
    /// Aggregates sequence outcomes.
    pub fn new(sequences: Vec<SequenceOutcome>) -> Self {
        let mut r = GraspReport::default();
        for o in &sequences {
            r.total.add(o);
            r.by_protocol
                .entry(o.protocol.name().to_string())
                .or_default()
                .add(o);
            if let Some(obj) = &o.object {
                r.by_object.entry(obj.clone()).or_default().add(o);
            }
            if let Some(c) = o.category {
                let name = serde_json::to_value(c)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default();
                r.by_category.entry(name).or_default().add(o);
            }
            r.by_distractors.entry(o.distractors).or_default().add(o);
            r.by_source.entry(o.source_set.clone()).or_default().add(o);
            if let Some(b) = &o.size_band {
                r.by_size.entry(b.clone()).or_default().add(o);
            }
        }
        r.sequences = sequences;
        r
    }
}

fn set_error(path: &Path, message: impl Into<String>) -> EvalError {
    EvalError::Set {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The ground truth of every frame of a sequence directory, in frame order.
fn load_truths(dir: &Path) -> Result<Vec<GroundTruth>, EvalError> {
    let frames = exograsp_io::list_depth_frames(dir)?;
    frames
        .iter()
        .map(|p| {
            let g = crate::loader::gt_path_for(p);
            let text = std::fs::read_to_string(&g).map_err(|source| {
                EvalError::Io(exograsp_io::IoError::Read {
                    path: g.clone(),
                    source,
                })
            })?;
            let gt: GroundTruth = serde_json::from_str(&text)
                .map_err(|e| set_error(&g, format!("not a ground-truth JSON: {e}")))?;
            if gt.sequence.is_none() {
                return Err(set_error(
                    &g,
                    "no approach-sequence ground truth (`sequence`); eval grasp needs sets \
                     written by `exograsp sim approach` (single scenes: `eval accuracy`)",
                ));
            }
            Ok(gt)
        })
        .collect()
}

/// A mode transition of the run.
#[derive(Debug, Clone, Copy)]
struct Transition {
    time_s: f64,
    to: Phase,
    /// Driven by a fault (the supervisor's safe state, or a fault reason).
    by_fault: bool,
}

/// Plays one sequence directory through the run loop and scores it.
pub fn evaluate_sequence(dir: &Path, cfg: &GraspEvalConfig) -> Result<SequenceOutcome, EvalError> {
    let truths = load_truths(dir)?;
    let first = truths
        .first()
        .and_then(|g| g.sequence.as_ref())
        .ok_or_else(|| set_error(dir, "no frames"))?;
    let mut options = cfg.run.clone();
    options.source = Some(SourceSpec::Folder {
        dir: dir.to_path_buf(),
        intrinsics: None,
        depth_unit_m: None,
        color: Default::default(),
    });
    options.fps = Some(first.fps);
    options.virtual_time = true;
    options.tail_s = 0.0;
    options.script = None;
    options.duration_s = None;
    let records = play(dir, &options)?;
    // `SET/seq_NNN_OBJECT`: sequences of several sets keep apart.
    let part = |p: Option<&Path>| {
        p.and_then(Path::file_name)
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let name = match part(dir.parent()) {
        set if set.is_empty() => part(Some(dir)),
        set => format!("{set}/{}", part(Some(dir))),
    };
    Ok(score(name, &truths, &records, cfg.identity_gate_mm))
}

/// Runs the loop with `options` on the sequence `dir` to its end; the run's records.
fn play(dir: &Path, options: &RunOptions) -> Result<Vec<Record>, EvalError> {
    let mut records = Records::default();
    let mut timeline = |_: &str| {};
    let mut stats = |_: &str| {};
    let mut sinks = Sinks {
        log: Some(&mut records),
        timeline: &mut timeline,
        stats: &mut stats,
        viz: None,
    };
    let mut actuator = options
        .actuator
        .open()
        .map_err(|e| set_error(dir, format!("{e:#}")))?;
    let mut run = |sinks: &mut Sinks<'_>| -> anyhow::Result<()> {
        let inbox = options.open_inbox(std::time::Instant::now())?;
        RunLoop::new(options, inbox, actuator.as_mut(), sinks)?.run(&Default::default())?;
        Ok(())
    };
    run(&mut sinks).map_err(|e| set_error(dir, format!("{e:#}")))?;
    Ok(records.0)
}

/// A run's records as the scoring reads them.
struct RunView<'r> {
    /// The frame records, in order.
    frames: Vec<&'r FrameRecord>,
    /// The mode transitions, in order.
    transitions: Vec<Transition>,
    /// The supervisor's faults, in order (their log names).
    faults: Vec<String>,
}

impl<'r> RunView<'r> {
    fn of(records: &'r [Record]) -> Self {
        let mut v = Self {
            frames: Vec::new(),
            transitions: Vec::new(),
            faults: Vec::new(),
        };
        for r in records {
            match r {
                Record::Frame(f) => v.frames.push(f),
                Record::Event(e) => match &e.event {
                    EventKind::Mode { to, reason, .. } => v.transitions.push(Transition {
                        time_s: e.time_s,
                        to: *to,
                        by_fault: matches!(reason, Reason::SafeState | Reason::Fault { .. }),
                    }),
                    EventKind::Fault { fault, .. } => v.faults.push(fault.name().to_string()),
                    _ => {}
                },
                _ => {}
            }
        }
        v
    }

    /// The last frame record at or before `t`.
    fn frame_at(&self, t: f64) -> Option<&'r FrameRecord> {
        self.frames
            .iter()
            .rev()
            .find(|f| f.time_s <= t + 1e-9)
            .copied()
    }

    /// The times of the transitions into `to`.
    fn entering(&self, to: Phase) -> impl DoubleEndedIterator<Item = (usize, &Transition)> + '_ {
        self.transitions
            .iter()
            .enumerate()
            .filter(move |(_, t)| t.to == to)
    }
}

/// The ground truth of a sequence's frames, as the scoring looks it up.
struct TruthView<'t> {
    truths: &'t [GroundTruth],
    /// [`GraspEvalConfig::identity_gate_mm`].
    gate_mm: f64,
}

impl TruthView<'_> {
    fn of(&self, f: &FrameRecord) -> Option<&GroundTruth> {
        self.truths.get(usize::try_from(f.frame).ok()?)
    }

    fn sequence_of(&self, f: Option<&FrameRecord>) -> Option<&SequenceTruth> {
        self.of(f?)?.sequence.as_ref()
    }

    /// The true object nearest a frame's target centroid (its visible centroid, else its
    /// centre), within the gate.
    fn object_at(&self, f: &FrameRecord) -> Option<usize> {
        let c = f.target_centroid_mm?;
        self.of(f)?
            .objects
            .iter()
            .map(|o| {
                let p = o.visible_centroid_mm.unwrap_or(o.centre_mm);
                let d =
                    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
                (o.index, d)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .filter(|&(_, d)| d <= self.gate_mm)
            .map(|(k, _)| k)
    }
}

/// What the first close was on: `None` without a close; `Some(None)` on air; else the object
/// the grasp was locked on — the true object at the locked target's centroid in the first frame
/// of the lock that shows it (near contact the camera is blind, and a tracker may follow other
/// points there); the paper's rule, which has no lock: its target where last seen before the
/// close.
fn first_close_on(run: &RunView<'_>, truth: &TruthView<'_>) -> Option<Option<usize>> {
    let (_, close) = run.entering(Phase::Closing).next()?;
    let t_close = close.time_s;
    let t_lock = run
        .entering(Phase::Armed)
        .map(|(_, t)| t.time_s)
        .rfind(|&t| t <= t_close + 1e-9)
        .unwrap_or(t_close);
    let shows_target = |f: &&&FrameRecord| f.target_cluster_id.is_some();
    let locked = run
        .frames
        .iter()
        .filter(|f| f.time_s >= t_lock - 1e-9 && f.time_s <= t_close + 1e-9)
        .filter(shows_target)
        .find(|f| f.target_locked)
        .or_else(|| {
            run.frames
                .iter()
                .rev()
                .filter(|f| f.time_s <= t_close + 1e-9)
                .filter(shows_target)
                .find(|f| f.target_centroid_mm.is_some())
        });
    Some(locked.and_then(|f| truth.object_at(f)))
}

/// After the first close: contact (Holding) and how the hold ended.
struct Hold {
    /// When the glove reached Holding, s.
    contact_s: Option<f64>,
    /// The hold ended by a fault.
    dropped: bool,
    /// The glove holding in the last frame the hand still holds the object, the hold not ended
    /// by a fault: the release is the system's (hold time), the wearer's, or the end of the
    /// sequence.
    held_to_release: bool,
}

fn hold_after_first_close(run: &RunView<'_>, truth: &TruthView<'_>) -> Hold {
    let after: &[Transition] = run
        .entering(Phase::Closing)
        .next()
        .map_or(&[], |(i, _)| &run.transitions[i + 1..]);
    let holding = after
        .iter()
        .take_while(|t| t.to != Phase::Closing)
        .position(|t| t.to == Phase::Holding);
    let hold_end = holding.and_then(|h| after.get(h + 1));
    let dropped = hold_end.is_some_and(|t| t.by_fault);
    let last_held_frame = run
        .frames
        .iter()
        .rev()
        .find(|f| truth.sequence_of(Some(f)).is_some_and(|s| s.held));
    Hold {
        contact_s: holding.map(|h| after[h].time_s),
        dropped,
        held_to_release: holding.is_some()
            && !dropped
            && last_held_frame.is_some_and(|f| f.phase == Phase::Holding)
            && hold_end.is_none_or(|t| t.to == Phase::Releasing),
    }
}

/// Closes that should not have happened (see the module documentation).
fn unwanted_closes(protocol: Protocol, closes: u32, closed_on_approached: bool) -> u32 {
    match protocol {
        Protocol::Approach => 0,
        Protocol::Grasp => {
            closes.saturating_sub(1) + u32::from(closes > 0 && !closed_on_approached)
        }
        _ => closes,
    }
}

/// Scores a run's records against the sequence's ground truth (pure), in the steps of the
/// module documentation: closes and what the first was on, the grasp, unwanted closes, true
/// distances.
fn score(
    sequence: String,
    truths: &[GroundTruth],
    records: &[Record],
    gate_mm: f64,
) -> SequenceOutcome {
    let run = RunView::of(records);
    let truth = TruthView { truths, gate_mm };
    let seq0 = truths.first().and_then(|g| g.sequence.as_ref());
    let protocol = seq0.map_or(Protocol::Approach, |s| s.protocol);
    let approached = seq0.and_then(|s| s.approached_object);
    let approached_truth = approached.and_then(|k| truths[0].objects.get(k));
    // Closes, and what the first was on.
    let locks = run.entering(Phase::Armed).count() as u32;
    let cancels = run
        .transitions
        .windows(2)
        .filter(|w| w[0].to == Phase::Armed && w[1].to == Phase::Idle)
        .count() as u32;
    let closes = run.entering(Phase::Closing).count() as u32;
    let first_on = first_close_on(&run, &truth);
    let closed_on_approached = matches!((first_on, approached), (Some(Some(k)), Some(a)) if k == a);
    let first_close_on = first_on.map(|on| match on {
        Some(k) => truths[0]
            .objects
            .get(k)
            .map_or_else(|| format!("object {k}"), |o| o.name.clone()),
        None => "air".to_string(),
    });
    // The grasp.
    let hold = hold_after_first_close(&run, &truth);
    let contact = hold.contact_s.is_some();
    let grasp_expected = protocol.grasp_expected();
    // True distances at the first lock, the first close and the contact.
    let lock_s = run.entering(Phase::Armed).next().map(|(_, t)| t.time_s);
    let close_s = run.entering(Phase::Closing).next().map(|(_, t)| t.time_s);
    let at = |t: Option<f64>| truth.sequence_of(run.frame_at(t?));
    let distance_at = |t| at(t).map(|s| s.camera_to_object_mm);
    let near_at = |t| at(t).and_then(|s| s.near_surface_mm);
    SequenceOutcome {
        sequence,
        protocol,
        object: approached_truth.map(|o| o.name.clone()),
        category: approached_truth.map(|o| o.category),
        distractors: truths[0].objects.len().saturating_sub(1),
        grasp_expected,
        locks,
        cancels,
        closes,
        first_close_on,
        closed_on_approached,
        contact,
        held_to_release: hold.held_to_release,
        dropped: hold.dropped,
        grasped: grasp_expected && closed_on_approached && contact && hold.held_to_release,
        unwanted_closes: unwanted_closes(protocol, closes, closed_on_approached),
        source_set: seq0
            .and_then(|s| s.source.as_deref())
            .map_or("sim", |s| s.split('/').next().unwrap_or(s))
            .to_string(),
        source: seq0.and_then(|s| s.source.clone()),
        extent_mm: seq0.and_then(|s| s.object_extent_mm),
        size_band: seq0
            .and_then(|s| s.object_extent_mm)
            .map(|e| size_band(e).to_string()),
        lock_near_mm: near_at(lock_s),
        close_near_mm: near_at(close_s),
        contact_near_mm: near_at(hold.contact_s),
        lock_distance_mm: distance_at(lock_s),
        close_distance_mm: distance_at(close_s),
        contact_distance_mm: distance_at(hold.contact_s),
        faults: run.faults,
    }
}

/// The sequence directories of the sets, in order (each set: a directory of sequences, or one
/// sequence).
pub fn sequence_dirs(sets: &[PathBuf]) -> Result<Vec<PathBuf>, EvalError> {
    let mut out = Vec::new();
    for s in sets {
        out.extend(crate::loader::list_sequences(s)?);
    }
    Ok(out)
}

/// Scores every sequence on `threads` worker threads; the outcomes keep the input order.
pub fn evaluate_grasp(
    dirs: &[PathBuf],
    cfg: &GraspEvalConfig,
    threads: usize,
) -> Result<GraspReport, EvalError> {
    let threads = threads.clamp(1, dirs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<(usize, SequenceOutcome), EvalError>> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        let Some(d) = dirs.get(i) else { break };
                        mine.push(evaluate_sequence(d, cfg).map(|o| (i, o)));
                    }
                    mine
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| {
                w.join().unwrap_or_else(|_| {
                    vec![Err(set_error(
                        Path::new("eval grasp"),
                        "a worker thread panicked (a bug: please report it)",
                    ))]
                })
            })
            .collect()
    });
    let mut outcomes: Vec<(usize, SequenceOutcome)> =
        results.into_iter().collect::<Result<_, _>>()?;
    outcomes.sort_by_key(|(i, _)| *i);
    Ok(GraspReport::new(
        outcomes.into_iter().map(|(_, o)| o).collect(),
    ))
}

fn rate(n: u32, of: u32) -> String {
    if of == 0 {
        "-".into()
    } else {
        format!("{n}/{of} ({:.1} %)", 100.0 * f64::from(n) / f64::from(of))
    }
}

fn mm(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.0}"))
}

/// Median (nearest rank, [`exograsp_core::quantiles`]: the lower middle value of an even count)
/// and range of some values, `median [min–max]` (`-` when there are none).
fn spread(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    match (percentile_sorted(&v, 0.5), v.first(), v.last()) {
        (Some(median), Some(min), Some(max)) => format!("{median:.0} [{min:.0}-{max:.0}]"),
        _ => "-".into(),
    }
}

impl GraspReport {
    /// A group table with the near-surface distances (median [min–max], mm) of the grasp
    /// sequences at the first lock, close and contact; rows in [`SIZE_BANDS`] order for the size
    /// bands, else by name.
    fn near_table(
        &self,
        s: &mut String,
        title: &str,
        key: impl Fn(&SequenceOutcome) -> Option<String>,
    ) {
        let mut rows: BTreeMap<String, (GroupCounts, [Vec<f64>; 3])> = BTreeMap::new();
        for o in &self.sequences {
            let Some(k) = key(o) else { continue };
            let row = rows.entry(k).or_default();
            row.0.add(o);
            if o.protocol == Protocol::Grasp {
                for (v, x) in
                    row.1
                        .iter_mut()
                        .zip([o.lock_near_mm, o.close_near_mm, o.contact_near_mm])
                {
                    v.extend(x);
                }
            }
        }
        let order = |k: &str| {
            SIZE_BANDS
                .iter()
                .position(|b| *b == k)
                .unwrap_or(SIZE_BANDS.len())
        };
        let mut keys: Vec<&String> = rows.keys().collect();
        keys.sort_by(|a, b| order(a).cmp(&order(b)).then(a.cmp(b)));
        s.push_str(&format!(
            "\n{title:<18} {:>5}  {:>22}  {:>8}  near surface at lock / close / contact, mm\n",
            "seq.", "grasped + held", "unwanted"
        ));
        for k in keys {
            let (g, near) = &rows[k];
            s.push_str(&format!(
                "{k:<18} {:>5}  {:>22}  {:>8}  {} / {} / {}\n",
                g.sequences,
                rate(g.grasped, g.grasp_sequences),
                g.unwanted_closes,
                spread(near[0].clone()),
                spread(near[1].clone()),
                spread(near[2].clone()),
            ));
        }
    }

    /// The readable report: grasps held to the release and unwanted closes, by protocol,
    /// object, seen/unseen and distractor count, by source set and size band (with the true
    /// near-surface distances at lock, close and contact, where the truth has them), then every
    /// sequence that failed.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let t = &self.total;
        s.push_str(&format!(
            "{} sequences: grasped and held to the release {}; unwanted closes {} in {} of {} \
             sequences\n",
            t.sequences,
            rate(t.grasped, t.grasp_sequences),
            t.unwanted_closes,
            t.sequences_with_unwanted_closes,
            t.sequences,
        ));
        let group = |s: &mut String, title: &str, rows: Vec<(String, &GroupCounts)>| {
            s.push_str(&format!(
                "\n{title:<18} {:>5}  {:>22}  {:>8}\n",
                "seq.", "grasped + held", "unwanted"
            ));
            for (k, g) in rows {
                s.push_str(&format!(
                    "{k:<18} {:>5}  {:>22}  {:>8}\n",
                    g.sequences,
                    rate(g.grasped, g.grasp_sequences),
                    g.unwanted_closes
                ));
            }
        };
        group(
            &mut s,
            "protocol",
            self.by_protocol
                .iter()
                .map(|(k, g)| (k.clone(), g))
                .collect(),
        );
        group(
            &mut s,
            "distractors",
            self.by_distractors
                .iter()
                .map(|(k, g)| (k.to_string(), g))
                .collect(),
        );
        group(
            &mut s,
            "seen / unseen",
            self.by_category
                .iter()
                .map(|(k, g)| (k.clone(), g))
                .collect(),
        );
        if self.by_object.len() <= 40 {
            group(
                &mut s,
                "object",
                self.by_object.iter().map(|(k, g)| (k.clone(), g)).collect(),
            );
        } else {
            s.push_str(&format!(
                "\n{} approached objects (per object: --format json, by_object)\n",
                self.by_object.len()
            ));
        }
        if self.by_source.len() > 1 || self.by_source.keys().any(|k| k != "sim") {
            self.near_table(&mut s, "source set", |o| Some(o.source_set.clone()));
        }
        if !self.by_size.is_empty() {
            self.near_table(&mut s, "size band", |o| o.size_band.clone());
        }
        let failed: Vec<&SequenceOutcome> = self
            .sequences
            .iter()
            .filter(|o| (o.grasp_expected && !o.grasped) || o.unwanted_closes > 0)
            .collect();
        if !failed.is_empty() {
            s.push_str(&format!(
                "\n{} sequence{} failed (true distance at lock / close / contact, mm):\n",
                failed.len(),
                if failed.len() == 1 { "" } else { "s" }
            ));
            for o in failed {
                let what = if o.grasp_expected && !o.grasped {
                    if o.closes == 0 {
                        "never closed".to_string()
                    } else if !o.closed_on_approached {
                        format!(
                            "closed on {}",
                            o.first_close_on.as_deref().unwrap_or("nothing")
                        )
                    } else if !o.contact {
                        "no contact".to_string()
                    } else if o.dropped {
                        "dropped".to_string()
                    } else {
                        "not released".to_string()
                    }
                } else {
                    format!(
                        "{} unwanted close{}",
                        o.unwanted_closes,
                        if o.unwanted_closes == 1 { "" } else { "s" }
                    )
                };
                let near = if o.lock_near_mm.is_some() || o.close_near_mm.is_some() {
                    format!(
                        " (surface {} / {} / {})",
                        mm(o.lock_near_mm),
                        mm(o.close_near_mm),
                        mm(o.contact_near_mm)
                    )
                } else {
                    String::new()
                };
                s.push_str(&format!(
                    "  {} ({}): {what}; {} locks, {} cancels, {} closes; {} / {} / {}{near}{}\n",
                    o.sequence,
                    o.protocol,
                    o.locks,
                    o.cancels,
                    o.closes,
                    mm(o.lock_distance_mm),
                    mm(o.close_distance_mm),
                    mm(o.contact_distance_mm),
                    if o.faults.is_empty() {
                        String::new()
                    } else {
                        format!("; faults: {}", o.faults.join(", "))
                    }
                ));
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_bands_by_the_largest_extent_and_flat_objects_apart() {
        assert_eq!(size_band([60.0, 50.0, 70.0]), "< 8 cm");
        assert_eq!(size_band([120.0, 80.0, 100.0]), "8-15 cm");
        assert_eq!(size_band([150.0, 80.0, 100.0]), "15-22 cm");
        assert_eq!(size_band([260.0, 180.0, 60.0]), "22-30 cm");
        assert_eq!(size_band([100.0, 80.0, 310.0]), ">= 30 cm");
        // A book lying down: flat whatever its length.
        assert_eq!(size_band([240.0, 170.0, 30.0]), "flat (< 4 cm high)");
        assert!(SIZE_BANDS.iter().all(|b| !b.is_empty()));
    }
}
