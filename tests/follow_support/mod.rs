//! A simulated rig for the closed loop: a "true" robot (scaled stiffness and
//! magnetisation) in a room with a background field runs a plan's steps (each move along
//! the plan's legs, then its samples by continuation, with the walls pushing back); the
//! camera's frame of the
//! robot after a step is drawn by the tests' independent renderer (`measure_support`) and
//! measured by `magplan::measure`. Needs `mod measure_support;` at the including crate's
//! root.
#![allow(dead_code)]

use image::GrayImage;
use magplan::check::{PlanRun, RunStep};
use magplan::database::scaled_robot;
use magplan::follow::{ReplanModel, ReplanSettings, replan};
use magplan::measure::{Base, MeasureInput, MeasureSettings, PixelFrame, measure};
use magplan::phantom::Phantom;
use magplan::plan::PlannedStep;
use magplan::plan::evaluate::{Evaluator, SampleState};
use magplan::robust::Uncertainty;
use magplan::rod::Robot;
use nalgebra::{Point2, Vector2, Vector3};

use crate::measure_support::{Look, MM, Scene, Tube};

/// What the rig and robot really are.
#[derive(Debug, Clone)]
pub struct World {
    /// The true robot.
    pub robot: Robot,
    /// Its factors.
    pub stiffness_factor: f64,
    pub magnetization_factor: f64,
    /// The room's in-plane background, T.
    pub background: Vector2<f64>,
}

impl World {
    pub fn new(nominal: &Robot, ks: f64, km: f64, background_mt: [f64; 2]) -> Self {
        Self {
            robot: scaled_robot(nominal, ks, km),
            stiffness_factor: ks,
            magnetization_factor: km,
            background: Vector2::new(background_mt[0], background_mt[1]) * 1e-3,
        }
    }

    /// The room as a set: the background known exactly, nothing uncertain.
    pub fn room(&self) -> Uncertainty {
        Uncertainty {
            background_field_mt: [self.background.x * 1e3, self.background.y * 1e3, 0.0],
            ..Uncertainty::none()
        }
    }

    /// The first step from the centred robot.
    pub fn first_step(&self, run: &PlanRun, step: &RunStep) -> Vec<SampleState> {
        let ev = Evaluator {
            walls: true,
            background: Vector3::new(self.background.x, self.background.y, 0.0),
            ..Evaluator::new(
                &self.robot,
                &run.rig,
                &run.phantom,
                run.settings.final_solver,
                magplan::field::FieldModel::Exact,
            )
        };
        ev.run_in_lumen(&step.condition, &step.poses, None)
    }

    /// `steps` executed from `state` in step `held`: each step's move into it (along the
    /// plan's legs, or straight where that ranks higher) and samples, as the re-plan's
    /// steps (the move after step k in step k's `transition`).
    pub fn execute(
        &self,
        run: &PlanRun,
        steps: &[RunStep],
        held: &RunStep,
        state: &SampleState,
    ) -> Vec<PlannedStep> {
        self.execute_from(run, steps, held, state).plan.steps
    }

    /// [`World::execute`] with the move into the first step.
    pub fn execute_from(
        &self,
        run: &PlanRun,
        steps: &[RunStep],
        held: &RunStep,
        state: &SampleState,
    ) -> magplan::follow::Replanned {
        let settings = ReplanSettings {
            refine_steps: 0,
            ..ReplanSettings::default()
        };
        self.execute_with(run, steps, held, state, &settings)
    }

    /// [`World::execute_from`] re-planned with `settings`.
    pub fn execute_with(
        &self,
        run: &PlanRun,
        steps: &[RunStep],
        held: &RunStep,
        state: &SampleState,
        settings: &ReplanSettings,
    ) -> magplan::follow::Replanned {
        let room = self.room();
        let model = ReplanModel {
            robot: &self.robot,
            rig: &run.rig,
            phantom: &run.phantom,
            set: &room,
        };
        replan(&model, steps, held, state, settings)
    }
}

/// The robot as the camera sees it: on the centerline from 20 mm before the entry to the
/// base, then the free part.
pub fn whole_robot(phantom: &Phantom, state: &SampleState) -> Vec<Point2<f64>> {
    let c = phantom.centerline();
    let s_base = state.pose.base_s;
    let t0 = c.tangent_at(0.0);
    let mut robot = vec![c.point_at(0.0) - t0 * 20.0 * MM];
    let n = (s_base / (0.05 * MM)).ceil().max(1.0) as usize;
    robot.extend((0..n).map(|i| c.point_at(s_base * i as f64 / n as f64)));
    robot.extend_from_slice(&state.eq.centerline);
    robot
}

/// The frame of `state` over the phantom `mask` and the same view without the robot.
pub fn photograph_state(
    phantom: &Phantom,
    mask: &GrayImage,
    state: &SampleState,
    seed: u64,
) -> (GrayImage, GrayImage) {
    let (w, h) = phantom.size_px();
    let scene = Scene {
        width: w,
        height: h,
        mm_per_px: phantom.mm_per_px(),
        tube: Tube {
            pieces: vec![],
            half_width: 0.0,
        },
        robot: whole_robot(phantom, state),
        radius: 0.3 * MM,
    };
    let look = Look {
        seed,
        ..Look::default()
    };
    (
        scene.render_over(mask, &look, true),
        scene.render_over(mask, &look, false),
    )
}

/// The measured free part of `state`'s frame, base given as the insertion model's.
pub fn measured_free(
    phantom: &Phantom,
    mask: &GrayImage,
    state: &SampleState,
    seed: u64,
) -> Vec<Point2<f64>> {
    let (frame, background) = photograph_state(phantom, mask, state, seed);
    let (w, h) = phantom.size_px();
    let input = MeasureInput {
        background: Some(&background),
        vessel: Some(phantom),
        base: Some(Base {
            point: state.pose.base,
            heading_rad: Some(state.pose.heading),
        }),
        ..MeasureInput::new(
            &frame,
            PixelFrame {
                width: w,
                height: h,
                mm_per_px: phantom.mm_per_px(),
            },
        )
    };
    measure(&input, &MeasureSettings::default())
        .expect("the rendered frame measures")
        .free
        .centerline
}
