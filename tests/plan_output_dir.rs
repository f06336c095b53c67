//! `magplan plan --out DIR` writes DIR as a set (issue 22, defect 5): killed at random
//! points of a run, DIR is found either exactly as it was or holding the new plan whole
//! and consistent (plan.json, plan.csv and program.csv of one plan, pictures only of its
//! steps), and a user's own files in DIR are never lost.

use std::collections::BTreeMap;
use std::hash::{BuildHasher, Hasher};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use magplan::report::PlanFile;

mod common;

fn plan_command(image: &Path, out: &Path, max_steps: usize) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_magplan"));
    c.arg("plan")
        .arg(image)
        .arg("--out")
        .arg(out)
        .args(["--max-steps", &max_steps.to_string()])
        // What is written, not what is planned, is under test: the faster objective.
        .args(["--objective", "nominal"])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    c
}

/// Every file of `dir` (not recursing) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// The step rows' insertion ranges of a CSV with a `step` column, by the columns named.
fn csv_column(text: &str, name: &str) -> Vec<String> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let k = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    r.records().map(|x| x.unwrap()[k].to_string()).collect()
}

/// Checks that `files` (a snapshot) hold one plan whole: plan.json, plan.csv and
/// program.csv of the same steps, the overview and clearance pictures, and a picture of
/// each step and no other. Returns the number of steps.
fn one_whole_plan(files: &BTreeMap<String, Vec<u8>>) -> Result<usize, String> {
    let text = |name: &str| {
        files
            .get(name)
            .map(|b| String::from_utf8_lossy(b).into_owned())
            .ok_or(format!("{name} is missing"))
    };
    let plan = PlanFile::from_json(&text("plan.json")?, "plan.json").map_err(|e| e.to_string())?;
    let n = plan.steps.len();
    let starts: Vec<f64> = plan.steps.iter().map(|s| s.insertion_mm[0]).collect();
    let csv_starts: Vec<f64> = csv_column(&text("plan.csv")?, "insertion_start_mm")
        .iter()
        .map(|x| x.parse().unwrap())
        .collect();
    if csv_starts != starts {
        return Err(format!("plan.csv {csv_starts:?} vs plan.json {starts:?}"));
    }
    let program = text("program.csv")?;
    let kinds = csv_column(&program, "kind");
    let depth = csv_column(&program, "insertion_mm");
    let program_starts: Vec<f64> = kinds
        .iter()
        .zip(&depth)
        .filter(|(k, _)| *k == "step")
        .map(|(_, d)| d.parse().unwrap())
        .collect();
    if program_starts != starts {
        return Err(format!(
            "program.csv {program_starts:?} vs plan.json {starts:?}"
        ));
    }
    for name in ["overview.png", "clearance.png"] {
        text(name)?;
    }
    let pictures: Vec<&String> = files
        .keys()
        .filter(|k| k.starts_with("step_") && k.ends_with(".png"))
        .collect();
    let expected: Vec<String> = (1..=n).map(|k| format!("step_{k:02}.png")).collect();
    if pictures
        .iter()
        .map(|s| s.as_str())
        .ne(expected.iter().map(|s| s.as_str()))
    {
        return Err(format!("pictures {pictures:?} for {n} steps"));
    }
    Ok(n)
}

/// A random fraction in [0, 1) (std's per-process random hasher keys).
fn random_fraction(salt: u64) -> f64 {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(salt);
    (h.finish() >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn a_killed_plan_leaves_the_directory_as_it_was_or_whole() {
    let root = tempfile::tempdir().unwrap();
    let image = common::s_bend_phantom(root.path());
    let dir = root.path().join("out");

    // An earlier plan with more steps, and the user's own files beside it.
    let ok = plan_command(&image, &dir, 6).status().unwrap();
    assert!(ok.success());
    std::fs::write(dir.join("notes.txt"), "the user's").unwrap();
    std::fs::create_dir(dir.join("photos")).unwrap();
    std::fs::write(dir.join("photos/frame1.txt"), "also the user's").unwrap();
    let old = snapshot(&dir);
    let old_steps = one_whole_plan(&old).unwrap();

    // How long a new plan takes, written elsewhere.
    let t0 = Instant::now();
    let timing = root.path().join("timing");
    assert!(plan_command(&image, &timing, 2).status().unwrap().success());
    let run = t0.elapsed();
    let new_steps = one_whole_plan(&snapshot(&timing)).unwrap();
    assert!(
        new_steps < old_steps,
        "the test needs the new plan to have fewer steps ({new_steps} vs {old_steps})"
    );

    // Killed at random points, most near the end where the files are written.
    let mut outcomes = Vec::new();
    for k in 0..2 {
        let at = run.mul_f64(0.6 + 0.5 * random_fraction(k));
        let mut child = plan_command(&image, &dir, 2).spawn().unwrap();
        std::thread::sleep(at);
        let finished = child.try_wait().unwrap().is_some();
        let _ = child.kill();
        let _ = child.wait();
        let now = snapshot(&dir);
        let state = if now == old {
            "as it was"
        } else {
            let n = one_whole_plan(&now).unwrap_or_else(|e| {
                panic!("killed after {at:?}: DIR is neither old nor whole: {e}")
            });
            assert_eq!(n, new_steps);
            assert_eq!(
                now["notes.txt"], old["notes.txt"],
                "the user's file changed"
            );
            "new"
        };
        assert_eq!(
            std::fs::read_to_string(dir.join("photos/frame1.txt")).unwrap(),
            "also the user's"
        );
        outcomes.push((at, finished, state));
    }
    eprintln!("kills (delay, had finished, DIR): {outcomes:?}");

    // And a run that finishes: the new plan whole, none of the old plan's pictures.
    assert!(plan_command(&image, &dir, 2).status().unwrap().success());
    let now = snapshot(&dir);
    assert_eq!(one_whole_plan(&now).unwrap(), new_steps);
    assert_eq!(now["notes.txt"], old["notes.txt"]);
    assert!(!dir.join(format!("step_{old_steps:02}.png")).exists());
    // Nothing is left beside DIR (staged or old copies).
    let beside: Vec<String> = std::fs::read_dir(root.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out."))
        .collect();
    assert!(
        beside.iter().all(|n| n.contains("staged")),
        "only a killed run's staging may be left: {beside:?}"
    );
}
