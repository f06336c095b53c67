//! Contact with walls: a one-sided quadratic penalty on every node of the rod that comes
//! closer to a wall than the robot's radius,
//!
//! U = Σ_i k_i/2 · max(0, r − d(x_i))²,  k_i = k · (length of rod node i stands for),
//!
//! with d the signed wall distance (positive in the lumen), r the robot's radius and k a
//! stiffness per unit length. The reaction k_i·φ_i pushes the node back along ∇d; its
//! Hessian is taken Gauss–Newton, k_i ∇d ∇dᵀ (the wall's own curvature term, k_i φ_i ∇∇d,
//! is dropped: φ is micrometres, so it is ~φ/R of the kept term for a wall of radius R).
//!
//! Written by hand rather than taken from a contact library: the rod's unknowns are its
//! element angles, and the penalty must enter the same exact gradient and dense Hessian as
//! the magnetic forces (see [`super::DiscreteRod`]), which no library provides.
//!
//! The default stiffness (1e5 N/m²) holds a distributed push of 0.3 N/m, a magnet 5 mm
//! away pulling the whole free part, to 3 µm of penetration, and 0.1 mN on one node of a
//! 0.5 mm rod (more than any wall force of the shipped plans) to 2 µm. Stiffer walls
//! (1e6) gave the same serpentine plan and left one more of the narrowing phantom's moves
//! unconverged (BENCHMARKS.md).

use nalgebra::{Matrix2, Point2, Vector2};

/// Default penalty stiffness per unit length of rod, N/m².
pub const DEFAULT_CONTACT_STIFFNESS_N_PER_M2: f64 = 1e5;

/// Step of the central differences of [`Walls::wall_normal`]'s default, m.
const NORMAL_STEP_M: f64 = 1e-6;

/// Walls the rod may touch.
pub trait Walls: Sync {
    /// Signed distance from `p` (m) to the nearest wall, m (positive on the free side).
    fn wall_distance(&self, p: &Point2<f64>) -> f64;

    /// Unit gradient of [`Walls::wall_distance`] at `p`: away from the nearest wall. The
    /// default takes central differences of 1 µm (a distance field is 1-Lipschitz, so they
    /// err only where two walls are equally near).
    fn wall_normal(&self, p: &Point2<f64>) -> Vector2<f64> {
        let dx = Vector2::new(NORMAL_STEP_M, 0.0);
        let dy = Vector2::new(0.0, NORMAL_STEP_M);
        let g = Vector2::new(
            self.wall_distance(&(p + dx)) - self.wall_distance(&(p - dx)),
            self.wall_distance(&(p + dy)) - self.wall_distance(&(p - dy)),
        );
        let n = g.norm();
        if n > 0.0 { g / n } else { Vector2::zeros() }
    }

    /// [`Walls::wall_distance`] and [`Walls::wall_normal`] as contact needs them: continuous
    /// in `p` (a fast distance that may jump by a fraction of a micrometre between nearby
    /// points stalls the solver's line search at a stiff wall). Called only within
    /// [`CONTACT_SCREEN_M`] of touching; the default is the two methods.
    fn contact_distance(&self, p: &Point2<f64>) -> (f64, Vector2<f64>) {
        (self.wall_distance(p), self.wall_normal(p))
    }
}

/// Nodes whose [`Walls::wall_distance`] exceeds the contact radius by more than this are
/// not in contact, without asking [`Walls::contact_distance`], m (above the fast distance's
/// error, a fraction of a micrometre).
pub const CONTACT_SCREEN_M: f64 = 10e-6;

/// Contact of the rod with walls (see the module documentation).
#[derive(Clone, Copy)]
pub struct Contact<'a> {
    /// The walls.
    pub walls: &'a dyn Walls,
    /// Distance from a wall at which the rod's centerline touches it: its radius, m.
    pub radius_m: f64,
    /// Penalty stiffness per unit length of rod, N/m².
    pub stiffness_n_per_m2: f64,
}

impl std::fmt::Debug for Contact<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Contact")
            .field("radius_m", &self.radius_m)
            .field("stiffness_n_per_m2", &self.stiffness_n_per_m2)
            .finish_non_exhaustive()
    }
}

/// The nodes' wall distances at one configuration, which bound them at any other (a
/// distance is 1-Lipschitz): a node that cannot have come within reach of a wall since is
/// not queried. One per Newton solve saves most of the queries of its iterations.
#[derive(Debug, Clone)]
pub(crate) struct Screen {
    nodes: Vec<Point2<f64>>,
    distance: Vec<f64>,
}

/// The contact terms at one configuration, per node after the base (node e + 1 ends
/// element e).
#[derive(Debug, Clone, Default)]
pub(crate) struct ContactTerms {
    /// U, J.
    pub energy: f64,
    /// Wall reaction on each node, N (−∇U).
    pub force: Vec<Vector2<f64>>,
    /// Gauss–Newton ∇∇U at each node, N/m.
    pub stiffness: Vec<Matrix2<f64>>,
}

impl Contact<'_> {
    /// The screen of the nodes after the base at one configuration.
    pub(crate) fn screen(&self, nodes: &[Point2<f64>]) -> Screen {
        Screen {
            nodes: nodes.to_vec(),
            distance: nodes.iter().map(|p| self.walls.wall_distance(p)).collect(),
        }
    }

    /// Whether node `e` at `p` may touch a wall, by the screen's bound.
    fn may_touch(&self, screen: Option<&Screen>, e: usize, p: &Point2<f64>) -> bool {
        screen.is_none_or(|s| {
            s.distance[e] - (p - s.nodes[e]).norm() <= self.radius_m + CONTACT_SCREEN_M
        })
    }

    /// The penetration r − d (m) and the wall's normal at `p`, where it is positive.
    fn penetration(&self, p: &Point2<f64>) -> Option<(f64, Vector2<f64>)> {
        if self.walls.wall_distance(p) > self.radius_m + CONTACT_SCREEN_M {
            return None;
        }
        let (d, n) = self.walls.contact_distance(p);
        let phi = self.radius_m - d;
        (phi > 0.0).then_some((phi, n))
    }

    /// Penetration weight of each node after the base: the rod length it stands for
    /// (half of each adjacent element), times the stiffness, N/m.
    fn node_stiffness<'h>(&self, h: &'h [f64]) -> impl Iterator<Item = f64> + 'h {
        let k = self.stiffness_n_per_m2;
        (0..h.len()).map(move |e| {
            let next = h.get(e + 1).copied().unwrap_or(0.0);
            k * 0.5 * (h[e] + next)
        })
    }

    /// U alone, J, for the nodes after the base.
    pub(crate) fn energy(&self, h: &[f64], nodes: &[Point2<f64>], screen: Option<&Screen>) -> f64 {
        self.node_stiffness(h)
            .zip(nodes)
            .enumerate()
            .filter(|(e, (_, p))| self.may_touch(screen, *e, p))
            .map(|(_, (k, p))| {
                self.penetration(p)
                    .map_or(0.0, |(phi, _)| 0.5 * k * phi * phi)
            })
            .sum()
    }

    /// The walls' total reaction on a rod with nodes `nodes` (base first), N: the sum of
    /// the reactions' magnitudes (each node's share of rod length from the node spacing).
    ///
    /// ```
    /// use magplan::rod::{Contact, Walls};
    /// use nalgebra::Point2;
    /// struct Floor;
    /// impl Walls for Floor {
    ///     fn wall_distance(&self, p: &Point2<f64>) -> f64 { p.y }
    /// }
    /// let c = Contact { walls: &Floor, radius_m: 0.3e-3, stiffness_n_per_m2: 1e6 };
    /// // A 2 mm rod lying 0.1 µm into the 0.3 mm contact band; its free nodes stand for 1.5 mm
    /// // of it (the clamped base node takes no reaction).
    /// let nodes: Vec<_> = (0..=2).map(|i| Point2::new(i as f64 * 1e-3, 0.2999e-3)).collect();
    /// assert!((c.total_reaction(&nodes) - 1.5e-3 * 1e6 * 1e-7).abs() < 1e-12);
    /// ```
    pub fn total_reaction(&self, nodes: &[Point2<f64>]) -> f64 {
        let h: Vec<f64> = nodes.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        self.node_stiffness(&h)
            .zip(&nodes[1.min(nodes.len())..])
            .map(|(k, p)| self.penetration(p).map_or(0.0, |(phi, _)| k * phi))
            .sum()
    }

    /// U, the reactions and the Gauss–Newton stiffnesses for the nodes after the base.
    pub(crate) fn terms(
        &self,
        h: &[f64],
        nodes: &[Point2<f64>],
        screen: Option<&Screen>,
    ) -> ContactTerms {
        let mut t = ContactTerms {
            energy: 0.0,
            force: vec![Vector2::zeros(); h.len()],
            stiffness: vec![Matrix2::zeros(); h.len()],
        };
        for (e, (k, p)) in self.node_stiffness(h).zip(nodes).enumerate() {
            if !self.may_touch(screen, e, p) {
                continue;
            }
            if let Some((phi, n)) = self.penetration(p) {
                t.energy += 0.5 * k * phi * phi;
                t.force[e] = k * phi * n;
                t.stiffness[e] = k * n * n.transpose();
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The half-plane y < `wall` is solid.
    struct Floor(f64);
    impl Walls for Floor {
        fn wall_distance(&self, p: &Point2<f64>) -> f64 {
            p.y - self.0
        }
    }

    #[test]
    fn only_nodes_within_the_radius_are_pushed_and_along_the_normal() {
        let c = Contact {
            walls: &Floor(0.0),
            radius_m: 0.3e-3,
            stiffness_n_per_m2: 1e6,
        };
        let h = [1e-3, 1e-3];
        let nodes = [Point2::new(0.0, 0.2e-3), Point2::new(1e-3, 0.5e-3)];
        let t = c.terms(&h, &nodes, None);
        // Node 1 stands for 1 mm of rod (half of each element), the tip for half of one.
        assert!((t.force[0] - Vector2::new(0.0, 1e6 * 1e-3 * 0.1e-3)).norm() < 1e-12);
        assert_eq!(t.force[1], Vector2::zeros());
        assert!((t.energy - 0.5 * 1e3 * 1e-8).abs() < 1e-15);
        assert!((c.energy(&h, &nodes, None) - t.energy).abs() < 1e-18);
        // A screen taken elsewhere only skips nodes that cannot have reached the wall.
        let screen = c.screen(&[Point2::new(0.0, 1e-3), Point2::new(1e-3, 3e-3)]);
        assert_eq!(c.terms(&h, &nodes, Some(&screen)).force, t.force);
        let far = c.screen(&[Point2::new(0.0, 5e-3), Point2::new(1e-3, 5e-3)]);
        let moved = [Point2::new(0.0, 5e-3), Point2::new(1e-3, 0.1e-3)];
        assert!(c.terms(&h, &moved, Some(&far)).force[1].y > 0.0);
        assert!((t.stiffness[0] - Matrix2::new(0.0, 0.0, 0.0, 1e3)).norm() < 1e-6);
    }

    #[test]
    fn the_default_normal_is_the_distance_gradient() {
        struct Disc;
        impl Walls for Disc {
            fn wall_distance(&self, p: &Point2<f64>) -> f64 {
                3e-3 - p.coords.norm()
            }
        }
        let n = Disc.wall_normal(&Point2::new(2e-3, 1e-3));
        let expect = -Vector2::new(2.0, 1.0).normalize();
        assert!((n - expect).norm() < 1e-6, "{n} vs {expect}");
    }
}
