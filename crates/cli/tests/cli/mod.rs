//! Running the `exograsp` binary in the end-to-end tests.
#![allow(dead_code)] // each test binary uses a part of it

use std::process::{Command, Output};

/// Runs `exograsp ARGS` to completion.
pub fn exograsp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .args(args)
        .output()
        .expect("run exograsp")
}

/// The stdout of a run that must succeed (its output in the message if not).
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The stderr of a run that must fail with exit status 2 (bad input).
pub fn fails(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The stdout of a run that must succeed, parsed as one JSON value.
pub fn ok_json(o: &Output) -> serde_json::Value {
    let out = ok(o);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// `exograsp sim ARGS --out OUT`, which must succeed.
pub fn sim(out: &std::path::Path, args: &[&str]) {
    let mut a = vec!["sim"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--out", out.to_str().unwrap()]);
    ok(&exograsp(&a));
}

/// [`sim`] with 160 × 120 frames (objects of 60 px and more count).
pub fn sim_small(out: &std::path::Path, args: &[&str]) {
    let mut a = args.to_vec();
    a.extend_from_slice(&["--width", "160", "--height", "120", "--min-target-px", "60"]);
    sim(out, &a);
}
