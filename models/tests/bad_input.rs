//! Bad trees, inflows and solver states give clear errors naming the item (issue 2).

use hemopinn_models::solver::{Solver, SolverConfig};
use hemopinn_models::tree::{Tree, parse_spec};
use hemopinn_models::{Inflow, SolverError, TreeError};

const GOOD: &str = r#"
schema_version = 1
id = "tiny"
description = "a bifurcation"
inlet_vessel = 1
[inflow]
file = "none"
[blood]
density_kg_m3 = 1050.0
viscosity_pa_s = 0.004
[profile]
alpha = 1.0
gamma = 9.0
[tube_law]
kind = "elastic"
external_pressure_pa = 0.0
[[vessel]]
id = 1
name = "parent"
length_m = 0.1
radius_proximal_m = 0.008
radius_distal_m = 0.008
youngs_modulus_pa = 5e5
wall_thickness_m = 1e-3
daughters = [2, 3]
[[vessel]]
id = 2
name = "left"
length_m = 0.1
radius_proximal_m = 0.005
radius_distal_m = 0.005
youngs_modulus_pa = 7e5
wall_thickness_m = 7e-4
[[vessel]]
id = 3
name = "right"
length_m = 0.1
radius_proximal_m = 0.005
radius_distal_m = 0.005
youngs_modulus_pa = 7e5
wall_thickness_m = 7e-4
[[windkessel]]
vessel = 2
r1_pa_s_m3 = 7e7
r2_pa_s_m3 = 3e9
c_m3_pa = 3.6e-10
[[windkessel]]
vessel = 3
r1_pa_s_m3 = 7e7
r2_pa_s_m3 = 3e9
c_m3_pa = 3.6e-10
"#;

fn inflow() -> Inflow {
    Inflow::fourier(1.0, 1e-5, vec![5e-6], vec![5e-6])
}

fn load(text: &str) -> Result<Tree, TreeError> {
    Tree::from_spec(parse_spec("test.toml", text)?, inflow())
}

fn err(text: &str) -> String {
    load(text).unwrap_err().to_string()
}

#[test]
fn good_tree_loads() {
    let t = load(GOOD).unwrap();
    assert_eq!(t.nodes().len(), 4);
}

#[test]
fn missing_field_is_named() {
    let e = err(&GOOD.replacen("length_m = 0.1\n", "", 1));
    assert!(e.contains("length_m") && e.contains("test.toml"), "{e}");
}

#[test]
fn unknown_field_is_named() {
    let e = err(&GOOD.replacen("name = \"left\"", "name = \"left\"\ncolour = \"red\"", 1));
    assert!(e.contains("colour"), "{e}");
}

#[test]
fn negative_length_is_named() {
    let e = err(&GOOD.replacen(
        "length_m = 0.1\nradius_proximal_m = 0.005",
        "length_m = -0.1\nradius_proximal_m = 0.005",
        1,
    ));
    assert!(
        e.contains("vessel 2") && e.contains("length_m") && e.contains("-0.1"),
        "{e}"
    );
}

#[test]
fn directed_cycle_is_found() {
    let text = GOOD
        .replacen("name = \"left\"", "name = \"left\"\ndaughters = [3]", 1)
        .replacen("name = \"right\"", "name = \"right\"\ndaughters = [2]", 1);
    let e = err(&text);
    assert!(e.contains("downstream of itself"), "{e}");
}

#[test]
fn dangling_daughter_is_named() {
    let e = err(&GOOD.replacen("daughters = [2, 3]", "daughters = [2, 3, 9]", 1));
    assert!(e.contains("vessel 1") && e.contains("daughter 9"), "{e}");
}

#[test]
fn non_positive_compliance_is_named() {
    let e = err(&GOOD.replacen("c_m3_pa = 3.6e-10", "c_m3_pa = 0.0", 1));
    assert!(e.contains("windkessel on vessel 2") && e.contains("c_m3_pa"), "{e}");
}

#[test]
fn open_end_is_reported() {
    let text = GOOD.replacen("[[windkessel]]\nvessel = 3", "[[windkessel]]\nvessel = 2", 1);
    let e = err(&text);
    assert!(e.contains("vessel 3") && e.contains("no daughters"), "{e}");
}

#[test]
fn missing_wall_parameter_is_named() {
    let e = err(&GOOD.replacen("youngs_modulus_pa = 5e5\n", "", 1));
    assert!(e.contains("youngs_modulus_pa") && e.contains("vessel 1"), "{e}");
}

#[test]
fn unsupported_schema_version() {
    let e = err(&GOOD.replacen("schema_version = 1", "schema_version = 7", 1));
    assert!(e.contains("schema_version 7"), "{e}");
}

#[test]
fn non_monotone_inflow_file() {
    let e = Inflow::from_csv("inflow.csv", "t_s,q_m3_s\n0,1\n0.3,2\n0.2,3\n1.0,1\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("inflow.csv") && e.contains("row 3"), "{e}");
}

#[test]
fn blow_up_is_an_error_not_a_panic() {
    // A net outflow of 50 l/s through the inlet empties the vessels: the area would become negative.
    let tree = Tree::from_spec(
        parse_spec("t", GOOD).unwrap(),
        Inflow::fourier(1.0, -5e-2, vec![5e-2], vec![0.0]),
    )
    .unwrap();
    let cfg = SolverConfig {
        max_cycles: 3,
        ..Default::default()
    };
    let r = Solver::new(&tree, &cfg).unwrap().run_periodic(&mut |_| true);
    match r {
        Err(SolverError::NonFinite { .. } | SolverError::Cfl { .. } | SolverError::Junction { .. }) => {}
        other => panic!("expected a solver error, got {other:?}"),
    }
}

#[test]
fn bad_solver_setting_is_named() {
    let tree = load(GOOD).unwrap();
    let cfg = SolverConfig {
        cfl: 1.5,
        ..Default::default()
    };
    let e = Solver::new(&tree, &cfg).err().unwrap().to_string();
    assert!(e.contains("cfl"), "{e}");
}

#[test]
fn bad_taper_refinement_is_named() {
    let tree = load(GOOD).unwrap();
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let cfg = SolverConfig {
            max_taper_per_cell: Some(bad),
            ..Default::default()
        };
        let e = Solver::new(&tree, &cfg).err().unwrap().to_string();
        assert!(e.contains("max_taper_per_cell") && e.contains("positive"), "{e}");
    }
}

#[test]
fn stiffening_on_an_elastic_tree_is_named() {
    let text = GOOD.replacen(
        "c_m3_pa = 3.6e-10\n[[windkessel]]",
        "c_m3_pa = 3.6e-10\nstiffening = { arterial_fraction = 0.5, reference_pressure_pa = 12000.0 }\n[[windkessel]]",
        1,
    );
    let e = err(&text);
    assert!(
        e.contains("windkessel on vessel 2") && e.contains("stiffening") && e.contains("Reymond"),
        "{e}"
    );
}

#[test]
fn stiffening_fraction_outside_the_unit_interval_is_named() {
    let t8 = Tree::named_or_file("reymond8").unwrap();
    for bad in [1.5, -0.1, f64::NAN] {
        let mut spec = t8.to_spec();
        let st = spec
            .windkessels
            .iter_mut()
            .find_map(|w| w.stiffening.as_mut())
            .expect("reymond8's lumped outlets stiffen");
        st.arterial_fraction = bad;
        let e = Tree::from_spec(spec, t8.inflow.clone()).unwrap_err().to_string();
        assert!(
            e.contains("stiffening.arterial_fraction") && e.contains("[0, 1]"),
            "{e}"
        );
    }
}

/// A wave correction of another period than the tree's inflow, with unequal real and imaginary
/// parts, non-finite harmonics or a non-positive fitted inflow is an error naming the field;
/// a tree whose inflow was replaced by one of another period is refused by the solver, naming
/// the outlet.
#[test]
fn a_bad_wave_correction_is_named() {
    let t8 = Tree::named_or_file("reymond8").unwrap();
    let edit = |f: &dyn Fn(&mut hemopinn_models::tree::WaveSpec)| {
        let mut spec = t8.to_spec();
        let w = spec
            .windkessels
            .iter_mut()
            .find_map(|w| w.wave.as_mut())
            .expect("reymond8's lumped outlets carry waves");
        f(w);
        Tree::from_spec(spec, t8.inflow.clone()).unwrap_err().to_string()
    };
    let e = edit(&|w| w.period_s = 0.8);
    assert!(e.contains("wave.period_s") && e.contains("inflow period"), "{e}");
    let e = edit(&|w| {
        w.im_pa.pop();
    });
    assert!(e.contains("wave.im_pa") && e.contains("as many"), "{e}");
    let e = edit(&|w| w.re_pa[3] = f64::NAN);
    assert!(e.contains("wave.re_pa") && e.contains("finite"), "{e}");
    let e = edit(&|w| w.fitted_pulse_m3_s = 0.0);
    assert!(e.contains("wave.fitted_pulse_m3_s") && e.contains("positive"), "{e}");
    let mut faster = t8.clone();
    faster.inflow = hemopinn_models::patient::template::inflow_template(&t8.inflow, 75.0, 7e-5);
    let e = Solver::new(&faster, &SolverConfig::default())
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("lumped: ") && e.contains("wave correction") && e.contains("rebuild the tree"),
        "{e}"
    );
}
