//! [`FaultSet`]: a set of faults as a bit set.

use serde::{Deserialize, Serialize};

use super::Fault;

/// A set of faults (a bit set; serialises as a list).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "Vec<Fault>", into = "Vec<Fault>")]
pub struct FaultSet(u32);

impl FaultSet {
    /// The empty set.
    pub const EMPTY: FaultSet = FaultSet(0);

    /// Whether `f` is in the set.
    pub fn contains(self, f: Fault) -> bool {
        self.0 & f.bit() != 0
    }
    /// Adds `f`.
    pub fn insert(&mut self, f: Fault) {
        self.0 |= f.bit();
    }
    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// The union of two sets.
    pub fn union(self, other: FaultSet) -> FaultSet {
        FaultSet(self.0 | other.0)
    }
    /// The faults in the set, in [`Fault::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Fault> {
        Fault::ALL.into_iter().filter(move |f| self.contains(*f))
    }
}

impl From<Vec<Fault>> for FaultSet {
    fn from(v: Vec<Fault>) -> Self {
        let mut s = FaultSet::EMPTY;
        for f in v {
            s.insert(f);
        }
        s
    }
}

impl From<FaultSet> for Vec<Fault> {
    fn from(s: FaultSet) -> Self {
        s.iter().collect()
    }
}
