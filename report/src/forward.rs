//! A forward solve's figures: `pressure_flow.png` ([`pressure_flow_png`]) and an input
//! impedance spectrum ([`impedance_png`]).

use std::path::Path;

use hemopinn_models::Tree;
use hemopinn_models::solver::Solution;
use hemopinn_models::units::{m3s_to_mls, pa_to_mmhg};
use hemopinn_plot::{Panel, Result, Series, panels_png};

/// `pressure_flow.png`: the pressure at the aortic root and the cuff site, and the root's
/// flow, over the last cycle of `sol`.
pub fn pressure_flow_png(tree: &Tree, sol: &Solution, path: &Path) -> Result<()> {
    let root = sol.trace(tree.inlet_vessel, 0.0).expect("inlet is recorded");
    let mut pressure = vec![Series {
        dashed_as: None,
        label: "aortic root".into(),
        x: &sol.time_s,
        y: root.p_pa.iter().map(|&p| pa_to_mmhg(p)).collect(),
    }];
    if let Some(c) = sol.trace_labelled("cuff") {
        pressure.push(Series {
            dashed_as: None,
            label: "cuff site (brachial)".into(),
            x: &sol.time_s,
            y: c.p_pa.iter().map(|&p| pa_to_mmhg(p)).collect(),
        });
    }
    let flow = vec![Series {
        dashed_as: None,
        label: "aortic root".into(),
        x: &sol.time_s,
        y: root.q_m3_s.iter().map(|&q| m3s_to_mls(q)).collect(),
    }];
    panels_png(
        path,
        &[
            Panel {
                title: format!("{}: pressure", tree.id),
                x_label: "t [s]".into(),
                y_label: "P [mmHg]".into(),
                series: pressure,
                ..Panel::default()
            },
            Panel {
                title: "flow".into(),
                x_label: "t [s]".into(),
                y_label: "Q [ml/s]".into(),
                series: flow,
                ..Panel::default()
            },
        ],
    )
}

/// `impedance.png`: the modulus and phase of the input impedance at the root of `tree`'s
/// vessel (its index) `vessel` at frequencies `f` (Hz).
pub fn impedance_png(tree: &Tree, vessel: usize, f: &[f64], m: Vec<f64>, ph: Vec<f64>, path: &Path) -> Result<()> {
    let name = &tree.vessels[vessel].name;
    panels_png(
        path,
        &[
            Panel {
                title: format!("{}: input impedance at the root of {name}", tree.id),
                x_label: "f [Hz]".into(),
                y_label: "|Z| [Pa s/m^3]".into(),
                series: vec![Series {
                    dashed_as: None,
                    label: "modulus".into(),
                    x: f,
                    y: m,
                }],
                ..Panel::default()
            },
            Panel {
                title: "phase".into(),
                x_label: "f [Hz]".into(),
                y_label: "phase [rad]".into(),
                series: vec![Series {
                    dashed_as: None,
                    label: "phase".into(),
                    x: f,
                    y: ph,
                }],
                ..Panel::default()
            },
        ],
    )
}
