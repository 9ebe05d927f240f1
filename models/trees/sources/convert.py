#!/usr/bin/env python3
"""One-off conversion of public arterial-network data into hemopinn's tree format.

Usage, from the repository root:  python3 models/trees/sources/convert.py DATA_DIR

DATA_DIR (required) holds the source files, laid out as models/trees/README.md describes:
reymond2009/reymond_full96_{vessels,terminals}.csv, reymond2009/raw/ReymondInflow__669b87c.csv
boileau2015/{cca,uta,ibif}/{case}.yaml, {case}_inlet.dat and boileau2015/adan56/adan56.yaml,
adan56_inlet.dat. The outputs are committed
(models/trees/*.toml except reymond8.toml, models/trees/inflow/*.csv); this script is kept so
that the conversion can be audited and repeated. See models/trees/README.md for the sources
(upstream repositories, commits, licences) and every choice made here.
"""
import csv
import math
import os
import sys

RHO_REYMOND = 1050.0
MMHG = 133.322387415


def fmt(x):
    return repr(float(x))


def write(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def reymond(data, out):
    vessels = list(csv.DictReader(open(f"{data}/reymond2009/reymond_full96_vessels.csv")))
    terms = list(csv.DictReader(open(f"{data}/reymond2009/reymond_full96_terminals.csv")))
    lines = [
        "# Reymond et al. 2009 (AJP-Heart 297:H208) arterial network, 96 segments, 43 WK3 terminals.",
        "# Converted by models/trees/sources/convert.py from the STARFiSh parse of the published data",
        "# (reymond_full96_vessels.csv, reymond_full96_terminals.csv); see models/trees/README.md.",
        "schema_version = 1",
        'id = "reymond96"',
        'description = "Reymond 2009 full arterial network (96 segments, radii at 100 mmHg, Reymond compliance law)"',
        'source = "Reymond et al. 2009 AJP-Heart 297:H208; STARFiSh bigDaddyFull_Reymond2009 (669b87c)"',
        "inlet_vessel = 1",
        "venous_pressure_pa = 0.0",
        "",
        "[inflow]",
        'file = "inflow/reymond2009.csv"',
        "",
        "[blood]",
        f"density_kg_m3 = {fmt(RHO_REYMOND)}",
        "viscosity_pa_s = 0.004",
        "",
        "[profile]",
        "alpha = 1.3333333333333333",
        "gamma = 2.0",
        "",
        "[tube_law]",
        'kind = "reymond"',
        "a = 0.4",
        "b = 5.0",
        f"p_m_pa = {fmt(20 * MMHG)}",
        f"p_w_pa = {fmt(30 * MMHG)}",
        f"p_ref_pa = {fmt(100 * MMHG)}",
        "",
    ]
    sites = [
        ("aortic_root", 1, 0.0),
        ("cuff", 7, 0.8),
        ("radial", 8, 0.5),
        ("carotid", 15, 0.5),
        ("femoral", 46, 0.5),
    ]
    for name, v, xi in sites:
        lines += ["[[site]]", f'name = "{name}"', f"vessel = {v}", f"xi = {fmt(xi)}", ""]
    by_id = {}
    for v in vessels:
        vid = int(v["id"])
        daughters = [int(v[k]) for k in ("leftDaughter", "rightDaughter") if v[k] != "None"]
        d = float(v["compl_distensibility"])
        pwv = 1.0 / math.sqrt(RHO_REYMOND * d)
        by_id[vid] = (float(v["radiusDistal_m"]), pwv)
        lines += [
            "[[vessel]]",
            f"id = {vid}",
            f'name = "{v["name"]}"',
            f"length_m = {fmt(v['length_m'])}",
            f"radius_proximal_m = {fmt(v['radiusProximal_m'])}",
            f"radius_distal_m = {fmt(v['radiusDistal_m'])}",
            f"pwv_m_s = {pwv!r}",
            f"daughters = {daughters}",
            "",
        ]
    for t in terms:
        if t["type"] != "Windkessel-3Elements":
            continue
        vid = int(t["vesselId"])
        rt = float(t["Rtotal"])
        if t["Z"] == "VesselImpedance":
            # rho c / A at the vessel's distal end (STARFiSh's meaning of this keyword).
            r, c = by_id[vid]
            r1 = RHO_REYMOND * c / (math.pi * r * r)
        else:
            r1 = float(t["Z"])
        if r1 >= 0.9 * rt:
            # Six terminals (71, 72, 74, 75, 80, 82) list an impedance Z = rho c / A above their
            # total resistance, which would make R2 negative. R_T sets the mean flow and is kept;
            # R1 is capped at 90% of it (see models/trees/README.md).
            r1 = 0.9 * rt
        lines += [
            "[[windkessel]]",
            f"vessel = {vid}",
            f"r1_pa_s_m3 = {r1!r}",
            f"r2_pa_s_m3 = {rt - r1!r}",
            f"c_m3_pa = {fmt(t['C'])}",
            "",
        ]
    write(f"{out}/reymond96.toml", "\n".join(lines))
    rows = list(csv.reader(open(f"{data}/reymond2009/raw/ReymondInflow__669b87c.csv"), delimiter=";"))[1:]
    q = [(float(t), float(v)) for t, v, _ in rows]
    # The file's last row (t = 1 s, Q = 0) closes the period but differs from the first row
    # (1.35 ml/s): the period must be continuous, so the closing row repeats the first value.
    q[-1] = (q[-1][0], q[0][1])
    write(f"{out}/inflow/reymond2009.csv", "t_s,q_m3_s\n" + "".join(f"{t!r},{v!r}\n" for t, v in q))


def boileau(data, out):
    import re

    cases = {
        "cca": ("Boileau 2015 benchmark 2: common carotid artery", [("mid", 1, 0.5)]),
        "uta": ("Boileau 2015 benchmark 3: upper thoracic aorta", [("mid", 1, 0.5)]),
        "ibif": (
            "Boileau 2015 benchmark 4: aortic bifurcation",
            [("aorta_mid", 1, 0.5), ("junction", 1, 1.0), ("iliac_mid", 2, 0.5)],
        ),
    }
    for case, (desc, sites) in cases.items():
        text = open(f"{data}/boileau2015/{case}/{case}.yaml").read()
        rho = float(re.search(r"rho:\s*([0-9.eE+-]+)", text).group(1))
        mu = float(re.search(r"mu:\s*([0-9.eE+-]+)", text).group(1))
        blocks = text.split("  - label:")[1:]
        vessels = []
        for b in blocks:
            def g(k):
                m = re.search(rf"\b{k}:\s*([0-9.eE+-]+)", b)
                return float(m.group(1)) if m else None
            vessels.append(dict(label=b.split()[0], sn=int(g("sn")), tn=int(g("tn")), L=g("L"), E=g("E"),
                                R0=g("R0"), h0=g("h0"), gamma=g("gamma_profile"), R1=g("R1"), R2=g("R2"), Cc=g("Cc")))
        gammas = {v["gamma"] for v in vessels}
        assert len(gammas) == 1
        lines = [
            f"# {desc}. Converted by models/trees/sources/convert.py from the openBF parameter set",
            f"# ({case}.yaml, openBF validation/ folder, commit 9e37b38); see models/trees/README.md.",
            "schema_version = 1",
            f'id = "boileau_{case}"',
            f'description = "{desc}"',
            'source = "Boileau et al. 2015 IJNMBE 31(10) e02732; openBF validation data"',
            "inlet_vessel = 1",
            "venous_pressure_pa = 0.0",
            "",
            "[inflow]",
            f'file = "inflow/boileau_{case}.csv"',
            "",
            "[blood]",
            f"density_kg_m3 = {fmt(rho)}",
            f"viscosity_pa_s = {fmt(mu)}",
            "",
            "[profile]",
            "alpha = 1.0",
            f"gamma = {fmt(gammas.pop())}",
            "",
            "[tube_law]",
            'kind = "elastic"',
            "external_pressure_pa = 0.0",
            "",
        ]
        for name, v, xi in sites:
            lines += ["[[site]]", f'name = "{name}"', f"vessel = {v}", f"xi = {fmt(xi)}", ""]
        for i, v in enumerate(vessels, start=1):
            daughters = [j for j, w in enumerate(vessels, start=1) if w["sn"] == v["tn"]]
            lines += [
                "[[vessel]]",
                f"id = {i}",
                f'name = "{v["label"]}"',
                f"length_m = {fmt(v['L'])}",
                f"radius_proximal_m = {fmt(v['R0'])}",
                f"radius_distal_m = {fmt(v['R0'])}",
                f"youngs_modulus_pa = {fmt(v['E'])}",
                f"wall_thickness_m = {fmt(v['h0'])}",
                f"daughters = {daughters}",
                "",
            ]
        for i, v in enumerate(vessels, start=1):
            if v["R1"] is not None:
                lines += [
                    "[[windkessel]]",
                    f"vessel = {i}",
                    f"r1_pa_s_m3 = {fmt(v['R1'])}",
                    f"r2_pa_s_m3 = {fmt(v['R2'])}",
                    f"c_m3_pa = {fmt(v['Cc'])}",
                    "",
                ]
        write(f"{out}/boileau_{case}.toml", "\n".join(lines))
        rows = [l.split() for l in open(f"{data}/boileau2015/{case}/{case}_inlet.dat") if l.strip()]
        write(f"{out}/inflow/boileau_{case}.csv",
              "t_s,q_m3_s\n" + "".join(f"{float(t)!r},{float(q)!r}\n" for t, q in rows))


def openbf_wall_thickness(r0):
    """openBF's empirical wall thickness at radius r0 (m), used where a vessel gives no h0."""
    return r0 * (0.2802 * math.exp(-505.3 * r0) + 0.1324 * math.exp(-11.14 * r0))


def adan56(data, out):
    import re

    text = open(f"{data}/boileau2015/adan56/adan56.yaml").read()
    rho = float(re.search(r"rho:\s*([0-9.eE+-]+)", text).group(1))
    mu = float(re.search(r"mu:\s*([0-9.eE+-]+)", text).group(1))
    vessels = []
    for b in text.split("  - label:")[1:]:
        def g(k):
            m = re.search(rf"\b{k}:\s*([0-9.eE+-]+)", b)
            return float(m.group(1)) if m else None
        vessels.append(dict(label=b.split()[0], sn=int(g("sn")), tn=int(g("tn")), L=g("L"), E=g("E"), Rp=g("Rp"),
                            Rd=g("Rd"), gamma=g("gamma_profile"), pext=g("Pext"), R1=g("R1"), R2=g("R2"), Cc=g("Cc")))
    (gamma,) = {v["gamma"] for v in vessels}
    (pext,) = {v["pext"] for v in vessels}
    index = {v["label"]: i for i, v in enumerate(vessels, start=1)}
    sites = [
        ("aortic_root", "aortic_arch_I", 0.0),
        ("cuff", "brachial_R", 0.6),
        ("radial", "radial_R", 0.9),
        ("carotid", "common_carotid_R", 0.5),
        ("femoral", "femoral_R_I", 0.5),
    ]
    lines = [
        "# ADAN56 (Boileau 2015 benchmark 6; Blanco et al. 2015's ADAN model reduced to 56 arteries, 77 segments,",
        "# 31 WK3 terminals). Converted by models/trees/sources/convert.py from openBF's parameter set",
        "# (models/boileau2015/adan56/adan56.yaml, openBF commit 45e5e38); see models/trees/README.md.",
        "schema_version = 1",
        'id = "adan56"',
        'description = "ADAN56: Boileau 2015 benchmark 6, 77 segments, linear elastic law, wall thickness by openBF\'s h(R0)"',
        'source = "Boileau et al. 2015 IJNMBE 31(10) e02732; Blanco et al. 2015 IEEE TBME 62:736; openBF 45e5e38 (Apache-2.0)"',
        "inlet_vessel = 1",
        "venous_pressure_pa = 0.0",
        "",
        "[inflow]",
        'file = "inflow/adan56.csv"',
        "",
        "[blood]",
        f"density_kg_m3 = {fmt(rho)}",
        f"viscosity_pa_s = {fmt(mu)}",
        "",
        "[profile]",
        "alpha = 1.0",
        f"gamma = {fmt(gamma)}",
        "",
        "[tube_law]",
        'kind = "elastic"',
        f"external_pressure_pa = {fmt(pext)}",
        "",
    ]
    for name, label, xi in sites:
        lines += ["[[site]]", f'name = "{name}"', f"vessel = {index[label]}", f"xi = {fmt(xi)}", ""]
    for i, v in enumerate(vessels, start=1):
        daughters = [j for j, w in enumerate(vessels, start=1) if w["sn"] == v["tn"]]
        lines += [
            "[[vessel]]",
            f"id = {i}",
            f'name = "{v["label"]}"',
            f"length_m = {fmt(v['L'])}",
            f"radius_proximal_m = {fmt(v['Rp'])}",
            f"radius_distal_m = {fmt(v['Rd'])}",
            f"youngs_modulus_pa = {fmt(v['E'])}",
            # One thickness per vessel: openBF's h(R0) at the mean radius (openBF evaluates it
            # node by node along a tapered vessel).
            f"wall_thickness_m = {openbf_wall_thickness(0.5 * (v['Rp'] + v['Rd']))!r}",
            f"daughters = {daughters}",
            "",
        ]
    for i, v in enumerate(vessels, start=1):
        if v["R1"] is not None:
            lines += [
                "[[windkessel]]",
                f"vessel = {i}",
                f"r1_pa_s_m3 = {fmt(v['R1'])}",
                f"r2_pa_s_m3 = {fmt(v['R2'])}",
                f"c_m3_pa = {fmt(v['Cc'])}",
                "",
            ]
    write(f"{out}/adan56.toml", "\n".join(lines))
    rows = [l.split() for l in open(f"{data}/boileau2015/adan56/adan56_inlet.dat") if l.strip()]
    write(f"{out}/inflow/adan56.csv", "t_s,q_m3_s\n" + "".join(f"{float(t)!r},{float(q)!r}\n" for t, q in rows))


if __name__ == "__main__":
    data = sys.argv[1] if len(sys.argv) == 2 else sys.exit(__doc__)
    out = "models/trees"
    os.makedirs(f"{out}/inflow", exist_ok=True)
    reymond(data, out)
    boileau(data, out)
    adan56(data, out)
