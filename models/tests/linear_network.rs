//! Linear network solver and truncation (issue 3).

use hemopinn_models::Inflow;
use hemopinn_models::linear::{C64, LinearNetwork};
use hemopinn_models::tree::{Tree, parse_spec};
use hemopinn_models::tube_law::TubeLaw;

const SINGLE: &str = r#"
schema_version = 1
id = "uniform"
description = "uniform vessel with WK3"
inlet_vessel = 1
[inflow]
file = "none"
[blood]
density_kg_m3 = 1050.0
viscosity_pa_s = 0.004
[profile]
alpha = 1.0
gamma = 2.0
[tube_law]
kind = "elastic"
external_pressure_pa = 0.0
[[vessel]]
id = 1
name = "uniform"
length_m = 0.3
radius_proximal_m = 0.004
radius_distal_m = 0.004
youngs_modulus_pa = 6e5
wall_thickness_m = 6e-4
[[windkessel]]
vessel = 1
r1_pa_s_m3 = 5e7
r2_pa_s_m3 = 9e8
c_m3_pa = 5e-10
"#;

#[test]
/// Without mean flow the linearised model is the classical transmission line.
fn uniform_vessel_matches_transmission_line_formula() {
    let tree = Tree::from_spec(
        parse_spec("t", SINGLE).unwrap(),
        Inflow::fourier(1.0, 0.0, vec![], vec![]),
    )
    .unwrap();
    let p = 12000.0;
    let net = LinearNetwork::new(&tree, Some(vec![[p; 3]]));
    let s = tree.section(0, 0.0);
    let (a, c) = (s.area(p), s.compliance(p));
    let rho = 1050.0;
    let kr = tree.profile.friction_m2_s(&tree.blood);
    for n in 1..=25 {
        let w = 2.0 * std::f64::consts::PI * n as f64;
        let zp = C64::new(rho * kr / (a * a), w * rho / a);
        let yp = C64::new(0.0, w * c);
        let (g, zc) = ((zp * yp).sqrt(), (zp / yp).sqrt());
        let (zr, zi) = tree.windkessels[0].impedance(w);
        let zl = C64::new(zr, zi);
        let t = (g * 0.3).tanh();
        let expected = zc * (zl + zc * t) / (zc + zl * t);
        let got = net.input_impedance(0, w);
        let rel = (got - expected).norm() / expected.norm();
        assert!(rel <= 1e-10, "harmonic {n}: relative error {rel:e}");
    }
}

#[test]
fn dc_input_resistance_is_series_parallel() {
    let tree = Tree::named_or_file("boileau_ibif").unwrap();
    let net = LinearNetwork::new(&tree, Some(vec![[13000.0; 3]; 3]));
    let kr = tree.profile.friction_m2_s(&tree.blood);
    let r = |v: usize| {
        let a = tree.section(v, 0.0).area(net.mean_pressure()[v]);
        1060.0 * kr * tree.vessels[v].length_m / (a * a)
    };
    let rt = |v: usize| {
        tree.windkessels
            .iter()
            .find(|w| w.vessel == v)
            .unwrap()
            .total_resistance()
    };
    let (b1, b2) = (r(1) + rt(1), r(2) + rt(2));
    let expected = r(0) + b1 * b2 / (b1 + b2);
    let got = net.input_impedance(0, 0.0);
    assert!(
        ((got.re - expected) / expected).abs() < 1e-12 && got.im.abs() < 1e-6 * expected,
        "{got} vs {expected}"
    );
}
