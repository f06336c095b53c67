//! The rig's sources together: magnets (exact cylinders, tabulated, or their dipoles), the
//! electromagnet's uniform field and the room's known uniform background, superposed.

use std::sync::Arc;

use nalgebra::{Point3, Vector3};

use super::{
    CylinderMagnet, CylinderTable, Dipole, FieldSample, FieldSource, TabulatedCylinder,
    UniformField,
};

/// `magnet` through `table`.
fn tabulated<'a>(magnet: &'a CylinderMagnet, table: &'a CylinderTable) -> TabulatedCylinder<'a> {
    TabulatedCylinder { magnet, table }
}

/// Which model stands for each permanent magnet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FieldModel {
    /// The exact field of the uniformly magnetised cylinder.
    #[default]
    Exact,
    /// A point dipole of the same moment at the magnet's centre.
    Dipole,
    /// The exact field interpolated from a table ([`super::CylinderTable`]): within 1e-6
    /// (B) and 5e-5 (gradient) of the exact one, relative, beyond the rig's 3 mm gap;
    /// several times faster; exact within 1 mm of the magnet and far from it.
    Tabulated,
}

impl std::str::FromStr for FieldModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "exact" => Ok(Self::Exact),
            "dipole" => Ok(Self::Dipole),
            "tabulated" => Ok(Self::Tabulated),
            other => Err(format!(
                "unknown field model `{other}`; use `exact`, `tabulated` or `dipole`"
            )),
        }
    }
}

impl std::fmt::Display for FieldModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Exact => "exact",
            Self::Dipole => "dipole",
            Self::Tabulated => "tabulated",
        })
    }
}

/// Any number of permanent magnets plus the electromagnet, itself a [`FieldSource`].
///
/// ```
/// use magplan::field::{CylinderMagnet, FieldModel, FieldSource, Sources, UniformField};
/// use nalgebra::{Point3, Vector3};
/// let magnet = CylinderMagnet::new(Point3::new(0.0, -0.02, 0.0), Vector3::y(), 3.5e-3, 7e-3, 1.42).unwrap();
/// let em = UniformField::everywhere(Vector3::new(2e-3, 0.0, 0.0));
/// let rig = Sources::new(vec![magnet.clone()], em, FieldModel::Exact);
/// let p = Point3::origin();
/// assert_eq!(rig.field(&p), magnet.field(&p) + em.b);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Sources {
    magnets: Vec<CylinderMagnet>,
    dipoles: Vec<Dipole>,
    /// Each magnet's table, for [`FieldModel::Tabulated`] (empty otherwise).
    tables: Vec<Arc<CylinderTable>>,
    electromagnet: UniformField,
    /// The room's known uniform background field (T), everywhere (SPEC §8).
    background: Vector3<f64>,
    model: FieldModel,
}

impl Sources {
    /// The sum of `magnets` (modelled by `model`) and `electromagnet`.
    pub fn new(
        magnets: Vec<CylinderMagnet>,
        electromagnet: UniformField,
        model: FieldModel,
    ) -> Self {
        let dipoles = magnets.iter().map(Dipole::from).collect();
        Self {
            magnets,
            dipoles,
            tables: Vec::new(),
            electromagnet,
            background: Vector3::zeros(),
            model: FieldModel::Exact,
        }
        .with_model(model)
    }

    /// The same sources with a known uniform background field `b` (T) added everywhere,
    /// not only inside the electromagnet's sphere: the room's field as measured in the lab
    /// (`background_field_mT` of `uncertainty.json`, SPEC §8). It replaces any background
    /// set before.
    ///
    /// ```
    /// use magplan::field::{FieldModel, FieldSource, Sources, UniformField};
    /// use nalgebra::{Point3, Vector3};
    /// let earth = Vector3::new(20e-6, -15e-6, 0.0);
    /// let rig = Sources::new(vec![], UniformField::everywhere(Vector3::zeros()), FieldModel::Exact)
    ///     .with_background(earth);
    /// assert_eq!(rig.field(&Point3::new(1.0, 0.0, 0.0)), earth);
    /// ```
    pub fn with_background(mut self, b: Vector3<f64>) -> Self {
        self.background = b;
        self
    }

    /// The known background field, T.
    pub fn background(&self) -> Vector3<f64> {
        self.background
    }

    /// The same sources under another magnet model.
    pub fn with_model(mut self, model: FieldModel) -> Self {
        self.model = model;
        self.tables = match model {
            FieldModel::Tabulated => self
                .magnets
                .iter()
                .map(|m| CylinderTable::shared(m.diameter(), m.length()))
                .collect(),
            _ => Vec::new(),
        };
        self
    }

    /// The same sources with the electromagnet's uniform region set to the sphere of
    /// `radius` (m) about `center` (the rig's, SPEC §3).
    pub fn with_electromagnet_region(mut self, center: Point3<f64>, radius: f64) -> Self {
        self.electromagnet.center = center;
        self.electromagnet.radius = radius;
        self
    }

    /// The permanent magnets.
    pub fn magnets(&self) -> &[CylinderMagnet] {
        &self.magnets
    }

    /// The electromagnet's uniform field.
    pub fn electromagnet(&self) -> &UniformField {
        &self.electromagnet
    }

    /// The magnet model in use.
    pub fn model(&self) -> FieldModel {
        self.model
    }

    fn magnet_sources(&self) -> Box<dyn Iterator<Item = &dyn FieldSource> + '_> {
        match self.model {
            // The table is valid wherever the exact model is (it falls back to it near
            // the surface).
            FieldModel::Exact | FieldModel::Tabulated => {
                Box::new(self.magnets.iter().map(|m| m as &dyn FieldSource))
            }
            FieldModel::Dipole => Box::new(self.dipoles.iter().map(|d| d as &dyn FieldSource)),
        }
    }
}

impl FieldSource for Sources {
    fn field(&self, p: &Point3<f64>) -> Vector3<f64> {
        let mut b = self.electromagnet.b + self.background;
        match self.model {
            FieldModel::Exact => self.magnets.iter().for_each(|m| b += m.field(p)),
            FieldModel::Dipole => self.dipoles.iter().for_each(|d| b += d.field(p)),
            FieldModel::Tabulated => self
                .magnets
                .iter()
                .zip(&self.tables)
                .for_each(|(m, t)| b += tabulated(m, t).field(p)),
        }
        b
    }

    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        let mut s = self.electromagnet.field_and_gradient(p);
        s.b += self.background;
        match self.model {
            FieldModel::Exact => self
                .magnets
                .iter()
                .for_each(|m| s += m.field_and_gradient(p)),
            FieldModel::Dipole => self
                .dipoles
                .iter()
                .for_each(|d| s += d.field_and_gradient(p)),
            FieldModel::Tabulated => self
                .magnets
                .iter()
                .zip(&self.tables)
                .for_each(|(m, t)| s += tabulated(m, t).field_and_gradient(p)),
        }
        s
    }

    /// Valid where every magnet's model is valid and, if the electromagnet is on, inside
    /// its uniform sphere (the background is valid everywhere).
    fn is_valid_at(&self, p: &Point3<f64>) -> bool {
        let em_ok = self.electromagnet.b == Vector3::zeros() || self.electromagnet.is_valid_at(p);
        em_ok && self.magnet_sources().all(|s| s.is_valid_at(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_magnets(model: FieldModel) -> Sources {
        let m1 = CylinderMagnet::new(
            Point3::new(0.01, 0.0, 0.0),
            Vector3::y(),
            3.5e-3,
            7e-3,
            1.42,
        )
        .unwrap();
        let m2 = CylinderMagnet::new(
            Point3::new(-0.01, 0.0, 0.0),
            -Vector3::x(),
            3.5e-3,
            7e-3,
            1.42,
        )
        .unwrap();
        let em = UniformField {
            b: Vector3::new(0.0, 0.0, 5e-3),
            center: Point3::origin(),
            radius: 0.015,
        };
        Sources::new(vec![m1, m2], em, model)
    }

    #[test]
    fn superposes_each_source_under_the_chosen_model() {
        let p = Point3::new(0.002, 0.004, 0.001);
        for model in [FieldModel::Exact, FieldModel::Dipole, FieldModel::Tabulated] {
            let rig = two_magnets(model);
            let mut expect = FieldSample {
                b: rig.electromagnet().b,
                gradient: nalgebra::Matrix3::zeros(),
            };
            for m in rig.magnets() {
                expect += match model {
                    FieldModel::Exact => m.field_and_gradient(&p),
                    FieldModel::Dipole => Dipole::from(m).field_and_gradient(&p),
                    FieldModel::Tabulated => {
                        tabulated(m, &CylinderTable::shared(m.diameter(), m.length()))
                            .field_and_gradient(&p)
                    }
                };
            }
            assert_eq!(rig.field_and_gradient(&p), expect);
            // The field-only path runs on plain f64s: the same up to rounding.
            assert!((rig.field(&p) - expect.b).norm() < 1e-14 * expect.b.norm());
        }
        let exact = two_magnets(FieldModel::Exact).field(&p);
        assert_ne!(exact, two_magnets(FieldModel::Dipole).field(&p));
    }

    #[test]
    fn validity_combines_the_em_sphere_and_the_magnets() {
        let rig = two_magnets(FieldModel::Exact);
        assert!(rig.is_valid_at(&Point3::origin()));
        assert!(
            !rig.is_valid_at(&Point3::new(0.0, 0.02, 0.0)),
            "outside the EM sphere"
        );
        assert!(
            !rig.is_valid_at(&Point3::new(0.01 + 1.75e-3, 0.0, 0.0)),
            "magnet surface"
        );
        let em_off = Sources::new(
            rig.magnets().to_vec(),
            UniformField::everywhere(Vector3::zeros()),
            FieldModel::Exact,
        )
        .with_electromagnet_region(Point3::origin(), 0.001);
        assert!(em_off.is_valid_at(&Point3::new(0.0, 0.02, 0.0)));
    }

    #[test]
    fn a_background_is_the_electromagnets_field_inside_its_sphere_and_acts_outside_it() {
        let b = Vector3::new(0.04e-3, -0.03e-3, 0.0);
        let magnets = two_magnets(FieldModel::Exact).magnets().to_vec();
        let sphere = |field: Vector3<f64>| UniformField {
            b: field,
            center: Point3::origin(),
            radius: 0.015,
        };
        let off = Sources::new(magnets.clone(), sphere(Vector3::zeros()), FieldModel::Exact);
        let with_em = Sources::new(magnets.clone(), sphere(b), FieldModel::Exact);
        let with_background = off.clone().with_background(b);
        assert_eq!(with_background.background(), b);
        let inside = Point3::new(0.002, 0.004, 0.001);
        let (e, g) = (
            with_em.field_and_gradient(&inside),
            with_background.field_and_gradient(&inside),
        );
        assert!((e.b - g.b).norm() <= 1e-15 * e.b.norm(), "{e:?} vs {g:?}");
        assert_eq!(e.gradient, g.gradient);
        assert!((with_background.field(&inside) - e.b).norm() <= 1e-15 * e.b.norm());
        // Outside the sphere the background still adds, and the model stays valid there.
        let outside = Point3::new(0.0, 0.03, 0.0);
        let delta = with_background.field(&outside) - off.field(&outside);
        assert!((delta - b).norm() < 1e-18, "{delta:?}");
        assert!(with_background.is_valid_at(&outside) && !with_em.is_valid_at(&outside));
        for model in [FieldModel::Dipole, FieldModel::Tabulated] {
            let plain = off.clone().with_model(model);
            let shifted = plain.clone().with_background(b);
            let d = shifted.field_and_gradient(&outside).b - plain.field_and_gradient(&outside).b;
            assert!((d - b).norm() < 1e-18, "{model}: {d:?}");
        }
    }

    #[test]
    fn model_names_parse_and_print() {
        for m in [FieldModel::Exact, FieldModel::Dipole] {
            assert_eq!(m.to_string().parse::<FieldModel>().unwrap(), m);
        }
        assert!(
            "solenoid"
                .parse::<FieldModel>()
                .unwrap_err()
                .contains("exact")
        );
    }
}
