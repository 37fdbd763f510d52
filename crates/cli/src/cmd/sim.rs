//! `exograsp sim`: synthetic tabletop scenes and approach sequences with ground truth.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use exograsp_sim::catalogue::{object_by_name, object_set, parse_object_list};
use exograsp_sim::scene::Range;
use exograsp_sim::{
    d415_intrinsics, d435_intrinsics, output, ApproachConfig, ApproachSpec, Layout, LayoutConfig,
    ObjectSpec, Protocol, ProtocolConfig, SceneConfig, ScenesSpec, SensorModel, SimError,
};

/// Subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Single seeded tabletop scenes: NAME_depth.png (u16 mm), NAME_label.png (0 none, 1 table,
    /// 2 floor/background, 10+k object k), NAME_gt.json, plus intrinsics.json and manifest.json.
    /// `--layout contact|stack|wall|mixed` puts objects in contact, stacked or against a wall
    /// (NAME_gt.json then lists them under `contacts` and `wall_contacts`).
    Scenes(Box<ScenesArgs>),
    /// Approach sequences: a wrist camera moving toward one object with hand tremor, one
    /// directory per sequence — the RSR approach (default), the whole grasp protocol
    /// (--protocol grasp), or reaches that must not end in a grasp (withdraw, pass-by, rest).
    Approach(Box<ApproachArgs>),
    /// List the 15 objects with sizes, grasp types and seen/unseen category.
    Objects,
}

/// Options shared by both generators.
#[derive(clap::Args)]
pub struct Common {
    /// Output directory (created; must be empty unless --overwrite).
    #[arg(long)]
    out: PathBuf,
    /// Seed: the same seed and options give bit-identical files.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Objects to draw from, comma-separated (see `exograsp sim objects`).
    #[arg(long, value_name = "NAME,...", conflicts_with = "set")]
    objects: Option<String>,
    /// Object set to draw from: seen, unseen or all.
    #[arg(long = "object-set", default_value = "all", value_name = "SET")]
    set: String,
    /// Image width, px (intrinsics of a D415 depth stream with 40° vertical FOV, or with
    /// `--sensor d435` of a D435 depth stream aligned to its 42.5° colour stream).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height, px.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Ideal sensor: range limits and 1 mm quantisation only (no noise, dropouts, shadows).
    #[arg(long)]
    no_noise: bool,
    /// Sensor model: `d415` (the paper's camera) or `d435` (50 mm baseline, depth aligned to
    /// colour, the D435's bend and ripple on top of the disparity noise; crates/sim/src/sensor.rs).
    #[arg(long, default_value = "d415", value_name = "d415|d435")]
    sensor: String,
    /// Add flying pixels at depth edges (probability per edge pixel).
    #[arg(long, value_name = "P")]
    flying_pixels: Option<f64>,
    /// Nearest depth the sensor returns, m; nearer surfaces have no depth (0), as on a D400,
    /// whose stereo search finds no match there. Default 0.2 (the paper's lower threshold).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    min_range_m: Option<f64>,
    /// Add a wall behind the table, 0.2-0.6 m beyond its far edge (nothing stands against it;
    /// `sim scenes --layout wall|mixed` put a wall at the table's edge, with objects against it).
    #[arg(long)]
    wall: bool,
    /// Fewest visible pixels of a true-target candidate (the `target` of NAME_gt.json; the rule
    /// `exograsp eval --min-target-px` scores with).
    /// Default: what the detector's default configuration can pick, target.min_cluster_points ×
    /// cloud.decimation² (30 × 6² = 1080). `exograsp eval` recomputes the target for the
    /// configuration it scores, so this only affects the JSON.
    #[arg(long, value_name = "PX")]
    min_target_px: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write into a non-empty directory, overwriting files of the same names.
    #[arg(long)]
    overwrite: bool,
}

/// `exograsp sim scenes`.
#[derive(clap::Args)]
pub struct ScenesArgs {
    #[command(flatten)]
    common: Common,
    /// Number of scenes.
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Fewest objects per scene.
    #[arg(long, default_value_t = 2)]
    min_objects: usize,
    /// Most objects per scene.
    #[arg(long, default_value_t = 6)]
    max_objects: usize,
    /// How the objects are arranged. `random`: each placed on its own, at least 2 cm from the
    /// others (the scenes as they always were: same seed, same files). `contact`: pairs of
    /// objects side by side, their surfaces 0-3 mm apart (--contact-gap-mm), any two of the set.
    /// `stack`: an object resting on the top face of another (a box, an upright can or the cup),
    /// its base within that face, no wider than it. `wall`: a wall at the table's far edge and
    /// objects whose back is 0-3 mm from it. `mixed`: all three in one scene. The other objects
    /// of a scene are placed as in `random`; every object keeps its own label, and NAME_gt.json
    /// lists the pairs (`contacts`: kind contact|stack, objects, labels, names, gap_mm measured
    /// on the geometry) and the wall objects (`wall_contacts`). A scene has at least the objects
    /// its arrangements need (--min-objects is raised to it; --max-objects must allow it).
    #[arg(long, default_value = "random", value_name = "LAYOUT", value_parser = parse_layout)]
    layout: Layout,
    /// Pairs of objects side by side per scene (layouts contact, mixed) [default: 1].
    #[arg(long, value_name = "N")]
    contact_pairs: Option<usize>,
    /// Objects stacked on another per scene (layouts stack, mixed) [default: 1].
    #[arg(long, value_name = "N")]
    stacks: Option<usize>,
    /// Objects against the wall per scene (layouts wall: default 2, mixed: default 1).
    #[arg(long, value_name = "N")]
    wall_objects: Option<usize>,
    /// Gap of a contact pair's surfaces and of a wall object to the wall, mm: MM or MIN..MAX,
    /// drawn uniformly [default: 0..3].
    #[arg(long, value_name = "MM|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    contact_gap_mm: Option<Range>,
    /// Distance from the camera to the point it looks at on the table, m: M or MIN..MAX, drawn
    /// uniformly [default: 0.3..0.9].
    #[arg(long, value_name = "M|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    camera_distance_m: Option<Range>,
}

/// Parses `--layout`.
fn parse_layout(s: &str) -> Result<Layout, String> {
    s.parse::<Layout>().map_err(|e| e.to_string())
}

/// The layout options of `sim scenes`.
fn layout_config(a: &ScenesArgs) -> anyhow::Result<LayoutConfig> {
    let d = LayoutConfig::of(a.layout);
    let layout = LayoutConfig {
        contact_pairs: a.contact_pairs.unwrap_or(d.contact_pairs),
        stacks: a.stacks.unwrap_or(d.stacks),
        wall_objects: a.wall_objects.unwrap_or(d.wall_objects),
        gap_mm: a.contact_gap_mm.unwrap_or(d.gap_mm),
        ..d
    };
    Ok(layout)
}

/// A scene-option error, prefixed with the flag it concerns.
fn scene_error(e: SimError) -> anyhow::Error {
    let flag = match &e {
        SimError::InvalidParameter { field, .. } => match *field {
            "contact_pairs" => Some("--contact-pairs"),
            "stacks" => Some("--stacks"),
            "wall_objects" => Some("--wall-objects"),
            "contact_pairs/stacks/wall_objects" => Some("--contact-pairs/--stacks/--wall-objects"),
            "contact_gap_mm" => Some("--contact-gap-mm"),
            "layout" => Some("--layout"),
            "max_objects" => Some("--max-objects"),
            "min_objects" => Some("--min-objects"),
            "min_objects/max_objects" => Some("--min-objects/--max-objects"),
            "camera.distance_m" => Some("--camera-distance-m"),
            _ => None,
        },
        _ => None,
    };
    match flag {
        Some(f) => anyhow::anyhow!("{f}: {e}"),
        None => anyhow::anyhow!("scene options: {e}"),
    }
}

/// `exograsp sim approach`.
#[derive(clap::Args)]
pub struct ApproachArgs {
    #[command(flatten)]
    common: Common,
    /// Sequences per approached object.
    #[arg(long, default_value_t = 1)]
    sequences: usize,
    /// What the hand does: `approach` (the RSR protocol: 100 frames ending 0.25–0.35 m from the
    /// object), `grasp` (the paper's whole protocol, Section III-D: approach to contact at
    /// ~12 cm, hold 3 s, lift ~15 cm while pronating 180° over ~1 s, hold 3 s palm-down,
    /// release), `withdraw` (reach to 25–35 cm, pull back beyond 60 cm), `pass-by` (a sweep
    /// across the table at grasp height, never stopping), `rest` (a still hand 25–40 cm from
    /// the objects). Every frame's truth has the phase, the approached object and whether a
    /// grasp is expected.
    #[arg(long, default_value = "approach", value_name = "KIND", value_parser = parse_protocol)]
    protocol: Protocol,
    /// Frames per sequence of `--protocol approach` [default: 100]; the other protocols' length
    /// follows from their durations.
    #[arg(long)]
    frames: Option<usize>,
    /// Frame rate, Hz.
    #[arg(long, default_value_t = 10.0)]
    fps: f64,
    /// The object to approach (default: every object of --objects / --object-set in turn;
    /// pass-by and rest draw the table around it).
    #[arg(long)]
    object: Option<String>,
    /// Grasp range τ of eq. 15, mm: every `approach` sequence ends closer than this.
    #[arg(long, default_value_t = 400.0)]
    grasp_range_mm: f64,
    /// Other objects on the table, N, MIN-MAX or MIN..MAX (drawn per sequence from --objects /
    /// --object-set). Default 0: the paper's protocol (one object handed to the participant at
    /// a time); e.g. 2..4 for clutter.
    #[arg(long, default_value = "0", value_name = "N|MIN..MAX", value_parser = parse_distractors)]
    distractors: (usize, usize),
    /// In the first frame the approached object is not the nearest (eq. 14's target is a
    /// distractor): the hand starts from behind a nearer object. Needs --distractors >= 1.
    #[arg(long)]
    approached_not_nearest: bool,
    /// Reach duration of grasp / withdraw, s (S or MIN..MAX) [default: 4..7].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    reach_s: Option<Range>,
    /// Time at contact while the fingers close, s [default: 0.5..1].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    contact_s: Option<Range>,
    /// Camera → object-centre distance at contact, m [default: 0.11..0.13].
    #[arg(long, value_name = "M|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    contact_distance_m: Option<Range>,
    /// Hold before the lift, s [default: 3].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    hold_before_lift_s: Option<Range>,
    /// Lift with pronation, s [default: 0.8..1.2].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    lift_s: Option<Range>,
    /// Height of the lift, m [default: 0.13..0.17].
    #[arg(long, value_name = "M|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    lift_m: Option<Range>,
    /// Pronation during the lift (roll about the optical axis), degrees [default: 180].
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pronation_deg: Option<f64>,
    /// Fraction of the image height, from the bottom, the closed fingers cover [default: 0.3].
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    hand_occlusion: Option<f64>,
    /// Hold palm-down, s [default: 3].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    palm_down_s: Option<Range>,
    /// Release (the hand opens), s [default: 1].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    release_s: Option<Range>,
    /// Pull-back of a withdraw, s [default: 1.5..3].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    withdraw_s: Option<Range>,
    /// Duration of a rest, s [default: 4..8].
    #[arg(long, value_name = "S|MIN..MAX", value_parser = parse_range, allow_hyphen_values = true)]
    rest_s: Option<Range>,
    #[command(flatten)]
    real: RealArgs,
}

/// `sim approach --from-real`: sequences rendered from real captures.
#[derive(clap::Args)]
pub struct RealArgs {
    /// Render the sequences from real captures instead of the simulator's scenes: a directory of
    /// depth frames (16-bit PNG / .npy, with intrinsics.json or NAME.json, any depth unit; each
    /// frame's label image found beside it: NAME_label.png, …-mask.png, …) or one depth file.
    /// Each capture is back-projected once and rendered from the moving wrist camera (a D415,
    /// --width × --height) for --protocol grasp, withdraw, pass-by or rest, --sequences times
    /// per object (default: every object the labels or the geometry find). Paths through an
    /// object or behind a blocked line of sight, and views that look mostly into space the
    /// capture never saw, are redrawn; the manifest lists what was rejected.
    #[arg(long, value_name = "DIR|FILE")]
    from_real: Option<PathBuf>,
    /// Label convention of the captures: mosd (0 none, 1-9 table, 10·id + part), sim (the
    /// simulator's), instance (a per-pixel instance PNG, 0 = none), mask (a binary mask: each
    /// connected piece an object, the others found by geometry), foreground (a binary mask of
    /// every object; also what a frame differs from its empty-scene frame beside it, ARC's
    /// `…-background-N`), none (objects found by geometry on the support plane), or auto (by the
    /// files and values; see `exograsp_sim::real::load`).
    #[arg(
        long,
        value_name = "CONVENTION",
        default_value = "auto",
        requires = "from_real"
    )]
    labels: String,
    /// The label image of a single depth file given to --from-real.
    #[arg(long, value_name = "FILE", requires = "from_real")]
    label_file: Option<PathBuf>,
    /// Only the depth files of --from-real whose name matches this glob (e.g.
    /// '*-opaque-depth-img-mm.png').
    #[arg(long = "real-frames", value_name = "GLOB", requires = "from_real")]
    real_frames: Option<String>,
    /// Intrinsics file for every capture (default: the file beside each).
    #[arg(long, value_name = "FILE", requires = "from_real")]
    intrinsics: Option<PathBuf>,
    /// Metres per depth unit of every capture (default: the intrinsics file's, the PNG's, 1 mm).
    #[arg(long, value_name = "M", requires = "from_real")]
    depth_unit: Option<f64>,
    /// The set's name in the ground truth's `source` (default: the directory's name).
    #[arg(long, value_name = "NAME", requires = "from_real")]
    source_name: Option<String>,
    /// Approach only the object under this pixel of each capture (U,V in the capture's image).
    #[arg(long, value_name = "U,V", value_parser = parse_pixel, requires = "from_real", conflicts_with = "target_label")]
    target_pixel: Option<(u32, u32)>,
    /// Approach only the object with this label in each capture's own label image (an mOSD
    /// label such as 30, the simulator's 10 + k, an instance value).
    #[arg(long, value_name = "LABEL", requires = "from_real")]
    target_label: Option<u16>,
    /// At most N sequences per capture (its objects taken in turn from one drawn with --seed),
    /// instead of --sequences per object.
    #[arg(long, value_name = "N", requires = "from_real", conflicts_with_all = ["target_pixel", "target_label"])]
    per_capture: Option<usize>,
    /// Camera → nearest point of the object at contact, m [default: 0.08..0.20].
    #[arg(long, value_name = "M|MIN..MAX", value_parser = parse_range, requires = "from_real")]
    stand_off_m: Option<Range>,
    /// Largest share of a view's rays through space the capture never saw [default: 0.25].
    #[arg(long, value_name = "F", requires = "from_real")]
    max_unseen_share: Option<f64>,
}

/// Parses `U,V`.
fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected U,V (whole pixel coordinates), got `{s}`"))?;
    let n = |t: &str| {
        t.trim()
            .parse::<u32>()
            .map_err(|_| format!("expected U,V (whole pixel coordinates), got `{s}`"))
    };
    Ok((n(a)?, n(b)?))
}

/// Parses `--protocol`.
fn parse_protocol(s: &str) -> Result<Protocol, String> {
    s.parse::<Protocol>().map_err(|e| e.to_string())
}

/// Parses `X` or `MIN..MAX` (numbers; ranges are checked by the protocol's validation).
fn parse_range(s: &str) -> Result<Range, String> {
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("expected a number or MIN..MAX, got `{s}`"))
    };
    match s.split_once("..") {
        Some((a, b)) => Ok(Range::new(num(a)?, num(b)?)),
        None => {
            let x = num(s)?;
            Ok(Range::new(x, x))
        }
    }
}

/// The command-line flag of an [`ApproachConfig`] field, where there is one.
fn approach_flag(field: &str) -> Option<&'static str> {
    Some(match field {
        "frames" => "--frames",
        "fps" => "--fps",
        "grasp_range_mm" | "end_distance_m" => "--grasp-range-mm",
        "distractors" => "--distractors",
        "approached_not_nearest" => "--approached-not-nearest",
        "protocol" => "--protocol",
        "reach_s" => "--reach-s",
        "contact_s" => "--contact-s",
        "contact_distance_m" => "--contact-distance-m",
        "hold_s" => "--hold-before-lift-s",
        "lift_s" => "--lift-s",
        "lift_m" => "--lift-m",
        "palm_down_s" => "--palm-down-s",
        "release_s" => "--release-s",
        "withdraw_s" => "--withdraw-s",
        "rest_s" => "--rest-s",
        "pronation_deg" => "--pronation-deg",
        "hand_occlusion" => "--hand-occlusion",
        _ => return None,
    })
}

/// An approach-option error, prefixed with the flag it concerns (other errors unchanged).
fn approach_error(e: SimError) -> anyhow::Error {
    match &e {
        SimError::InvalidParameter { field, .. } => match approach_flag(field) {
            Some(flag) => anyhow::anyhow!("{flag}: {e}"),
            None => anyhow::anyhow!("approach options: {e}"),
        },
        _ => e.into(),
    }
}

/// Parses `N`, `MIN-MAX` or `MIN..MAX`.
fn parse_distractors(s: &str) -> Result<(usize, usize), String> {
    exograsp_sim::parse_count_range(s)
}

/// `--min-target-px`, defaulting to what the detector's default configuration can pick.
fn min_visible_px(c: &Common) -> usize {
    c.min_target_px
        .unwrap_or_else(|| exograsp_sim::min_target_px(&exograsp_core::DetectConfig::default()))
}

/// Runs the subcommand.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Scenes(a) => scenes(*a),
        Command::Approach(a) => approach(*a),
        Command::Objects => {
            objects();
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn objects() {
    println!(
        "{:<18} {:<7} {:<12} shape / size source",
        "name", "set", "grasp"
    );
    for o in &exograsp_sim::CATALOGUE {
        println!(
            "{:<18} {:<7} {:<12} {}",
            o.name,
            format!("{:?}", o.category).to_lowercase(),
            format!("{:?}", o.grasp).to_lowercase(),
            o.size_source
        );
    }
}

fn pool(c: &Common) -> anyhow::Result<Vec<&'static ObjectSpec>> {
    Ok(match &c.objects {
        Some(list) => parse_object_list(list).context("--objects")?,
        None => object_set(&c.set).context("--object-set")?,
    })
}

/// The camera of `--sensor`: its model and its intrinsics at `--width` × `--height`.
fn camera(c: &Common) -> anyhow::Result<(SensorModel, exograsp_core::Intrinsics)> {
    let intrinsics = match c.sensor.as_str() {
        "d415" => d415_intrinsics(c.width, c.height),
        "d435" => d435_intrinsics(c.width, c.height),
        other => anyhow::bail!("--sensor: expected d415 or d435, got {other:?}"),
    }
    .context("--width/--height")?;
    Ok((sensor(c)?, intrinsics))
}

fn sensor(c: &Common) -> anyhow::Result<SensorModel> {
    let mut s = if c.no_noise {
        SensorModel::ideal()
    } else if c.sensor == "d435" {
        SensorModel::d435()
    } else {
        SensorModel::d415()
    };
    if let Some(p) = c.flying_pixels {
        s.flying_pixel_probability = p;
        s.validate().context("--flying-pixels")?;
    }
    if let Some(m) = c.min_range_m {
        s.min_range_m = m;
        s.validate().context("--min-range-m")?;
    }
    s.validate().context("sensor options")?;
    Ok(s)
}

fn threads(c: &Common) -> anyhow::Result<usize> {
    match c.threads {
        Some(0) => anyhow::bail!("--threads: expected at least 1, got 0"),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

fn scenes(a: ScenesArgs) -> anyhow::Result<ExitCode> {
    let c = &a.common;
    if a.count == 0 {
        anyhow::bail!("--count: expected at least 1 scene, got 0");
    }
    let mut scene = SceneConfig {
        pool: pool(c)?,
        min_objects: a.min_objects,
        max_objects: a.max_objects,
        wall: c.wall,
        layout: layout_config(&a)?,
        ..SceneConfig::default()
    };
    if let Some(d) = a.camera_distance_m {
        scene.camera.distance_m = d;
    }
    scene.validate().map_err(scene_error)?;
    let spec = ScenesSpec {
        scene,
        sensor: camera(c)?.0,
        intrinsics: camera(c)?.1,
        min_visible_px: min_visible_px(c),
        seed: c.seed,
    };
    let threads = threads(c)?;
    output::prepare_output_dir(&c.out, c.overwrite)?;
    let start = Instant::now();
    let w = output::write_scenes(&c.out, &spec, a.count, threads)?;
    eprintln!(
        "exograsp sim scenes: wrote {} frames to {} in {:.2} s",
        w.frames,
        c.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn approach(a: ApproachArgs) -> anyhow::Result<ExitCode> {
    let c = &a.common;
    if a.sequences == 0 {
        anyhow::bail!("--sequences: expected at least 1, got 0");
    }
    if a.real.from_real.is_some() {
        return approach_from_real(&a);
    }
    let pool = pool(c)?;
    let targets: Vec<&'static ObjectSpec> = match &a.object {
        Some(name) => vec![object_by_name(name).context("--object")?],
        None => pool.clone(),
    };
    let approached: Vec<&'static ObjectSpec> = targets
        .iter()
        .flat_map(|o| std::iter::repeat_n(*o, a.sequences))
        .collect();
    let scene = SceneConfig {
        pool,
        min_objects: 1,
        ..SceneConfig::default()
    };
    if a.frames.is_some() && a.protocol != Protocol::Approach {
        anyhow::bail!(
            "--frames: applies to --protocol approach only; a {} sequence's length follows from \
             its durations (--reach-s, --hold-before-lift-s, ...) and --fps",
            a.protocol
        );
    }
    let timing = timing(&a, ProtocolConfig::default());
    let approach = ApproachConfig {
        protocol: a.protocol,
        timing,
        approached_not_nearest: a.approached_not_nearest,
        frames: a.frames.unwrap_or(ApproachConfig::default().frames),
        fps: a.fps,
        grasp_range_mm: a.grasp_range_mm,
        distractors: a.distractors,
        ..ApproachConfig::default()
    };
    approach.validate().map_err(approach_error)?;
    let spec = ApproachSpec {
        scene: SceneConfig {
            wall: c.wall,
            ..scene
        },
        approach,
        sensor: camera(c)?.0,
        intrinsics: camera(c)?.1,
        min_visible_px: min_visible_px(c),
        seed: c.seed,
        approached,
    };
    let threads = threads(c)?;
    output::prepare_output_dir(&c.out, c.overwrite)?;
    let start = Instant::now();
    let w = output::write_approach(&c.out, &spec, threads).map_err(approach_error)?;
    eprintln!(
        "exograsp sim approach: wrote {} {} sequences, {} frames to {} in {:.2} s",
        spec.approached.len(),
        a.protocol,
        w.frames,
        c.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// The protocol's durations and distances: `d` with the flags given.
fn timing(a: &ApproachArgs, d: ProtocolConfig) -> ProtocolConfig {
    ProtocolConfig {
        reach_s: a.reach_s.unwrap_or(d.reach_s),
        contact_s: a.contact_s.unwrap_or(d.contact_s),
        contact_distance_m: a.contact_distance_m.unwrap_or(d.contact_distance_m),
        hold_s: a.hold_before_lift_s.unwrap_or(d.hold_s),
        lift_s: a.lift_s.unwrap_or(d.lift_s),
        lift_m: a.lift_m.unwrap_or(d.lift_m),
        palm_down_s: a.palm_down_s.unwrap_or(d.palm_down_s),
        release_s: a.release_s.unwrap_or(d.release_s),
        withdraw_s: a.withdraw_s.unwrap_or(d.withdraw_s),
        rest_s: a.rest_s.unwrap_or(d.rest_s),
        pronation_deg: a.pronation_deg.unwrap_or(d.pronation_deg),
        hand_occlusion: a.hand_occlusion.unwrap_or(d.hand_occlusion),
        ..d
    }
}

/// `sim approach --from-real`: the flags that only the simulator's scenes take are refused.
fn refuse_scene_flags(a: &ApproachArgs) -> anyhow::Result<()> {
    let c = &a.common;
    let given = [
        ("--objects", c.objects.is_some()),
        ("--object-set", c.set != "all"),
        ("--wall", c.wall),
        ("--object", a.object.is_some()),
        ("--frames", a.frames.is_some()),
        ("--distractors", a.distractors != (0, 0)),
        ("--approached-not-nearest", a.approached_not_nearest),
        ("--contact-distance-m", a.contact_distance_m.is_some()),
    ];
    if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
        anyhow::bail!(
            "{flag}: applies to the simulator's scenes, not to --from-real (a real capture's \
             objects are what it shows; the stand-off at contact is --stand-off-m)"
        );
    }
    Ok(())
}

/// `sim approach --from-real DIR`.
fn approach_from_real(a: &ApproachArgs) -> anyhow::Result<ExitCode> {
    use exograsp_sim::real::{capture::Capture, load_captures, path::RealConfig, LoadOptions};
    use exograsp_sim::real::{RealSpec, Target};
    let c = &a.common;
    let r = &a.real;
    refuse_scene_flags(a)?;
    let dir = r.from_real.as_deref().context("--from-real")?;
    let convention = match r.labels.as_str() {
        "auto" => None,
        other => Some(other.parse().context("--labels")?),
    };
    let options = LoadOptions {
        convention,
        frames: r.real_frames.clone(),
        labels: r.label_file.clone(),
        intrinsics: r.intrinsics.clone(),
        depth_unit_m: r.depth_unit,
        set: r.source_name.clone(),
    };
    let inputs =
        load_captures(dir, &options).with_context(|| format!("--from-real {}", dir.display()))?;
    let mut config = RealConfig::default();
    config.approach.protocol = a.protocol;
    config.approach.fps = a.fps;
    config.approach.grasp_range_mm = a.grasp_range_mm;
    config.approach.timing = timing(a, config.approach.timing);
    if let Some(s) = r.stand_off_m {
        config.stand_off_m = s;
    }
    if let Some(u) = r.max_unseen_share {
        config.max_unseen_share = u;
    }
    config.validate().map_err(approach_error)?;
    let captures = inputs
        .iter()
        .enumerate()
        .map(|(i, input)| {
            Capture::build(input, exograsp_sim::frame_seed(c.seed, 21, i as u64))
                .with_context(|| format!("capture {}/{}", input.set, input.name))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let targets = if r.target_pixel.is_some() || r.target_label.is_some() {
        let mut t = Vec::new();
        for (ci, cap) in captures.iter().enumerate() {
            let k = cap
                .object_at(r.target_pixel, r.target_label)
                .map_err(|e| anyhow::anyhow!("--target-pixel/--target-label: {e}"))?;
            t.extend(std::iter::repeat_n(
                Target {
                    capture: ci,
                    object: k,
                },
                a.sequences,
            ));
        }
        t
    } else if let Some(n) = r.per_capture {
        anyhow::ensure!(n >= 1, "--per-capture: expected at least 1, got 0");
        RealSpec::per_capture(&captures, n, c.seed)
    } else {
        RealSpec::every_object(&captures, a.sequences)
    };
    anyhow::ensure!(
        !targets.is_empty(),
        "--from-real {}: no object to approach in {} capture(s) (objects need at least {} points)",
        dir.display(),
        captures.len(),
        exograsp_sim::real::capture::MIN_TARGET_POINTS
    );
    let spec = RealSpec {
        captures,
        config,
        sensor: sensor(c)?,
        intrinsics: d415_intrinsics(c.width, c.height).context("--width/--height")?,
        min_visible_px: min_visible_px(c),
        seed: c.seed,
        targets,
        fingers: Default::default(),
    };
    let threads = threads(c)?;
    output::prepare_output_dir(&c.out, c.overwrite)?;
    let start = Instant::now();
    let w = output::write_real(&c.out, &spec, threads).map_err(approach_error)?;
    eprintln!(
        "exograsp sim approach --from-real: wrote {} {} sequences from {} captures, {} frames to \
         {} in {:.2} s{}",
        w.sequences,
        a.protocol,
        spec.captures.len(),
        w.frames,
        c.out.display(),
        start.elapsed().as_secs_f64(),
        if w.not_drawn.is_empty() {
            String::new()
        } else {
            format!(
                "; no acceptable path for {} of {} targets (manifest.json: not_drawn)",
                w.not_drawn.len(),
                spec.targets.len()
            )
        }
    );
    Ok(ExitCode::SUCCESS)
}
