//! `hemopinn_model.c`: the model's constants as `static const` tables, and the evaluation (the
//! Fourier features, the MLP, the Reymond A(P) recovery and the clinical summary), written once
//! as a template and instantiated for `double` and `float`.
//!
//! The f64 arithmetic follows the plain-Rust reference (`FrozenModel::evaluate`) operation by
//! operation, in the same order, so that with the same `math.h` the results are the same bits;
//! the f32 kernel is the same code in `float`, its constants rounded once.

use std::fmt::Write;

use super::Kernel;
use super::literal::Real;
use crate::summary::PA_PER_MMHG;

/// The evaluation of one precision. `@T@` is the type, `@S@` the names' suffix, `@M@` the
/// `math.h` suffix.
const EVALUATE: &str = r#"
int hemopinn_eval_@S@(int vessel, @T@ x_m, @T@ t_s, struct hemopinn_fields_@S@ *out)
{
    @T@ act[HEMOPINN_WIDTH];
    @T@ z[HEMOPINN_WIDTH];
    @T@ length, r, a_ref, u, p, g;
    int k, l, i, j;
    if (out == 0) {
        return HEMOPINN_ERR_OUTPUT;
    }
    if (vessel < 0 || vessel >= HEMOPINN_VESSELS) {
        return HEMOPINN_ERR_VESSEL;
    }
    length = length_@S@[vessel];
    if (!(x_m >= 0 && x_m <= length)) {
        return HEMOPINN_ERR_POSITION;
    }
    if (!isfinite(t_s)) {
        return HEMOPINN_ERR_TIME;
    }
    /* Features: cos(k w t), sin(k w t) interleaved (k = 1..M), xi, e_v. */
    for (k = 0; k < HEMOPINN_HARMONICS; k++) {
        @T@ phase = kw_@S@[k] * t_s;
        act[2 * k] = cos@M@(phase);
        act[2 * k + 1] = sin@M@(phase);
    }
    act[2 * HEMOPINN_HARMONICS] = x_m / length;
    act[2 * HEMOPINN_HARMONICS + 1] = embedding_@S@[vessel];
    /* z = b + a W, tanh after every layer but the last. */
    for (l = 0; l < HEMOPINN_LAYERS; l++) {
        const @T@ *w = weight_@S@[l];
        const int inputs = layer_inputs[l];
        const int outputs = layer_outputs[l];
        for (j = 0; j < outputs; j++) {
            z[j] = bias_@S@[l][j];
        }
        for (i = 0; i < inputs; i++) {
            for (j = 0; j < outputs; j++) {
                z[j] += act[i] * w[i * outputs + j];
            }
        }
        for (j = 0; j < outputs; j++) {
            act[j] = l + 1 < HEMOPINN_LAYERS ? tanh@M@(z[j]) : z[j];
        }
    }
    u = u_offset_@S@[vessel] + u_scale_@S@[vessel] * act[0];
    p = p_offset_@S@ + p_scale_@S@ * act[1];
    /* A = A_ref (1 + g(P) / (rho c^2)), g(P) = a (P - P_ref) + b P_w (atan z - atan z_ref). */
    r = radius_proximal_@S@[vessel] + (radius_distal_@S@[vessel] - radius_proximal_@S@[vessel]) * x_m / length;
    a_ref = pi_@S@ * r * r;
    g = law_a_@S@ * (p - law_p_ref_@S@)
        + law_b_@S@ * law_p_w_@S@ * (atan@M@((p - law_p_m_@S@) / law_p_w_@S@) - law_atan_ref_@S@);
    out->u_m_s = u;
    out->p_pa = p;
    out->a_m2 = a_ref * (1 + g / (density_@S@ * pwv_@S@[vessel] * pwv_@S@[vessel]));
    out->q_m3_s = u * out->a_m2;
    return HEMOPINN_OK;
}
"#;

/// The summary of one precision (the same placeholders).
const SUMMARY: &str = r#"
/* Extremes and sums of P and Q at (vessel, xi) over `samples` uniform times of one cycle. */
static void waveform_@S@(int vessel, @T@ xi, int samples, @T@ *p_max, @T@ *p_min, @T@ *p_sum, @T@ *q_sum)
{
    struct hemopinn_fields_@S@ f;
    const @T@ x = xi * length_@S@[vessel];
    int k;
    *p_max = -@HUGE@;
    *p_min = @HUGE@;
    *p_sum = 0;
    *q_sum = 0;
    for (k = 0; k < samples; k++) {
        /* The point is in range: the site was checked when the kernel was written. */
        (void)hemopinn_eval_@S@(vessel, x, (@T@)k * period_@S@ / (@T@)samples, &f);
        *p_max = f.p_pa > *p_max ? f.p_pa : *p_max;
        *p_min = f.p_pa < *p_min ? f.p_pa : *p_min;
        *p_sum += f.p_pa;
        *q_sum += f.q_m3_s;
    }
}

int hemopinn_summary_@S@(int samples, struct hemopinn_summary_@S@ *out)
{
    @T@ p_max, p_min, p_sum, q_sum, sv;
    if (out == 0) {
        return HEMOPINN_ERR_OUTPUT;
    }
    if (samples < HEMOPINN_MIN_SUMMARY_SAMPLES) {
        return HEMOPINN_ERR_SAMPLES;
    }
    waveform_@S@(HEMOPINN_SITE_AORTIC_ROOT_VESSEL, root_xi_@S@, samples, &p_max, &p_min, &p_sum, &q_sum);
    sv = q_sum * period_@S@ / (@T@)samples;
    out->hr_bpm = 60 / period_@S@;
    out->co_root_flow_l_min = sv * 1e3@F@ * out->hr_bpm;
    out->sv_root_flow_ml = sv * 1e6@F@;
    out->central_sbp_mmhg = p_max / pa_per_mmhg_@S@;
    out->central_dbp_mmhg = p_min / pa_per_mmhg_@S@;
    out->central_map_mmhg = p_sum / (@T@)samples / pa_per_mmhg_@S@;
    waveform_@S@(HEMOPINN_SITE_CUFF_VESSEL, cuff_xi_@S@, samples, &p_max, &p_min, &p_sum, &q_sum);
    out->cuff_sbp_mmhg = p_max / pa_per_mmhg_@S@;
    out->cuff_dbp_mmhg = p_min / pa_per_mmhg_@S@;
    out->cuff_map_mmhg = p_sum / (@T@)samples / pa_per_mmhg_@S@;
    return HEMOPINN_OK;
}
"#;

/// The source's text.
pub(super) fn source(k: &Kernel) -> String {
    let m = k.model;
    let mut c = String::new();
    let _ = writeln!(c, "{}", k.banner());
    c.push_str("#include <math.h>\n\n#include \"hemopinn_model.h\"\n\n");
    let widest = m.layers.iter().map(|d| d.inputs.max(d.outputs)).max().unwrap_or(0);
    let _ = writeln!(c, "#define HEMOPINN_HARMONICS {}", m.harmonics);
    let _ = writeln!(c, "#define HEMOPINN_LAYERS {}", m.layers.len());
    let _ = writeln!(c, "#define HEMOPINN_WIDTH {widest}\n");
    let dims =
        |f: fn(&crate::model::Dense) -> usize| m.layers.iter().map(|d| f(d).to_string()).collect::<Vec<_>>().join(", ");
    c.push_str("#if !defined(HEMOPINN_NO_F64) || !defined(HEMOPINN_NO_F32)\n");
    let _ = writeln!(
        c,
        "static const int layer_inputs[HEMOPINN_LAYERS] = {{ {} }};",
        dims(|d| d.inputs)
    );
    let _ = writeln!(
        c,
        "static const int layer_outputs[HEMOPINN_LAYERS] = {{ {} }};",
        dims(|d| d.outputs)
    );
    c.push_str("#endif\n\n");
    for real in Real::ALL {
        let _ = writeln!(c, "#ifndef {}", real.guard());
        c.push_str(&tables(k, real));
        let fill = |template: &str| {
            template
                .replace("@T@", real.ty())
                .replace("@S@", real.suffix())
                .replace("@M@", real.math())
                .replace("@F@", if real == Real::F32 { "f" } else { "" })
                .replace("@HUGE@", if real == Real::F32 { "HUGE_VALF" } else { "HUGE_VAL" })
        };
        c.push_str(&fill(EVALUATE));
        if k.summary {
            c.push_str(&fill(SUMMARY));
        }
        let _ = writeln!(c, "#endif /* {} */\n", real.guard());
    }
    c
}

/// The constants of one precision.
fn tables(k: &Kernel, real: Real) -> String {
    let m = k.model;
    let (t, s) = (real.ty(), real.suffix());
    let mut c = String::new();
    let mut array = |name: &str, values: &[f64]| {
        let _ = writeln!(
            c,
            "static const {t} {name}_{s}[{}] = {{\n{}\n}};",
            values.len(),
            real.array(values)
        );
    };
    let col = |f: fn(&crate::model::VesselTable) -> f64| m.vessels.iter().map(f).collect::<Vec<f64>>();
    array("length", &col(|v| v.length_m));
    array("radius_proximal", &col(|v| v.radius_proximal_m));
    array("radius_distal", &col(|v| v.radius_distal_m));
    array("pwv", &col(|v| v.pwv_m_s));
    array("u_offset", &col(|v| v.u_offset_m_s));
    array("u_scale", &col(|v| v.u_scale_m_s));
    array("embedding", &m.embedding);
    // k w in f64, as the reference's `k as f64 * w` (the f32 table rounds it once, as the
    // candle runtime does).
    let w = 2.0 * std::f64::consts::PI / m.period_s;
    array("kw", &(1..=m.harmonics).map(|h| h as f64 * w).collect::<Vec<_>>());
    for (l, d) in m.layers.iter().enumerate() {
        array(&format!("weight{l}"), &d.weight);
        array(&format!("bias{l}"), &d.bias);
    }
    let names = |what: &str| {
        (0..m.layers.len())
            .map(|l| format!("{what}{l}_{s}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        c,
        "static const {t} *const weight_{s}[HEMOPINN_LAYERS] = {{ {} }};",
        names("weight")
    );
    let _ = writeln!(
        c,
        "static const {t} *const bias_{s}[HEMOPINN_LAYERS] = {{ {} }};",
        names("bias")
    );
    let law = m.law;
    let mut scalars = vec![
        ("p_offset", m.p_offset_pa),
        ("p_scale", m.p_scale_pa),
        ("density", m.density_kg_m3),
        ("pi", std::f64::consts::PI),
        ("law_a", law.a),
        ("law_b", law.b),
        ("law_p_m", law.p_m_pa),
        ("law_p_w", law.p_w_pa),
        ("law_p_ref", law.p_ref_pa),
        ("law_atan_ref", law.atan_ref()),
    ];
    if k.summary {
        scalars.extend([
            ("period", m.period_s),
            ("pa_per_mmhg", PA_PER_MMHG),
            ("root_xi", m.sites["aortic_root"].1),
            ("cuff_xi", m.sites["cuff"].1),
        ]);
    }
    for (name, v) in scalars {
        let _ = writeln!(c, "static const {t} {name}_{s} = {};", real.literal(v));
    }
    c
}
