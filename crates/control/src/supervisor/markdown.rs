//! The reaction table rendered as Markdown, as `docs/safety.md` carries it (the test
//! `crates/control/tests/safety_doc.rs` keeps the two in step).

use super::{reaction, Fault, PHASES};
use crate::event::Phase;

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Idle => "idle",
        Phase::Armed => "armed",
        Phase::Closing => "closing",
        Phase::Holding => "holding",
        Phase::Releasing => "releasing",
    }
}

/// The reaction table as Markdown (faults × phases), as written into `docs/safety.md`.
pub fn reaction_table_markdown() -> String {
    let mut s = String::from("| fault | source |");
    for p in PHASES {
        s.push_str(&format!(" {} |", phase_name(p)));
    }
    s.push_str("\n|---|---|");
    for _ in PHASES {
        s.push_str("---|");
    }
    s.push('\n');
    for f in Fault::TABLE {
        s.push_str(&format!("| `{}` | {} |", f.name(), f.source().name()));
        for p in PHASES {
            s.push_str(&format!(" {} |", reaction(f, p).name()));
        }
        s.push('\n');
    }
    s
}
