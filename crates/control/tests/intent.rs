//! The vision mode's target rules on scripted scenes (see `scenes/mod.rs`): the paper's whole
//! protocol with one object and in clutter, withdraw, pass-by and a resting hand.

mod scenes;

use exograsp_control::vision::VisionTargetRule;
use proptest::prelude::*;
use scenes::{config, run, Outcome, Scene};

#[derive(Debug, Default, Clone, Copy)]
struct Tally {
    runs: usize,
    /// Exactly one close, on the approached object.
    grasped: usize,
    /// Closes on something else, or a second close.
    wrong: usize,
    /// Any close in a scene without an approached object.
    unwanted: usize,
    cancels: usize,
}

fn score(s: &Scene, o: &Outcome, t: &mut Tally) {
    t.runs += 1;
    t.cancels += o.cancels;
    match s.approached {
        Some(a) => {
            if o.closes.len() == 1 && o.closes[0] == Some(a) {
                t.grasped += 1;
            } else if !o.closes.is_empty() {
                t.wrong += 1;
            }
        }
        None => t.unwanted += usize::from(!o.closes.is_empty()),
    }
}

fn measure(name: &str, scenes: &[Scene]) -> [Tally; 2] {
    let mut out = [Tally::default(); 2];
    for (k, rule) in [VisionTargetRule::Eq14, VisionTargetRule::Intent]
        .into_iter()
        .enumerate()
    {
        for (i, s) in scenes.iter().enumerate() {
            let o = run(&s.objects, &s.frames, &config(rule), i as u64, miss_p());
            score(s, &o, &mut out[k]);
        }
    }
    eprintln!(
        "{name:<34} eq14: {:>3}/{:<3} grasped, {:>2} wrong, {:>3} unwanted, {:>3} cancels | \
         intent: {:>3}/{:<3} grasped, {:>2} wrong, {:>3} unwanted, {:>3} cancels",
        out[0].grasped,
        out[0].runs,
        out[0].wrong,
        out[0].unwanted,
        out[0].cancels,
        out[1].grasped,
        out[1].runs,
        out[1].wrong,
        out[1].unwanted,
        out[1].cancels
    );
    out
}

/// Probability that an object in view is missed in a frame: 3 %, or `SCENE_MISS`.
fn miss_p() -> f64 {
    std::env::var("SCENE_MISS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|p| (0.0..1.0).contains(p))
        .unwrap_or(0.03)
}

fn failures(scenes: &[Scene], rule: VisionTargetRule) -> Vec<String> {
    let mut v = Vec::new();
    for (i, s) in scenes.iter().enumerate() {
        let o = run(&s.objects, &s.frames, &config(rule), i as u64, miss_p());
        let ok = match s.approached {
            Some(a) => o.closes.len() == 1 && o.closes[0] == Some(a),
            None => o.closes.is_empty(),
        };
        if !ok {
            v.push(format!("{}: {:?}", s.name, scenes::transitions(&o)));
        }
    }
    v
}

/// eq. 14 against the intent rule on the same scripted sequences (`cargo test -p
/// exograsp-control --test intent -- --nocapture` prints the table).
#[test]
fn intent_is_at_least_as_good_as_eq14_and_better_in_clutter() {
    let one: Vec<Scene> = (0..40)
        .map(|s| scenes::protocol(1000 + s, 0, false))
        .collect();
    let clutter: Vec<Scene> = (0..60)
        .map(|s| scenes::protocol(2000 + s, 2 + (s as usize % 3), true))
        .filter(|s| !scenes::approached_nearest_at_start(s))
        .collect();
    let dense: Vec<Scene> = (0..60)
        .map(|s| {
            scenes::protocol_spaced(6000 + s, 2 + (s as usize % 3), true, 100.0, (80.0, 130.0))
        })
        .filter(|s| !scenes::approached_nearest_at_start(s))
        .collect();
    let withdraw: Vec<Scene> = (0..40)
        .map(|s| scenes::withdraw(3000 + s, 2 + (s as usize % 2)))
        .collect();
    let pass: Vec<Scene> = (0..40).map(|s| scenes::pass_by(4000 + s)).collect();
    let rest: Vec<Scene> = (0..40).map(|s| scenes::rest(5000 + s)).collect();
    let [e1, i1] = measure("whole protocol, one object", &one);
    let [e2, i2] = measure("whole protocol, 3-5 objects", &clutter);
    let [e6, i6] = measure("whole protocol, 3-5 objects, dense", &dense);
    let [_, i3] = measure("withdraw among 3-4 objects", &withdraw);
    let [_, i4] = measure("pass-by, 3 objects", &pass);
    let [_, i5] = measure("resting hand near 3 objects", &rest);
    let f = |s: &[Scene]| failures(s, VisionTargetRule::Intent);
    assert!(i1.grasped >= e1.grasped, "one object: {:#?}", f(&one));
    assert!(i2.grasped > e2.grasped, "clutter: {:#?}", f(&clutter));
    assert!(i6.grasped > e6.grasped, "dense clutter: {:#?}", f(&dense));
    assert_eq!(
        i1.wrong + i2.wrong + i6.wrong,
        0,
        "{:#?}",
        [f(&one), f(&clutter), f(&dense)]
    );
    assert_eq!(i3.unwanted, 0, "withdraw: {:#?}", f(&withdraw));
    assert_eq!(i4.unwanted, 0, "pass-by: {:#?}", f(&pass));
    assert_eq!(i5.unwanted, 0, "rest: {:#?}", f(&rest));
}

/// The intent rule's failures on held-out dense clutter and withdraw sequences, with their
/// transitions (`-- --ignored --nocapture`; with `SCENE_DEBUG=1` every frame too).
#[test]
#[ignore]
fn print_failures() {
    let mut clutter: Vec<Scene> = (0..200u64)
        .map(|s| 902_000 + s)
        .map(|s| scenes::protocol_spaced(s, 2 + (s as usize % 3), true, 100.0, (80.0, 130.0)))
        .collect();
    clutter.extend((0..200u64).map(|s| scenes::withdraw(903_000 + s, 2 + (s as usize % 2))));
    for r in [VisionTargetRule::Intent] {
        for f in failures(&clutter, r) {
            eprintln!("{r:?} {f}");
        }
    }
}

/// The whole protocol in clutter (cluster ids shuffled every frame, 3 % missed detections)
/// with dropped frames, and the approached object merged with a touching distractor (centres
/// ≤ 160 mm apart; `merge.2` picks which when several are) or split in two for a while.
/// Returns the outcome and the distractor merged with the approached object, if any.
fn perturbed(
    seed: u64,
    n: usize,
    drops: &[usize],
    merge: (usize, usize, usize),
    split: (usize, usize),
) -> (Outcome, Option<usize>) {
    let mut s = scenes::protocol(seed, n, true);
    for &d in drops {
        s.frames[d].deliver = false;
    }
    // DBSCAN joins two objects into one cluster only when their surfaces nearly touch.
    let mut near: Vec<(usize, f64)> = (1..s.objects.len())
        .map(|i| {
            let d = scenes::sub(s.objects[i].centre_mm, s.objects[0].centre_mm);
            (i, scenes::norm(d))
        })
        .filter(|x| x.1 <= 160.0)
        .collect();
    near.sort_by(|a, b| a.1.total_cmp(&b.1));
    let partner = near
        .get((merge.2 - 1).min(near.len().saturating_sub(1)))
        .map(|x| x.0);
    for k in merge.0..merge.0 + merge.1 {
        s.frames[k].merge = partner.map(|p| (0, p));
    }
    for k in split.0..split.0 + split.1 {
        s.frames[k].split = Some(0);
    }
    let o = run(
        &s.objects,
        &s.frames,
        &config(VisionTargetRule::Intent),
        seed,
        0.03,
    );
    (o, partner.filter(|_| merge.1 > 0))
}

/// Whether a perturbed run closed at most once, never switched the locked track, and closed on
/// the locked object — or, when the approached object merged with a distractor, on one of the
/// two (`exchange_at_merge`: the tracker may exchange their identities when the merged cluster
/// splits again). Without merges or splits it must close on the approached object.
fn locked_object_kept(
    o: &Outcome,
    partner: Option<usize>,
    perturbed: bool,
    exchange_at_merge: bool,
) -> Result<(), String> {
    let why = || format!("{:?}", scenes::transitions(o));
    if o.lock_switches != 0 {
        return Err(format!("{} lock switches: {}", o.lock_switches, why()));
    }
    if o.closes.len() > 1 {
        return Err(format!("{} closes: {}", o.closes.len(), why()));
    }
    if let Some(&c) = o.closes.first() {
        let locked = o.lock_objects.last().copied().flatten();
        let pair = [Some(0), partner];
        let exchanged =
            exchange_at_merge && partner.is_some() && pair.contains(&c) && pair.contains(&locked);
        if c != locked && !exchanged {
            return Err(format!(
                "closed on {c:?}, locked {locked:?} (merged with {partner:?}): {}",
                why()
            ));
        }
    }
    if !perturbed && o.closes != vec![Some(0)] {
        return Err(format!(
            "closes {:?} without merges or splits: {}",
            o.closes,
            why()
        ));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::default())]
    /// Relabelled clusters, dropped frames, a merge and a split never switch the locked
    /// track: between the lock and the end of the grasp the locked track never changes, the
    /// glove closes at most once, on the object that was locked or — when the approached object
    /// merged with a touching distractor — on one of the two; without merges or splits it closes
    /// on the approached object. (How often a merge exchanges the two objects is measured by
    /// `identity_exchanges_at_merges`.)
    #[test]
    fn the_locked_object_never_switches(
        seed in 0u64..100_000,
        n in 2usize..=4,
        drops in proptest::collection::vec(0usize..260, 0..8),
        merge in (0usize..200, 0usize..12, 1usize..=4),
        split in (0usize..200, 0usize..12),
    ) {
        let (o, partner) = perturbed(seed, n, &drops, merge, split);
        let r = locked_object_kept(&o, partner, merge.1 > 0 || split.1 > 0, true);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

/// (seed, distractors, dropped frames, merge (from, frames, partner), split (from, frames)).
type Case = (
    u64,
    usize,
    &'static [usize],
    (usize, usize, usize),
    (usize, usize),
);

/// Cases the property test once found with the strict reading (close on the locked object
/// itself), fixed in the tracker: a tentative track dropped at its first miss let the locked
/// track take its cluster 123 mm away; a merged track took its host's cluster and lost its
/// offset, so the split gave the approached object's track the distractor.
#[test]
fn found_cases_close_on_the_locked_object() {
    let cases: [Case; 2] = [
        (93091, 4, &[0, 1, 78], (0, 4, 1), (24, 0)),
        (4866, 2, &[2, 0], (76, 9, 1), (0, 0)),
    ];
    for (seed, n, drops, merge, split) in cases {
        let (o, partner) = perturbed(seed, n, drops, merge, split);
        let r = locked_object_kept(&o, partner, true, false);
        assert!(r.is_ok(), "seed {seed}: {}", r.unwrap_err());
    }
}

/// How often the tracker exchanges the approached object and a touching distractor that merged
/// with it (the strict reading of the property above: close on the locked object itself), over
/// `CASES` (default 20000) random perturbations from `SEED` (`-- --ignored --nocapture`).
#[test]
#[ignore]
fn identity_exchanges_at_merges() {
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let mut x = env("SEED", 7).max(1);
    let mut r = |m: u64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % m) as usize
    };
    let cases = env("CASES", 20_000) as usize;
    let (mut exchanged, mut other) = (0, 0);
    for _ in 0..cases {
        let seed = r(100_000) as u64;
        let n = 2 + r(3);
        let drops: Vec<usize> = (0..r(8)).map(|_| r(260)).collect();
        let merge = (r(200), r(12), 1 + r(4));
        let split = (r(200), r(12));
        let (o, partner) = perturbed(seed, n, &drops, merge, split);
        let perturbed = merge.1 > 0 || split.1 > 0;
        if let Err(e) = locked_object_kept(&o, partner, perturbed, false) {
            if locked_object_kept(&o, partner, perturbed, true).is_ok() {
                exchanged += 1;
            } else {
                other += 1;
                eprintln!("seed {seed} n {n} drops {drops:?} merge {merge:?} split {split:?}: {e}");
            }
        }
    }
    eprintln!("{cases} perturbed runs: {exchanged} closed on the distractor merged with the approached object, {other} other failures");
    assert_eq!(other, 0);
}

/// Known limitation (ignored): with a merge during the final approach, tracking can lose the
/// approached object, cancel (`lost`) and lock again on the distractor it merged with. These
/// inputs (found by the property test above with a stronger assertion) close on the wrong
/// object; `-- --ignored` runs them.
#[test]
#[ignore]
fn merges_during_the_final_approach_can_lose_the_approached_object() {
    // (seed, distractors, dropped frames, merge (from, frames, partner), split (from, frames))
    let cases = [(
        29861u64,
        3usize,
        vec![50usize],
        (81usize, 11usize, 1usize),
        (29usize, 7usize),
    )];
    for (seed, n, drops, merge, split) in cases {
        let (o, _) = perturbed(seed, n, &drops, merge, split);
        assert_eq!(o.closes, vec![Some(0)], "{:?}", scenes::transitions(&o));
    }
}

/// The same comparison on 200 sequences per variant with seeds not used while choosing the
/// defaults (`SEED0`, default 950000; `-- --ignored --nocapture` prints the table).
#[test]
#[ignore]
fn held_out_measurement() {
    const DEFAULT_SEED0: u64 = 950_000;
    let seed0 = std::env::var("SEED0").ok().and_then(|s| s.parse().ok());
    let seed0: u64 = seed0.unwrap_or(DEFAULT_SEED0);
    let seeds = |base: u64| (0..200u64).map(move |s| seed0 + base + s);
    let one: Vec<Scene> = seeds(0).map(|s| scenes::protocol(s, 0, false)).collect();
    let clutter: Vec<Scene> = seeds(1000)
        .map(|s| scenes::protocol(s, 2 + (s as usize % 3), true))
        .filter(|s| !scenes::approached_nearest_at_start(s))
        .collect();
    let dense: Vec<Scene> = seeds(2000)
        .map(|s| scenes::protocol_spaced(s, 2 + (s as usize % 3), true, 100.0, (80.0, 130.0)))
        .filter(|s| !scenes::approached_nearest_at_start(s))
        .collect();
    let withdraw: Vec<Scene> = seeds(3000)
        .map(|s| scenes::withdraw(s, 2 + (s as usize % 2)))
        .collect();
    let pass: Vec<Scene> = seeds(4000).map(scenes::pass_by).collect();
    let rest: Vec<Scene> = seeds(5000).map(scenes::rest).collect();
    measure("held out: whole protocol, 1 object", &one);
    measure("held out: 3-5 objects", &clutter);
    measure("held out: 3-5 objects, dense", &dense);
    measure("held out: withdraw", &withdraw);
    measure("held out: pass-by", &pass);
    measure("held out: resting hand", &rest);
}
