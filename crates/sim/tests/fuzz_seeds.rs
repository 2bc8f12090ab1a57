//! The committed seeds of the `scenario_parser` fuzz target
//! (`fuzz/corpus/scenario_parser/`, see `docs/fuzzing.md`) parse as
//! documented here, so that a seed keeps exercising what it was written for.

use std::path::{Path, PathBuf};

use crosstrack_sim::scenario::{IdentifierKind, Scenario, ScenarioError, StackLevel};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/scenario_parser")
}

fn parse(name: &str) -> Result<Scenario, ScenarioError> {
    let path = corpus().join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Scenario::from_toml(&text)
}

/// Seeds the parser accepts.
const ACCEPTED: [&str; 11] = [
    "seed_default",
    "seed_empty",
    "seed_doc_example",
    "seed_cli_rls",
    "seed_register_stack",
    "seed_paper_options",
    "seed_every_option",
    "seed_dotted_and_inline",
    "seed_faults",
    "seed_unseen_plant",
    "seed_joint",
];

/// Seeds the parser refuses, with the key the error names (empty for a
/// syntax error).
const REFUSED: [(&str, &str); 14] = [
    ("seed_unknown_key", "plant.r_lmm"),
    ("seed_unknown_section", "unknown"),
    ("seed_wrong_type", "identify.period_s"),
    ("seed_negative_radius", "plant.r_l_mm"),
    ("seed_negative_seed", "seed"),
    ("seed_huge", "plant.r_l_mm"),
    ("seed_nan", "plant.gauge_mm"),
    ("seed_nan_spans", "identify.mrac_burn_in_s"),
    ("seed_nan_ignored_gamma", "identify.mrac_gamma"),
    ("seed_inf", "sonar.max_range_mm"),
    ("seed_tiny_periods", "plant.physics_step_ms"),
    ("seed_faults_jitter", "faults.deadline_jitter"),
    ("seed_faults_nan_time", "faults.power_cut_at_s"),
    ("seed_syntax_error", ""),
];

#[test]
fn every_seed_is_listed() {
    let mut on_disk: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with("seed_"))
        .collect();
    let mut listed: Vec<String> = ACCEPTED
        .iter()
        .chain(REFUSED.iter().map(|(n, _)| n))
        .map(ToString::to_string)
        .collect();
    on_disk.sort();
    listed.sort();
    assert_eq!(on_disk, listed);
}

#[test]
fn the_accepted_seeds_parse_and_round_trip() {
    for name in ACCEPTED {
        let s = parse(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let back = Scenario::from_toml(&s.to_toml().unwrap()).unwrap();
        assert_eq!(back, s, "{name}");
    }
    let default = Scenario::default();
    for name in ["seed_default", "seed_empty"] {
        assert_eq!(parse(name).unwrap(), default, "{name}");
    }
    // The paper's scenario (examples/scenarios/paper.toml) is the default
    // but for the paper's identifier.
    let mut paper = default.clone();
    paper.identify.identifier = "mrac".to_string();
    assert_eq!(parse("seed_doc_example").unwrap(), paper);
    // The full default file is what `to_toml` writes (regenerate it when a
    // key is added).
    let text = std::fs::read_to_string(corpus().join("seed_default")).unwrap();
    assert_eq!(text, default.to_toml().unwrap());
    let joint = parse("seed_joint").unwrap();
    assert_eq!(joint.identifier_kind(), Ok(IdentifierKind::Joint));
    assert_eq!(joint.weave_mm_s(), Ok(6.0));
    assert_eq!(joint.apply_unconverged(), Ok(false));
    let rls = parse("seed_cli_rls").unwrap();
    assert_eq!(rls.identifier_kind(), Ok(IdentifierKind::Rls));
    assert_eq!(
        parse("seed_register_stack").unwrap().stack_level(),
        Ok(StackLevel::Register)
    );
    let every = parse("seed_every_option").unwrap();
    assert!(every.plant.icr_offset_mm.is_some() && every.drive.c_r.is_some());
    assert_eq!(parse("seed_dotted_and_inline").unwrap().drive.runs, 1);
    let unseen = parse("seed_unseen_plant").unwrap().plant_config().unwrap();
    assert!(unseen.sonar.opposite_wall.is_some() && unseen.speed_slip.per_mm_s.right > 0.0);
    let faults = parse("seed_faults").unwrap().faults_config().unwrap();
    assert!(faults.power_cut_at.is_some() && !faults.none());
}

#[test]
fn the_refused_seeds_name_their_key() {
    for (name, key) in REFUSED {
        let err = parse(name).expect_err(name);
        match (&err, key) {
            (ScenarioError::Parse { key: k, .. }, "") => assert!(k.is_empty(), "{name}: {err}"),
            _ => {
                let msg = err.to_string();
                assert!(msg.contains(&format!("`{key}`")), "{name}: {msg}");
            }
        }
    }
}
