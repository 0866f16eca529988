#!/usr/bin/env python3
"""Compares `anatomirror run --report` files exactly, for refactorings that must change nothing.

Usage: compare_runs.py REF.json NEW.json [REF2.json NEW2.json ...]
       compare_runs.py REF_DIR NEW_DIR          (every *.json in REF_DIR against NEW_DIR's)

Every value must be equal, bit for bit (floats as parsed from the JSON, which writes them
round-trip exact), except the timings and the memory, which differ from run to run:
keys named ms, latency_ms, anatomy_ms, ms_per_frame, pipeline_fps, wall_s and memory are skipped
wherever they appear. per_frame (each frame's eta before and after per region, the region
status, the joint errors) is compared frame by frame.

Prints each difference (up to --max, default 20, per pair) with its path, a summary line per
pair, and exits 1 if any pair differs, 2 on bad arguments or unreadable files, 0 otherwise.
"""

import json
import math
import os
import sys

IGNORED = {"ms", "latency_ms", "anatomy_ms", "ms_per_frame", "pipeline_fps", "wall_s", "memory"}


def same_number(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b and type(a) is type(b)


def diff(a, b, path, out):
    """Appends (path, a, b) for every difference between a and b to out."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in IGNORED:
                continue
            if k not in a or k not in b:
                out.append((f"{path}.{k}", a.get(k, "<missing>"), b.get(k, "<missing>")))
                continue
            diff(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((f"{path} (length)", len(a), len(b)))
        for i, (x, y) in enumerate(zip(a, b)):
            # per_frame entries are named by their frame, not their index.
            name = f"{path}[frame {x['frame']}]" if isinstance(x, dict) and "frame" in x else f"{path}[{i}]"
            diff(x, y, name, out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if not same_number(a, b):
            out.append((path, a, b))
    elif a != b or type(a) is not type(b):
        out.append((path, a, b))


def load(path):
    # Python's json reads NaN and Infinity as floats (same_number compares NaN equal to NaN).
    with open(path) as f:
        return json.load(f)


def main(argv):
    args = argv[1:]
    limit = 20
    if "--max" in args:
        i = args.index("--max")
        try:
            limit = int(args[i + 1])
        except (IndexError, ValueError):
            print("compare_runs.py: --max needs a number", file=sys.stderr)
            return 2
        del args[i:i + 2]
    if len(args) == 2 and os.path.isdir(args[0]) and os.path.isdir(args[1]):
        names = sorted(n for n in os.listdir(args[0]) if n.endswith(".json"))
        if not names:
            print(f"compare_runs.py: {args[0]}: no .json files", file=sys.stderr)
            return 2
        pairs = [(os.path.join(args[0], n), os.path.join(args[1], n)) for n in names]
    elif len(args) >= 2 and len(args) % 2 == 0:
        pairs = list(zip(args[0::2], args[1::2]))
    else:
        print(__doc__, file=sys.stderr)
        return 2
    failed = False
    for ref_path, new_path in pairs:
        try:
            ref, new = load(ref_path), load(new_path)
        except (OSError, ValueError) as e:
            print(f"compare_runs.py: {e}", file=sys.stderr)
            return 2
        out = []
        diff(ref, new, "$", out)
        frames = len(ref.get("per_frame", [])) if isinstance(ref, dict) else 0
        if out:
            failed = True
            for path, a, b in out[:limit]:
                print(f"  {path}: {a!r} != {b!r}")
            if len(out) > limit:
                print(f"  ... and {len(out) - limit} more")
            print(f"DIFFERENT {new_path} vs {ref_path}: {len(out)} differences ({frames} frames)")
        else:
            print(f"identical {new_path} vs {ref_path} ({frames} frames)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
