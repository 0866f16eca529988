#!/usr/bin/env python3
"""The image-space correction (paper 5) on virtual-Kinect subjects: synthesises squat and
hand-crossing sessions for several subjects (both sexes, tight to loose clothing), runs
`anatomirror run` on each (no video) and prints eta before / after, coverage, the area ratio and
the joints' distance from the true ones (before / after), and the eta of the subject's true
anatomy at its true pose (a perfect tracker and calibration) as Markdown (docs/BENCHMARKS.md,
"Image-space correction").

usage: scripts/correction_table.py BINARY [SEEDS] [--calibrate | --true-anatomy] [RUN ARGS...]

SEEDS: how many subjects (default 4; seeds 11, 12, ...). RUN ARGS go to every `anatomirror run`
(e.g. --skip-eta 2 --detail light). Subject i wears tight, normal or loose clothes in turn.
--calibrate: each subject also records the calibration poses (the same seed: the same person),
`anatomirror calibrate` measures them (told their sex and clothes), and every run uses that
user's anatomy (`run --user`), as the paper's pipeline does; without it, the generic model
fitted to the tracked skeleton. --true-anatomy: every run uses the subject's own anatomy (the
recording's truth/subject.glb): a perfect calibration, the tracking as it is.
"""
import json, os, statistics, subprocess, sys, tempfile

CLOTHING = ["loose", "tight", "normal"]
MOTIONS = ["squat", "hand_crossing"]


def truth(r):
    """The joints' mean distance from the true ones, before → after, depth px ('–' without truth)."""
    t = r.get("truth_joint_error_px")
    return f"{t['before_mean']:.2f} → {t['after_mean']:.2f}" if t else "–"


def true_eta(r):
    """Eta of the subject's true anatomy at its true pose ('–' where the recording has none)."""
    t = r.get("true_anatomy_eta")
    return f"{t['mean']:.4f}" if t else "–"


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    seeds = int(sys.argv[2]) if len(sys.argv) > 2 else 4
    run_args = sys.argv[3:]
    calibrated = "--calibrate" in run_args
    true_anatomy = "--true-anatomy" in run_args
    if calibrated and true_anatomy:
        print("--calibrate and --true-anatomy exclude each other", file=sys.stderr)
        return 2
    run_args = [a for a in run_args if a not in ("--calibrate", "--true-anatomy")]
    rows = {m: [] for m in MOTIONS}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(seeds):
            seed = 11 + k
            user = []
            if calibrated:
                cal = os.path.join(tmp, f"s{seed}_calibration")
                clothing = CLOTHING[k % len(CLOTHING)]
                synth = subprocess.run([binary, "synth", "--out", cal, "--seed", str(seed), "--motion", "calibration",
                                        "--clothing", clothing, "--no-anatomy", "-q"], check=True, capture_output=True,
                                       text=True)
                sex = [l for l in synth.stdout.splitlines() if l.startswith("subject:")][0].split()[1].rstrip(",")
                glb = os.path.join(tmp, f"s{seed}_user.glb")
                detail = run_args[run_args.index("--detail") + 1] if "--detail" in run_args else "standard"
                subprocess.run([binary, "calibrate", cal, "--out", glb, "--report", os.path.join(tmp, "calib.json"),
                                "--sex", sex, "--clothing", clothing, "--detail", detail, "-q"], check=True,
                               stdout=subprocess.DEVNULL)
                user = ["--user", glb]
            for motion in MOTIONS:
                rec = os.path.join(tmp, f"s{seed}_{motion}")
                clothing = CLOTHING[k % len(CLOTHING)]
                synth = subprocess.run([binary, "synth", "--out", rec, "--seed", str(seed), "--motion", motion,
                                        "--clothing", clothing], check=True, capture_output=True, text=True)
                subject = [l for l in synth.stdout.splitlines() if l.startswith("subject:")][0]
                rep = os.path.join(tmp, "run.json")
                if true_anatomy:
                    user = ["--user", os.path.join(rec, "truth", "subject.glb")]
                subprocess.run([binary, "run", rec, "--report", rep, "--no-video", "-q"] + user + run_args, check=True,
                               stdout=subprocess.DEVNULL)
                r = json.load(open(rep))
                rows[motion].append((seed, subject.split(";")[0].replace("subject: ", ""), r))
    print("| motion | seed | subject | eta before | eta after | coverage before → after | area after/before | "
          "regions warped | joints from the truth, px | true anatomy at the true pose |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for motion in MOTIONS:
        for seed, subject, r in rows[motion]:
            print(f"| {motion} | {seed} | {subject} | {r['eta_before_mean']:.4f} ± {r['eta_before_std']:.4f} | "
                  f"{r['eta_after_mean']:.4f} ± {r['eta_after_std']:.4f} | {100 * r['coverage_before_mean']:.1f} → "
                  f"{100 * r['coverage_after_mean']:.1f} % | {r['area_ratio']:.3f} | "
                  f"{100 * r['regions_warped_fraction']:.0f} % | {truth(r)} | {true_eta(r)} |")
    for motion in MOTIONS:
        b = [r["eta_before_mean"] for _, _, r in rows[motion]]
        a = [r["eta_after_mean"] for _, _, r in rows[motion]]
        sa = [r["eta_after_std"] for _, _, r in rows[motion]]
        print(f"\n{motion}: eta before {statistics.mean(b):.4f}, after {statistics.mean(a):.4f} "
              f"(mean over {len(a)} subjects; worst after {min(a):.4f}, largest SD after {max(sa):.4f})")
        t = [r["truth_joint_error_px"] for _, _, r in rows[motion] if "truth_joint_error_px" in r]
        if t:
            print(f"{motion}: joints from the truth {statistics.mean(x['before_mean'] for x in t):.2f} → "
                  f"{statistics.mean(x['after_mean'] for x in t):.2f} depth px (mean over {len(t)} subjects)")
        e = [r["true_anatomy_eta"]["mean"] for _, _, r in rows[motion] if "true_anatomy_eta" in r]
        if e:
            print(f"{motion}: the true anatomy at the true pose, eta {statistics.mean(e):.4f} "
                  f"(mean over {len(e)} subjects; a perfect tracker and calibration)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
