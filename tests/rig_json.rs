//! rig.json: the built-in default against SPEC §3's JSON, round trips, and every
//! validation error naming its key and the fix.

use magplan::rig::{Orientations, Rig, RigError};
use proptest::prelude::*;
use serde_json::Value;

/// SPEC §3's default rig, verbatim.
const SPEC_DEFAULT: &str = r#"{
  "arms": [
    {"name": "arm1", "base_mm": [-150.0, -150.0, 0.0], "base_yaw_deg": 45.0, "reach_mm": [120.0, 320.0],
     "magnet": {"diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
     "orientations_deg": [0, 90, 180, 270]},
    {"name": "arm2", "base_mm": [150.0, -150.0, 0.0], "base_yaw_deg": 135.0, "reach_mm": [120.0, 320.0],
     "magnet": {"diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
     "orientations_deg": "continuous"}
  ],
  "magnet_height_mm": 0.0,
  "min_magnet_gap_mm": 3.0,
  "wall_thickness_mm": 1.5,
  "phantom_top_mm": 10.0,
  "electromagnet": {"max_field_mT": 20.0, "center_mm": [0.0, 0.0, 0.0], "radius_mm": 15.0}
}"#;

/// JSON values equal with numbers compared as f64 (`90` and `90.0` are the same).
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        _ => a == b,
    }
}

#[test]
fn default_is_the_spec_rig_exactly() {
    let spec = Rig::from_json_str(SPEC_DEFAULT, "SPEC §3").unwrap();
    assert_eq!(spec, Rig::default());
    let written = serde_json::to_value(Rig::default()).unwrap();
    let expected: Value = serde_json::from_str(SPEC_DEFAULT).unwrap();
    assert!(same(&written, &expected), "{written:#}");
}

#[test]
fn omitted_optional_keys_take_their_defaults() {
    let mut v: Value = serde_json::from_str(SPEC_DEFAULT).unwrap();
    let obj = v.as_object_mut().unwrap();
    for k in [
        "magnet_height_mm",
        "min_magnet_gap_mm",
        "wall_thickness_mm",
        "phantom_top_mm",
        "electromagnet",
    ] {
        obj.remove(k);
    }
    let rig: Rig = serde_json::from_value(v).unwrap();
    assert_eq!(rig, Rig::default());
}

#[test]
fn a_rig_inside_another_document_is_validated() {
    #[derive(serde::Deserialize)]
    struct Plan {
        #[allow(dead_code)]
        rig: Rig,
    }
    let bad = SPEC_DEFAULT.replace("\"radius_mm\": 15.0", "\"radius_mm\": -1");
    let err = serde_json::from_str::<Plan>(&format!("{{\"rig\": {bad}}}"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("electromagnet.radius_mm") && err.contains("line"),
        "{err}"
    );
}

fn invalid(text: &str) -> (String, String) {
    match Rig::from_json_str(text, "my_rig.json") {
        Err(e @ RigError::Invalid { .. }) => {
            let RigError::Invalid { ref key, .. } = e else {
                unreachable!()
            };
            (key.clone(), e.to_string())
        }
        other => panic!("expected a validation error, got {other:?}"),
    }
}

#[test]
fn every_bad_value_names_its_key_and_the_fix() {
    let cases: [(&str, &str, &str, &str); 14] = [
        (
            "\"name\": \"arm2\"",
            "\"name\": \"arm1\"",
            "arms[1].name",
            "unique",
        ),
        (
            "\"name\": \"arm1\"",
            "\"name\": \"\"",
            "arms[0].name",
            "non-empty",
        ),
        (
            "\"name\": \"arm1\"",
            "\"name\": \"arm 1,x\"",
            "arms[0].name",
            "letters",
        ),
        (
            "\"reach_mm\": [120.0, 320.0]",
            "\"reach_mm\": [320.0, 120.0]",
            "arms[0] (\"arm1\").reach_mm",
            "min < max",
        ),
        (
            "\"reach_mm\": [120.0, 320.0]",
            "\"reach_mm\": [-5.0, 320.0]",
            "arms[0] (\"arm1\").reach_mm",
            "0 <= min",
        ),
        (
            "\"diameter_mm\": 3.5",
            "\"diameter_mm\": 0",
            "arms[0] (\"arm1\").magnet.diameter_mm",
            "positive",
        ),
        (
            "\"length_mm\": 7.0",
            "\"length_mm\": -7",
            "arms[0] (\"arm1\").magnet.length_mm",
            "positive",
        ),
        (
            "\"remanence_T\": 1.42",
            "\"remanence_T\": 1420",
            "arms[0] (\"arm1\").magnet.remanence_T",
            "tesla",
        ),
        (
            "[0, 90, 180, 270]",
            "[]",
            "arms[0] (\"arm1\").orientations_deg",
            "continuous",
        ),
        (
            "\"min_magnet_gap_mm\": 3.0",
            "\"min_magnet_gap_mm\": -1",
            "min_magnet_gap_mm",
            ">= 0",
        ),
        (
            "\"wall_thickness_mm\": 1.5",
            "\"wall_thickness_mm\": -1.5",
            "wall_thickness_mm",
            ">= 0",
        ),
        (
            "\"phantom_top_mm\": 10.0",
            "\"phantom_top_mm\": -3",
            "phantom_top_mm",
            ">= 0",
        ),
        (
            "\"max_field_mT\": 20.0",
            "\"max_field_mT\": -20",
            "electromagnet.max_field_mT",
            ">= 0",
        ),
        (
            "\"radius_mm\": 15.0",
            "\"radius_mm\": 0",
            "electromagnet.radius_mm",
            "positive",
        ),
    ];
    for (from, to, key, fix) in cases {
        assert!(SPEC_DEFAULT.contains(from), "{from}");
        let (got_key, message) = invalid(&SPEC_DEFAULT.replacen(from, to, 1));
        assert_eq!(got_key, key, "{message}");
        assert!(message.starts_with("my_rig.json: "), "{message}");
        assert!(message.contains(fix), "{message}");
    }
}

#[test]
fn malformed_json_is_a_parse_error_with_its_position() {
    let cases = [
        ("\"reach_mm\"", "\"reach\"", "unknown field `reach`"),
        ("\"continuous\"", "\"any\"", "\"continuous\""),
        ("[-150.0, -150.0, 0.0]", "[-150.0, -150.0]", "line 3"),
        (
            "\"magnet_height_mm\"",
            "\"magnet_height\"",
            "unknown field `magnet_height`",
        ),
        ("\"radius_mm\"", "\"radius\"", "unknown field `radius`"),
    ];
    for (from, to, needle) in cases {
        let err = Rig::from_json_str(&SPEC_DEFAULT.replacen(from, to, 1), "r.json").unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, RigError::Parse { .. }), "{msg}");
        assert!(msg.starts_with("r.json: ") && msg.contains(needle), "{msg}");
    }
    let trailing = format!("{SPEC_DEFAULT} x");
    assert!(matches!(
        Rig::from_json_str(&trailing, "t"),
        Err(RigError::Parse { .. })
    ));
}

#[test]
fn files_are_read_and_missing_ones_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rig.json");
    std::fs::write(&path, SPEC_DEFAULT).unwrap();
    assert_eq!(Rig::from_file(&path).unwrap(), Rig::default());
    let missing = dir.path().join("nope.json");
    let err = Rig::from_file(&missing).unwrap_err();
    assert!(matches!(err, RigError::Read { .. }));
    assert!(err.to_string().contains("nope.json"), "{err}");
}

fn finite_mm() -> impl Strategy<Value = f64> {
    -500.0..500.0f64
}

fn rigs() -> impl Strategy<Value = Rig> {
    let arm = (
        (finite_mm(), finite_mm(), finite_mm()),
        -360.0..360.0f64,
        (0.0..100.0f64, 1e-3..300.0f64),
        (0.1..20.0f64, 0.1..40.0f64, 0.01..2.0f64),
        prop::option::of(prop::collection::vec(-360.0..360.0f64, 1..6)),
    );
    (
        prop::collection::vec(arm, 0..4),
        -50.0..50.0f64,
        0.0..10.0f64,
        (
            0.0..50.0f64,
            (finite_mm(), finite_mm(), finite_mm()),
            0.1..100.0f64,
        ),
    )
        .prop_map(|(arms, height, gap, (max_field, c, radius))| {
            let mut rig = Rig::default();
            rig.arms = arms
                .into_iter()
                .enumerate()
                .map(
                    |(i, (b, yaw, (rmin, extra), (d, l, br), orient))| magplan::rig::Arm {
                        name: format!("arm_{i}"),
                        base_mm: [b.0, b.1, b.2],
                        base_yaw_deg: yaw,
                        reach_mm: [rmin, rmin + extra],
                        magnet: magplan::rig::Magnet {
                            diameter_mm: d,
                            length_mm: l,
                            remanence_t: br,
                        },
                        orientations_deg: orient
                            .map_or(Orientations::Continuous, Orientations::Discrete),
                    },
                )
                .collect();
            rig.magnet_height_mm = height;
            rig.min_magnet_gap_mm = gap;
            rig.electromagnet.max_field_mt = max_field;
            rig.electromagnet.center_mm = [c.0, c.1, c.2];
            rig.electromagnet.radius_mm = radius;
            rig
        })
}

proptest! {
    #[test]
    fn valid_rigs_round_trip_exactly(rig in rigs()) {
        rig.validate().unwrap();
        let text = serde_json::to_string_pretty(&rig).unwrap();
        let back = Rig::from_json_str(&text, "round trip").unwrap();
        prop_assert_eq!(back, rig);
    }
}

#[test]
fn a_keep_out_that_is_not_a_number_names_its_key() {
    // JSON has no NaN; a rig built in code can, and validation names the key.
    for key in ["wall_thickness_mm", "phantom_top_mm"] {
        let mut rig = Rig::default();
        match key {
            "wall_thickness_mm" => rig.wall_thickness_mm = f64::NAN,
            _ => rig.phantom_top_mm = f64::NAN,
        }
        let e = rig.validate().unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("NaN"), "{e}");
    }
}
