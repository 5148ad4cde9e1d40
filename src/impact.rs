//! Impact index and solution state (MODEL.md §6).

use serde::{Serialize, Serializer};
use std::collections::BTreeSet;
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
    /// Classify by the table of MODEL.md §6.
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

/// State `n/I` of a point of a parameter plane: the number of coexisting stable periodic
/// solutions and the set of their impact indices (MODEL.md §6).
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct State {
    pub n: usize,
    pub impacts: BTreeSet<Impact>,
}

impl State {
    /// State from the impact indices of the stable solutions present.
    pub fn from_solutions(impacts: impl IntoIterator<Item = Impact>) -> State {
        let mut n = 0;
        let mut set = BTreeSet::new();
        for i in impacts {
            n += 1;
            set.insert(i);
        }
        State { n, impacts: set }
    }

    /// Safe operation: exactly one stable solution, without impact.
    pub fn is_safe(&self) -> bool {
        self.n == 1 && self.impacts.len() == 1 && self.impacts.contains(&Impact::None)
    }

    /// Label such as `1/0`, `2/0-1`, `0/-`.
    pub fn label(&self) -> String {
        let imp = if self.impacts.is_empty() {
            "-".to_string()
        } else {
            self.impacts
                .iter()
                .map(|i| i.label())
                .collect::<Vec<_>>()
                .join("-")
        };
        format!("{}/{}", self.n, imp)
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
