#!/usr/bin/env python3
"""The calibration on virtual-Kinect subjects (issue 5's acceptance table).

    python3 scripts/calibration_table.py build/anatomirror [WORK_DIR]

Synthesises 12 subjects (both sexes, statures 1.50-1.95 m, tight, normal and loose clothing)
doing the calibration poses, runs `anatomirror calibrate` on each (told the sex and the
clothing, as a user would say what they are and wear), and prints a Markdown table of its errors against the ground
truth next to the stature-only baseline and the stream median, plus the tight/loose pair.
The calibration never reads the ground truth; the table does, afterwards.
"""
import json
import os
import subprocess
import sys

SUBJECTS = [  # seed, sex, stature m, clothing
    (201, "f", 1.52, "tight"), (202, "m", 1.58, "normal"), (203, "f", 1.60, "loose"),
    (204, "m", 1.66, "tight"), (205, "f", 1.68, "normal"), (206, "m", 1.72, "loose"),
    (207, "f", 1.75, "tight"), (208, "m", 1.79, "normal"), (209, "f", 1.82, "loose"),
    (210, "m", 1.86, "tight"), (211, "f", 1.90, "normal"), (212, "m", 1.94, "loose"),
]
# The same subject in tight and in loose clothes, seen with other sensor noise (repeatability,
# paper: 1.2 % and 2.5 %): seed, sex, stature, clothing, noise seed.
PAIR = [(220, "m", 1.76, "tight", 1220), (220, "m", 1.76, "loose", 2220)]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")
    return r


def calibrate(binary, work, seed, sex, stature, clothing, noise_seed=None):
    rec = os.path.join(work, f"s{seed}_{clothing}" + (f"_n{noise_seed}" if noise_seed else ""))
    if not os.path.exists(os.path.join(rec, "manifest.json")):
        run([binary, "synth", "--out", rec, "--seed", str(seed), "--sex", sex, "--stature", str(stature),
             "--clothing", clothing, "--motion", "calibration", "--detail", "light", "-q"]
            + (["--noise-seed", str(noise_seed)] if noise_seed else []))
    report = rec + ".calib.json"
    run([binary, "calibrate", rec, "--out", rec + ".user.glb", "--report", report, "--clothing", clothing, "--sex", sex,
         "--detail", "light", "-q"])
    with open(report) as f:
        r = json.load(f)
    # The girth (soft tissue) against the subject's, read here, after the calibration.
    with open(os.path.join(rec, "ground_truth.json")) as f:
        true_girth = json.load(f)["subject"]["generator"]["girth"]
    r["girth_error_pct"] = abs(r["body_parameters"]["girth"] - true_girth) / true_girth * 100
    return r


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    binary = sys.argv[1]
    work = sys.argv[2] if len(sys.argv) > 2 else "out/calibration_table"
    os.makedirs(work, exist_ok=True)
    keys = ["bone_length_error_pct_mean", "bone_length_error_pct_max", "stature_error_pct",
            "shoulder_width_error_pct", "hip_width_error_pct"]
    print("| seed | sex | stature m | clothing | bones mean % | bones max % (bone) | stature % | shoulders % | hips % "
          "| girth % | limb radii % before → after | silhouette IoU, template → final | stature-only: mean / max % | stream median: mean / max % | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    sums = {k: [] for k in keys}
    base = {k: [] for k in keys}
    med = {k: [] for k in keys}
    girth, seconds, limb_before, limb_after, iou_t, iou_f = [], [], [], [], [], []
    reg_rows = []
    for seed, sex, stature, clothing in SUBJECTS:
        r = calibrate(binary, work, seed, sex, stature, clothing)
        t, b, m = r["truth"], r["baselines"]["stature_only"], r["baselines"]["stream_median"]
        for k in keys:
            sums[k].append(t[k])
            base[k].append(b[k])
            med[k].append(m[k])
        girth.append(r["girth_error_pct"])
        seconds.append(r["seconds"])
        limb_before.append(r["limb_radius_error_pct_before"])
        limb_after.append(r["limb_radius_error_pct_after"])
        iou_t.append(r["silhouette_fit"][0]["silhouette_iou"])
        iou_f.append(r["silhouette_fit"][-1]["silhouette_iou"])
        if "skin_registration" in r:
            sr = r["skin_registration"]
            reg_rows.append((seed, sex, stature, clothing, r["torso_breadth_error_pct_before"], r["torso_breadth_error_pct_after"],
                             r["limb_radius_error_pct_after"], r["limb_radius_error_pct_registered"],
                             r["silhouette_fit"][-2]["silhouette_iou"], r["silhouette_fit"][-1]["silhouette_iou"],
                             sr["stages"][0]["cloudpoint_rms_mm"], sr["stages"][-1]["cloudpoint_rms_mm"],
                             sr["stages"][0]["keypoint_rms_mm"], sr["stages"][-1]["keypoint_rms_mm"], sr["seconds"],
                             r["anatomy_transfer"]["inner_vertices_outside_skin_before"],
                             r["anatomy_transfer"]["inner_vertices_outside_skin"], r["anatomy_transfer"]["seconds"]))
        print(f"| {seed} | {sex} | {stature:.2f} | {clothing} | {t[keys[0]]:.2f} | {t[keys[1]]:.2f} ({t['worst_bone']}) "
              f"| {t[keys[2]]:.2f} | {t[keys[3]]:.2f} | {t[keys[4]]:.2f} | {r['girth_error_pct']:.1f} "
              f"| {r['limb_radius_error_pct_before']:.1f} → {r['limb_radius_error_pct_after']:.1f} "
              f"| {iou_t[-1]:.3f} → {iou_f[-1]:.3f} | {b[keys[0]]:.2f} / {b[keys[1]]:.2f} "
              f"| {m[keys[0]]:.2f} / {m[keys[1]]:.2f} | {r['seconds']:.1f} |")
    mean = lambda v: sum(v) / len(v)
    print(f"| **mean** | | | | {mean(sums[keys[0]]):.2f} | {mean(sums[keys[1]]):.2f} (worst {max(sums[keys[1]]):.2f}) "
          f"| {mean(sums[keys[2]]):.2f} | {mean(sums[keys[3]]):.2f} | {mean(sums[keys[4]]):.2f} | {mean(girth):.1f} | {mean(limb_before):.1f} → {mean(limb_after):.1f} | {mean(iou_t):.3f} → {mean(iou_f):.3f} "
          f"| {mean(base[keys[0]]):.2f} / {mean(base[keys[1]]):.2f} | {mean(med[keys[0]]):.2f} / {mean(med[keys[1]]):.2f} "
          f"| {mean(seconds):.1f} |")
    if reg_rows:
        print("\nThe skin registration (paper 2.2) on the same subjects: the user's model before and after it.\n")
        print("| seed | sex | stature m | clothing | torso breadths % off, before → after | limb radii % off, before → after "
              "| silhouette IoU, before → after | cloud RMS mm, Kinect pose → end | key points RMS mm | s "
              "| inner vertices outside the skin, before → after transfer | transfer s |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for row in reg_rows:
            print("| %d | %s | %.2f | %s | %.2f → %.2f | %.1f → %.1f | %.3f → %.3f | %.1f → %.1f | %.1f → %.1f | %.2f "
                  "| %d → %d | %.2f |" % row)
        cols = list(zip(*reg_rows))
        print("| **mean** | | | | %.2f → %.2f | %.1f → %.1f | %.3f → %.3f | %.1f → %.1f | %.1f → %.1f | %.2f "
              "| %.0f → %.0f | %.2f |" % tuple(mean(c) for c in cols[4:]))
    print()
    print("Baselines on the same subjects: stature-only (the template at the calibrated stature):",
          ", ".join(f"{k} {mean(base[k]):.2f}" for k in keys))
    # Repeatability.
    a, b = (calibrate(binary, work, *p) for p in PAIR)
    bones = [abs(a["bone_lengths"][k] - b["bone_lengths"][k]) / a["bone_lengths"][k] * 100 for k in a["bone_lengths"]]
    widths = {k: abs(a["widths"][k] - b["widths"][k]) / a["widths"][k] * 100 for k in ("chest_m", "waist_m", "hips_m")}
    print(f"\nSame subject (seed {PAIR[0][0]}, noise seeds {PAIR[0][4]} and {PAIR[1][4]}) tight vs loose: "
          f"bone lengths {mean(bones):.2f} % apart on average "
          f"(max {max(bones):.2f} %); girth {a['body_parameters']['girth']:.3f} vs {b['body_parameters']['girth']:.3f} "
          f"({abs(a['body_parameters']['girth'] - b['body_parameters']['girth']) / a['body_parameters']['girth'] * 100:.1f} % apart); "
          "silhouette breadths (clothes included, before their allowance) " + ", ".join(f"{k} {v:.1f} %" for k, v in widths.items()))
    if "skin_registration" in a and "skin_registration" in b:
        for when in ("before", "after"):
            ta, tb = a["skin_registration"][f"torso_breadths_{when}"], b["skin_registration"][f"torso_breadths_{when}"]
            d = {k: abs(ta[k] - tb[k]) / ta[k] * 100 for k in ("chest_m", "waist_m", "hips_m")}
            print(f"The model's torso breadths, tight vs loose, {when} the skin registration: "
                  + ", ".join(f"{k} {v:.1f} %" for k, v in d.items()) + f" (mean {mean(list(d.values())):.1f} %)")


if __name__ == "__main__":
    main()
