//! Touching objects: whether the detector splits objects that are in contact (side by side or
//! stacked, `exograsp sim scenes --layout contact|stack|mixed`) and finds objects standing
//! against a wall (`--layout wall|mixed`). Pure: scores in, counts out.
//!
//! Definitions (per pair of the ground truth's `contacts`, in a frame where both objects are
//! evaluated — ≥ `min_object_px` scored pixels; best cluster = the cluster of highest IoU with
//! the object, [`crate::score::ObjectScore::best_cluster`]):
//! * **split**: both objects have a best cluster, and they differ;
//! * **merged**: both have the same best cluster;
//! * **unmatched**: at least one has no cluster overlapping it;
//! * **pair separation rate** = split / scored pairs;
//! * **split and recalled**: split, and both objects recalled (IoU ≥ threshold).
//!
//! Pairs with an object below `min_object_px` (occluded, out of view) are counted as not scored.
//! A wall object is scored like any object: **wall-object recall** = recalled / evaluated.

use exograsp_sim::ContactKind;
use serde::{Deserialize, Serialize};

use crate::score::FrameScore;

/// A pair of objects of a frame's truth in contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TruthPair {
    /// Side by side or stacked.
    pub kind: ContactKind,
    /// Their indices in the frame's truth (a stack: lower, upper).
    pub objects: [usize; 2],
}

/// What the detector made of one pair (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairOutcome {
    /// Best-matched by two different clusters.
    Split,
    /// Best-matched by the same cluster.
    Merged,
    /// An object without any overlapping cluster.
    Unmatched,
    /// An object not evaluated (too few scored pixels).
    NotScored,
}

impl PairOutcome {
    /// Name in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            PairOutcome::Split => "split",
            PairOutcome::Merged => "merged",
            PairOutcome::Unmatched => "unmatched",
            PairOutcome::NotScored => "not_scored",
        }
    }
}

/// The outcome of `pair` in a frame scored as `score`.
pub fn pair_outcome(score: &FrameScore, pair: &TruthPair) -> PairOutcome {
    let [a, b] = pair.objects.map(|j| score.objects.get(j));
    let (Some(a), Some(b)) = (a, b) else {
        return PairOutcome::NotScored;
    };
    if !(a.evaluated && b.evaluated) {
        return PairOutcome::NotScored;
    }
    match (a.best_cluster, b.best_cluster) {
        (Some(x), Some(y)) if x != y => PairOutcome::Split,
        (Some(_), Some(_)) => PairOutcome::Merged,
        _ => PairOutcome::Unmatched,
    }
}

/// Counts of the pairs of one kind (or `all`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairRow {
    /// `contact`, `stack` or `all`.
    pub kind: String,
    /// Pairs in the ground truth.
    pub pairs: usize,
    /// Pairs with both objects evaluated.
    pub scored: usize,
    /// Split.
    pub split: usize,
    /// Merged.
    pub merged: usize,
    /// Unmatched.
    pub unmatched: usize,
    /// Split, both objects recalled.
    pub split_recalled: usize,
    /// split / scored.
    pub separation_rate: Option<f64>,
}

/// Objects against the wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallRow {
    /// Wall objects in the ground truth.
    pub objects: usize,
    /// Of those, evaluated.
    pub evaluated: usize,
    /// Of those, recalled.
    pub recalled: usize,
    /// recalled / evaluated.
    pub recall: Option<f64>,
}

/// The touching-objects part of the accuracy report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchingReport {
    /// Per kind present (`contact`, `stack`), then `all` when both are.
    pub pairs: Vec<PairRow>,
    /// Objects against the wall, when the set has any.
    pub wall: Option<WallRow>,
}

#[derive(Default)]
struct Acc {
    pairs: usize,
    scored: usize,
    split: usize,
    merged: usize,
    unmatched: usize,
    split_recalled: usize,
}

impl Acc {
    fn add(&mut self, outcome: PairOutcome, both_recalled: bool) {
        self.pairs += 1;
        match outcome {
            PairOutcome::NotScored => return,
            PairOutcome::Split => {
                self.split += 1;
                self.split_recalled += usize::from(both_recalled);
            }
            PairOutcome::Merged => self.merged += 1,
            PairOutcome::Unmatched => self.unmatched += 1,
        }
        self.scored += 1;
    }

    fn row(&self, kind: &str) -> PairRow {
        PairRow {
            kind: kind.to_string(),
            pairs: self.pairs,
            scored: self.scored,
            split: self.split,
            merged: self.merged,
            unmatched: self.unmatched,
            split_recalled: self.split_recalled,
            separation_rate: (self.scored > 0).then(|| self.split as f64 / self.scored as f64),
        }
    }
}

/// The touching-objects counts over frames `(score, pairs, wall objects)`; `None` when no frame
/// has a pair or a wall object.
pub fn touching_report<'a>(
    frames: impl IntoIterator<Item = (&'a FrameScore, &'a [TruthPair], &'a [usize])>,
) -> Option<TouchingReport> {
    let mut contact = Acc::default();
    let mut stack = Acc::default();
    let mut wall = WallRow {
        objects: 0,
        evaluated: 0,
        recalled: 0,
        recall: None,
    };
    for (score, pairs, wall_objects) in frames {
        for p in pairs {
            let outcome = pair_outcome(score, p);
            let recalled = p
                .objects
                .iter()
                .all(|&j| score.objects.get(j).is_some_and(|o| o.recalled));
            match p.kind {
                ContactKind::Contact => contact.add(outcome, recalled),
                ContactKind::Stack => stack.add(outcome, recalled),
            }
        }
        for &j in wall_objects {
            wall.objects += 1;
            if let Some(o) = score.objects.get(j).filter(|o| o.evaluated) {
                wall.evaluated += 1;
                wall.recalled += usize::from(o.recalled);
            }
        }
    }
    if contact.pairs + stack.pairs + wall.objects == 0 {
        return None;
    }
    let mut rows = Vec::new();
    if contact.pairs > 0 {
        rows.push(contact.row("contact"));
    }
    if stack.pairs > 0 {
        rows.push(stack.row("stack"));
    }
    if contact.pairs > 0 && stack.pairs > 0 {
        let all = Acc {
            pairs: contact.pairs + stack.pairs,
            scored: contact.scored + stack.scored,
            split: contact.split + stack.split,
            merged: contact.merged + stack.merged,
            unmatched: contact.unmatched + stack.unmatched,
            split_recalled: contact.split_recalled + stack.split_recalled,
        };
        rows.push(all.row("all"));
    }
    wall.recall = (wall.evaluated > 0).then(|| wall.recalled as f64 / wall.evaluated as f64);
    Some(TouchingReport {
        pairs: rows,
        wall: (wall.objects > 0).then_some(wall),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convention::{LabelConvention, TruthImage};
    use crate::score::{score_frame, ScoreConfig};

    fn score(labels: &[u16], pred: &[u16]) -> FrameScore {
        let depth = vec![600u16; labels.len()];
        let t = TruthImage::from_labels(
            labels.len() as u32,
            1,
            labels,
            &depth,
            LabelConvention::Sim,
            &[],
            "t",
        )
        .unwrap();
        let cfg = ScoreConfig {
            min_object_px: 2,
            ..ScoreConfig::default()
        };
        score_frame(pred, &t, None, None, &cfg).unwrap()
    }

    const CONTACT: TruthPair = TruthPair {
        kind: ContactKind::Contact,
        objects: [0, 1],
    };

    #[test]
    fn outcomes_of_a_pair() {
        // Objects 0 and 1 touch; object 2 apart. Labels: 10 + k; predictions: 3 + cluster.
        let truth = [10, 10, 10, 11, 11, 11, 1, 12, 12];
        // Split: clusters a, b.
        let s = score(&truth, &[3, 3, 3, 4, 4, 4, 1, 5, 5]);
        assert_eq!(pair_outcome(&s, &CONTACT), PairOutcome::Split);
        // Merged: one cluster over both.
        let s = score(&truth, &[3, 3, 3, 3, 3, 3, 1, 4, 4]);
        assert_eq!(pair_outcome(&s, &CONTACT), PairOutcome::Merged);
        // Unmatched: object 1 is plane.
        let s = score(&truth, &[3, 3, 3, 1, 1, 1, 1, 4, 4]);
        assert_eq!(pair_outcome(&s, &CONTACT), PairOutcome::Unmatched);
        // Not scored: object 1 has 1 pixel (< min_object_px 2).
        let s = score(
            &[10, 10, 10, 11, 1, 1, 1, 12, 12],
            &[3, 3, 3, 4, 1, 1, 1, 5, 5],
        );
        assert_eq!(pair_outcome(&s, &CONTACT), PairOutcome::NotScored);
    }

    #[test]
    fn counts_per_kind_and_wall_recall() {
        let truth = [10, 10, 10, 11, 11, 11, 1, 12, 12];
        let split = score(&truth, &[3, 3, 3, 4, 4, 4, 1, 5, 5]);
        let merged = score(&truth, &[3, 3, 3, 3, 3, 3, 1, 4, 4]);
        let stack = TruthPair {
            kind: ContactKind::Stack,
            objects: [1, 2],
        };
        let pairs_a = [CONTACT, stack];
        let pairs_b = [CONTACT];
        let wall = [2usize];
        let r = touching_report([
            (&split, &pairs_a[..], &wall[..]),
            (&merged, &pairs_b[..], &[][..]),
        ])
        .unwrap();
        let c = &r.pairs[0];
        assert_eq!(c.kind, "contact");
        assert_eq!((c.pairs, c.scored, c.split, c.merged), (2, 2, 1, 1));
        assert_eq!(c.separation_rate, Some(0.5));
        assert_eq!(c.split_recalled, 1);
        let s = &r.pairs[1];
        // Objects 1 (cluster b) and 2 (cluster c) in the split frame.
        assert_eq!(
            (s.kind.as_str(), s.split, s.separation_rate),
            ("stack", 1, Some(1.0))
        );
        assert_eq!(r.pairs[2].kind, "all");
        assert_eq!((r.pairs[2].pairs, r.pairs[2].split), (3, 2));
        let w = r.wall.unwrap();
        assert_eq!((w.objects, w.evaluated, w.recalled), (1, 1, 1));
        // Nothing touching: no report.
        assert!(touching_report([(&split, &[][..], &[][..])]).is_none());
    }
}
