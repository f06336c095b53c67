//! A straight test lumen for the planner's unit tests.

use nalgebra::Point2;

use super::insertion::Lumen;
use crate::phantom::Centerline;
use crate::rod::Walls;

/// A straight 6 mm channel along x from `x0` (m), 80 mm long, sampled every 1 mm.
pub(crate) struct Channel(Centerline);

impl Channel {
    pub(crate) fn new(x0: f64) -> Self {
        let pts: Vec<Point2<f64>> = (0..=80)
            .map(|i| Point2::new(x0 + i as f64 * 1e-3, 0.0))
            .collect();
        Self(Centerline::from_points(pts, vec![3e-3; 81]))
    }
}

impl Lumen for Channel {
    fn centerline(&self) -> &Centerline {
        &self.0
    }
}

impl Walls for Channel {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        3e-3 - p.y.abs()
    }
}

/// The default robot and rig in a [`Channel`], for tests at the evaluator's level.
pub(crate) struct ChannelBench {
    pub(crate) lumen: Channel,
    pub(crate) robot: crate::rod::Robot,
    pub(crate) rig: crate::rig::Rig,
}

impl ChannelBench {
    pub(crate) fn new(x0: f64) -> Self {
        Self {
            lumen: Channel::new(x0),
            robot: Default::default(),
            rig: Default::default(),
        }
    }

    pub(crate) fn evaluator(
        &self,
        solver: crate::rod::SolverSettings,
        model: crate::field::FieldModel,
    ) -> super::evaluate::Evaluator<'_> {
        super::evaluate::Evaluator::new(&self.robot, &self.rig, &self.lumen, solver, model)
    }

    /// Dipole-field evaluators with elements of at most `h` (m): the rod passing through
    /// the walls, and the rod the walls push back.
    pub(crate) fn free_and_walled(
        &self,
        h: f64,
    ) -> (
        super::evaluate::Evaluator<'_>,
        super::evaluate::Evaluator<'_>,
    ) {
        let free = self.evaluator(solver_with_elements_of(h), crate::field::FieldModel::Dipole);
        (
            free,
            super::evaluate::Evaluator {
                walls: true,
                ..free
            },
        )
    }
}

/// The default solver with elements of at most `h` (m).
pub(crate) fn solver_with_elements_of(h: f64) -> crate::rod::SolverSettings {
    crate::rod::SolverSettings {
        discretisation: crate::rod::Discretisation {
            max_element_length_m: h,
            min_elements: 4,
        },
        ..Default::default()
    }
}

/// One magnet 10 mm below a [`Channel`]'s axis near the tip of a robot inserted 50 mm: it
/// pulls the free part down through the wall (at y = −3 mm) unless the wall pushes back.
pub(crate) fn pull_through_wall() -> super::condition::Condition {
    super::condition::Condition {
        magnets: vec![super::condition::PlacedMagnet {
            arm: 0,
            center: nalgebra::Point3::new(0.045, -0.010, 0.0),
            angle: std::f64::consts::FRAC_PI_2,
        }],
        em: nalgebra::Vector2::zeros(),
    }
}
