//! Arbitrary bytes as a scenario file. Whatever the text, the parser must
//! answer `Ok` or `Err` without panicking. A scenario it accepts must then
//! be usable: `validate()` and every derived configuration succeed (the
//! parser already validated it), the controllers, identifiers and the
//! plant build from those configurations, and the scenario survives the
//! round trip the CLI makes (`to_toml()` into the output directory, read
//! back by `crosstrack run`) unchanged.

#![no_main]

use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi};
use crosstrack_core::independent::IndependentP;
use crosstrack_core::mrac::Mrac;
use crosstrack_core::orientation_model::OrientationModel;
use crosstrack_core::rls::Rls;
use crosstrack_core::supervisor::Supervisor;
use crosstrack_core::track_geometry::{EstimatorConfig, GeometryEstimator};
use crosstrack_sim::devices::sonar_estimator;
use crosstrack_sim::plant::Plant;
use crosstrack_sim::scenario::{IdentifierKind, Scenario};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(scenario) = Scenario::from_toml(text) else {
        return;
    };
    check(&scenario);

    // The round trip. The serializer writes each f32 as the shortest
    // decimal that reads back to the same f32, so it is exact, and
    // `PartialEq` holds. The one exception is NaN (NaN != NaN); see below.
    let toml = scenario
        .to_toml()
        .unwrap_or_else(|e| panic!("a valid scenario serializes: {e}\n{scenario:?}"));
    let back = Scenario::from_toml(&toml)
        .unwrap_or_else(|e| panic!("the serialized scenario parses: {e}\n{toml}"));
    assert_eq!(back, scenario, "the round trip changed the scenario\n{toml}");
    assert_eq!(back.to_toml().as_deref(), Ok(toml.as_str()));
});

/// Everything a valid scenario must give without error.
fn check(s: &Scenario) {
    let fail = |what: &str, e: &dyn std::fmt::Display| -> ! {
        panic!("accepted scenario, but {what} fails: {e}\n{s:?}")
    };
    s.validate().unwrap_or_else(|e| fail("validate", &e));
    let plant = s.plant_config().unwrap_or_else(|e| fail("plant_config", &e));
    s.stack_level().unwrap_or_else(|e| fail("stack_level", &e));
    s.drive_mode().unwrap_or_else(|e| fail("drive_mode", &e));
    let kind = s.identifier_kind().unwrap_or_else(|e| fail("identifier_kind", &e));
    // The identification run's options of a validated scenario are usable.
    s.weave_mm_s().unwrap_or_else(|e| fail("weave_mm_s", &e));
    s.apply_unconverged().unwrap_or_else(|e| fail("apply_unconverged", &e));
    let mrac = s.mrac_config().unwrap_or_else(|e| fail("mrac_config", &e));
    let rls = s.rls_config().unwrap_or_else(|e| fail("rls_config", &e));
    let supervisor = s
        .supervisor_config()
        .unwrap_or_else(|e| fail("supervisor_config", &e));
    let coupling = s.coupling_config().unwrap_or_else(|e| fail("coupling_config", &e));
    let independent = s
        .independent_config()
        .unwrap_or_else(|e| fail("independent_config", &e));
    let gauge_mm = s
        .controller_gauge_mm()
        .unwrap_or_else(|e| fail("controller_gauge_mm", &e));
    s.faults_config().unwrap_or_else(|e| fail("faults_config", &e));

    // What the runner builds from them.
    Plant::new(plant.clone(), s.seed).unwrap_or_else(|e| fail("Plant::new", &e));
    let range_std = s
        .sonar_range_std_mm()
        .unwrap_or_else(|e| fail("sonar_range_std_mm", &e));
    sonar_estimator(&plant.sonar, range_std).unwrap_or_else(|e| fail("sonar_estimator", &e));
    IndependentP::new(independent).unwrap_or_else(|e| fail("IndependentP::new", &e));
    let pi = CrossCoupledPi::new(coupling, Compensation::UNITY)
        .unwrap_or_else(|e| fail("CrossCoupledPi::new", &e));
    let model = OrientationModel {
        k_l: s.plant.k_l,
        k_r: s.plant.k_r,
        nominal_radius_mm: s.plant.nominal_radius_mm,
        gauge_mm,
    };
    let mrac = Mrac::new(mrac).unwrap_or_else(|e| fail("Mrac::new", &e));
    let rls = Rls::new(rls).unwrap_or_else(|e| fail("Rls::new", &e));
    let built = match kind {
        IdentifierKind::Mrac => Supervisor::identifying(supervisor, model, pi, mrac).map(drop),
        IdentifierKind::Rls => Supervisor::identifying(supervisor, model, pi, rls).map(drop),
        IdentifierKind::Joint => {
            let joint = GeometryEstimator::new(EstimatorConfig::new(gauge_mm))
                .unwrap_or_else(|e| fail("GeometryEstimator::new", &e));
            Supervisor::identifying(supervisor, model, pi, joint).map(drop)
        }
    };
    built.unwrap_or_else(|e| fail("Supervisor::identifying", &e));
}
