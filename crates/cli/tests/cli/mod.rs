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
