//! Impact index and solution state (docs/model.md §6).

use serde::{Serialize, Serializer};
use std::fmt;

/// Tooth-impact index of one periodic solution, from the extremes of λ over a period.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Impact {
    /// I = 0: λmin > b, the teeth never separate.
    None,
    /// I = 1: λmin ≤ b < λmax and λmin ≥ −b: separation, drive side only (single-sided impact).
    Single,
    /// I = 2: λmin < −b and λmax > b: back-side contact (double-sided impact).
    Double,
    /// λmax ≤ b: the teeth never touch on the drive side (reported separately, label `F`).
    NoDriveContact,
}

impl Impact {
    /// Classify by the table of docs/model.md §6.
    pub fn classify(lambda_min: f64, lambda_max: f64, b: f64) -> Impact {
        if lambda_max <= b {
            Impact::NoDriveContact
        } else if lambda_min > b {
            Impact::None
        } else if lambda_min >= -b {
            Impact::Single
        } else {
            Impact::Double
        }
    }

    /// Numeric index I (0, 1, 2), `None` for no drive contact.
    pub fn index(self) -> Option<u8> {
        match self {
            Impact::None => Some(0),
            Impact::Single => Some(1),
            Impact::Double => Some(2),
            Impact::NoDriveContact => None,
        }
    }

    /// Label used in CSV files and state labels: `0`, `1`, `2` or `F`.
    pub fn label(self) -> &'static str {
        match self {
            Impact::None => "0",
            Impact::Single => "1",
            Impact::Double => "2",
            Impact::NoDriveContact => "F",
        }
    }

    /// Whether the teeth separate at all (I ≥ 1 or no drive contact).
    pub fn impacts(self) -> bool {
        self != Impact::None
    }
}

impl fmt::Display for Impact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

impl Serialize for Impact {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.index() {
            Some(i) => s.serialize_u8(i),
            None => s.serialize_str("F"),
        }
    }
}

impl Impact {
    const ALL: [Impact; 4] = [
        Impact::None,
        Impact::Single,
        Impact::Double,
        Impact::NoDriveContact,
    ];

    fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// A set of impact indices (ordered as 0, 1, 2, F), stored as bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct ImpactSet(u8);

impl ImpactSet {
    pub fn insert(&mut self, i: Impact) {
        self.0 |= i.bit();
    }
    pub fn contains(&self, i: Impact) -> bool {
        self.0 & i.bit() != 0
    }
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
    pub fn len(&self) -> usize {
        self.0.count_ones() as usize
    }
    /// The members in order 0, 1, 2, F.
    pub fn iter(&self) -> impl Iterator<Item = Impact> + '_ {
        Impact::ALL.into_iter().filter(|i| self.contains(*i))
    }
}

/// State `n/I` of a point of a parameter plane: the number of coexisting stable periodic
/// solutions and the set of their impact indices (docs/model.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct State {
    pub n: usize,
    pub impacts: ImpactSet,
}

impl State {
    /// State from the impact indices of the stable solutions present.
    pub fn from_solutions(impacts: impl IntoIterator<Item = Impact>) -> State {
        let mut s = State::default();
        for i in impacts {
            s.add(i);
        }
        s
    }

    /// One more stable solution, with impact index `i`.
    pub fn add(&mut self, i: Impact) {
        self.n += 1;
        self.impacts.insert(i);
    }

    /// Safe operation: exactly one stable solution, without impact.
    pub fn is_safe(&self) -> bool {
        self.n == 1 && self.impacts.len() == 1 && self.impacts.contains(Impact::None)
    }

    /// The impact part of the label: `0`, `0-1`, … or `-` when there is no stable solution.
    pub fn impacts_label(&self) -> String {
        if self.impacts.is_empty() {
            "-".to_string()
        } else {
            self.impacts
                .iter()
                .map(|i| i.label())
                .collect::<Vec<_>>()
                .join("-")
        }
    }

    /// Label such as `1/0`, `2/0-1`, `0/-`.
    pub fn label(&self) -> String {
        format!("{}/{}", self.n, self.impacts_label())
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_of_model_section_6() {
        let b = 1.0;
        assert_eq!(Impact::classify(1.2, 1.8, b), Impact::None);
        assert_eq!(Impact::classify(1.0, 1.8, b), Impact::Single);
        assert_eq!(Impact::classify(-1.0, 1.8, b), Impact::Single);
        assert_eq!(Impact::classify(-1.01, 1.8, b), Impact::Double);
        assert_eq!(Impact::classify(-0.5, 0.9, b), Impact::NoDriveContact);
    }

    #[test]
    fn labels() {
        let s = State::from_solutions([Impact::Single, Impact::None]);
        assert_eq!(s.label(), "2/0-1");
        assert_eq!(State::default().label(), "0/-");
        assert!(State::from_solutions([Impact::None]).is_safe());
        assert!(!State::from_solutions([Impact::None, Impact::None]).is_safe());
    }
}
