#!/usr/bin/env python3
"""Side-by-side filter comparison on BVH clips with synthetic Kinect v2 noise.

Each clip is treated as ground truth, `anatomirror track --add-noise` adds the anchors.md §2
noise model, and every filter tracks the same noisy stream (same seed). Prints a Markdown
table of position error and lag per filter, averaged over clips (docs/BENCHMARKS.md).

usage: scripts/compare_filters.py BINARY CLIP.bvh [CLIP.bvh ...] [--seeds N] [--extra ARGS]
"""
import json, os, subprocess, sys, tempfile

def main():
    args = sys.argv[1:]
    if len(args) < 2:
        print(__doc__)
        return 2
    seeds, extra = 1, []
    if "--extra" in args:
        i = args.index("--extra")
        extra = args[i + 1].split()
        del args[i:i + 2]
    if "--seeds" in args:
        i = args.index("--seeds")
        seeds = int(args[i + 1])
        del args[i:i + 2]
    binary, clips = args[0], args[1:]
    configs = [
        ("ours: kalman smooth + skeleton + limits (default)", ["--filter", "kalman"]),
        ("ours: kalman balanced + skeleton + limits", ["--filter", "kalman", "--kalman-preset", "balanced"]),
        ("ours: kalman responsive + skeleton + limits", ["--filter", "kalman", "--kalman-preset", "responsive"]),
        ("kalman smooth, positions only", ["--filter", "kalman", "--no-fixed-lengths"]),
        ("kalman balanced, positions only", ["--filter", "kalman", "--kalman-preset", "balanced", "--no-fixed-lengths"]),
        ("none (raw)", ["--filter", "none", "--no-fixed-lengths"]),
        ("holt default", ["--filter", "holt", "--holt-preset", "default", "--no-fixed-lengths"]),
        ("holt smoothed", ["--filter", "holt", "--holt-preset", "smoothed", "--no-fixed-lengths"]),
        ("holt very-smooth", ["--filter", "holt", "--holt-preset", "very-smooth", "--no-fixed-lengths"]),
        ("holt v2-port", ["--filter", "holt", "--holt-preset", "v2-port", "--no-fixed-lengths"]),
        ("one euro (1 Hz, beta 0.5)", ["--filter", "oneeuro", "--oneeuro-min-cutoff", "1", "--oneeuro-beta", "0.5",
                                       "--no-fixed-lengths"]),
        ("one euro tuned (4 Hz, beta 16)", ["--filter", "oneeuro", "--oneeuro-min-cutoff", "4", "--oneeuro-beta", "16",
                                             "--no-fixed-lengths"]),
        ("holt default + skeleton + limits", ["--filter", "holt", "--holt-preset", "default"]),
        ("one euro tuned + skeleton + limits", ["--filter", "oneeuro", "--oneeuro-min-cutoff", "4", "--oneeuro-beta", "16"]),
        ("none + skeleton + limits", ["--filter", "none"]),
    ]
    rows = {name: [] for name, _ in configs}
    with tempfile.TemporaryDirectory() as tmp:
        for clip in clips:
            for seed in range(1, seeds + 1):
                for name, flags in configs:
                    out, rep = os.path.join(tmp, "t.json"), os.path.join(tmp, "r.json")
                    cmd = [binary, "track", clip, "--add-noise", "--noise-seed", str(seed), "--out", out,
                           "--report", rep, "-q"] + flags + extra
                    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
                    r = json.load(open(rep))
                    f = r["truth"]["filtered"]
                    rows[name].append((f["position_error_mm_mean"], f["position_error_mm_p95"], f["lag_ms"],
                                       r["filtered"]["jitter_mm_median"], r["filtered"]["bone_length_cv_max"],
                                       r["filtered"]["limit_violations"]))
    print("| filter | position error mean (mm) | p95 (mm) | lag (ms) | jitter median (mm) | bone CV max | limit violations |")
    print("|---|---|---|---|---|---|---|")
    for name, _ in configs:
        v = rows[name]
        n = len(v)
        mean = [sum(x[k] for x in v) / n for k in range(6)]
        print(f"| {name} | {mean[0]:.1f} | {mean[1]:.1f} | {mean[2]:.1f} | {mean[3]:.2f} | {mean[4]:.2g} | {mean[5]:.0f} |")
    return 0

if __name__ == "__main__":
    sys.exit(main())
