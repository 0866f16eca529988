#!/usr/bin/env python3
"""Mean ANSUR II body dimensions / stature per sex: the constants of src/anatomy/builder.hpp
(BodyDimensions) and src/anatomy/generate.cpp (body_dimensions).

usage: scripts/ansur_body_ratios.py [../shared/data/ansur2]
"""
import csv
import statistics
import sys
from pathlib import Path

COLUMNS = ("chestbreadth chestdepth waistbreadth waistdepth hipbreadth buttockdepth bideltoidbreadth "
           "neckcircumference headbreadth headlength bicepscircumferenceflexed forearmcircumferenceflexed "
           "wristcircumference thighcircumference lowerthighcircumference calfcircumference anklecircumference "
           "handbreadth footbreadthhorizontal bicristalbreadth tenthribheight iliocristaleheight crotchheight").split()

def main():
    root = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent.parent / "shared/data/ansur2")
    for sex, name in (("men", "ANSUR_II_MALE_Public.csv"), ("women", "ANSUR_II_FEMALE_Public.csv")):
        with open(root / name, encoding="latin-1") as f:
            rows = list(csv.DictReader(f))
        print(f"{sex} (n {len(rows)})")
        for c in COLUMNS:
            ratios = [float(r[c]) / float(r["stature"]) for r in rows]
            print(f"  {c:28s} {statistics.mean(ratios):.4f} ± {statistics.stdev(ratios):.4f}")

if __name__ == "__main__":
    main()
