//! Accuracy of the centerline, half-width and length against analytic phantoms
//! (issue 4): mean offset ≤ 0.02 mm at 0.1 mm/px, max ≤ 0.1 mm away from junctions and
//! the last 3 mm at the border, half-width error ≤ 0.03 mm, length within 0.5 %.

use magplan::phantom::synthetic::{PhotoLook, Piece, SyntheticPhantom, Tube, photo_of_print};
use magplan::phantom::{Phantom, PhantomOverrides, PhantomSettings, PhantomSpec};

struct Errors {
    mean_mm: f64,
    max_mm: f64,
    max_half_width_mm: f64,
    length_rel: f64,
    length_mm: f64,
}

fn extract(ph: &SyntheticPhantom, img: image::GrayImage, o: &PhantomOverrides) -> Phantom {
    let spec = PhantomSpec::from_overrides(
        "synthetic",
        &PhantomOverrides {
            mm_per_px: Some(ph.mm_per_px),
            ..o.clone()
        },
        "test",
    );
    Phantom::from_image(img, &spec, &PhantomSettings::default()).expect("extraction succeeds")
}

/// Compares the extracted centerline with the true route `route` (tubes in order),
/// skipping points within `skip_near` (mm) of the given points and 3 mm of the border.
fn errors(
    ph: &SyntheticPhantom,
    out: &Phantom,
    route: &[&Tube],
    skip_near: &[[f64; 2]],
    skip_mm: f64,
) -> Errors {
    let (hw, hh) = (
        ph.width_px as f64 * ph.mm_per_px / 2.0,
        ph.height_px as f64 * ph.mm_per_px / 2.0,
    );
    let c = out.centerline();
    let (mut sum, mut n, mut max, mut max_w) = (0.0, 0, 0.0f64, 0.0f64);
    for (p, w) in c.points().iter().zip(c.half_width()) {
        let q = [p.x * 1e3, p.y * 1e3];
        if q[0].abs() > hw - 3.0 || q[1].abs() > hh - 3.0 {
            continue;
        }
        if skip_near
            .iter()
            .any(|j| (q[0] - j[0]).hypot(q[1] - j[1]) < skip_mm)
        {
            continue;
        }
        let near = route
            .iter()
            .map(|t| t.nearest(q))
            .min_by(|a, b| a.distance_mm.total_cmp(&b.distance_mm))
            .unwrap();
        sum += near.distance_mm;
        n += 1;
        max = max.max(near.distance_mm);
        max_w = max_w.max((w * 1e3 - near.half_width_mm).abs());
    }
    assert!(n > 20, "too few points compared: {n}");
    // Lengths inside the image and outside the junction discs (where the medial axis of
    // the union and the generating curves differ by construction).
    let outside = |a: [f64; 2], b: [f64; 2]| {
        let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        !skip_near
            .iter()
            .any(|j| (m[0] - j[0]).hypot(m[1] - j[1]) < skip_mm)
    };
    let true_len: f64 = if skip_near.is_empty() {
        route.iter().map(|t| t.length_inside_mm(hw, hh)).sum()
    } else {
        route
            .iter()
            .flat_map(|t| t.centerline_mm.windows(2))
            .filter(|w| outside(w[0], w[1]) && w[0][0].abs() <= hw && w[0][1].abs() <= hh)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum()
    };
    let pts: Vec<[f64; 2]> = c.points().iter().map(|p| [p.x * 1e3, p.y * 1e3]).collect();
    let len: f64 = pts
        .windows(2)
        .filter(|w| outside(w[0], w[1]))
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    Errors {
        mean_mm: sum / n as f64,
        max_mm: max,
        max_half_width_mm: max_w,
        length_rel: (len - true_len).abs() / true_len,
        length_mm: len,
    }
}

fn check(name: &str, e: &Errors, mean: f64, max: f64, width: f64) {
    eprintln!(
        "{name}: mean {:.4} mm, max {:.4} mm, half-width {:.4} mm, length {:.3} mm ({:.3} %)",
        e.mean_mm,
        e.max_mm,
        e.max_half_width_mm,
        e.length_mm,
        100.0 * e.length_rel
    );
    assert!(
        e.mean_mm <= mean,
        "{name}: mean offset {} mm > {mean}",
        e.mean_mm
    );
    assert!(
        e.max_mm <= max,
        "{name}: max offset {} mm > {max}",
        e.max_mm
    );
    assert!(
        e.max_half_width_mm <= width,
        "{name}: half-width error {} mm > {width}",
        e.max_half_width_mm
    );
    assert!(
        e.length_rel <= 0.005,
        "{name}: length off by {} %",
        100.0 * e.length_rel
    );
}

fn phantom(w: u32, h: u32, s: f64, tube: Tube, bright: bool) -> SyntheticPhantom {
    SyntheticPhantom {
        width_px: w,
        height_px: h,
        mm_per_px: s,
        tubes: vec![tube],
        lumen_bright: bright,
    }
}

#[test]
fn straight_slanted_lumen() {
    let a = 12f64.to_radians();
    let t = Tube::from_pieces(
        [-33.0 * a.cos(), -33.0 * a.sin()],
        12.0,
        &[Piece::Straight(66.0)],
        3.0,
    );
    let ph = phantom(600, 300, 0.1, t, true);
    let out = extract(&ph, ph.render(), &PhantomOverrides::default());
    check(
        "straight",
        &errors(&ph, &out, &[&ph.tubes[0]], &[], 0.0),
        0.02,
        0.1,
        0.03,
    );
}

#[test]
fn arc_lumen_dark_on_bright() {
    let t = Tube::from_pieces(
        [-33.0, -12.0],
        0.0,
        &[
            Piece::Straight(15.0),
            Piece::Arc {
                radius_mm: 15.0,
                turn_deg: 90.0,
            },
            Piece::Straight(20.0),
        ],
        3.0,
    );
    let ph = phantom(500, 400, 0.1, t, false);
    let out = extract(&ph, ph.render(), &PhantomOverrides::default());
    check(
        "arc",
        &errors(&ph, &out, &[&ph.tubes[0]], &[], 0.0),
        0.02,
        0.1,
        0.03,
    );
}

#[test]
fn s_bend_at_every_scale() {
    for (s, mean, max, width) in [
        (0.05, 0.02, 0.1, 0.03),
        (0.1, 0.02, 0.1, 0.03),
        (0.2, 0.02, 0.1, 0.03),
    ] {
        let t = Tube::from_pieces(
            [-23.0, 7.0],
            0.0,
            &[
                Piece::Straight(5.0),
                Piece::Arc {
                    radius_mm: 12.0,
                    turn_deg: -70.0,
                },
                Piece::Arc {
                    radius_mm: 12.0,
                    turn_deg: 70.0,
                },
                Piece::Straight(20.0),
            ],
            2.5,
        );
        let (w, h) = ((40.0 / s) as u32, (30.0 / s) as u32);
        let ph = phantom(w, h, s, t, true);
        let out = extract(&ph, ph.render(), &PhantomOverrides::default());
        check(
            &format!("S at {s} mm/px"),
            &errors(&ph, &out, &[&ph.tubes[0]], &[], 0.0),
            mean,
            max,
            width,
        );
    }
}

#[test]
fn sine_lumen_with_varying_width() {
    let t = Tube::from_curve(
        |t| {
            let x = -33.0 + 66.0 * t;
            [x, 6.0 * (2.0 * std::f64::consts::PI * x / 40.0).sin()]
        },
        3.0,
    );
    let len = t.length_mm();
    let t = t.with_half_width(|s| 2.8 - 1.3 * s / len);
    let ph = phantom(600, 300, 0.1, t, true);
    let out = extract(&ph, ph.render(), &PhantomOverrides::default());
    check(
        "sine, narrowing",
        &errors(&ph, &out, &[&ph.tubes[0]], &[], 0.0),
        0.02,
        0.1,
        0.03,
    );
}

#[test]
fn photo_like_image_with_noise_and_uneven_lighting() {
    let t = Tube::from_pieces(
        [-33.0, 5.0],
        0.0,
        &[
            Piece::Straight(10.0),
            Piece::Arc {
                radius_mm: 15.0,
                turn_deg: -50.0,
            },
            Piece::Arc {
                radius_mm: 15.0,
                turn_deg: 50.0,
            },
            Piece::Straight(30.0),
        ],
        3.0,
    );
    let ph = phantom(600, 300, 0.1, t, true);
    for dark_ink in [true, false] {
        let photo = photo_of_print(
            &ph.render(),
            &PhotoLook {
                seed: 3,
                ..Default::default()
            },
            dark_ink,
        );
        // Through JPEG, as a phone would save it.
        let mut buf = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 85)
            .encode_image(&photo)
            .unwrap();
        let img = image::load_from_memory(&buf).unwrap().into_luma8();
        let out = extract(&ph, img, &PhantomOverrides::default());
        assert_eq!(out.lumen_is_bright(), !dark_ink);
        check(
            &format!("photo (dark ink: {dark_ink})"),
            &errors(&ph, &out, &[&ph.tubes[0]], &[], 0.0),
            0.03,
            0.15,
            0.06,
        );
    }
}

#[test]
fn bifurcation_takes_the_named_branch_or_the_farthest_opening() {
    use magplan::phantom::synthetic::shipped;
    // The shipped bifurcation geometry at half the resolution (keeps the test quick).
    let mut ph = shipped::bifurcation();
    ph.width_px /= 2;
    ph.height_px /= 2;
    ph.mm_per_px *= 2.0;
    let j = shipped::BIFURCATION_JUNCTION_MM;
    let img = ph.render();
    // Default target: the right-border opening, farthest along the lumen.
    let out = extract(&ph, img.clone(), &PhantomOverrides::default());
    let t = out.target();
    assert!(
        t.x > 59e-3,
        "default target {t:?} should be on the right border"
    );
    check(
        "bifurcation, main branch",
        &errors(&ph, &out, &[&ph.tubes[0], &ph.tubes[1]], &[j], 8.0),
        0.02,
        0.1,
        0.03,
    );
    // Named target on the side branch (as the shipped sidecar does).
    let side_end = ph.tubes[2]
        .centerline_mm
        .iter()
        .copied()
        .find(|p| p[1] <= -39.5)
        .unwrap();
    let out = extract(
        &ph,
        img,
        &PhantomOverrides {
            target_mm: Some([side_end[0], -39.9]),
            ..Default::default()
        },
    );
    assert!(
        out.target().y < -39e-3,
        "named target not reached: {:?}",
        out.target()
    );
    let e = errors(&ph, &out, &[&ph.tubes[0], &ph.tubes[2]], &[j], 8.0);
    check("bifurcation, side branch", &e, 0.02, 0.1, 0.03);
    // Every point of the path lies on the trunk or the side branch, not the main one.
    for p in out.centerline().points() {
        let q = [p.x * 1e3, p.y * 1e3];
        let on_route = ph.tubes[0]
            .nearest(q)
            .distance_mm
            .min(ph.tubes[2].nearest(q).distance_mm);
        assert!(
            on_route < 1.5,
            "point {q:?} is {on_route} mm off the chosen route"
        );
    }
}

#[test]
fn no_spur_survives_on_rough_noisy_walls() {
    use magplan::phantom::synthetic::SplitMix;
    let mut rng = SplitMix(11);
    let t = Tube::from_pieces(
        [-33.0, -6.0],
        0.0,
        &[
            Piece::Straight(12.0),
            Piece::Arc {
                radius_mm: 14.0,
                turn_deg: 60.0,
            },
            Piece::Arc {
                radius_mm: 14.0,
                turn_deg: -60.0,
            },
            Piece::Straight(30.0),
        ],
        3.0,
    );
    // Wall roughness: 40 bumps of 0.3-0.8 mm radius on either wall, plus sensor noise.
    let mut tubes = vec![t.clone()];
    for _ in 0..40 {
        let i = (rng.uniform() * (t.centerline_mm.len() - 2) as f64) as usize;
        let (a, b) = (t.centerline_mm[i], t.centerline_mm[i + 1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = dx.hypot(dy);
        let side = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
        let c = [a[0] - side * 3.0 * dy / l, a[1] + side * 3.0 * dx / l];
        tubes.push(Tube::from_pieces(
            c,
            0.0,
            &[Piece::Straight(0.02)],
            0.3 + 0.5 * rng.uniform(),
        ));
    }
    let ph = SyntheticPhantom {
        width_px: 600,
        height_px: 300,
        mm_per_px: 0.1,
        tubes,
        lumen_bright: true,
    };
    let photo = photo_of_print(
        &ph.render(),
        &PhotoLook {
            noise_sigma: 14.0,
            seed: 5,
            ..Default::default()
        },
        true,
    );
    // Unpruned, the rough walls do grow spurs (so the check below can fail) ...
    let spec = PhantomSpec::from_overrides(
        "rough",
        &PhantomOverrides {
            mm_per_px: Some(0.1),
            ..Default::default()
        },
        "test",
    );
    let unpruned = Phantom::from_image(
        photo.clone(),
        &spec,
        &PhantomSettings {
            spur_factor: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let spurs = unpruned.skeleton().free_ends.len();
    eprintln!("unpruned skeleton: {spurs} free ends");
    assert!(spurs >= 3, "the test image should make spurs: {spurs}");
    // ... and pruning removes every one of them.
    let out = extract(&ph, photo, &PhantomOverrides::default());
    let g = out.skeleton();
    assert!(g.junctions.is_empty(), "junctions left: {:?}", g.junctions);
    assert!(
        g.free_ends.is_empty(),
        "spurs left, ends at {:?}",
        g.free_ends
    );
    let e = errors(&ph, &out, &[&ph.tubes[0]], &[], 0.0);
    eprintln!("rough: mean {} max {}", e.mean_mm, e.max_mm);
    assert!(
        e.mean_mm < 0.05 && e.length_rel < 0.005,
        "mean {} length {}",
        e.mean_mm,
        e.length_rel
    );
}
