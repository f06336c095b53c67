//! One picture per step: its samples, magnets and field.

use super::*;
/// One step: every sample's shape, the magnets, and the field on a grid of arrows.
pub fn step_picture(
    backdrop: &Backdrop,
    plan: &PlanFile,
    k: usize,
    field_at: &FieldAt,
    settings: &PictureSettings,
) -> RgbImage {
    let (view, mut img) = canvas(backdrop, plan, settings);
    let step = &plan.steps[k];
    let sp = settings.arrow_spacing_mm;
    let (nx, ny) = (
        (view.width_px as f64 * view.mm_per_px / sp) as i64,
        (view.height_px as f64 * view.mm_per_px / sp) as i64,
    );
    for i in 0..=nx {
        for j in 0..=ny {
            let p = [
                view.x_min_mm + (i as f64 + 0.5) * sp,
                view.y_max_mm - (j as f64 + 0.5) * sp,
            ];
            draw_arrow_mm(
                &mut img,
                &view,
                p,
                arrow(field_at(step, p), settings),
                Rgb([90, 140, 90]),
            );
        }
    }
    let col = PALETTE[k % PALETTE.len()];
    for s in &step.samples {
        draw_robot_mm(&mut img, &view, &s.centerline_mm, col);
    }
    // The worst cases' shapes (plan.json's `robust_centerline_mm`), thin: the envelope of
    // where the robot may lie over the uncertainty set.
    let worst: Vec<&Vec<[f64; 2]>> = step
        .samples
        .iter()
        .filter_map(|s| s.robust_centerline_mm.as_ref())
        .collect();
    for c in &worst {
        draw_polyline_mm(&mut img, &view, c, ROBUST_ORANGE, 1.5);
    }
    // Shapes that rest on a wall, over the others in the contact colour.
    let touching: Vec<f64> = step
        .samples
        .iter()
        .filter_map(|s| s.wall_force_mn)
        .collect();
    for s in step.samples.iter().filter(|s| s.wall_force_mn.is_some()) {
        draw_polyline_mm(
            &mut img,
            &view,
            &s.centerline_mm,
            CONTACT,
            0.3 / view.mm_per_px as f32,
        );
    }
    for m in &step.magnets {
        draw_magnet(&mut img, &view, m);
    }
    let b = step.em_field_mt;
    let contact = if touching.is_empty() {
        String::new()
    } else {
        format!(
            "  {} shapes on a wall (red, {:.3} mN)",
            touching.len(),
            touching.iter().copied().fold(0.0, f64::max)
        )
    };
    if let Some(r) = step.robust_min_wall_distance_mm {
        let sub = format!(
            "orange, thin: the worst case's shape over the uncertainty set at each depth; robust min wall distance {r:.2} mm"
        );
        draw_label(&mut img, 10, 36, 20.0, ROBUST_ORANGE, &sub);
    }
    let title = format!(
        "step {}  insertion {:.1}-{:.1} mm  EM ({:.1}, {:.1}) mT  min wall distance {:.2} mm{contact}",
        step.index,
        step.insertion_mm[0],
        step.insertion_mm[1],
        b[0],
        b[1],
        step.min_wall_distance_mm
    );
    draw_label(&mut img, 10, 8, 24.0, BLACK, &title);
    img
}
