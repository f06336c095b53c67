//! A database's summary (`magplan db info`): entries per family, classes reached, TDA
//! range per class, and what the sweep kept out.

use serde::Serialize;

use super::entry::{Entry, Family, Provenance};
use super::store::{Database, FORMAT_VERSION, ModelSettings};
use super::sweep::RejectionCounts;

/// TDA range of one class within a set of entries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassRange {
    /// Body-shape class 1-10.
    pub class: u8,
    /// Entries of that class.
    pub entries: u64,
    /// Smallest and largest TDA, degrees.
    pub tda_range_deg: [f64; 2],
}

/// One family's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyInfo {
    /// The family.
    pub family: Family,
    /// Entries of the family in the database (simulated, mirrored and measured).
    pub entries: u64,
    /// Simulated (solved) entries.
    pub simulated: u64,
    /// Mirror entries.
    pub mirrored: u64,
    /// Measured (imported) entries.
    pub measured: u64,
    /// Conditions the sweep tried.
    pub conditions: u64,
    /// Conditions kept out, by reason.
    pub rejected: RejectionCounts,
    /// The classes reached, ascending.
    pub classes: Vec<u8>,
    /// TDA range per class reached.
    pub per_class: Vec<ClassRange>,
}

/// The whole database's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Info {
    /// `magplan.shape-db/<version>`.
    pub format: String,
    /// magplan version that built it.
    pub magplan_version: String,
    /// All entries.
    pub entries: u64,
    /// Model settings it was built with.
    pub model: ModelSettings,
    /// Per family, in [`Family::ALL`] order (families without entries or conditions are left out).
    pub families: Vec<FamilyInfo>,
    /// Classes reached by any family, with TDA ranges.
    pub classes: Vec<ClassRange>,
}

/// Class ranges over a set of entries, ascending by class.
pub fn class_ranges<'a>(entries: impl IntoIterator<Item = &'a Entry>) -> Vec<ClassRange> {
    let mut ranges: Vec<Option<ClassRange>> = vec![None; 10];
    for e in entries {
        if !(1..=10).contains(&e.class) || !e.tda_deg.is_finite() {
            continue;
        }
        let slot = &mut ranges[usize::from(e.class - 1)];
        match slot {
            Some(r) => {
                r.entries += 1;
                r.tda_range_deg[0] = r.tda_range_deg[0].min(e.tda_deg);
                r.tda_range_deg[1] = r.tda_range_deg[1].max(e.tda_deg);
            }
            None => {
                *slot = Some(ClassRange {
                    class: e.class,
                    entries: 1,
                    tda_range_deg: [e.tda_deg, e.tda_deg],
                })
            }
        }
    }
    ranges.into_iter().flatten().collect()
}

impl Database {
    /// The summary `magplan db info` prints.
    pub fn info(&self) -> Info {
        let families = Family::ALL
            .into_iter()
            .filter_map(|family| {
                let of: Vec<&Entry> = self.entries.iter().filter(|e| e.family == family).collect();
                let summary = self.header.families.iter().find(|s| s.family == family);
                if of.is_empty() && summary.is_none() {
                    return None;
                }
                let count = |p: Provenance| of.iter().filter(|e| e.provenance == p).count() as u64;
                let per_class = class_ranges(of.iter().copied());
                Some(FamilyInfo {
                    family,
                    entries: of.len() as u64,
                    simulated: count(Provenance::Simulated),
                    mirrored: count(Provenance::SimulatedMirror),
                    measured: count(Provenance::Measured),
                    conditions: summary.map_or(0, |s| s.conditions),
                    rejected: summary.map_or_else(RejectionCounts::default, |s| s.rejected),
                    classes: per_class.iter().map(|c| c.class).collect(),
                    per_class,
                })
            })
            .collect();
        Info {
            format: format!("magplan.shape-db/{FORMAT_VERSION}"),
            magplan_version: self.header.magplan_version.clone(),
            entries: self.entries.len() as u64,
            model: self.header.model.clone(),
            families,
            classes: class_ranges(&self.entries),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::entry::Actuation;

    #[test]
    fn ranges_per_class_and_family() {
        let e = |family, class, tda_deg, provenance| Entry {
            family,
            actuation: Actuation {
                magnets: vec![],
                em_field_mt: [0.0, 0.0],
            },
            class,
            tda_deg,
            tip_angle_deg: 0.0,
            centerline_mm: vec![],
            provenance,
        };
        let mut db = crate::database::store::tests::sample();
        db.header.families.clear();
        db.entries = vec![
            e(Family::EmOnly, 2, 10.0, Provenance::Simulated),
            e(Family::EmOnly, 2, -4.0, Provenance::SimulatedMirror),
            e(Family::EmOnly, 1, 0.5, Provenance::Simulated),
            e(Family::PushPull, 7, 30.0, Provenance::Measured),
        ];
        let info = db.info();
        assert_eq!(info.entries, 4);
        assert_eq!(info.families.len(), 2);
        let em = &info.families[1];
        assert_eq!(em.family, Family::EmOnly);
        assert_eq!(em.classes, vec![1, 2]);
        assert_eq!(em.per_class[1].tda_range_deg, [-4.0, 10.0]);
        assert_eq!((em.simulated, em.mirrored, em.measured), (2, 1, 0));
        assert_eq!(
            info.classes.iter().map(|c| c.class).collect::<Vec<_>>(),
            vec![1, 2, 7]
        );
        let json = serde_json::to_string(&info).unwrap();
        assert!(json.contains("\"family\":\"push-pull\""), "{json}");
    }
}
