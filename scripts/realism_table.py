#!/usr/bin/env python3
"""Is the virtual Kinect's skeleton like a real Kinect v2's? Computes the same raw-stream
statistics on the real NTU RGB+D files and on virtual-Kinect sessions of similar motions, and
prints them side by side as Markdown (docs/BENCHMARKS.md, "Virtual vs real Kinect").

usage: scripts/realism_table.py BINARY NTU_FOLDER [SEEDS]

Statistics of the raw (untracked) stream of the main body, from `anatomirror track`'s report:
bone-length CV (median over the 24 bones, and the worst bone), jitter (median over joints of the
median |second difference|, robust to outliers; and of the RMS second difference), and the
share of Inferred joint samples.
"""
import glob, json, os, statistics, subprocess, sys, tempfile

MOTIONS = ["sitting", "squat", "arm_raises", "hand_crossing", "walk_in_place", "turn_three_quarter"]
KEYS = [("bone_length_cv_median", "bone CV median", 100, "%"), ("bone_length_cv_max", "bone CV worst", 100, "%"),
        ("jitter_mm_robust", "jitter robust", 1, "mm"), ("jitter_mm_median", "jitter RMS", 1, "mm"),
        ("inferred_fraction", "inferred", 100, "%")]


def raw_stats(binary, recording, tmp):
    out, rep = os.path.join(tmp, "t.json"), os.path.join(tmp, "r.json")
    subprocess.run([binary, "track", recording, "--out", out, "--report", rep, "-q"], check=True,
                   stdout=subprocess.DEVNULL)
    return json.load(open(rep))["raw"]


def row(name, raw):
    return "| " + name + " | " + " | ".join(f"{raw[k] * s:.1f}" for k, _, s, _ in KEYS) + " |"


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    binary, ntu = sys.argv[1], sys.argv[2]
    seeds = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    header = "| stream | " + " | ".join(f"{label} ({unit})" for _, label, _, unit in KEYS) + " |"
    rule = "|---" * (len(KEYS) + 1) + "|"
    real, virtual = [], []
    with tempfile.TemporaryDirectory() as tmp:
        print("Real Kinect v2 (NTU RGB+D):\n")
        print(header)
        print(rule)
        for f in sorted(glob.glob(os.path.join(ntu, "*.skeleton"))):
            r = raw_stats(binary, f, tmp)
            real.append(r)
            print(row(os.path.basename(f).replace(".skeleton", ""), r))
        print("\nVirtual Kinect (anatomirror synth --skeleton-only):\n")
        print(header)
        print(rule)
        for seed in range(1, seeds + 1):
            for motion in MOTIONS:
                rec = os.path.join(tmp, f"s{seed}_{motion}")
                subprocess.run([binary, "synth", "--out", rec, "--seed", str(seed), "--motion", motion, "--detail", "light",
                                "--skeleton-only", "--no-anatomy", "--no-silhouettes", "-q"], check=True,
                               stdout=subprocess.DEVNULL)
                r = raw_stats(binary, rec, tmp)
                virtual.append(r)
                print(row(f"seed {seed}, {motion}", r))
    print("\nMedians over the streams:\n")
    print(header)
    print(rule)
    for name, rs in (("real (NTU, %d files)" % len(real), real), ("virtual (%d sessions)" % len(virtual), virtual)):
        print(row(name, {k: statistics.median(r[k] for r in rs) for k, _, _, _ in KEYS}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
