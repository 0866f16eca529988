#!/usr/bin/env bash
# make demo: the virtual Kinect records a synthetic subject doing the calibration poses, a
# squat and hand crossing (depth, colour, body index, an SDK-like noisy skeleton, ground
# truth); then the pipeline runs on that recording as on a real one: tracking (paper §3),
# compared with the truth, the anatomy rendered over the colour video, and eta (paper §5)
# measured against the body index.
set -euo pipefail
bin=${1:-build/anatomirror}
out=${2:-out/demo}
mkdir -p "$out"
out=$(cd "$out" && pwd)
export GLIBC_TUNABLES=${GLIBC_TUNABLES:-glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=1073741824}
start=$(date +%s)
"$bin" synth --out "$out/recording" --seed 1 --motion calibration,squat,hand_crossing
"$bin" render "$out/recording" --out "$out/overlay.mp4" --systems bone,muscle,organ --eta "$out/eta.json"
"$bin" track "$out/recording" --out "$out/tracked.json" --report "$out/report.json" --html "$out/report.html" \
  --eta "$out/eta.json"
end=$(date +%s)
echo
echo "demo finished in $((end - start)) s; outputs:"
echo "  $out/recording/          the virtual Kinect's recording (docs/formats.md) with ground_truth.json"
echo "  $out/report.html         bone lengths true vs estimated, error and jitter before and after tracking, eta over time"
echo "  $out/eta.json            eta (paper 5) per region and frame, before image-space correction"
echo "  $out/report.json         the same figures as JSON"
echo "  $out/tracked.json        tracked skeleton, 25 joints per frame"
echo "  $out/overlay.mp4         the anatomy fitted to the tracked skeleton over the colour video"
echo "  $out/overlay_sheet.png   six frames of it"
