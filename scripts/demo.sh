#!/usr/bin/env bash
# make demo: track the built-in scripted motion (a person of 1.75 m, 8 s, with Kinect v2
# noise from anchors.md §2), render the generic anatomy fitted to it over the frames, write
# the generic model as glTF, and say where the outputs are.
set -euo pipefail
bin=${1:-build/anatomirror}
out=${2:-out/demo}
mkdir -p "$out"
out=$(cd "$out" && pwd)
export GLIBC_TUNABLES=${GLIBC_TUNABLES:-glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=1073741824}
"$bin" track builtin --add-noise --out "$out/tracked.json" --report "$out/report.json"
"$bin" render builtin --out "$out/overlay.mp4" --systems bone,muscle,organ
"$bin" model generate --out "$out/generic.glb"
echo
echo "demo outputs:"
echo "  $out/tracked.json        tracked skeleton, 25 joints per frame (docs/formats.md)"
echo "  $out/report.json         raw vs filtered quality, error against the ground truth"
echo "  $out/overlay.mp4         the anatomy skinned to the tracked motion (bones, muscles, organs)"
echo "  $out/overlay_sheet.png   six frames of it"
echo "  $out/generic.glb         the generic anatomy, glTF 2.0 with skin (for Blender and other glTF viewers)"
