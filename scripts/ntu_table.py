#!/usr/bin/env python3
"""Tracks every NTU RGB+D file in a folder and prints raw vs filtered quality per body as a
Markdown table (docs/BENCHMARKS.md).

usage: scripts/ntu_table.py BINARY NTU_FOLDER [extra track args...]
"""
import glob, json, os, subprocess, sys, tempfile

def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    binary, folder, extra = sys.argv[1], sys.argv[2], sys.argv[3:]
    print("| file | body | frames | bone CV max raw → filtered | jitter median mm raw → filtered (ratio) | limit violations raw → filtered | swaps | µs/body-frame |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for f in sorted(glob.glob(os.path.join(folder, "*.skeleton"))):
            out, rep = os.path.join(tmp, "t.json"), os.path.join(tmp, "r.json")
            subprocess.run([binary, "track", f, "--out", out, "--report", rep, "-q"] + extra, check=True,
                           stdout=subprocess.DEVNULL)
            r = json.load(open(rep))
            for b in r["bodies"]:
                raw, fil = b["raw"], b["filtered"]
                ratio = raw["jitter_mm_median"] / fil["jitter_mm_median"]
                name = os.path.basename(f).replace(".skeleton", "")
                print(f"| {name} | {'main' if b['main'] else 'other'}{' (back-facing)' if b.get('back_facing') else ''} | {b['frames']} | "
                      f"{raw['bone_length_cv_max']:.3f} → {fil['bone_length_cv_max']:.1e} | "
                      f"{raw['jitter_mm_median']:.1f} → {fil['jitter_mm_median']:.1f} ({ratio:.2f}×) | "
                      f"{raw['limit_violations']} → {fil['limit_violations']} | {b['swaps_detected']} | "
                      f"{r['us_per_frame']:.0f} |")
    return 0

if __name__ == "__main__":
    sys.exit(main())
