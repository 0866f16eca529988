#!/usr/bin/env bash
# make demo: track the built-in scripted motion (a person of 1.75 m, 8 s, with Kinect v2
# noise from anchors.md §2) and say where the outputs are.
set -euo pipefail
bin=${1:-build/anatomirror}
out=${2:-out/demo}
mkdir -p "$out"
out=$(cd "$out" && pwd)
"$bin" track builtin --add-noise --out "$out/tracked.json" --report "$out/report.json"
echo
echo "demo outputs:"
echo "  $out/tracked.json   tracked skeleton, 25 joints per frame (docs/formats.md)"
echo "  $out/report.json    raw vs filtered quality, error against the ground truth"
