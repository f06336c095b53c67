//! The overview picture: the whole plan on the phantom.

use super::*;
/// The overview: the phantom with each step's last predicted shape in the step's colour,
/// its magnets, and an arrow of the field at the middle of the free part.
pub fn overview_picture(
    backdrop: &Backdrop,
    plan: &PlanFile,
    field_at: &FieldAt,
    settings: &PictureSettings,
) -> RgbImage {
    let (view, mut img) = canvas(backdrop, plan, settings);
    for (k, step) in plan.steps.iter().enumerate() {
        let col = PALETTE[k % PALETTE.len()];
        if let Some(s) = step.samples.last() {
            draw_robot_mm(&mut img, &view, &s.centerline_mm, col);
            let mid = s.centerline_mm[s.centerline_mm.len() / 2];
            draw_arrow_mm(
                &mut img,
                &view,
                mid,
                arrow(field_at(step, mid), settings),
                col,
            );
        }
        for m in &step.magnets {
            draw_magnet(&mut img, &view, m);
            let (x, y) = view.to_px([m.center_mm[0], m.center_mm[1]]);
            draw_label(
                &mut img,
                x as i32 + 14,
                y as i32 - 10,
                20.0,
                col,
                &step.index.to_string(),
            );
        }
    }
    let title = format!(
        "{}  {} steps  mean min wall distance {:.2} mm (ideal {:.2})  worst {:.2} mm",
        plan.strategy,
        plan.summary.steps,
        plan.summary.mean_min_wall_distance_mm,
        plan.summary.ideal_mean_min_wall_distance_mm,
        plan.summary.worst_min_wall_distance_mm
    );
    draw_label(&mut img, 10, 8, 24.0, BLACK, &title);
    img
}
