//! End-to-end tests of `exograsp study`: plan, record (including a kill mid-session and a
//! torn last line), report, rom, simulate, table1.

use std::collections::HashSet;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn exograsp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
}

fn run_ok(args: &[&str], dir: &Path) -> String {
    let out = exograsp()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("spawn");
    assert!(
        out.status.success(),
        "exograsp {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf8")
}

/// Data rows (after the header) of a CSV file, as field vectors (no quoting in these files).
fn rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .expect("read")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn make_plan(dir: &Path) -> Vec<Vec<String>> {
    run_ok(
        &[
            "study",
            "plan",
            "--participant-count",
            "2",
            "--modes",
            "force-sensing,vision",
            "--trial-count",
            "2",
            "--seed",
            "5",
            "--out",
            "plan.csv",
        ],
        dir,
    );
    rows(&dir.join("plan.csv"))
}

/// The answers for planned trial `i`: grasping, maintaining, notes (deterministic).
fn answers(i: usize) -> String {
    let g = ["1", "0.5", "0"][i % 3];
    let m = ["1", "0", "0.5", "1"][i % 4];
    format!("{g}\n{m}\nnote {i}\n")
}

#[test]
fn plan_is_seeded_complete_and_not_overwritten() {
    let dir = tempfile::tempdir().expect("tempdir");
    let plan = make_plan(dir.path());
    assert_eq!(plan.len(), 2 * 2 * 15 * 2);
    let keys: HashSet<(String, String, String, String)> = plan
        .iter()
        .map(|r| (r[0].clone(), r[2].clone(), r[3].clone(), r[5].clone()))
        .collect();
    assert_eq!(keys.len(), plan.len());
    // Two participants, two modes: the Williams set for k = 2 is AB, BA.
    let first: HashSet<&str> = plan
        .iter()
        .filter(|r| r[1] == "1")
        .map(|r| r[2].as_str())
        .collect();
    assert_eq!(first.len(), 2);
    let again = run_ok(
        &[
            "study",
            "plan",
            "--participant-count",
            "2",
            "--modes",
            "force-sensing,vision",
            "--trial-count",
            "2",
            "--seed",
            "5",
        ],
        dir.path(),
    );
    assert_eq!(
        again,
        std::fs::read_to_string(dir.path().join("plan.csv")).expect("read")
    );
    let out = exograsp()
        .args([
            "study",
            "plan",
            "--participant-count",
            "2",
            "--seed",
            "1",
            "--out",
            "plan.csv",
        ])
        .current_dir(dir.path())
        .output()
        .expect("spawn");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("pass --overwrite"));
}

#[test]
fn recorder_survives_kill_and_torn_line_then_resumes_without_loss_or_duplicates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let plan = make_plan(dir.path());
    let trials = dir.path().join("trials.csv");

    // Session 1: answer 7 trials fully and the 8th half-way, then SIGKILL the process.
    let mut child = exograsp()
        .args(["study", "record", "--plan", "plan.csv", "trials.csv"])
        .current_dir(dir.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    {
        let stdin = child.stdin.as_mut().expect("stdin");
        let mut input = String::new();
        for i in 0..7 {
            input += &answers(i);
        }
        input += "1\n"; // 8th trial: Grasping only.
        stdin.write_all(input.as_bytes()).expect("write");
        stdin.flush().expect("flush");
    }
    let deadline = Instant::now() + Duration::from_secs(20);
    while !trials.exists() || rows(&trials).len() < 7 {
        assert!(Instant::now() < deadline, "recorder did not save 7 trials");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(100));
    child.kill().expect("kill");
    child.wait().expect("wait");
    assert_eq!(
        rows(&trials).len(),
        7,
        "exactly the 7 completed trials are on disk"
    );

    // Simulate a crash in the middle of writing trial 8: a torn last line.
    let p8 = &plan[7];
    let torn = format!("{},{},{},{},{},1,0", p8[0], p8[2], p8[3], p8[4], p8[5]);
    std::fs::OpenOptions::new()
        .append(true)
        .open(&trials)
        .and_then(|mut f| f.write_all(torn.as_bytes()))
        .expect("append torn");

    // Session 2: resume with the answers for trials 8.. and close stdin after 10 more.
    let mut child = exograsp()
        .args(["study", "record", "--plan", "plan.csv", "trials.csv"])
        .current_dir(dir.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    {
        let mut stdin = child.stdin.take().expect("stdin");
        let input: String = (7..17).map(answers).collect();
        stdin.write_all(input.as_bytes()).expect("write");
    } // stdin closed: end of input mid-session.
    let out = child.wait_with_output().expect("wait");
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("removed an incomplete last line"),
        "{stdout}"
    );
    assert!(stdout.contains("Resuming: 7 of 120"), "{stdout}");
    assert_eq!(rows(&trials).len(), 17);

    // Session 3: finish, with one invalid answer that must be re-asked.
    let mut input = String::from("2\n");
    input += &(17..plan.len()).map(answers).collect::<String>();
    let mut child = exograsp()
        .args(["study", "record", "--plan", "plan.csv", "trials.csv"])
        .current_dir(dir.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("wait");
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"2\" is not a score"));

    // Every planned trial exactly once, in plan order, with the answers given for it.
    let got = rows(&trials);
    assert_eq!(got.len(), plan.len());
    for (i, (r, p)) in got.iter().zip(&plan).enumerate() {
        assert_eq!(
            (&r[0], &r[1], &r[2], &r[4]),
            (&p[0], &p[2], &p[3], &p[5]),
            "row {i}"
        );
        let a = answers(i);
        let want: Vec<&str> = a.lines().collect();
        assert_eq!(
            (r[5].as_str(), r[6].as_str(), r[7].as_str()),
            (want[0], want[1], want[2]),
            "row {i}"
        );
    }
}

#[test]
fn report_rom_simulate_and_table1() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    run_ok(
        &[
            "study",
            "simulate",
            "--seed",
            "3",
            "--participant-count",
            "6",
            "--out",
            "t.csv",
            "--participant-table-out",
            "p.csv",
            "--rom-out",
            "rom.csv",
        ],
        d,
    );
    run_ok(
        &[
            "study",
            "report",
            "t.csv",
            "--participant-table",
            "p.csv",
            "--out",
            "rep",
        ],
        d,
    );
    for f in [
        "report.md",
        "table1.csv",
        "tests.csv",
        "gas_by_participant.svg",
        "gas_by_participant.png",
        "gas_by_object.svg",
        "gas_by_object.png",
        "grasp_maintain_heatmap.svg",
        "grasp_maintain_heatmap.png",
    ] {
        assert!(
            d.join("rep")
                .join(f)
                .metadata()
                .map(|m| m.len() > 100)
                .unwrap_or(false),
            "{f}"
        );
    }
    let md = std::fs::read_to_string(d.join("rep/report.md")).expect("read");
    assert!(md.contains("**Synthetic data.**"));
    assert!(md.contains("| all modes | 6 |"));
    assert!(std::fs::read(d.join("rep/gas_by_object.png"))
        .expect("png")
        .starts_with(b"\x89PNG"));
    // Existing report not replaced without --overwrite.
    let out = exograsp()
        .args(["study", "report", "t.csv", "--out", "rep"])
        .current_dir(d)
        .output()
        .expect("spawn");
    assert!(!out.status.success());
    run_ok(
        &[
            "study",
            "report",
            "t.csv",
            "--out",
            "rep",
            "--overwrite",
            "--formats",
            "svg",
        ],
        d,
    );

    let rom = run_ok(&["study", "rom", "rom.csv", "--out", "romdir"], d);
    assert!(rom.contains("| index | MCP | cylindrical |"), "{rom}");
    assert!(d.join("romdir/rom.png").exists());

    let t1 = run_ok(&["study", "table1"], d);
    assert!(t1.contains("8 of 12 GAS cells"), "{t1}");
}

#[test]
fn bad_rows_are_reported_with_line_numbers() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    std::fs::write(
        d.join("bad.csv"),
        "participant,mode,object,grasp_type,trial,grasping,maintaining,notes\n\
P01,vision,banana,cylindrical,1,1,1,\n\
P01,vision,banana,cylindrical,2,yes,1,\n\
P01,vision,teapot,cylindrical,3,1,1,\n",
    )
    .expect("write");
    let out = exograsp()
        .args(["study", "report", "bad.csv", "--out", "r"])
        .current_dir(d)
        .output()
        .expect("spawn");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv:3: grasping \"yes\" is not 0, 0.5 or 1"),
        "{err}"
    );
    // Parsing errors come first; fix row 3 and the unknown object on line 4 is named.
    std::fs::write(
        d.join("bad.csv"),
        "participant,mode,object,grasp_type,trial,grasping,maintaining\n\
P01,vision,banana,cylindrical,1,1,1\n\
P01,vision,teapot,cylindrical,3,1,1\n",
    )
    .expect("write");
    let out = exograsp()
        .args(["study", "report", "bad.csv", "--out", "r"])
        .current_dir(d)
        .output()
        .expect("spawn");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv:3: object \"teapot\" is not in the object table"),
        "{err}"
    );
    assert!(!d.join("r/report.md").exists());
}
