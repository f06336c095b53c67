//! Helpers shared by the command-line tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// A temporary directory that tests write input files into and read outputs from.
pub struct Dir(tempfile::TempDir);

impl Dir {
    /// A fresh, empty directory, removed when dropped.
    pub fn new() -> Self {
        Self(tempfile::tempdir().unwrap())
    }

    /// Writes `text` to `name` inside the directory and returns its path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// The path of `name` inside the directory (not created).
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.path().join(name)
    }
}

/// The S-bend ([`magplan::phantom::s_bend`]: a short S-shaped 6 mm lumen in an 80 × 50 mm
/// image at 0.1 mm/px, fast enough to plan in a test), saved as `s.png` in `dir`.
pub fn s_bend_phantom(dir: &std::path::Path) -> PathBuf {
    let path = dir.join("s.png");
    magplan::phantom::s_bend::phantom()
        .render()
        .save(&path)
        .unwrap();
    path
}

/// [`s_bend_phantom`] in `dir`, planned with `settings` for the default robot and rig and
/// written to `dir/plan.json`: the image and the plan.
pub fn plan_s_bend(
    dir: &std::path::Path,
    settings: &magplan::plan::PlanSettings,
) -> (PathBuf, magplan::report::PlanFile) {
    use magplan::phantom::{Phantom, PhantomOverrides};
    use magplan::plan::export::{PhantomInfo, to_plan_file};
    let image = s_bend_phantom(dir);
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let (robot, rig) = (magplan::rod::Robot::default(), magplan::rig::Rig::default());
    let planned =
        magplan::plan::plan(&phantom, &robot, &rig, settings, &magplan::plan::NoProgress).unwrap();
    let info = PhantomInfo::of(&phantom, &image.display().to_string());
    let file = to_plan_file(&planned, &info, &robot, &rig, settings);
    file.write(&dir.join("plan.json")).unwrap();
    (image, file)
}

/// Small, fast planner settings for planning [`s_bend_phantom`] in a test.
pub fn quick_plan_settings(strategy: magplan::plan::Strategy) -> magplan::plan::PlanSettings {
    use magplan::plan::PlanSettings;
    use magplan::plan::search::SampledSeedSettings;
    PlanSettings {
        strategy,
        max_steps: 4,
        anchor_every: 8,
        window: 8,
        breakpoint_every: 4,
        seeds: SampledSeedSettings {
            samples: 120,
            keep: 2,
            ..SampledSeedSettings::default()
        },
        anchor_refine_count: 1,
        refine: magplan::plan::refine::RefineSettings {
            max_iterations: 2,
            ..Default::default()
        },
        ..PlanSettings::default()
    }
}

/// [`quick_plan_settings`] for a continuous plan of [`s_bend_phantom`]: shorter tracks.
pub fn quick_continuous_settings(strategy: magplan::plan::Strategy) -> magplan::plan::PlanSettings {
    use magplan::plan::continuous::ContinuousSettings;
    magplan::plan::PlanSettings {
        continuous: Some(ContinuousSettings {
            track_reach: 4,
            pursuit_reach: 8,
            ..ContinuousSettings::default()
        }),
        ..quick_plan_settings(strategy)
    }
}

/// Runs `magplan shape ARGS`.
pub fn shape(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("shape")
        .args(args)
        .output()
        .unwrap()
}

/// A successful command's stdout as JSON (the stderr shown otherwise).
pub fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
