//! Synthetic rig measurements for calibration: a fixed set of conditions (electromagnet
//! alone at three angles and strengths, one magnet pulling from six poses) and their TDAs
//! predicted for a robot of known parameters, with Gaussian noise. Shared by the
//! calibration tests and the calibrate → plan → check example.
#![allow(dead_code)]

use magplan::database::{
    Actuation, BuildSettings, Family, MagnetPose, Measurement, predicted_tdas, scaled_robot,
};
use magplan::rig::Rig;
use magplan::rod::Robot;

/// Deterministic standard normal samples (xorshift64* + Box-Muller).
pub struct Noise(pub u64);

impl Noise {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

pub fn conditions() -> Vec<Measurement> {
    let mut out = Vec::new();
    let mut push = |family, magnets: Vec<MagnetPose>, em: [f64; 2]| {
        out.push(Measurement {
            line: out.len() + 2,
            family,
            actuation: Actuation {
                magnets,
                em_field_mt: em,
            },
            tda_deg: 0.0,
            class: 1,
            free_length_mm: None,
        })
    };
    for angle in [45.0f64, 90.0, 135.0] {
        for b in [1.5, 4.0, 9.0] {
            let (s, c) = angle.to_radians().sin_cos();
            push(Family::EmOnly, vec![], [b * c, b * s]);
        }
    }
    for (x, y) in [
        (25.0, -25.0),
        (30.0, -30.0),
        (35.0, -35.0),
        (15.0, -40.0),
        (25.0, -40.0),
        (35.0, -20.0),
    ] {
        let magnet = MagnetPose {
            position_mm: [x, y],
            direction_deg: -90.0,
        };
        push(Family::OneMagnetPull, vec![magnet], [0.0, 0.0]);
    }
    out
}

/// Measurements made with a robot `stiffness` times stiffer than nominal and the first
/// magnet `strength` times its nominal remanence, with 0.3° of TDA noise.
pub fn synthetic(stiffness: f64, strength: f64) -> Vec<Measurement> {
    synthetic_with_noise(stiffness, strength, 0x9E37_79B9_7F4A_7C15)
}

/// [`synthetic`] with the noise drawn from `seed`.
pub fn synthetic_with_noise(stiffness: f64, strength: f64, seed: u64) -> Vec<Measurement> {
    let truth = scaled_robot(&Robot::default(), stiffness, 1.0);
    let mut m = conditions();
    let tdas = predicted_tdas(
        &truth,
        &Rig::default(),
        &BuildSettings::default(),
        &m,
        &[strength, 1.0],
    )
    .expect("every synthetic condition solves");
    let mut noise = Noise(seed);
    for (meas, t) in m.iter_mut().zip(tdas) {
        meas.tda_deg = t + 0.3 * noise.normal();
    }
    m
}
