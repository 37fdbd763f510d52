//! Old spellings of flags, kept for one release: each is rewritten to its new spelling before
//! the arguments are parsed, with a deprecation note on stderr. They are hidden by construction
//! (clap never sees them, so no `--help` lists them), and every one is in [`DEPRECATED`], which
//! the tests walk.
//!
//! The conventions the new spellings follow (those of cargo, ripgrep and ROS 2's command line,
//! `docs/cli.md`): `--format text|json` chooses what goes to stdout, `--out PATH` names a file
//! or directory written, a number of things is `--count` (`--<thing>-count` where a command
//! counts several things), an input file is a path argument, and one flag means one thing in
//! every subcommand.

use std::ffi::OsString;

/// What an old spelling becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Becomes {
    /// Another flag, taking the same value (if any).
    Flag(&'static str),
    /// A flag with a fixed value, in place of a flag without one (`--fast` → `--clock
    /// simulated`).
    FlagValue(&'static str, &'static str),
    /// A path argument: the flag goes, its value stays where it was.
    Positional,
    /// Nothing: the flag asked for what is now the default.
    Nothing,
}

/// One old spelling.
#[derive(Debug, Clone, Copy)]
pub struct Deprecated {
    /// The subcommand it belongs to (`["study", "plan"]`).
    pub command: &'static [&'static str],
    /// The old flag (`--participants`).
    pub old: &'static str,
    /// Its new spelling.
    pub becomes: Becomes,
}

const fn flag(
    command: &'static [&'static str],
    old: &'static str,
    new: &'static str,
) -> Deprecated {
    Deprecated {
        command,
        old,
        becomes: Becomes::Flag(new),
    }
}

/// Every old spelling still accepted.
pub const DEPRECATED: &[Deprecated] = &[
    // `--json` printed JSON on stdout in one place and named a file in another.
    Deprecated {
        command: &["link", "probe"],
        old: "--json",
        becomes: Becomes::FlagValue("--format", "json"),
    },
    flag(&["eval", "accuracy"], "--json", "--out"),
    flag(&["eval", "rsr"], "--json", "--out"),
    flag(&["eval", "grasp"], "--json", "--out"),
    // `--trials`, `--participants` and `--objects` were counts, lists or files.
    flag(&["study", "plan"], "--participants", "--participant-count"),
    flag(
        &["study", "simulate"],
        "--participants",
        "--participant-count",
    ),
    flag(&["study", "plan"], "--trials", "--trial-count"),
    flag(&["study", "simulate"], "--trials", "--trial-count"),
    Deprecated {
        command: &["study", "record"],
        old: "--trials",
        becomes: Becomes::Positional,
    },
    flag(&["study", "plan"], "--objects", "--object-table"),
    flag(&["study", "report"], "--objects", "--object-table"),
    flag(
        &["study", "report"],
        "--participants",
        "--participant-table",
    ),
    flag(
        &["study", "simulate"],
        "--participants-out",
        "--participant-table-out",
    ),
    // `--hold-s` is the controller's auto-release time; the simulator's hold before the lift
    // has its own name.
    flag(&["sim", "approach"], "--hold-s", "--hold-before-lift-s"),
    // One rule, one name: the fewest pixels of a true-target candidate.
    flag(&["sim", "scenes"], "--min-visible-px", "--min-target-px"),
    flag(&["sim", "approach"], "--min-visible-px", "--min-target-px"),
    // `--set` is a detector setting everywhere else.
    flag(&["sim", "scenes"], "--set", "--object-set"),
    flag(&["sim", "approach"], "--set", "--object-set"),
    // One word for replacing outputs.
    flag(&["sim", "scenes"], "--force", "--overwrite"),
    flag(&["sim", "approach"], "--force", "--overwrite"),
    flag(&["study", "plan"], "--force", "--overwrite"),
    flag(&["study", "report"], "--force", "--overwrite"),
    flag(&["study", "rom"], "--force", "--overwrite"),
    flag(&["study", "simulate"], "--force", "--overwrite"),
    // Simulated or real time: one flag with a value, in both commands.
    Deprecated {
        command: &["run"],
        old: "--fast",
        becomes: Becomes::FlagValue("--clock", "simulated"),
    },
    Deprecated {
        command: &["demo"],
        old: "--real-time",
        becomes: Becomes::FlagValue("--clock", "real"),
    },
    Deprecated {
        command: &["run"],
        old: "--start-disarmed",
        becomes: Becomes::Nothing,
    },
];

/// The subcommands that have subcommands of their own.
const GROUPS: &[&str] = &["sim", "eval", "link", "study", "node"];

/// The subcommand path of `args` (without the program name): `["study", "plan"]`.
fn command_of(args: &[OsString]) -> Vec<String> {
    let mut path = Vec::new();
    for a in args {
        let Some(s) = a.to_str() else { break };
        if s.starts_with('-') {
            break;
        }
        path.push(s.to_string());
        if path.len() == 2 || !GROUPS.contains(&s) {
            break;
        }
    }
    path
}

/// The deprecation note of `d` in `command`.
pub fn note(d: &Deprecated, command: &[String]) -> String {
    let cmd = command.join(" ");
    let now = match d.becomes {
        Becomes::Flag(new) => format!("use {new}"),
        Becomes::FlagValue(new, value) => format!("use {new} {value}"),
        Becomes::Positional => "give the file as a path argument".to_string(),
        Becomes::Nothing => "it is the default; drop it".to_string(),
    };
    format!(
        "exograsp {cmd}: warning: {} is deprecated and goes in the next release; {now}",
        d.old
    )
}

/// `args` (without the program name) with every old spelling rewritten, and the notes to print.
pub fn rewrite(args: Vec<OsString>) -> (Vec<OsString>, Vec<String>) {
    let command = command_of(&args);
    let table: Vec<&Deprecated> = DEPRECATED
        .iter()
        .filter(|d| {
            d.command
                .iter()
                .copied()
                .eq(command.iter().map(String::as_str))
        })
        .collect();
    if table.is_empty() {
        return (args, Vec::new());
    }
    let mut out = Vec::with_capacity(args.len());
    let mut notes = Vec::new();
    let mut it = args.into_iter();
    while let Some(a) = it.next() {
        let Some(s) = a.to_str().map(str::to_owned) else {
            out.push(a);
            continue;
        };
        // After `--` everything is a value.
        if s == "--" {
            out.push(a);
            out.extend(it);
            break;
        }
        let (name, inline) = match s.split_once('=') {
            Some((n, v)) if n.starts_with("--") => (n.to_string(), Some(v.to_string())),
            _ => (s.clone(), None),
        };
        let Some(d) = table.iter().find(|d| d.old == name) else {
            out.push(a);
            continue;
        };
        let n = note(d, &command);
        if !notes.contains(&n) {
            notes.push(n);
        }
        match d.becomes {
            Becomes::Flag(new) => match inline {
                Some(v) => out.push(format!("{new}={v}").into()),
                None => out.push(new.into()),
            },
            Becomes::FlagValue(new, value) => {
                out.push(new.into());
                out.push(value.into());
            }
            Becomes::Positional => match inline {
                Some(v) => out.push(v.into()),
                None => {
                    if let Some(v) = it.next() {
                        out.push(v);
                    }
                }
            },
            // A value given as the next argument stays where it is (`--json FILE` → `--out
            // FILE`).
            Becomes::Nothing => {}
        }
    }
    (out, notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &[&str]) -> Vec<OsString> {
        s.iter().map(OsString::from).collect()
    }

    fn strs(v: &[OsString]) -> Vec<&str> {
        v.iter().map(|a| a.to_str().unwrap()).collect()
    }

    #[test]
    fn the_command_path_stops_at_the_first_flag_or_the_leaf() {
        assert_eq!(
            command_of(&args(&["study", "plan", "--seed", "1"])),
            ["study", "plan"]
        );
        assert_eq!(command_of(&args(&["run", "--fast"])), ["run"]);
        assert_eq!(
            command_of(&args(&["eval", "accuracy", "dir"])),
            ["eval", "accuracy"]
        );
        assert_eq!(command_of(&args(&["--version"])), Vec::<String>::new());
        assert_eq!(command_of(&args(&["detect", "a.png"])), ["detect"]);
    }

    #[test]
    fn old_spellings_are_rewritten_with_a_note() {
        let (a, n) = rewrite(args(&[
            "study",
            "plan",
            "--participants",
            "12",
            "--trials=3",
        ]));
        assert_eq!(
            strs(&a),
            [
                "study",
                "plan",
                "--participant-count",
                "12",
                "--trial-count=3"
            ]
        );
        assert_eq!(n.len(), 2);
        assert!(n[0].contains("--participants is deprecated"), "{n:?}");
        assert!(n[0].contains("use --participant-count"), "{n:?}");

        let (a, n) = rewrite(args(&[
            "study", "record", "--plan", "p.csv", "--trials", "t.csv",
        ]));
        assert_eq!(strs(&a), ["study", "record", "--plan", "p.csv", "t.csv"]);
        assert!(n[0].contains("path argument"), "{n:?}");

        let (a, _) = rewrite(args(&[
            "run",
            "--fast",
            "--start-disarmed",
            "--hold-s",
            "2",
        ]));
        assert_eq!(strs(&a), ["run", "--clock", "simulated", "--hold-s", "2"]);
        let (a, _) = rewrite(args(&["demo", "--real-time"]));
        assert_eq!(strs(&a), ["demo", "--clock", "real"]);
        let (a, _) = rewrite(args(&["link", "probe", "/dev/x", "--json"]));
        assert_eq!(strs(&a), ["link", "probe", "/dev/x", "--format", "json"]);
    }

    #[test]
    fn flags_of_the_same_name_elsewhere_are_left_alone() {
        // `--hold-s` is current in `run`, `--set` in `eval`, `--objects` in `sim`.
        for a in [
            &["run", "--hold-s", "2"][..],
            &["eval", "grasp", "set", "--set", "k=v"],
            &["sim", "approach", "--objects", "cup,banana", "--out", "d"],
            &["study", "report", "t.csv", "--out", "d"],
            &["sim", "approach", "--out", "d", "--", "--hold-s"],
        ] {
            let (out, notes) = rewrite(args(a));
            assert_eq!(strs(&out), a);
            assert!(notes.is_empty(), "{notes:?}");
        }
    }

    /// Lines of the documents and scripts, continuation lines (`\` at the end) joined.
    fn command_lines(text: &str) -> Vec<String> {
        let mut out = Vec::new();
        let mut cur = String::new();
        for line in text.lines() {
            let t = line.trim_end();
            if let Some(head) = t.strip_suffix('\\') {
                cur.push_str(head);
                cur.push(' ');
            } else {
                cur.push_str(t);
                out.push(std::mem::take(&mut cur));
            }
        }
        out
    }

    /// Whether `line` holds the words of `command` in order, then `flag` as a whole word.
    fn uses(line: &str, command: &[&str], flag: &str) -> bool {
        let words: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || "\"'`|()[],;".contains(c))
            .filter(|w| !w.is_empty())
            .collect();
        let Some(start) = words
            .windows(command.len())
            .position(|w| w.iter().copied().eq(command.iter().copied()))
        else {
            return false;
        };
        words[start + command.len()..]
            .iter()
            .any(|w| *w == flag || w.strip_prefix(flag).is_some_and(|r| r.starts_with('=')))
    }

    /// The README, the docs, the examples' and crates' READMEs and the scripts CI runs use the
    /// current spellings only (nothing prints a deprecation note in CI).
    #[test]
    fn documents_and_scripts_use_no_old_spelling() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut files = vec![
            root.join("README.md"),
            root.join("ARCHITECTURE.md"),
            root.join(".ci/run"),
        ];
        let mut dirs = vec![
            root.join("docs"),
            root.join("scripts"),
            root.join("examples"),
            root.join("crates"),
        ];
        while let Some(d) = dirs.pop() {
            let Ok(rd) = std::fs::read_dir(&d) else {
                continue;
            };
            for e in rd.flatten() {
                let p = e.path();
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if p.is_dir() {
                    if name != "target" && !name.starts_with('.') {
                        dirs.push(p);
                    }
                } else if ["md", "sh", "py", "rs"]
                    .iter()
                    .any(|x| p.extension().is_some_and(|e| e == *x))
                    && !p.ends_with("crates/cli/src/deprecated.rs")
                    && !p.ends_with("crates/cli/tests/flags.rs")
                {
                    files.push(p);
                }
            }
        }
        let mut found = Vec::new();
        for f in &files {
            let Ok(text) = std::fs::read_to_string(f) else {
                continue;
            };
            for line in command_lines(&text) {
                for d in DEPRECATED {
                    // Tests of the old spellings name them on purpose.
                    if line.contains("deprecated") {
                        continue;
                    }
                    if uses(&line, d.command, d.old) {
                        found.push(format!(
                            "{}: {} {}: {}",
                            f.display(),
                            d.command.join(" "),
                            d.old,
                            line.trim()
                        ));
                    }
                }
            }
        }
        assert!(files.len() > 50, "{}", files.len());
        assert!(
            found.is_empty(),
            "old spellings in use:\n{}",
            found.join("\n")
        );
    }

    #[test]
    fn the_scan_finds_old_spellings() {
        assert!(uses(
            "exograsp study plan --participants 3",
            &["study", "plan"],
            "--participants"
        ));
        assert!(uses(
            "  \"$bin\" eval accuracy \"$d\" --json=\"$o\"",
            &["eval", "accuracy"],
            "--json"
        ));
        assert!(!uses(
            "exograsp study plan --participant-count 3",
            &["study", "plan"],
            "--participants"
        ));
        assert!(!uses(
            "exograsp run --hold-s 3",
            &["sim", "approach"],
            "--hold-s"
        ));
        let joined = command_lines("exograsp sim approach --out d \\\n  --hold-s 1\n");
        assert!(
            uses(&joined[0], &["sim", "approach"], "--hold-s"),
            "{joined:?}"
        );
    }

    #[test]
    fn every_entry_names_a_real_command_and_a_flag() {
        for d in DEPRECATED {
            assert!(d.old.starts_with("--"), "{d:?}");
            assert!(!d.command.is_empty(), "{d:?}");
            if let Becomes::Flag(new) | Becomes::FlagValue(new, _) = d.becomes {
                assert!(new.starts_with("--") && new != d.old, "{d:?}");
            }
        }
    }
}
