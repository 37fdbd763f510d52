//! `exograsp study report`: the paper's tables, tests and figures from a trials file, as
//! CSV files, SVG/PNG figures and a Markdown report that embeds them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::aggregate::{
    by_object, by_participant, levels, scores, table_one, Levels, Measure, Scores,
};
use crate::compare::{compare_modes, ModeComparison};
use crate::csv;
use crate::objects::ObjectInfo;
use crate::participants::Participant;
use crate::plan::is_balanced;
use crate::plot::charts::{bar_chart, heatmap, BarChart, Bracket, Heatmap};
use crate::plot::{svg, Scene};
use crate::trial::Trial;
use crate::StudyError;

/// Which image formats to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// SVG figures.
    pub svg: bool,
    /// PNG figures (requires the `png` feature).
    pub png: bool,
}

/// Checks trials against the object table: every object known, grasp types agreeing.
pub fn check_against_objects(
    trials: &[Trial],
    objects: &[ObjectInfo],
    source: &str,
) -> Result<(), StudyError> {
    let mut errors = Vec::new();
    for t in trials {
        match objects.iter().find(|o| o.id == t.key.object) {
            None => errors.push(StudyError::Csv {
                file: source.into(),
                line: t.line,
                message: format!(
                    "object {:?} is not in the object table (pass --object-table FILE to extend it)",
                    t.key.object
                ),
            }),
            Some(o) if o.grasp_type != t.grasp_type => errors.push(StudyError::Csv {
                file: source.into(),
                line: t.line,
                message: format!(
                    "grasp type {} of {:?} disagrees with the object table ({})",
                    t.grasp_type, o.id, o.grasp_type
                ),
            }),
            Some(_) => {}
        }
    }
    match errors.len() {
        0 => Ok(()),
        1 => Err(errors.remove(0)),
        _ => Err(StudyError::Rows(errors)),
    }
}

fn pm(s: &crate::aggregate::Summary) -> String {
    match s.sd_pct {
        Some(sd) => format!("{:.2} ± {:.2}", s.mean_pct, sd),
        None => format!("{:.2}", s.mean_pct),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    std::fs::write(path, bytes).map_err(|e| StudyError::io(path, e))
}

fn save_figure(
    dir: &Path,
    name: &str,
    scene: &Scene,
    formats: Formats,
) -> Result<Vec<String>, StudyError> {
    let mut files = Vec::new();
    if formats.svg {
        write(
            &dir.join(format!("{name}.svg")),
            svg::render(scene).as_bytes(),
        )?;
        files.push(format!("{name}.svg"));
    }
    if formats.png {
        #[cfg(feature = "png")]
        {
            let bytes = crate::plot::raster::render_png(scene)
                .map_err(|e| StudyError::Invalid(format!("PNG encoding of {name}: {e}")))?;
            write(&dir.join(format!("{name}.png")), &bytes)?;
            files.push(format!("{name}.png"));
        }
        #[cfg(not(feature = "png"))]
        return Err(StudyError::Invalid(
            "PNG output needs the `png` feature of exograsp-study".into(),
        ));
    }
    Ok(files)
}

fn brackets(c: &ModeComparison, modes: &[String]) -> Vec<Bracket> {
    c.pairs
        .iter()
        .filter(|p| matches!(p.mark(), "*" | "**" | "***"))
        .filter_map(|p| {
            Some(Bracket {
                a: modes.iter().position(|m| *m == p.a)?,
                b: modes.iter().position(|m| *m == p.b)?,
                mark: p.mark().to_string(),
            })
        })
        .collect()
}

fn comparison_md(c: &ModeComparison, unit: &str) -> String {
    let mut s = String::new();
    for p in &c.pairs {
        match &p.result {
            Ok(r) => {
                let _ = writeln!(
                    s,
                    "| {} vs {} | {} | W = {:.1} | {:.4} | {} | Wilcoxon ({:?}) |",
                    p.a,
                    p.b,
                    p.n_pairs,
                    r.statistic,
                    r.p_value,
                    p.mark(),
                    r.method
                );
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "| {} vs {} | {} | – | – | n/a | {e} |",
                    p.a, p.b, p.n_pairs
                );
            }
        }
    }
    if let Some((n, f)) = &c.friedman {
        match f {
            Ok(r) => {
                let _ = writeln!(
                    s,
                    "| all modes | {n} | χ² = {:.3} (df {}) | {:.4} | {} | Friedman |",
                    r.statistic,
                    r.k - 1,
                    r.p_value,
                    crate::stats::significance_mark(r.p_value)
                );
            }
            Err(e) => {
                let _ = writeln!(s, "| all modes | {n} | – | – | n/a | Friedman: {e} |");
            }
        }
    }
    format!(
        "| comparison | {unit}s | statistic | p | mark | test |\n|---|---|---|---|---|---|\n{s}"
    )
}

fn tests_csv_rows(out: &mut String, scope: &str, group: &str, c: &ModeComparison) {
    for p in &c.pairs {
        let (stat, pv, method) = match &p.result {
            Ok(r) => (
                format!("{}", r.statistic),
                format!("{}", r.p_value),
                format!("wilcoxon-{:?}", r.method).to_lowercase(),
            ),
            Err(e) => (String::new(), String::new(), format!("n/a: {e}")),
        };
        *out += &csv::line(&[
            scope,
            group,
            &format!("{} vs {}", p.a, p.b),
            &p.n_pairs.to_string(),
            &stat,
            &pv,
            p.mark(),
            &method,
        ]);
    }
    if let Some((n, f)) = &c.friedman {
        let (stat, pv, mark) = match f {
            Ok(r) => (
                r.statistic.to_string(),
                r.p_value.to_string(),
                crate::stats::significance_mark(r.p_value).to_string(),
            ),
            Err(e) => (String::new(), String::new(), format!("n/a: {e}")),
        };
        *out += &csv::line(&[
            scope,
            group,
            "all modes",
            &n.to_string(),
            &stat,
            &pv,
            &mark,
            "friedman",
        ]);
    }
}

/// Writes the full report into `dir` (created if needed) and returns the path of
/// `report.md`. `source` names the trials file in the report.
pub fn write_report(
    trials: &[Trial],
    objects: &[ObjectInfo],
    participants: &[Participant],
    source: &str,
    dir: &Path,
    formats: Formats,
) -> Result<PathBuf, StudyError> {
    if trials.is_empty() {
        return Err(StudyError::Invalid(format!(
            "{source}: no trials to report"
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| StudyError::io(dir, e))?;
    let Levels {
        modes,
        participants: pids,
        objects: oids,
    } = levels(trials);
    let synthetic = trials.iter().all(|t| t.notes.contains("SYNTHETIC"));
    let mut md = String::new();
    let _ = writeln!(md, "# Grasping Ability Score report\n");
    if synthetic {
        let _ = writeln!(md, "> **Synthetic data.** Every trial in `{source}` is marked SYNTHETIC: these numbers come from a seeded simulator, not from people.\n");
    }
    let _ = writeln!(
        md,
        "Source: `{source}` — {} trials, {} participants, {} objects, modes: {}.\n",
        trials.len(),
        pids.len(),
        oids.len(),
        modes.join(", ")
    );
    let _ = writeln!(md, "Generated by `exograsp study report`. Definitions: Grasping and Maintaining are the means of the 0/0.5/1 scores in %, GAS = (Grasping + Maintaining)/2 (Llop-Harillo et al. 2019, as used in the paper); ± is the sample sd (n − 1) across participants (Table I, per-object) or across objects (per-participant). Tests: two-sided Wilcoxon signed-rank between each pair of modes and Friedman across all modes, paired by participant (or by object for a participant's own comparison); p-values are not corrected for multiple comparisons. Marks: * p ≤ 0.05, ** p ≤ 0.01, *** p ≤ 0.001.\n");

    // Table I.
    let t1 = table_one(trials, &modes);
    let _ = writeln!(
        md,
        "## Grasping, Maintaining and GAS per grasp type (form of Table I)\n"
    );
    let _ = writeln!(
        md,
        "| Mode | Score (%) | Pinch | Spherical Grip | Cylindrical Grip |\n|---|---|---|---|---|"
    );
    let mut t1_csv = csv::line(&[
        "mode",
        "grasp_type",
        "measure",
        "mean_pct",
        "sd_pct",
        "n_trials",
        "n_participants",
    ]);
    for m in &modes {
        let cells: Vec<&Option<Scores>> = t1
            .iter()
            .filter(|(mm, _, _)| mm == m)
            .map(|(_, _, s)| s)
            .collect();
        for (label, f) in [
            (
                "Grasping score",
                (|s: &Scores| s.grasping) as fn(&Scores) -> crate::aggregate::Summary,
            ),
            ("Maintaining score", |s: &Scores| s.maintaining),
            ("GAS score", |s: &Scores| s.gas),
        ] {
            let row: Vec<String> = cells
                .iter()
                .map(|c| c.as_ref().map(|s| pm(&f(s))).unwrap_or("–".into()))
                .collect();
            let _ = writeln!(
                md,
                "| {} | {label} | {} |",
                if label.starts_with("Grasping") {
                    m.as_str()
                } else {
                    ""
                },
                row.join(" | ")
            );
        }
    }
    for (m, g, s) in &t1 {
        if let Some(s) = s {
            for (name, v) in [
                ("grasping", s.grasping),
                ("maintaining", s.maintaining),
                ("gas", s.gas),
            ] {
                t1_csv += &csv::line(&[
                    m,
                    g.id(),
                    name,
                    &format!("{:.4}", v.mean_pct),
                    &opt(v.sd_pct),
                    &v.n_trials.to_string(),
                    &v.n_units.to_string(),
                ]);
            }
        }
    }
    write(&dir.join("table1.csv"), t1_csv.as_bytes())?;
    let _ = writeln!(
        md,
        "\nPer grasp type, GAS between modes (paired by participant):\n"
    );
    let mut tests_csv = csv::line(&[
        "scope",
        "group",
        "comparison",
        "n_units",
        "statistic",
        "p_value",
        "mark",
        "test",
    ]);
    for g in crate::trial::GraspType::ALL {
        let c = compare_modes(
            trials,
            &modes,
            Measure::Gas,
            |t| t.grasp_type == g,
            by_participant,
        );
        let _ = writeln!(
            md,
            "**{}**\n\n{}",
            g.title(),
            comparison_md(&c, "participant")
        );
        tests_csv_rows(&mut tests_csv, "grasp_type", g.id(), &c);
    }

    // Overall.
    let overall = compare_modes(trials, &modes, Measure::Gas, |_| true, by_participant);
    let _ = writeln!(md, "## Overall GAS per mode\n\n| Mode | GAS (%) mean ± sd across participants | trials |\n|---|---|---|");
    for m in &modes {
        let cell: Vec<&Trial> = trials.iter().filter(|t| &t.key.mode == m).collect();
        if let Some(s) = scores(&cell, by_participant) {
            let _ = writeln!(md, "| {m} | {} | {} |", pm(&s.gas), s.gas.n_trials);
        }
    }
    let _ = writeln!(md, "\n{}", comparison_md(&overall, "participant"));
    tests_csv_rows(&mut tests_csv, "overall", "all", &overall);
    if modes.len() >= 2 && !is_balanced(pids.len(), modes.len()) {
        let _ = writeln!(md, "Note: {} participants is not a multiple of the Williams-design set size for {} modes, so mode order is not exactly counterbalanced.\n", pids.len(), modes.len());
    }

    // Per participant.
    let mut by_p_csv = csv::line(&[
        "participant",
        "mode",
        "gas_mean_pct",
        "gas_sd_pct_across_objects",
        "grasping_pct",
        "maintaining_pct",
        "n_trials",
    ]);
    let mut chart = BarChart {
        title: "GAS per participant".into(),
        y_label: "GAS (%)".into(),
        y_max: 100.0,
        groups: pids.clone(),
        series: modes.clone(),
        values: Vec::new(),
        brackets: Vec::new(),
    };
    let _ = writeln!(md, "## GAS per participant\n");
    let hand = !participants.is_empty();
    let _ = writeln!(
        md,
        "| Participant | {}{} | tests (paired by object) |\n|---|{}{}---|",
        modes.join(" | "),
        if hand {
            " | thumb / index / middle to wrist (mm)"
        } else {
            ""
        },
        "---|".repeat(modes.len()),
        if hand { "---|" } else { "" }
    );
    for p in &pids {
        let mut row = Vec::new();
        let mut vals = Vec::new();
        for m in &modes {
            let cell: Vec<&Trial> = trials
                .iter()
                .filter(|t| &t.key.participant == p && &t.key.mode == m)
                .collect();
            match scores(&cell, by_object) {
                Some(s) => {
                    row.push(pm(&s.gas));
                    vals.push(Some((s.gas.mean_pct, s.gas.sd_pct)));
                    by_p_csv += &csv::line(&[
                        p,
                        m,
                        &format!("{:.4}", s.gas.mean_pct),
                        &opt(s.gas.sd_pct),
                        &format!("{:.4}", s.grasping.mean_pct),
                        &format!("{:.4}", s.maintaining.mean_pct),
                        &s.gas.n_trials.to_string(),
                    ]);
                }
                None => {
                    row.push("–".into());
                    vals.push(None);
                }
            }
        }
        let c = compare_modes(
            trials,
            &modes,
            Measure::Gas,
            |t| &t.key.participant == p,
            by_object,
        );
        tests_csv_rows(&mut tests_csv, "participant", p, &c);
        let marks: Vec<String> = c
            .pairs
            .iter()
            .map(|t| format!("{}–{}: {}", t.a, t.b, t.mark()))
            .collect();
        let handcol = if hand {
            let q = participants.iter().find(|q| &q.id == p);
            let f = |v: Option<f64>| v.map(|x| format!("{x:.0}")).unwrap_or("–".into());
            format!(
                " | {}",
                q.map(|q| format!("{} / {} / {}", f(q.thumb_mm), f(q.index_mm), f(q.middle_mm)))
                    .unwrap_or("–".into())
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {p} | {}{handcol} | {} |",
            row.join(" | "),
            marks.join("; ")
        );
        chart.brackets.push(brackets(&c, &modes));
        chart.values.push(vals);
    }
    write(&dir.join("gas_by_participant.csv"), by_p_csv.as_bytes())?;
    let files = save_figure(dir, "gas_by_participant", &bar_chart(&chart), formats)?;
    if let Some(f) = files.first() {
        let _ = writeln!(md, "\n![GAS per participant]({f})\n");
    }

    // Per object.
    let _ = writeln!(md, "## GAS per object\n");
    let _ = writeln!(md, "| Object | seen | grasp type | mass (g) | dimensions (mm) | material | {} | tests (paired by participant) |\n|---|---|---|---|---|---|{}---|", modes.join(" | "), "---|".repeat(modes.len()));
    let mut by_o_csv = csv::line(&[
        "object",
        "mode",
        "gas_mean_pct",
        "gas_sd_pct_across_participants",
        "grasping_pct",
        "maintaining_pct",
        "n_trials",
    ]);
    let mut ochart = BarChart {
        title: "GAS per object".into(),
        y_label: "GAS (%)".into(),
        y_max: 100.0,
        groups: oids.iter().map(|o| o.replace('_', " ")).collect(),
        series: modes.clone(),
        values: Vec::new(),
        brackets: Vec::new(),
    };
    let mut heat = Heatmap {
        title: "Grasping (G) and Maintaining (M) per object and mode, %".into(),
        rows: oids.iter().map(|o| o.replace('_', " ")).collect(),
        cols: modes
            .iter()
            .flat_map(|m| [format!("{m} G"), format!("{m} M")])
            .collect(),
        values: Vec::new(),
    };
    let mut matrix_csv = csv::line(&[
        "object",
        "mode",
        "grasping_pct",
        "maintaining_pct",
        "gas_pct",
    ]);
    for o in &oids {
        let info = objects.iter().find(|x| &x.id == o);
        let mut row = Vec::new();
        let mut vals = Vec::new();
        let mut hrow = Vec::new();
        for m in &modes {
            let cell: Vec<&Trial> = trials
                .iter()
                .filter(|t| &t.key.object == o && &t.key.mode == m)
                .collect();
            match scores(&cell, by_participant) {
                Some(s) => {
                    row.push(pm(&s.gas));
                    vals.push(Some((s.gas.mean_pct, s.gas.sd_pct)));
                    hrow.push(Some(s.grasping.mean_pct));
                    hrow.push(Some(s.maintaining.mean_pct));
                    by_o_csv += &csv::line(&[
                        o,
                        m,
                        &format!("{:.4}", s.gas.mean_pct),
                        &opt(s.gas.sd_pct),
                        &format!("{:.4}", s.grasping.mean_pct),
                        &format!("{:.4}", s.maintaining.mean_pct),
                        &s.gas.n_trials.to_string(),
                    ]);
                    matrix_csv += &csv::line(&[
                        o,
                        m,
                        &format!("{:.4}", s.grasping.mean_pct),
                        &format!("{:.4}", s.maintaining.mean_pct),
                        &format!("{:.4}", s.gas.mean_pct),
                    ]);
                }
                None => {
                    row.push("–".into());
                    vals.push(None);
                    hrow.extend([None, None]);
                }
            }
        }
        let c = compare_modes(
            trials,
            &modes,
            Measure::Gas,
            |t| &t.key.object == o,
            by_participant,
        );
        tests_csv_rows(&mut tests_csv, "object", o, &c);
        let marks: Vec<String> = c
            .pairs
            .iter()
            .map(|t| format!("{}–{}: {}", t.a, t.b, t.mark()))
            .collect();
        let (seen, gt, mass, dims, mat) = match info {
            Some(i) => (
                if i.seen { "seen" } else { "unseen" }.to_string(),
                i.grasp_type.id().to_string(),
                i.mass_g
                    .map(|m| format!("{m:.0}{}", if i.source == "typical" { "†" } else { "" }))
                    .unwrap_or("–".into()),
                i.dimensions_mm.clone(),
                i.material.clone(),
            ),
            None => ("?".into(), "?".into(), "–".into(), "–".into(), "–".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {seen} | {gt} | {mass} | {dims} | {mat} | {} | {} |",
            o.replace('_', " "),
            row.join(" | "),
            marks.join("; ")
        );
        ochart.values.push(vals);
        ochart.brackets.push(brackets(&c, &modes));
        heat.values.push(hrow);
    }
    let _ = writeln!(
        md,
        "\n† typical values for such an object, not measured (see the object table's `source`)."
    );
    write(&dir.join("gas_by_object.csv"), by_o_csv.as_bytes())?;
    write(
        &dir.join("grasp_maintain_matrix.csv"),
        matrix_csv.as_bytes(),
    )?;
    let files = save_figure(dir, "gas_by_object", &bar_chart(&ochart), formats)?;
    if let Some(f) = files.first() {
        let _ = writeln!(md, "\n![GAS per object]({f})\n");
    }
    let _ = writeln!(md, "## Grasp/maintain matrix\n");
    let files = save_figure(dir, "grasp_maintain_heatmap", &heatmap(&heat), formats)?;
    if let Some(f) = files.first() {
        let _ = writeln!(md, "![Grasping and Maintaining per object and mode]({f})\n");
    }
    let _ = writeln!(md, "Values: `grasp_maintain_matrix.csv`. All test results: `tests.csv`. Table I numbers: `table1.csv`.");
    write(&dir.join("tests.csv"), tests_csv.as_bytes())?;
    let path = dir.join("report.md");
    write(&path, md.as_bytes())?;
    Ok(path)
}
