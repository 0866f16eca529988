#!/usr/bin/env bash
# make demo: the virtual Kinect records a synthetic subject doing the calibration poses, a
# squat and hand crossing (depth, colour, body index, an SDK-like noisy skeleton, ground
# truth); then the pipeline runs on that recording as on a real one: `calibrate` measures the
# user from the calibration poses and the silhouette (paper §2.1) and builds their anatomy
# (told the sex and clothing, as the user would say them); `run` tracks it (paper §3),
# renders the anatomy over the colour video, corrects it in image space and layers it (§5),
# with eta before and after; `track` compares the tracking with the truth.
set -euo pipefail
bin=${1:-build/anatomirror}
out=${2:-out/demo}
mkdir -p "$out"
out=$(cd "$out" && pwd)
export GLIBC_TUNABLES=${GLIBC_TUNABLES:-glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=1073741824}
start=$(date +%s)
# Seed 1 draws a woman in loose clothes; said explicitly so that calibrate can be told the same.
"$bin" synth --out "$out/recording" --seed 1 --sex f --clothing loose --motion calibration,squat,hand_crossing
"$bin" calibrate "$out/recording" --sex f --clothing loose --out "$out/user.glb" --report "$out/calib.json" \
  --html "$out/calib.html"
"$bin" run "$out/recording" --user "$out/user.glb" --out "$out/overlay.mp4" --report "$out/run.json" --html "$out/run.html" \
  --debug-frame 600 --debug-out "$out/correction_frame600.png"
"$bin" track "$out/recording" --out "$out/tracked.json" --report "$out/report.json" --html "$out/report.html" \
  --eta "$out/run.json"
end=$(date +%s)
echo
echo "demo finished in $((end - start)) s; outputs:"
echo "  $out/recording/          the virtual Kinect's recording (docs/formats.md) with ground_truth.json"
echo "  $out/user.glb            the user's anatomy from the calibration (paper 2: body size, skin registration, anatomy transfer), used by run"
echo "  $out/calib.html          the calibration: bone lengths calibrated vs true vs baselines, the silhouette"
echo "  $out/calib.json          the same as JSON (docs/formats.md)"
echo "  $out/overlay.mp4         the anatomy over the colour video, corrected in image space (paper 5)"
echo "  $out/run.json            eta before/after per region and frame, regions warped, ms per stage"
echo "  $out/run.html            eta over time per region, before and after the correction (paper Fig. 24)"
echo "  $out/correction_frame600.png  one frame's correction on the depth grid: features, skeletons, outlines"
echo "  $out/report.html         bone lengths true vs estimated, error and jitter before and after tracking, eta"
echo "  $out/report.json         the same figures as JSON"
echo "  $out/tracked.json        tracked skeleton, 25 joints per frame"
