//! One flag, one meaning: the old spellings still work for one release and say so on stderr;
//! the README's command table and every `--help` agree.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod cli;

use std::path::Path;
use std::process::{Command, Output};

use cli::{exograsp, ok};

/// `exograsp ARGS` run in `dir`.
fn in_dir(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run exograsp")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The old and the new spelling give the same stdout; only the old one warns, naming the new.
fn same(dir: &Path, old: &[&str], new: &[&str], warns_of: &str, use_instead: &str) {
    let o = in_dir(dir, old);
    let n = in_dir(dir, new);
    assert_eq!(ok(&o), ok(&n), "{old:?} vs {new:?}");
    let e = stderr(&o);
    assert!(
        e.contains(&format!("warning: {warns_of} is deprecated")) && e.contains(use_instead),
        "{old:?}: {e}"
    );
    assert!(
        !stderr(&n).contains("deprecated"),
        "{new:?}: {}",
        stderr(&n)
    );
}

#[test]
fn old_study_spellings_work_and_warn() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    same(
        d,
        &[
            "study",
            "plan",
            "--participants",
            "3",
            "--trials",
            "1",
            "--seed",
            "2",
        ],
        &[
            "study",
            "plan",
            "--participant-count",
            "3",
            "--trial-count",
            "1",
            "--seed",
            "2",
        ],
        "--participants",
        "use --participant-count",
    );
    let table = ok(&exograsp(&["study", "objects"]));
    std::fs::write(d.join("objects.csv"), table).unwrap();
    same(
        d,
        &[
            "study",
            "plan",
            "--participant-count",
            "2",
            "--seed",
            "1",
            "--objects",
            "objects.csv",
        ],
        &[
            "study",
            "plan",
            "--participant-count",
            "2",
            "--seed",
            "1",
            "--object-table",
            "objects.csv",
        ],
        "--objects",
        "use --object-table",
    );
    // simulate: the old spellings write the same files.
    for (dir, participants, trials, table_out) in [
        ("old", "--participants", "--trials", "--participants-out"),
        (
            "new",
            "--participant-count",
            "--trial-count",
            "--participant-table-out",
        ),
    ] {
        std::fs::create_dir(d.join(dir)).unwrap();
        let o = in_dir(
            &d.join(dir),
            &[
                "study",
                "simulate",
                "--seed",
                "4",
                participants,
                "4",
                trials,
                "1",
                "--out",
                "t.csv",
                table_out,
                "p.csv",
            ],
        );
        ok(&o);
        assert_eq!(
            stderr(&o).contains("deprecated"),
            dir == "old",
            "{}",
            stderr(&o)
        );
    }
    for f in ["t.csv", "p.csv"] {
        assert_eq!(
            std::fs::read(d.join("old").join(f)).unwrap(),
            std::fs::read(d.join("new").join(f)).unwrap(),
            "{f}"
        );
    }
    // report: --participants FILE and --objects FILE, --force.
    let dir = d.join("new");
    std::fs::copy(d.join("objects.csv"), dir.join("objects.csv")).unwrap();
    let o = in_dir(
        &dir,
        &[
            "study",
            "report",
            "t.csv",
            "--participants",
            "p.csv",
            "--objects",
            "objects.csv",
            "--out",
            "rep",
            "--formats",
            "svg",
        ],
    );
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.contains("use --participant-table") && e.contains("use --object-table"),
        "{e}"
    );
    let md = std::fs::read_to_string(dir.join("rep/report.md")).unwrap();
    let o = in_dir(
        &dir,
        &[
            "study",
            "report",
            "t.csv",
            "--participant-table",
            "p.csv",
            "--out",
            "rep",
            "--force",
            "--formats",
            "svg",
        ],
    );
    ok(&o);
    assert!(stderr(&o).contains("use --overwrite"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(dir.join("rep/report.md")).unwrap(),
        md
    );
}

#[test]
fn study_record_takes_the_trials_file_as_a_path_argument_or_the_old_flag() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    let plan = ok(&exograsp(&[
        "study",
        "plan",
        "--participant-count",
        "1",
        "--seed",
        "1",
    ]));
    std::fs::write(d.join("plan.csv"), plan).unwrap();
    // No answers on stdin: the session ends at once; the trials file is created either way.
    for (args, warns) in [
        (
            &["study", "record", "a.csv", "--plan", "plan.csv"][..],
            false,
        ),
        (
            &["study", "record", "--plan", "plan.csv", "--trials", "b.csv"][..],
            true,
        ),
    ] {
        let o = in_dir(d, args);
        ok(&o);
        assert_eq!(
            stderr(&o).contains("give the file as a path argument"),
            warns,
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(
        std::fs::read(d.join("a.csv")).unwrap(),
        std::fs::read(d.join("b.csv")).unwrap()
    );
}

#[test]
fn old_sim_spellings_work_and_warn() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    let common = [
        "--count",
        "1",
        "--width",
        "80",
        "--height",
        "60",
        "--seed",
        "3",
        "--threads",
        "1",
    ];
    for (dir, min_px, set) in [
        ("old", "--min-visible-px", "--set"),
        ("new", "--min-target-px", "--object-set"),
    ] {
        let mut a = vec!["sim", "scenes", "--out", dir, min_px, "20", set, "seen"];
        a.extend(common);
        let o = in_dir(d, &a);
        ok(&o);
        assert_eq!(
            stderr(&o).contains("deprecated"),
            dir == "old",
            "{}",
            stderr(&o)
        );
        if dir == "old" {
            assert!(stderr(&o).contains("use --min-target-px"), "{}", stderr(&o));
            assert!(stderr(&o).contains("use --object-set"), "{}", stderr(&o));
        }
    }
    for f in [
        "scene_0000_depth.png",
        "scene_0000_label.png",
        "scene_0000_gt.json",
    ] {
        assert_eq!(
            std::fs::read(d.join("old").join(f)).unwrap(),
            std::fs::read(d.join("new").join(f)).unwrap(),
            "{f}"
        );
    }
    // --force is --overwrite.
    let mut a = vec!["sim", "scenes", "--out", "old", "--force"];
    a.extend(common);
    let o = in_dir(d, &a);
    ok(&o);
    assert!(stderr(&o).contains("use --overwrite"), "{}", stderr(&o));
    // sim approach --hold-s is --hold-before-lift-s (the run's --hold-s is the auto-release).
    let o = in_dir(d, &["sim", "approach", "--help"]);
    let help = ok(&o);
    assert!(
        help.contains("--hold-before-lift-s") && !help.contains("--hold-s "),
        "{help}"
    );
    let o = in_dir(d, &["sim", "approach", "--hold-s", "1", "--help"]);
    ok(&o);
    assert!(
        stderr(&o).contains("use --hold-before-lift-s"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn run_fast_and_demo_real_time_are_the_clock() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    let base = ["run", "--mode", "button", "--duration-s", "0.3", "--quiet"];
    let mut old = base.to_vec();
    old.extend(["--fast", "--start-disarmed"]);
    let mut new = base.to_vec();
    new.extend(["--clock", "simulated"]);
    let o = in_dir(d, &old);
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.contains("warning: --fast is deprecated") && e.contains("use --clock simulated"),
        "{e}"
    );
    assert!(
        e.contains("--start-disarmed is deprecated") && e.contains("it is the default"),
        "{e}"
    );
    ok(&in_dir(d, &new));
    let help = ok(&exograsp(&["demo", "--help"]));
    assert!(
        help.contains("--clock <CLOCK>") && !help.contains("--real-time"),
        "{help}"
    );
    let o = exograsp(&["demo", "--real-time", "--help"]);
    ok(&o);
    assert!(stderr(&o).contains("use --clock real"), "{}", stderr(&o));
    let help = ok(&exograsp(&["run", "--help"]));
    assert!(
        help.contains("--clock <CLOCK>") && !help.contains("--fast"),
        "{help}"
    );
}

#[test]
fn eval_json_is_out_and_link_probe_json_is_format() {
    for cmd in [["eval", "accuracy"], ["eval", "rsr"], ["eval", "grasp"]] {
        let help = ok(&exograsp(&[cmd[0], cmd[1], "--help"]));
        assert!(
            help.contains("--out <FILE>") && help.contains("--format <FORMAT>"),
            "{help}"
        );
        assert!(!help.contains("--json"), "{help}");
        let o = exograsp(&[cmd[0], cmd[1], "--json", "x.json", "--help"]);
        ok(&o);
        assert!(stderr(&o).contains("use --out"), "{}", stderr(&o));
    }
    let help = ok(&exograsp(&["link", "probe", "--help"]));
    assert!(
        help.contains("--format <FORMAT>") && !help.contains("--json"),
        "{help}"
    );
    let o = exograsp(&["link", "probe", "/dev/null", "--json", "--help"]);
    ok(&o);
    assert!(stderr(&o).contains("use --format json"), "{}", stderr(&o));
}

/// The `exograsp …` commands of the README's command table (the rows before the first blank
/// line after its header), each with the text of its row.
fn readme_commands() -> Vec<(Vec<String>, String)> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .unwrap();
    let start = readme
        .find("| command | what it does |")
        .expect("the README's command table");
    let mut out = Vec::new();
    for line in readme[start..].lines().skip(2) {
        if !line.starts_with('|') {
            break;
        }
        let cells: Vec<&str> = line.split(" | ").collect();
        let first = cells[0].trim_start_matches('|').trim();
        // Each `exograsp a b\|c` in the first cell: commands `a b` and `a c`.
        for code in first.split('`').skip(1).step_by(2) {
            let Some(rest) = code.strip_prefix("exograsp ") else {
                continue;
            };
            let words: Vec<&str> = rest.split(' ').collect();
            let last = words.len() - 1;
            for alt in words[last].split("\\|") {
                let mut cmd: Vec<String> = words[..last].iter().map(|w| (*w).to_string()).collect();
                cmd.push(alt.to_string());
                out.push((cmd, line.to_string()));
            }
        }
    }
    out
}

fn help_of(cmd: &[String]) -> String {
    let mut a: Vec<&str> = cmd.iter().map(String::as_str).collect();
    a.push("--help");
    ok(&exograsp(&a))
}

/// The subcommands `exograsp [CMD] --help` lists.
fn subcommands(help: &str) -> Vec<String> {
    let Some(i) = help.find("Commands:") else {
        return Vec::new();
    };
    help[i..]
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        // A name at column 2; wrapped descriptions are indented further.
        .filter(|l| !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

#[test]
fn the_readme_command_table_and_every_help_agree() {
    let rows = readme_commands();
    assert!(rows.len() >= 15, "{rows:?}");
    let listed: Vec<Vec<String>> = rows.iter().map(|(c, _)| c.clone()).collect();
    // Every command of the table exists, and every flag its row names (with the values it
    // lists, `--flag a\|b`) is in that command's --help.
    let zenoh = subcommands(&ok(&exograsp(&["--help"])))
        .iter()
        .any(|c| c == "node");
    for (cmd, row) in &rows {
        if row.contains("feature `zenoh`") && !zenoh {
            continue;
        }
        let help = help_of(cmd);
        // Only rows of one command name its flags.
        if rows.iter().filter(|(_, r)| r == row).count() > 1 {
            continue;
        }
        for code in row.split('`').skip(1).step_by(2) {
            let Some(flag) = code.split(' ').next().filter(|f| f.starts_with("--")) else {
                continue;
            };
            assert!(
                help.contains(flag),
                "{cmd:?}: the README names {flag}; --help:\n{help}"
            );
            if let Some(values) = code.split(' ').nth(1) {
                for v in values.split("\\|") {
                    let v = v.trim_end_matches(':').split(':').next().unwrap_or(v);
                    if v.chars()
                        .all(|c| c.is_ascii_lowercase() || c == '-' || c.is_ascii_digit())
                    {
                        assert!(
                            help.contains(v),
                            "{cmd:?}: {flag} {v} is not in --help:\n{help}"
                        );
                    }
                }
            }
        }
    }
    // Every subcommand of every --help is in the table (node: only with the zenoh feature).
    let top = subcommands(&ok(&exograsp(&["--help"])));
    assert!(top.len() >= 10, "{top:?}");
    for c in &top {
        let sub = subcommands(&help_of(std::slice::from_ref(c)));
        let want: Vec<Vec<String>> = if sub.is_empty() {
            vec![vec![c.clone()]]
        } else {
            sub.iter().map(|s| vec![c.clone(), s.clone()]).collect()
        };
        for w in want {
            assert!(
                listed.contains(&w),
                "`exograsp {}` is not in the README's command table",
                w.join(" ")
            );
        }
    }
    // And the other way round: nothing listed that --help does not have (rows of a feature
    // this binary was built without aside).
    let zenoh = top.iter().any(|c| c == "node");
    for (c, row) in &rows {
        if row.contains("feature `zenoh`") && !zenoh {
            continue;
        }
        let parent = subcommands(&help_of(&c[..c.len() - 1]));
        assert!(
            parent.contains(&c[c.len() - 1]),
            "{c:?} is in the README but not in --help"
        );
    }
}

#[test]
fn the_shared_groups_say_the_same_everywhere() {
    // --preset lists every preset; --source lists every kind of source, zenoh included.
    for cmd in [
        &["detect"][..],
        &["run"],
        &["eval", "grasp"],
        &["eval", "accuracy"],
        &["render"],
    ] {
        let cmd: Vec<String> = cmd.iter().map(|s| (*s).to_string()).collect();
        let help = help_of(&cmd);
        for p in ["`default`", "`paper`", "`exact`"] {
            assert!(help.contains(p), "{cmd:?} --preset lacks {p}:\n{help}");
        }
    }
    let mut source_help = Vec::new();
    for cmd in [&["run"][..], &["record"], &["detect"]] {
        let cmd: Vec<String> = cmd.iter().map(|s| (*s).to_string()).collect();
        let help = help_of(&cmd);
        for k in ["dir:PATH", "bag:FILE", "sim:approach", "realsense", "zenoh"] {
            assert!(help.contains(k), "{cmd:?} --source lacks {k}:\n{help}");
        }
        let i = help.find("Depth source:").unwrap();
        let j = i + help[i..].find("on any of them").unwrap();
        source_help.push(help[i..j].split_whitespace().collect::<Vec<_>>().join(" "));
    }
    assert!(
        source_help.windows(2).all(|w| w[0] == w[1]),
        "{source_help:#?}"
    );
}
