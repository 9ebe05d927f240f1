"""One-off extraction of the Boileau et al. 2015 reference solutions that models/tests/boileau2015.rs reads.

Usage: python3 extract.py SRC
SRC is a copy of openBF's validation data (commit 9e37b38, folder validation/; see README.md), holding
cca/cca_ref/, uta/uta_ref/ and ibif/ibif_ref/. Writes next to this script, for each reference file the
test uses, the columns it reads (t [s], P [kPa], Q [ml/s]) as they stand in the source (text copied, not
re-formatted); of the 1-D finite-volume files (FV_*.dat, several cycles) only the last full period.
"""

import math
import pathlib
import sys

# case -> (period s, FV files, B3D files)
CASES = {
    "cca": (1.1, ["FV_carotid.dat"], ["B3D_commoncarotid.txt"]),
    "uta": (0.955, ["FV_aortic.dat"], ["B3D_aortic.txt"]),
    "ibif": (1.1, ["FV_aorta-bif.dat", "FV_aorta_bif-bif.dat", "FV_iliac-bif.dat"],
             ["B3D_AortaMid.txt", "B3D_Junction.txt", "B3D_IliacMid.txt"]),
}


def rows(path):
    return [line.split() for line in path.read_text().splitlines() if line.strip()]


def write(path, rows_):
    path.write_text("".join(" ".join(r[:3]) + "\n" for r in rows_))


def main(src):
    here = pathlib.Path(__file__).resolve().parent
    for case, (period, fv_files, b3d_files) in CASES.items():
        ref = pathlib.Path(src) / case / f"{case}_ref"
        out = here / case
        out.mkdir(exist_ok=True)
        for name in fv_files:
            r = rows(ref / name)
            t_end = float(r[-1][0])
            n_full = math.floor(t_end / period + 1e-9)
            lo, hi = (n_full - 1) * period - 1e-9, n_full * period - 1e-9
            write(out / name, [x for x in r if lo <= float(x[0]) < hi])
        for name in b3d_files:
            write(out / name, rows(ref / name))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
