//! One test per case of the stiff and extreme case list (docs/results.md, "Numerical stability"). Each case
//! lives in `penumbra::lab::stability` (shared with `penumbra stability`), where every
//! comparison states its independent answer and the arithmetic behind its tolerance; here
//! each case is asserted: no NaN, no infinity, no panic, every error within tolerance.

use penumbra::lab::stability;

fn assert_case(n: u32) {
    let r = stability::run(n).expect("case exists");
    assert!(r.probes > 0, "case {n} made no comparison");
    assert!(
        r.passed(),
        "case {n} {}: {} failed of {} probes, {} non-finite, worst relative error {:?}:\n{}",
        r.name,
        r.failed,
        r.probes,
        r.non_finite,
        r.worst_rel_err,
        r.failures.join("\n")
    );
}

#[test]
fn case_01_receiver_near_the_light_line() {
    assert_case(1);
}

#[test]
fn case_02_receiver_on_the_line_extension() {
    assert_case(2);
}

#[test]
fn case_03_receiver_on_the_light_segment() {
    assert_case(3);
}

#[test]
fn case_04_light_crossing_the_horizon() {
    assert_case(4);
}

#[test]
fn case_05_very_long_and_very_short_lights() {
    assert_case(5);
}

#[test]
fn case_06_invalid_lights() {
    assert_case(6);
}

#[test]
fn case_07_polygon_pierced_by_light_line() {
    assert_case(7);
}

#[test]
fn case_08_polygon_edge_on_to_the_light() {
    assert_case(8);
}

#[test]
fn case_09_polygon_crossing_theta_zero() {
    assert_case(9);
}

#[test]
fn case_10_polygon_touching_or_pierced_by_the_light() {
    assert_case(10);
}

#[test]
fn case_11_occluder_in_contact_with_the_receiver() {
    assert_case(11);
}

#[test]
fn case_12_grazing_occluder() {
    assert_case(12);
}

#[test]
fn case_13_deep_stacks() {
    assert_case(13);
}

#[test]
fn case_14_degenerate_triangles() {
    assert_case(14);
}

#[test]
fn case_15_translation_and_scale() {
    assert_case(15);
}

#[test]
fn case_16_buffer_resolutions() {
    assert_case(16);
}

#[test]
fn case_17_receivers_on_sector_and_band_boundaries() {
    assert_case(17);
}

#[test]
fn case_18_light_inside_a_closed_mesh() {
    assert_case(18);
}

#[test]
fn case_19_bad_input_files() {
    assert_case(19);
}
