//! `exograsp study`: plans, the trial recorder, the GAS report, ROM analysis, synthetic data
//! and the consistency check of the paper's Table I (crate `exograsp-study`).

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};
use exograsp_study::objects::{builtin_objects, objects_csv, parse_objects, ObjectInfo};
use exograsp_study::participants::{parse_participants, participants_csv};
use exograsp_study::plan::{is_balanced, make_plan, parse_plan, plan_csv, PlanConfig, TrialOrder};
use exograsp_study::record::{run_session, TrialsFile};
use exograsp_study::report::{check_against_objects, write_report, Formats};
use exograsp_study::trial::{header_line, read_trials};

/// Subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Randomised, counterbalanced trial order (Williams design over modes) as CSV.
    Plan(PlanArgs),
    /// Walk through a plan, prompting for each score; every trial is synced to disk
    /// before the next prompt. Run again to resume.
    Record(RecordArgs),
    /// Table I, per-participant and per-object GAS, paired tests, figures, report.md.
    Report(ReportArgs),
    /// Range of motion per joint and grasp type, with vs without the glove.
    Rom(RomArgs),
    /// Seeded SYNTHETIC trials (and participants / ROM series) for demos and examples.
    Simulate(SimulateArgs),
    /// Print the built-in object table as CSV (edit it and pass it back with --object-table).
    Objects,
    /// Recompute each GAS cell of the paper's Table I from its Grasping and Maintaining cells.
    Table1,
}

#[derive(clap::ValueEnum, Clone, Copy)]
enum Order {
    Consecutive,
    Rounds,
}

/// `study plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// Number of participants (ids P01, P02, ...).
    #[arg(long, value_name = "N")]
    participant_count: usize,
    /// Control modes, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "push-button,force-sensing,vision"
    )]
    modes: Vec<String>,
    /// Trials of each object per mode (repetitions).
    #[arg(long, default_value_t = 3, value_name = "N")]
    trial_count: u32,
    /// Randomisation seed.
    #[arg(long)]
    seed: u64,
    /// Object table CSV (default: the paper's 15 objects; `study objects` prints it).
    #[arg(long, value_name = "FILE")]
    object_table: Option<PathBuf>,
    /// Order of repetitions: an object's trials back to back, or in rounds.
    #[arg(long, value_enum, default_value = "consecutive")]
    trial_order: Order,
    /// Output CSV (default: stdout). Never overwritten unless --overwrite.
    #[arg(long, short, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    overwrite: bool,
}

/// `study record`.
#[derive(clap::Args)]
pub struct RecordArgs {
    /// Trials CSV to append to (created if missing; resumed if present).
    #[arg(value_name = "TRIALS")]
    trials: PathBuf,
    /// The plan CSV (from `study plan`).
    #[arg(long, value_name = "FILE")]
    plan: PathBuf,
    /// Only this participant's trials.
    #[arg(long)]
    participant: Option<String>,
}

/// `study report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// Trials CSV.
    trials: PathBuf,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Object table CSV (default: the paper's 15 objects).
    #[arg(long, value_name = "FILE")]
    object_table: Option<PathBuf>,
    /// Participant table CSV with hand dimensions.
    #[arg(long, value_name = "FILE")]
    participant_table: Option<PathBuf>,
    /// Figure formats, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "svg,png")]
    formats: Vec<String>,
    /// Replace an existing report in --out.
    #[arg(long)]
    overwrite: bool,
}

/// `study rom`.
#[derive(clap::Args)]
pub struct RomArgs {
    /// Joint-angle CSV: participant,condition,grasp_type,finger,joint,trial,time_s,angle_deg.
    angles: PathBuf,
    /// Output directory (rom.md, rom.csv, rom.svg/png).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Replace existing outputs.
    #[arg(long)]
    overwrite: bool,
}

/// `study simulate`.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Seed.
    #[arg(long)]
    seed: u64,
    /// Number of participants.
    #[arg(long, default_value_t = 10, value_name = "N")]
    participant_count: usize,
    /// Control modes, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "push-button,force-sensing,vision"
    )]
    modes: Vec<String>,
    /// Trials of each object per mode (repetitions).
    #[arg(long, default_value_t = 3, value_name = "N")]
    trial_count: u32,
    /// Output trials CSV.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Also write a synthetic participant table (hand dimensions) here.
    #[arg(long, value_name = "FILE")]
    participant_table_out: Option<PathBuf>,
    /// Also write synthetic joint-angle series (1 trial per cell) here.
    #[arg(long, value_name = "FILE")]
    rom_out: Option<PathBuf>,
    /// Overwrite existing outputs.
    #[arg(long)]
    overwrite: bool,
}

fn load_objects(path: Option<&Path>) -> anyhow::Result<Vec<ObjectInfo>> {
    match path {
        None => Ok(builtin_objects()),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Ok(parse_objects(&text, &p.display().to_string())?)
        }
    }
}

fn write_new(path: &Path, bytes: &[u8], force: bool) -> anyhow::Result<()> {
    if path.exists() && !force {
        bail!("{} exists; pass --overwrite to replace it", path.display());
    }
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Runs the subcommand.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Plan(a) => plan(&a)?,
        Command::Record(a) => record(&a)?,
        Command::Report(a) => report(&a)?,
        Command::Rom(a) => rom(&a)?,
        Command::Simulate(a) => simulate(&a)?,
        Command::Objects => print!("{}", objects_csv(&builtin_objects())),
        Command::Table1 => print!("{}", exograsp_study::paper::consistency_markdown()),
    }
    Ok(ExitCode::SUCCESS)
}

fn plan(a: &PlanArgs) -> anyhow::Result<()> {
    let objects = load_objects(a.object_table.as_deref())?;
    let plan = make_plan(&PlanConfig {
        participants: a.participant_count,
        modes: a.modes.clone(),
        objects,
        trials: a.trial_count,
        seed: a.seed,
        trial_order: match a.trial_order {
            Order::Consecutive => TrialOrder::Consecutive,
            Order::Rounds => TrialOrder::Rounds,
        },
    })?;
    if !is_balanced(a.participant_count, a.modes.len()) {
        eprintln!(
            "note: {} participants is not a multiple of the Williams-design set size for {} modes; mode order is balanced only approximately",
            a.participant_count,
            a.modes.len()
        );
    }
    let text = plan_csv(&plan);
    match &a.out {
        Some(p) => write_new(p, text.as_bytes(), a.overwrite)?,
        None => print!("{text}"),
    }
    Ok(())
}

fn record(a: &RecordArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.plan)
        .with_context(|| format!("reading {}", a.plan.display()))?;
    let plan = parse_plan(&text, &a.plan.display().to_string())?;
    let mut file = TrialsFile::open(&a.trials)?;
    let stdin = std::io::stdin();
    let input: Box<dyn BufRead> = Box::new(stdin.lock());
    let outcome = run_session(
        &plan,
        a.participant.as_deref(),
        &mut file,
        input,
        std::io::stdout(),
    )?;
    eprintln!(
        "{} trial(s) recorded this session in {}; {} remaining{}",
        outcome.recorded,
        a.trials.display(),
        outcome.remaining,
        if outcome.remaining > 0 {
            " (run the same command again to resume)"
        } else {
            ""
        }
    );
    Ok(())
}

fn report(a: &ReportArgs) -> anyhow::Result<()> {
    let objects = load_objects(a.object_table.as_deref())?;
    let trials = read_trials(&a.trials)?;
    check_against_objects(&trials, &objects, &a.trials.display().to_string())?;
    let participants = match &a.participant_table {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            parse_participants(&text, &p.display().to_string())?
        }
        None => Vec::new(),
    };
    let mut formats = Formats {
        svg: false,
        png: false,
    };
    for f in &a.formats {
        match f.trim().to_ascii_lowercase().as_str() {
            "svg" => formats.svg = true,
            "png" => formats.png = true,
            other => bail!("--formats: {other:?} is not svg or png"),
        }
    }
    if a.out.join("report.md").exists() && !a.overwrite {
        bail!(
            "{} already holds a report; pass --overwrite to replace it",
            a.out.display()
        );
    }
    let path = write_report(
        &trials,
        &objects,
        &participants,
        &a.trials.display().to_string(),
        &a.out,
        formats,
    )?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

fn rom(a: &RomArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.angles)
        .with_context(|| format!("reading {}", a.angles.display()))?;
    let analysis = exograsp_study::rom::analyse_rom(&text, &a.angles.display().to_string())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let scene = analysis.chart();
    let md = format!(
        "# Range of motion\n\nSource: `{}`. ROM = max − min joint angle of each series; mean ± sd across participants; two-sided Wilcoxon signed-rank paired by participant (SciPy defaults). Marks: * p ≤ 0.05, ** p ≤ 0.01, *** p ≤ 0.001.\n\n{}\n![ROM](rom.svg)\n",
        a.angles.display(),
        analysis.markdown()
    );
    write_new(&a.out.join("rom.md"), md.as_bytes(), a.overwrite)?;
    write_new(
        &a.out.join("rom.csv"),
        analysis.csv().as_bytes(),
        a.overwrite,
    )?;
    write_new(
        &a.out.join("rom.svg"),
        exograsp_study::plot::svg::render(&scene).as_bytes(),
        a.overwrite,
    )?;
    let png = exograsp_study::plot::raster::render_png(&scene).context("encoding rom.png")?;
    write_new(&a.out.join("rom.png"), &png, a.overwrite)?;
    print!("{}", analysis.markdown());
    Ok(())
}

fn simulate(a: &SimulateArgs) -> anyhow::Result<()> {
    let objects = builtin_objects();
    let trials = exograsp_study::simulate::simulate_trials(
        a.participant_count,
        &a.modes,
        &objects,
        a.trial_count,
        a.seed,
    )?;
    let mut text = header_line();
    for t in &trials {
        text += &t.to_csv_line();
    }
    write_new(&a.out, text.as_bytes(), a.overwrite)?;
    if let Some(p) = &a.participant_table_out {
        let ps = exograsp_study::simulate::simulate_participants(a.participant_count, a.seed);
        write_new(p, participants_csv(&ps).as_bytes(), a.overwrite)?;
    }
    if let Some(p) = &a.rom_out {
        let rom = exograsp_study::simulate::simulate_rom_csv(a.participant_count, 1, a.seed);
        write_new(p, rom.as_bytes(), a.overwrite)?;
    }
    eprintln!(
        "wrote {} SYNTHETIC trials to {}",
        trials.len(),
        a.out.display()
    );
    Ok(())
}
