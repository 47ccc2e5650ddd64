#!/usr/bin/env python3
"""Rewrite a measurement case folder in one of the forms an independent campaign may use.

The robustness study of docs/diagnosis.md §12 ("Robustness to the form of the campaign")
rewrote seed-2034 benchmark cases with this script and diagnosed each with
`siwms-cli diagnose DST --out DIR`. Usage:

    scripts/rewrite_case.py SRC_CASE DST_CASE REWRITE

REWRITE is one of
  nonoise     every declared `noise_rms` removed
  required    the optional channels Fz_tire, z_susp and az_axle dropped
  dec500      every second sample dropped, `sample_rate_hz = 500`
  classonly   road files removed, `road = { iso_class = X }` (X from a run id `rK_xNN_X...`,
              else C)
  shortroad   each road file cut at 60 % of its run's travel (integral of v_vehicle dt)
  roadx0      each road file without its points behind x = 0
  coarse      each road file thinned to points at least 50 mm apart
  nosensors   the whole [sensors] table but `sample_rate_hz` removed
  shuffle     the run files' columns in a random (seeded) order
  bom         a UTF-8 byte-order mark before every CSV file (runs and roads)
  bias        constant accelerometer offsets: az_body +0.05, ax_body +0.08 (a 0.5 degree
              mounting tilt), az_axle +0.1 m/s^2
  irregular   non-uniform sampling: from a case sampled at 2 kHz (make-case with
              sample_rate_hz = 2000), keep samples at seeded steps of 1, 2 or 3 (probabilities
              1/4, 1/2, 1/4: periods 0.5-1.5 ms, 1 kHz on average), `sample_rate_hz = 1000`
  heldcmd     T_brake_cmd logged as a held command: each sample the mean of the applied torque
              over the interval that follows it, (u_k + u_k+1)/2, so that the applied torque is
              that command held from one sample to the next (to first order); a linear replay
              of it leads the applied torque by half a sample

Only the Python standard library is used. DST_CASE is replaced if it exists.
"""
import csv
import os
import random
import re
import shutil
import sys

REWRITES = ("nonoise", "required", "dec500", "classonly", "shortroad", "roadx0", "coarse",
            "nosensors", "shuffle", "bom", "bias", "irregular", "heldcmd")
BIAS = {"az_body": 0.05, "ax_body": 0.08, "az_axle": 0.1}


def run_files(dst):
    return sorted(f for f in os.listdir(dst) if f.endswith(".csv") and not f.startswith("road_"))


def road_files(dst):
    return sorted(f for f in os.listdir(dst) if f.startswith("road_") and f.endswith(".csv"))


def travel(path):
    rows = list(csv.reader(open(path)))
    h = rows[0]
    it, iv = h.index("t"), h.index("v_vehicle")
    s = 0.0
    for a, b in zip(rows[1:-1], rows[2:]):
        s += 0.5 * (float(a[iv]) + float(b[iv])) * (float(b[it]) - float(a[it]))
    return s


def rewrite_roads(dst, kind):
    for f in road_files(dst):
        p = os.path.join(dst, f)
        pts = [(float(a), b) for a, b in (l.strip().split(",") for l in list(open(p))[1:])]
        if kind == "shortroad":
            run = os.path.join(dst, f[len("road_"):])
            if os.path.exists(run):
                end = 0.6 * travel(run)
                pts = [q for q in pts if q[0] <= end]
        elif kind == "roadx0":
            pts = [q for q in pts if q[0] >= 0.0]
        elif kind == "coarse":
            out, last = [], None
            for q in pts:
                if last is None or q[0] - last >= 0.05 - 1e-9:
                    out.append(q)
                    last = q[0]
            pts = out
        with open(p, "w") as o:
            o.write("x,z\n")
            for a, b in pts:
                o.write("%r,%s\n" % (a, b))


def main():
    if len(sys.argv) != 4 or sys.argv[3] not in REWRITES:
        sys.exit(__doc__)
    src, dst, kind = sys.argv[1:]
    if os.path.exists(dst):
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    toml_path = os.path.join(dst, "case.toml")
    toml = open(toml_path).read()
    drop, step = [], 1
    if kind == "nonoise":
        toml = re.sub(r", noise_rms = [0-9.eE+-]+", "", toml)
        toml = re.sub(r"noise_rms = [0-9.eE+-]+, ", "", toml)
        toml = re.sub(r"\n[A-Za-z_]+ = \{ noise_rms = [0-9.eE+-]+ \}", "", toml)
    elif kind == "required":
        drop = ["Fz_tire", "z_susp", "az_axle"]
    elif kind == "irregular":
        toml = re.sub(r"sample_rate_hz = [0-9.]+", "sample_rate_hz = 1000", toml)
    elif kind == "dec500":
        step = 2
        toml = re.sub(r"sample_rate_hz = [0-9.]+", "sample_rate_hz = 500", toml)
    elif kind == "classonly":
        out, cls = [], "C"
        for line in toml.split("\n"):
            if line.startswith("id = "):
                parts = line.split('"')[1].split("_")
                cls = parts[2] if len(parts) > 2 and re.fullmatch("[A-H]", parts[2]) else "C"
            if line.startswith("road = { file"):
                line = 'road = { iso_class = "%s" }' % cls
            out.append(line)
        toml = "\n".join(out)
        for f in road_files(dst):
            os.remove(os.path.join(dst, f))
    elif kind == "nosensors":
        toml = re.sub(r"\[sensors\]\n(.*\n)*?\n", "[sensors]\nsample_rate_hz = 1000\n\n", toml,
                      count=1)
    elif kind in ("shortroad", "roadx0", "coarse"):
        rewrite_roads(dst, kind)
    elif kind == "bom":
        for f in road_files(dst):
            p = os.path.join(dst, f)
            text = open(p).read()
            with open(p, "w", encoding="utf-8-sig") as o:
                o.write(text)
    open(toml_path, "w").write(toml)
    rng = random.Random(3)
    for f in run_files(dst):
        p = os.path.join(dst, f)
        rows = list(csv.reader(open(p)))
        keep = [i for i, c in enumerate(rows[0]) if c not in drop]
        if kind == "shuffle":
            rng.shuffle(keep)
        body = rows[1::step]
        h = rows[0]
        if kind == "bias":
            for c, b in BIAS.items():
                if c in h:
                    j = h.index(c)
                    for r in body:
                        if r[j] != "":
                            r[j] = repr(float(r[j]) + b)
        elif kind == "heldcmd" and "T_brake_cmd" in h:
            j = h.index("T_brake_cmd")
            u = [float(r[j]) for r in body]
            for k, r in enumerate(body):
                r[j] = "%.4f" % (0.5 * (u[k] + u[min(k + 1, len(u) - 1)]))
        elif kind == "irregular":
            keep_rows, k = [], 0
            while k < len(body):
                keep_rows.append(body[k])
                k += rng.choice((1, 2, 2, 3))
            body = keep_rows
        text = "".join(",".join(r[i] for i in keep) + "\n" for r in [rows[0]] + body)
        with open(p, "w", encoding="utf-8-sig" if kind == "bom" else "utf-8") as o:
            o.write(text)


if __name__ == "__main__":
    main()
