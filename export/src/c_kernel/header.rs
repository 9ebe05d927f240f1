//! `hemopinn_model.h`: the kernel's interface: sizes, sites, vessels, error codes, the field
//! and summary structs and the evaluation functions of both precisions.

use std::fmt::Write;

use super::Kernel;
use super::literal::{Real, comment, identifier};

/// The header's text.
pub(super) fn header(k: &Kernel) -> String {
    let m = k.model;
    let mut h = String::new();
    let _ = writeln!(h, "{}", k.banner());
    h.push_str("#ifndef HEMOPINN_MODEL_H\n#define HEMOPINN_MODEL_H\n\n");
    h.push_str("#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n");
    let _ = writeln!(h, "/* Vessels, in the model's order (index: id, name, length). */");
    let _ = writeln!(h, "#define HEMOPINN_VESSELS {}", m.vessels.len());
    for (i, v) in m.vessels.iter().enumerate() {
        let _ = writeln!(
            h,
            "/*   {i}: id {}, {}, L = {} m */",
            v.id,
            comment(&v.name),
            v.length_m
        );
    }
    let lengths: Vec<String> = m.vessels.iter().map(|v| Real::F64.literal(v.length_m)).collect();
    let _ = writeln!(
        h,
        "/* Lengths L (m), as an initialiser: static const double L[] = HEMOPINN_VESSEL_LENGTHS_M; */"
    );
    let _ = writeln!(h, "#define HEMOPINN_VESSEL_LENGTHS_M {{ {} }}", lengths.join(", "));
    let _ = writeln!(h, "/* Cardiac period T (s); the fields are T-periodic in t. */");
    let _ = writeln!(h, "#define HEMOPINN_PERIOD_S {}", Real::F64.literal(m.period_s));
    let l = m.lambdas;
    let _ = writeln!(
        h,
        "/* The learned multipliers (inlet flow, terminal resistances, compliances). */"
    );
    for (name, v) in [("U", l.u), ("RT", l.rt), ("CT", l.ct)] {
        let _ = writeln!(h, "#define HEMOPINN_LAMBDA_{name} {}", Real::F64.literal(v));
    }
    let _ = writeln!(h, "/* Named sites: vessel index and xi = x / L. */");
    for (name, &(vessel, xi)) in &m.sites {
        let id = identifier(name);
        let _ = writeln!(h, "#define HEMOPINN_SITE_{id}_VESSEL {vessel}");
        let _ = writeln!(h, "#define HEMOPINN_SITE_{id}_XI {}", Real::F64.literal(xi));
    }
    h.push_str(ERRORS);
    if k.summary {
        let _ = writeln!(
            h,
            "/* Fewest samples per cycle the summary accepts (as the candle runtime). */\n#define HEMOPINN_MIN_SUMMARY_SAMPLES {}\n",
            super::MIN_SUMMARY_SAMPLES
        );
    }
    for real in Real::ALL {
        h.push_str(&declarations(real, k.summary));
    }
    h.push_str("#ifdef __cplusplus\n}\n#endif\n\n#endif /* HEMOPINN_MODEL_H */\n");
    h
}

/// The return codes.
const ERRORS: &str = "
/* Return codes: 0 on success; otherwise nothing is written to *out. */
#define HEMOPINN_OK 0
/* vessel is not in 0 .. HEMOPINN_VESSELS - 1 */
#define HEMOPINN_ERR_VESSEL 1
/* x_m is not in [0, L] of its vessel (or is NaN) */
#define HEMOPINN_ERR_POSITION 2
/* t_s is not finite */
#define HEMOPINN_ERR_TIME 3
/* samples is below HEMOPINN_MIN_SUMMARY_SAMPLES */
#define HEMOPINN_ERR_SAMPLES 4
/* out is a null pointer */
#define HEMOPINN_ERR_OUTPUT 5

";

/// The structs and prototypes of one precision, inside its guard.
fn declarations(real: Real, summary: bool) -> String {
    let (t, s, guard) = (real.ty(), real.suffix(), real.guard());
    let mut d = format!(
        "#ifndef {guard}
/* The fields at one point, {t}. */
struct hemopinn_fields_{s} {{
    {t} u_m_s;  /* velocity, m/s */
    {t} p_pa;   /* pressure, Pa */
    {t} a_m2;   /* area, m^2 */
    {t} q_m3_s; /* flow, m^3/s */
}};

/* u, P, A, Q at vessel index `vessel`, x_m in [0, L] (m), t_s (s), in {t}. No allocation,
   no state: safe to call from any thread or interrupt. Returns HEMOPINN_OK or an error code. */
int hemopinn_eval_{s}(int vessel, {t} x_m, {t} t_s, struct hemopinn_fields_{s} *out);
"
    );
    if summary {
        let _ = write!(
            d,
            "
/* The clinical summary from the fields over one cycle, as the candle runtime's: CO and SV
   integrate the network's flow at the aortic root (rectangle rule over `samples` uniform
   times), pressures are the extremes and mean of the sampled waveforms, mmHg. */
struct hemopinn_summary_{s} {{
    {t} co_root_flow_l_min;
    {t} sv_root_flow_ml;
    {t} hr_bpm;
    {t} central_sbp_mmhg;
    {t} central_dbp_mmhg;
    {t} central_map_mmhg;
    {t} cuff_sbp_mmhg;
    {t} cuff_dbp_mmhg;
    {t} cuff_map_mmhg;
}};

/* The summary from `samples` (>= HEMOPINN_MIN_SUMMARY_SAMPLES) times per cycle. */
int hemopinn_summary_{s}(int samples, struct hemopinn_summary_{s} *out);
"
        );
    }
    let _ = writeln!(d, "#endif /* {guard} */\n");
    d
}
