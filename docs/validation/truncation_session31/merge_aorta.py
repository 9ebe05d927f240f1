"""Experiment (session 31, not kept): an 8-vessel tree whose vessel 18 runs from thoracic aorta
A to abdominal aorta E. The 14-vessel tree `hemopinn truncate --keep
1,2,14,18,3,4,7,8,27,28,35,37,39,41 --out T14.toml` is rewritten with the aortic chain merged
into one vessel: lengths summed, radius tapering linearly from 18's inlet to 41's outlet, PWV
keeping the chain's travel time, and every lumped outlet of the chain moved to its end.

    python3 merge_aorta.py T14.toml T8.toml   # then: truncation_cohort DIR T8.toml
"""
import sys
import tomllib

CHAIN = [18, 27, 28, 35, 37, 39, 41]


def fmt(v):
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return repr(v)


def main(src, dst):
    t = tomllib.load(open(src, "rb"))
    vessels = {v["id"]: v for v in t["vessel"]}
    length = sum(vessels[i]["length_m"] for i in CHAIN)
    travel = sum(vessels[i]["length_m"] / vessels[i]["pwv_m_s"] for i in CHAIN)
    out = [f"{k} = {fmt(t[k])}" for k in ["schema_version", "id", "description", "source", "inlet_vessel", "venous_pressure_pa"]]
    for sec in ["inflow", "blood", "profile", "tube_law"]:
        out.append(f"\n[{sec}]")
        out += [f"{k} = {fmt(v)}" for k, v in t[sec].items()]
    for s in t["site"]:
        out.append("\n[[site]]")
        out += [f"{k} = {fmt(v)}" for k, v in s.items()]
    for v in t["vessel"]:
        if v["id"] in CHAIN[1:]:
            continue
        v = dict(v)
        if v["id"] == CHAIN[0]:
            v.update(
                name="Thoracic aorta A to abdominal aorta E (merged)",
                length_m=length,
                radius_distal_m=vessels[CHAIN[-1]]["radius_distal_m"],
                pwv_m_s=length / travel,
                daughters=[],
            )
        out.append("\n[[vessel]]")
        out += [f"{k} = {fmt(x)}" for k, x in v.items()]
    for w in t["windkessel"]:
        w = dict(w)
        stiffening = w.pop("stiffening", None)
        if w["vessel"] in CHAIN:
            w["vessel"] = CHAIN[0]
        out.append("\n[[windkessel]]")
        out += [f"{k} = {fmt(x)}" for k, x in w.items()]
        if stiffening:
            out.append("\n[windkessel.stiffening]")
            out += [f"{k} = {fmt(x)}" for k, x in stiffening.items()]
    open(dst, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
