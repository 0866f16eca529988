#!/usr/bin/env python3
"""The tracker's defaults against the truth on real motion (issue 23, docs/BENCHMARKS.md).

Every CMU clip is ground truth; `anatomirror track --add-noise` adds the Kinect v2 noise model
(anchors.md §2) with each seed, and every configuration tracks the same noisy stream. Prints,
per clip (mean over seeds), the mean joint error (mm) of the noisy input, the default tracker,
Holt (SDK default preset), One Euro (the tuned default), and the default's lag (ms); then the
means over clips, and the clips where the default is farther from the truth than the input.
With --sweep, also the candidate configurations the defaults were chosen from.

usage: scripts/tracker_table.py BINARY CLIP.bvh [CLIP.bvh ...] [--seeds 1,2,3] [--sweep] [--jobs N]
"""
import json, os, subprocess, sys, tempfile
from concurrent.futures import ThreadPoolExecutor

BASE = [
    ("input", ["--filter", "none", "--no-fixed-lengths"]),
    ("default", []),
    ("holt", ["--filter", "holt", "--no-fixed-lengths"]),
    ("oneeuro", ["--filter", "oneeuro", "--no-fixed-lengths"]),
]
SWEEP = [
    ("smooth", ["--kalman-preset", "smooth"]),
    ("balanced", ["--kalman-preset", "balanced"]),
    ("responsive", ["--kalman-preset", "responsive"]),
    ("balanced, no pre-constrain", ["--kalman-preset", "balanced", "--no-pre-constrain"]),
    ("balanced, no limits", ["--kalman-preset", "balanced", "--no-constraints"]),
    ("kalman balanced, positions only", ["--kalman-preset", "balanced", "--no-fixed-lengths"]),
    ("none + skeleton + limits", ["--filter", "none"]),
]


def run(binary, clip, seed, flags, tmp):
    tag = f"{os.path.basename(clip)}.{seed}.{abs(hash(tuple(flags)))}"
    out, rep = os.path.join(tmp, tag + ".t.json"), os.path.join(tmp, tag + ".r.json")
    cmd = [binary, "track", clip, "--add-noise", "--noise-seed", str(seed), "--out", out, "--report", rep, "-q"] + flags
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"tracker_table: {' '.join(cmd)} failed: {p.stderr.strip()}")
    f = json.load(open(rep))["truth"]["filtered"]
    return f["position_error_mm_mean"], f["lag_ms"]


def main():
    args = sys.argv[1:]
    seeds, sweep, jobs = [1, 2, 3], False, 2
    if "--seeds" in args:
        i = args.index("--seeds")
        seeds = [int(s) for s in args[i + 1].split(",")]
        del args[i:i + 2]
    if "--jobs" in args:
        i = args.index("--jobs")
        jobs = int(args[i + 1])
        del args[i:i + 2]
    if "--sweep" in args:
        args.remove("--sweep")
        sweep = True
    if len(args) < 2:
        print(__doc__)
        return 2
    binary, clips = args[0], args[1:]
    configs = BASE + (SWEEP if sweep else [])
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(jobs) as pool:
        futures = {(c, s, name): pool.submit(run, binary, c, s, flags, tmp)
                   for c in clips for s in seeds for name, flags in configs}
        res = {k: f.result() for k, f in futures.items()}
    names = [n for n, _ in configs]
    mean = lambda xs: sum(xs) / len(xs)
    per = {(c, n): (mean([res[(c, s, n)][0] for s in seeds]), mean([res[(c, s, n)][1] for s in seeds]))
           for c in clips for n in names}
    print(f"seeds {','.join(map(str, seeds))}; mean joint error (mm) against the truth; lag of the default (ms)\n")
    print("| clip | " + " | ".join(names) + " | default lag (ms) |")
    print("|---" * (len(names) + 2) + "|")
    for c in clips:
        print(f"| {os.path.basename(c)} | " + " | ".join(f"{per[(c, n)][0]:.1f}" for n in names) +
              f" | {per[(c, 'default')][1]:.1f} |")
    print("| **mean** | " + " | ".join(f"{mean([per[(c, n)][0] for c in clips]):.1f}" for n in names) +
          f" | {mean([per[(c, 'default')][1] for c in clips]):.1f} |")
    worse = [os.path.basename(c) for c in clips if per[(c, "default")][0] > per[(c, "input")][0]]
    print(f"\ndefault farther from the truth than the input on: {', '.join(worse) if worse else 'no clip'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
