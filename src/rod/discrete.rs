//! The discretised rod: the free part cut into elements of constant tangent angle, its
//! energy, exact gradient and Hessian in a field.
//!
//! Unknowns are the absolute tangent angles θ_j of N elements (lengths h_j, base first).
//! Nodes are x_0 = base and x_{j+1} = x_j + h_j t(θ_j), t = (cos θ, sin θ). The energy is
//!
//! Π(θ) = Σ_j k_j/2 (θ_j − θ_{j−1})² − λ Σ_j m_j(θ_j)·B(p_j(θ)),
//!
//! with θ_{−1} the clamped base heading, k_j the rotational stiffness joining the middles
//! of elements j−1 and j (series springs: 1/k_j = h_{j−1}/(2EI_{j−1}) + h_j/(2EI_j), and
//! k_0 = 2EI_0/h_0 to the clamp), m_j = A M h_j (cos(θ_j+α_j), sin(θ_j+α_j)) the element's
//! moment, p_j = x_j + h_j/2 t(θ_j) its midpoint (midpoint quadrature) and λ a load scale
//! for continuation (1 is the physical load). This is the cell-centred finite-difference
//! scheme of the elastica: second order in h. Because p_j depends on all θ_i with i ≤ j, the
//! magnetic force (m·∇)B enters the gradient and the Hessian is dense.
//!
//! Hessian: every term is exact except ∇∇(m·B), which the field sources do not provide;
//! it is taken by forward differences of their exact gradient with a step δ (default
//! 0.1 µm), two extra gradient evaluations per element. With field length scales ℓ ≥ 1 mm
//! (the rig keeps magnets ≥ 3 mm from the robot) the truncation error is δ/ℓ ≲ 1e-4 of
//! that one term and the round-off ε_field·ℓ/δ ≲ 1e-6 for fields accurate to 1e-13; the
//! gradient, which decides the solution, stays exact, so the error only slows Newton's
//! quadratic convergence imperceptibly and cannot shift an equilibrium. (Central
//! differences would cost four evaluations for an accuracy no decision here needs.)

use nalgebra::{DMatrix, DVector, Matrix2, Point2, Point3, Vector2};

use super::Robot;
use super::contact::{Contact, ContactTerms, Screen};
use crate::field::FieldSource;

/// The clamp at the base of the free part: position (m) and tangent heading (rad, CCW from
/// +x), in the phantom frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BasePose {
    /// Position of the clamp, m.
    pub position: Point2<f64>,
    /// Heading of the tangent at the clamp, rad.
    pub heading_rad: f64,
}

impl BasePose {
    /// A base at `position` (m) with heading `heading_rad`.
    pub fn new(position: Point2<f64>, heading_rad: f64) -> Self {
        Self {
            position,
            heading_rad,
        }
    }
}

/// How finely to cut the free part into elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discretisation {
    /// Longest element, m (default 0.5 mm: the tip angle of a 25 mm tip is then within
    /// ~0.01° of the continuum for q ≲ 10, and the centerline is ≤ 1 mm apart, SPEC §6).
    pub max_element_length_m: f64,
    /// Fewest elements over the whole free part (default 16), for short free parts.
    pub min_elements: usize,
}

impl Default for Discretisation {
    fn default() -> Self {
        Self {
            max_element_length_m: 0.5e-3,
            min_elements: 16,
        }
    }
}

impl Discretisation {
    /// The finer cut for reporting a single shape (`magplan shape`): 0.2 mm elements. The
    /// tip angle of a 25 mm uniform-field elastica measured on the centerline, as `shape`
    /// reports it, is then within 0.01° of the continuum for q ≤ 60 and φ ≤ 175° (about
    /// 0.006° at worst; at the default 0.5 mm it is up to 0.04°, tests/rod_elastica.rs);
    /// the cost, 2.5 times the elements, is paid once per shape, not in the planner.
    pub fn single_shape() -> Self {
        Self {
            max_element_length_m: 0.2e-3,
            ..Self::default()
        }
    }
}

/// A field, the base clamp and a load scale: what the rod is loaded by.
#[derive(Debug, Clone, Copy)]
pub struct Loading<'a> {
    /// The field sources (phantom frame, SI).
    pub field: &'a dyn FieldSource,
    /// The clamp.
    pub base: BasePose,
    /// Multiplies the magnetic energy; 1 is the physical load, smaller for continuation.
    pub load_scale: f64,
    /// Walls the rod touches, if any (their reaction is not scaled by `load_scale`).
    pub contact: Option<&'a Contact<'a>>,
}

/// The free part of a robot cut into elements (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteRod {
    h: Vec<f64>,
    k: Vec<f64>,
    moment: Vec<f64>,
    alpha: Vec<f64>,
    bending: Vec<f64>,
}

/// Energy, gradient and (optionally) Hessian at one configuration.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Π, J.
    pub energy: f64,
    /// ∂Π/∂θ_j, N·m.
    pub gradient: DVector<f64>,
    /// ∂²Π/∂θ_j∂θ_k, N·m (empty 0×0 when not requested).
    pub hessian: DMatrix<f64>,
}

/// Per-element field data at a configuration.
struct Kinematics {
    tangent: Vec<Vector2<f64>>,
    midpoint: Vec<Point2<f64>>,
    /// The nodes after the base (x_1 .. x_N), kept only when walls need them.
    nodes: Vec<Point2<f64>>,
}

#[inline]
fn plane(p: &Point2<f64>) -> Point3<f64> {
    Point3::new(p.x, p.y, 0.0)
}

impl DiscreteRod {
    /// Cuts `robot` (the free part, base first) into elements that respect section ends.
    pub fn new(robot: &Robot, disc: &Discretisation) -> DiscreteRod {
        let total = robot.total_length_m();
        let h_max = disc
            .max_element_length_m
            .min(total / disc.min_elements.max(1) as f64);
        let mut rod = DiscreteRod {
            h: Vec::new(),
            k: Vec::new(),
            moment: Vec::new(),
            alpha: Vec::new(),
            bending: Vec::new(),
        };
        for s in &robot.sections {
            let n = ((s.length_m() / h_max) - 1e-9).ceil().max(1.0) as usize;
            let h = s.length_m() / n as f64;
            for _ in 0..n {
                rod.h.push(h);
                rod.bending.push(s.bending_stiffness_nm2());
                rod.moment.push(s.moment_per_length_am() * h);
                rod.alpha.push(s.magnetization_angle_rad());
            }
        }
        let n = rod.h.len();
        rod.k = (0..n)
            .map(|j| {
                let own = rod.h[j] / (2.0 * rod.bending[j]);
                let prev = if j == 0 {
                    0.0
                } else {
                    rod.h[j - 1] / (2.0 * rod.bending[j - 1])
                };
                1.0 / (own + prev)
            })
            .collect();
        rod
    }

    /// Number of elements N.
    pub fn elements(&self) -> usize {
        self.h.len()
    }

    /// Element lengths, m, base first.
    pub fn element_lengths(&self) -> &[f64] {
        &self.h
    }

    /// Arc length of each element's middle from the base, m.
    pub fn element_midpoints_s(&self) -> Vec<f64> {
        let mut s = 0.0;
        self.h
            .iter()
            .map(|h| {
                s += h;
                s - h / 2.0
            })
            .collect()
    }

    /// Diagonal of the elastic Hessian, N·m/rad: the stiffness holding each angle.
    pub fn elastic_diagonal(&self) -> Vec<f64> {
        let n = self.elements();
        (0..n)
            .map(|j| self.k[j] + if j + 1 < n { self.k[j + 1] } else { 0.0 })
            .collect()
    }

    /// The rotation (rad) by which the unbalanced moments `gradient` would turn each
    /// element of the rod without its magnetic stiffness, max over elements: ‖H_el⁻¹ g‖_∞,
    /// with H_el the clamped–free spring chain (O(N) by suffix and prefix sums). It bounds
    /// the angle error of a near-converged solution, tip included.
    pub fn residual_rad(&self, gradient: &[f64]) -> f64 {
        let n = self.elements();
        let mut suffix = vec![0.0; n];
        let mut acc = 0.0;
        for j in (0..n).rev() {
            acc += gradient[j];
            suffix[j] = acc;
        }
        let mut turn = 0.0;
        let mut worst: f64 = 0.0;
        for (moment, k) in suffix.iter().zip(&self.k) {
            turn += moment / k;
            worst = worst.max(turn.abs());
        }
        worst
    }

    /// The nodes x_0 (base) .. x_N (tip), m.
    pub fn centerline(&self, base: &BasePose, theta: &[f64]) -> Vec<Point2<f64>> {
        let mut x = base.position;
        let mut out = Vec::with_capacity(theta.len() + 1);
        out.push(x);
        for (h, t) in self.h.iter().zip(theta) {
            x += *h * Vector2::new(t.cos(), t.sin());
            out.push(x);
        }
        out
    }

    /// Tangents and midpoints at `theta`, and the nodes after the base when `nodes`.
    fn kinematics(&self, base: &BasePose, theta: &[f64], nodes: bool) -> Kinematics {
        let n = self.elements();
        let mut kin = Kinematics {
            tangent: Vec::with_capacity(n),
            midpoint: Vec::with_capacity(n),
            nodes: Vec::with_capacity(if nodes { n } else { 0 }),
        };
        let mut x = base.position;
        for (h, t) in self.h.iter().zip(theta) {
            let tv = Vector2::new(t.cos(), t.sin());
            kin.midpoint.push(x + 0.5 * h * tv);
            x += *h * tv;
            kin.tangent.push(tv);
            if nodes {
                kin.nodes.push(x);
            }
        }
        kin
    }

    fn moment_vector(&self, j: usize, theta: f64) -> Vector2<f64> {
        let a = theta + self.alpha[j];
        self.moment[j] * Vector2::new(a.cos(), a.sin())
    }

    fn elastic_energy(&self, heading: f64, theta: &[f64]) -> f64 {
        let mut prev = heading;
        let mut e = 0.0;
        for (k, t) in self.k.iter().zip(theta) {
            e += 0.5 * k * (t - prev) * (t - prev);
            prev = *t;
        }
        e
    }

    /// Π(θ), J. Needs only the field, not its gradient (used by line searches).
    pub fn energy(&self, load: &Loading, theta: &[f64]) -> f64 {
        self.energy_screened(load, theta, None)
    }

    /// [`DiscreteRod::energy`] with the walls queried only where `screen` allows.
    pub(crate) fn energy_screened(
        &self,
        load: &Loading,
        theta: &[f64],
        screen: Option<&Screen>,
    ) -> f64 {
        let kin = self.kinematics(&load.base, theta, load.contact.is_some());
        let mut mag = 0.0;
        for (j, (t, p)) in theta.iter().zip(&kin.midpoint).enumerate() {
            if self.moment[j] != 0.0 {
                let b = load.field.field(&plane(p));
                let m = self.moment_vector(j, *t);
                mag += m.x * b.x + m.y * b.y;
            }
        }
        let walls = load
            .contact
            .map_or(0.0, |c| c.energy(&self.h, &kin.nodes, screen));
        self.elastic_energy(load.base.heading_rad, theta) - load.load_scale * mag + walls
    }

    /// Π, ∇Π and, when `hessian_fd_step_m` is `Some(δ)`, the Hessian (∇∇(m·B) by forward
    /// differences of step δ of the exact field gradient; see the module documentation).
    pub fn evaluate(
        &self,
        load: &Loading,
        theta: &[f64],
        hessian_fd_step_m: Option<f64>,
    ) -> Evaluation {
        let sample = self.sample(load, theta, None);
        let hessian = match hessian_fd_step_m {
            Some(delta) => {
                let curvature = self.curvature(load, &sample, delta, 1);
                self.hessian(load, &sample, &curvature)
            }
            None => DMatrix::zeros(0, 0),
        };
        Evaluation {
            energy: sample.energy,
            gradient: sample.gradient,
            hessian,
        }
    }

    /// Kinematics, per-element field data, Π and ∇Π at `theta` (the walls queried only
    /// where `screen` allows).
    pub(crate) fn sample(&self, load: &Loading, theta: &[f64], screen: Option<&Screen>) -> Sample {
        let n = self.elements();
        let lam = load.load_scale;
        let kin = self.kinematics(&load.base, theta, load.contact.is_some());
        let mut grad = DVector::zeros(n);

        spring_gradient(&self.k, load.base.heading_rad, theta, &mut grad);
        let mut energy = self.elastic_energy(load.base.heading_rad, theta);

        // Magnetic part: per element m, m·B, m'·B, f = Gᵀm and v = Gᵀm'.
        let mut moment = vec![Vector2::zeros(); n];
        let mut grad2 = vec![Matrix2::zeros(); n];
        let mut mb = vec![0.0; n];
        let mut mpb = vec![0.0; n];
        let mut f = vec![Vector2::zeros(); n];
        let mut v = vec![Vector2::zeros(); n];
        for j in 0..n {
            if self.moment[j] == 0.0 {
                continue;
            }
            let s = load.field.field_and_gradient(&plane(&kin.midpoint[j]));
            let m = self.moment_vector(j, theta[j]);
            let mp = Vector2::new(-m.y, m.x);
            let g = s.gradient;
            moment[j] = m;
            grad2[j] = g.fixed_view::<2, 2>(0, 0).into_owned();
            mb[j] = m.x * s.b.x + m.y * s.b.y;
            mpb[j] = mp.x * s.b.x + mp.y * s.b.y;
            f[j] = Vector2::new(
                m.x * g[(0, 0)] + m.y * g[(1, 0)],
                m.x * g[(0, 1)] + m.y * g[(1, 1)],
            );
            v[j] = Vector2::new(
                mp.x * g[(0, 0)] + mp.y * g[(1, 0)],
                mp.x * g[(0, 1)] + mp.y * g[(1, 1)],
            );
            energy -= lam * mb[j];
        }

        // Suffix sums of the forces distal to each element.
        let mut f_after = vec![Vector2::zeros(); n]; // Σ_{i>j} f_i
        for j in (0..n.saturating_sub(1)).rev() {
            f_after[j] = f_after[j + 1] + f[j + 1];
        }
        let normal: Vec<Vector2<f64>> = kin
            .tangent
            .iter()
            .map(|t| Vector2::new(-t.y, t.x))
            .collect();
        for j in 0..n {
            let lever = 0.5 * f[j] + f_after[j];
            grad[j] -= lam * (mpb[j] + self.h[j] * normal[j].dot(&lever));
        }

        // Wall reactions at the nodes: node e + 1 (ending element e) moves with θ_k for
        // k ≤ e, so element k carries the suffix sum of reactions from its own end on.
        let contact = match load.contact {
            Some(c) => {
                let mut t = c.terms(&self.h, &kin.nodes, screen);
                energy += t.energy;
                for e in (0..n.saturating_sub(1)).rev() {
                    let (f_next, k_next) = (t.force[e + 1], t.stiffness[e + 1]);
                    t.force[e] += f_next;
                    t.stiffness[e] += k_next;
                }
                for j in 0..n {
                    grad[j] -= self.h[j] * normal[j].dot(&t.force[j]);
                }
                t
            }
            None => ContactTerms::default(),
        };
        Sample {
            contact,
            kin,
            normal,
            moment,
            grad2,
            mb,
            f,
            f_after,
            v,
            energy,
            gradient: grad,
        }
    }

    /// K_j = ∇∇(m_j·B) at each element's middle (moment held fixed), symmetrised. The
    /// field's derivatives ∂G/∂x, ∂G/∂y (G the in-plane gradient) are taken by forward
    /// differences of step `delta` (m) at every `stride`-th magnetised element (and the
    /// last) and interpolated linearly along the rod in between. Near a magnet they fall
    /// like r⁻⁵, so the interpolation errs by ~(stride·h)²·30/(8r²) in this one Hessian
    /// term: ~2% for stride 2 (1 mm) at 15 mm from a magnet, ~15% at 5 mm. Stride 1 (the
    /// default) interpolates nothing.
    pub(crate) fn curvature(
        &self,
        load: &Loading,
        sample: &Sample,
        delta: f64,
        stride: usize,
    ) -> Vec<Matrix2<f64>> {
        let n = self.elements();
        let magnetised: Vec<usize> = (0..n).filter(|&j| self.moment[j] != 0.0).collect();
        let mut out = vec![Matrix2::zeros(); n];
        if magnetised.is_empty() {
            return out;
        }
        let derivatives = |j: usize| -> [Matrix2<f64>; 2] {
            let p = sample.kin.midpoint[j];
            let g0 = sample.grad2[j];
            [Vector2::x(), Vector2::y()].map(|e| {
                let q = p + delta * e;
                let g = load.field.field_and_gradient(&plane(&q)).gradient;
                (g.fixed_view::<2, 2>(0, 0) - g0) / delta
            })
        };
        let stride = stride.max(1);
        let mut knots: Vec<usize> = (0..magnetised.len()).step_by(stride).collect();
        if knots.last() != Some(&(magnetised.len() - 1)) {
            knots.push(magnetised.len() - 1);
        }
        let at_knots: Vec<[Matrix2<f64>; 2]> =
            knots.iter().map(|&k| derivatives(magnetised[k])).collect();
        let s_mid = self.element_midpoints_s();
        for (w, pair) in knots.windows(2).zip(at_knots.windows(2)) {
            let (s0, s1) = (s_mid[magnetised[w[0]]], s_mid[magnetised[w[1]]]);
            for &j in &magnetised[w[0]..=w[1]] {
                let t = if s1 > s0 {
                    (s_mid[j] - s0) / (s1 - s0)
                } else {
                    0.0
                };
                let d = [0, 1].map(|b| pair[0][b] * (1.0 - t) + pair[1][b] * t);
                out[j] = curvature_of(&sample.moment[j], &d);
            }
        }
        if knots.len() == 1 {
            let j = magnetised[0];
            out[j] = curvature_of(&sample.moment[j], &at_knots[0]);
        }
        out
    }

    /// The magnetic part of ∇Π at `theta` at the physical load (`load_scale` 1) in `field`,
    /// N·m: −∂(Σ_j m_j·B(p_j))/∂θ, torque and force. It is linear in the field, so with
    /// `field` the derivative of a field in a parameter (a unit uniform field, one magnet
    /// alone) it is ∂∇Π/∂(that parameter); with the whole field, ∂∇Π/∂(magnetisation
    /// scale). Computed on request (for sensitivities), not on the solver's path.
    pub fn magnetic_gradient(
        &self,
        field: &dyn FieldSource,
        base: &BasePose,
        theta: &[f64],
    ) -> DVector<f64> {
        let load = Loading {
            field,
            base: *base,
            load_scale: 1.0,
            contact: None,
        };
        let mut grad = self.sample(&load, theta, None).gradient;
        let mut elastic = DVector::zeros(self.elements());
        spring_gradient(&self.k, base.heading_rad, theta, &mut elastic);
        grad -= elastic;
        grad
    }

    /// ∂∇Π/∂s at `theta` (N·m per unit scale) for s scaling the bending stiffness of the
    /// magnetised elements (the tip, as [`crate::database::scaled_robot`] scales it) at
    /// s = 1. A spring joining a magnetised and an unmagnetised element is in series, so
    /// its ∂k/∂s = k²·(the magnetised half's compliance h/2EI).
    pub fn stiffness_scale_gradient(&self, heading_rad: f64, theta: &[f64]) -> DVector<f64> {
        let n = self.elements();
        let magnetised_compliance = |j: usize| {
            if self.moment[j] != 0.0 {
                self.h[j] / (2.0 * self.bending[j])
            } else {
                0.0
            }
        };
        let dk: Vec<f64> = (0..n)
            .map(|j| {
                let c = magnetised_compliance(j)
                    + if j > 0 {
                        magnetised_compliance(j - 1)
                    } else {
                        0.0
                    };
                self.k[j] * self.k[j] * c
            })
            .collect();
        let mut grad = DVector::zeros(n);
        spring_gradient(&dk, heading_rad, theta, &mut grad);
        grad
    }

    /// The Hessian at `sample` with the field curvatures `kk` (see [`Self::curvature`]).
    pub(crate) fn hessian(
        &self,
        load: &Loading,
        sample: &Sample,
        kk: &[Matrix2<f64>],
    ) -> DMatrix<f64> {
        let n = self.elements();
        let lam = load.load_scale;
        let (kin, normal, f, f_after, v) = (
            &sample.kin,
            &sample.normal,
            &sample.f,
            &sample.f_after,
            &sample.v,
        );
        let mut k_after = vec![Matrix2::zeros(); n]; // Σ_{i>j} K_i
        for j in (0..n.saturating_sub(1)).rev() {
            k_after[j] = k_after[j + 1] + kk[j + 1];
        }
        let mut hm = DMatrix::zeros(n, n);
        for j in 0..n {
            hm[(j, j)] += self.k[j];
            if j + 1 < n {
                hm[(j, j)] += self.k[j + 1];
                hm[(j, j + 1)] -= self.k[j + 1];
                hm[(j + 1, j)] -= self.k[j + 1];
            }
        }
        for j in 0..n {
            // (a) m''·B and (d) f·∂²p/∂θ_j² on the diagonal.
            let lever = 0.5 * f[j] + f_after[j];
            hm[(j, j)] += lam * (sample.mb[j] + self.h[j] * kin.tangent[j].dot(&lever));
            // (b) mixed m'·G ∂p/∂θ_k: row j (element j's moment), columns k ≤ j.
            if self.moment[j] != 0.0 {
                hm[(j, j)] -= lam * self.h[j] * v[j].dot(&normal[j]);
                for k in 0..j {
                    let c = -lam * self.h[k] * v[j].dot(&normal[k]);
                    hm[(j, k)] += c;
                    hm[(k, j)] += c;
                }
            }
        }
        // (c) ∇∇(m·B)[∂p/∂θ_j, ∂p/∂θ_k]: Σ_{i ≥ max(j,k)} c_ij c_ik h_j h_k n_jᵀ K_i n_k.
        for k in 0..n {
            let w_off = 0.5 * kk[k] + k_after[k];
            let w_diag = 0.25 * kk[k] + k_after[k];
            let wn = w_off * normal[k];
            for j in 0..k {
                let c = -lam * self.h[j] * self.h[k] * normal[j].dot(&wn);
                hm[(j, k)] += c;
                hm[(k, j)] += c;
            }
            hm[(k, k)] -= lam * self.h[k] * self.h[k] * normal[k].dot(&(w_diag * normal[k]));
        }
        // Wall reactions (suffix sums): their turning of the lever, diagonal, and the
        // Gauss–Newton stiffness Σ_{e ≥ max(j,k)} k_e (n_j·∇d)(n_k·∇d) h_j h_k.
        let c = &sample.contact;
        if !c.force.is_empty() {
            for k in 0..n {
                hm[(k, k)] += self.h[k] * kin.tangent[k].dot(&c.force[k]);
                let sn = c.stiffness[k] * normal[k];
                for j in 0..k {
                    let v = self.h[j] * self.h[k] * normal[j].dot(&sn);
                    hm[(j, k)] += v;
                    hm[(k, j)] += v;
                }
                hm[(k, k)] += self.h[k] * self.h[k] * normal[k].dot(&sn);
            }
        }
        hm
    }
}

/// Adds the gradient of Σ_j k_j/2 (θ_j − θ_{j−1})² (θ_{−1} = `heading`) to `grad`.
fn spring_gradient(k: &[f64], heading: f64, theta: &[f64], grad: &mut DVector<f64>) {
    let mut prev = heading;
    for j in 0..k.len() {
        let d = k[j] * (theta[j] - prev);
        grad[j] += d;
        if j > 0 {
            grad[j - 1] -= d;
        }
        prev = theta[j];
    }
}

/// K = ∇∇(m·B) from the field derivatives d[b] = ∂G/∂x_b: K_ab = Σ_c m_c ∂G_ca/∂x_b,
/// symmetrised.
fn curvature_of(m: &Vector2<f64>, d: &[Matrix2<f64>; 2]) -> Matrix2<f64> {
    let k = Matrix2::from_columns(&[d[0].transpose() * m, d[1].transpose() * m]);
    0.5 * (k + k.transpose())
}

/// Per-element data of one configuration, shared by the gradient and the Hessian.
pub(crate) struct Sample {
    kin: Kinematics,
    /// Suffix sums (from each element's end node on) of the wall reactions and their
    /// stiffnesses; empty without contact.
    contact: ContactTerms,
    normal: Vec<Vector2<f64>>,
    moment: Vec<Vector2<f64>>,
    /// In-plane block of the field gradient, ∂B_c/∂x_a for c, a ∈ {x, y}.
    grad2: Vec<Matrix2<f64>>,
    mb: Vec<f64>,
    f: Vec<Vector2<f64>>,
    f_after: Vec<Vector2<f64>>,
    v: Vec<Vector2<f64>>,
    /// Π, J.
    pub energy: f64,
    /// ∇Π, N·m.
    pub gradient: DVector<f64>,
}

impl Sample {
    /// Element midpoints, m.
    pub fn midpoints(&self) -> &[Point2<f64>] {
        &self.kin.midpoint
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Dipole;
    use crate::rod::Robot;
    use nalgebra::Vector3;

    #[test]
    fn interpolated_curvatures_stay_within_their_error_estimate() {
        let tip = Robot::default().free_part(0.025).unwrap();
        let rod = DiscreteRod::new(&tip, &Discretisation::default());
        // A magnet 15 mm from the nearest element.
        let centre = Point3::new(0.012, -0.0125, 0.0);
        let field = Dipole::new(centre, Vector3::new(0.0, -0.076, 0.0)).unwrap();
        let load = Loading {
            field: &field,
            base: BasePose::new(Point2::origin(), 0.0),
            load_scale: 1.0,
            contact: None,
        };
        let theta: Vec<f64> = (0..rod.elements()).map(|j| 0.02 * j as f64).collect();
        let sample = rod.sample(&load, &theta, None);
        let nearest = sample
            .midpoints()
            .iter()
            .map(|p| (Point3::new(p.x, p.y, 0.0) - centre).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            (nearest - 0.015).abs() < 0.002,
            "nearest element at {nearest} m"
        );
        let every = rod.curvature(&load, &sample, 1e-7, 1);
        let scale = every.iter().map(|k| k.amax()).fold(0.0, f64::max);
        for (stride, bound) in [(2, 0.025), (3, 0.05)] {
            let interp = rod.curvature(&load, &sample, 1e-7, stride);
            let worst = every
                .iter()
                .zip(&interp)
                .map(|(a, b)| (a - b).amax())
                .fold(0.0, f64::max);
            assert!(worst < bound * scale, "stride {stride}: {worst} vs {scale}");
            assert!(worst > 0.0, "stride {stride} must interpolate");
        }
    }
}
