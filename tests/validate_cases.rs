//! The hard cases of `splash validate` at the sizes that keep `cargo test` fast.
//! Each case carries its own tolerance, justified in `splash::validate`.

use splash::validate::{self, Case, Size};

fn assert_all_pass(cases: &[Case]) {
    assert!(!cases.is_empty(), "no case ran");
    let failed: Vec<String> = cases
        .iter()
        .filter(|c| !c.pass)
        .map(|c| {
            format!(
                "{}: measured {:e}, expected {:e}",
                c.name, c.measured, c.expected
            )
        })
        .collect();
    assert!(failed.is_empty(), "failed cases:\n{}", failed.join("\n"));
}

#[test]
fn head_on_collisions() {
    let cases = validate::head_on_cases();
    // 2 partners x 4 speeds x (restitution, contact time, overlap, energy).
    assert_eq!(cases.len(), 32);
    assert!(
        cases
            .iter()
            .filter(|c| c.name.contains("restitution"))
            .count()
            == 8
    );
    assert_all_pass(&cases);
}

#[test]
fn restitution_converges_at_second_order() {
    assert_all_pass(&validate::convergence_cases());
}

#[test]
fn grazing_contact_neither_tunnels_nor_gains_energy() {
    assert_all_pass(&validate::grazing_cases());
}

#[test]
fn resting_column_matches_static_hertz() {
    assert_all_pass(&validate::column_cases(Size::Quick));
}

#[test]
fn energy_budget_closes() {
    assert_all_pass(&validate::energy_cases(Size::Quick));
}

#[test]
fn too_large_a_step_is_refused() {
    assert_all_pass(&validate::step_refusal_cases());
}

#[test]
fn hooke_restitution_and_contact_time_are_analytic() {
    assert_all_pass(&validate::hooke::cases());
}

#[test]
fn a_failing_case_is_reported_as_failing() {
    // The table and pass flags must not hide a failure.
    let c = Case::new("x", 1.0, 0.9, 0.002, validate::Check::Within, "");
    assert!(!c.pass);
    assert!(validate::table(&[c]).contains("FAIL"));
}
