#!/usr/bin/env bash
# `make demo`: the main job. The live ROS 2 graph of the paper's scenario (Section 4: Cooper's
# sun path for day 93 at 19.12 N, 99.12 W; plant Eq. (38) with Table 1; 1440-count joint
# encoders; 1 ms steps) with the adaptive ADRC's service preset (aadrc:service, docs/control.md
# 5.3) in the disturbed case: five nodes as separate processes (sun reference, plant,
# controller, metrics, recorder) in lockstep sim time, every topic recorded to a rosbag2 MCAP
# bag; then the offline engine over the same window for both AADRC presets (the paper's and the
# service design) and the three baselines in both cases, and the comparison report of the
# graph's bag next to them.
#
# The window is config/demo.yaml's (two minutes across solar noon). Environment:
# SOLARTRACK_DEMO_OUT (default runs/demo), SOLARTRACK_DEMO_START / _END (HH:MM, override the
# window), SOLARTRACK_DEMO_LAYOUT (processes, default, or composed).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=${SOLARTRACK_VENV:-$root/.venv}
out=${SOLARTRACK_DEMO_OUT:-$root/runs/demo}
window=()
[[ -n ${SOLARTRACK_DEMO_START:-} ]] && window+=(--start "$SOLARTRACK_DEMO_START")
[[ -n ${SOLARTRACK_DEMO_END:-} ]] && window+=(--end "$SOLARTRACK_DEMO_END")
# DDS stays on the loopback interface, on a domain of its own.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-10}
unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS ROS_DISCOVERY_SERVER

st="$venv/bin/solartrack"
rm -rf "$out/graph-aadrc-service-disturbed" "$out/graph-aadrc-service-disturbed.run"
mkdir -p "$out"
echo "== The sun at the paper's site at solar noon of day 93 (NREL SPA)"
"$st" sun --lat 19.12 --lon -99.12 --time 2021-04-03T12:39:40-06:00 --algorithm spa
echo
echo "== The live graph (config/demo.yaml ${window[*]}): sun_reference, plant, controller,"
echo "   metrics and recorder nodes in lockstep, adaptive ADRC (service preset), disturbed case"
"$st" up --config "$root/config/demo.yaml" "${window[@]}" --controller aadrc:service \
  --case disturbed \
  --mode lockstep --layout "${SOLARTRACK_DEMO_LAYOUT:-processes}" \
  --record "$out/graph-aadrc-service-disturbed"
echo
echo "== Offline engine over the same window, 1 ms steps, 10 runs on $(nproc) cores"
"$st" simulate --config "$root/config/demo.yaml" "${window[@]}" --out "$out/offline" \
  --overwrite --quiet
echo
echo "== Comparison report: the graph's bag next to the offline runs"
"$st" compare "$out/graph-aadrc-service-disturbed" "$out"/offline/aadrc-undisturbed \
  "$out"/offline/assc-undisturbed "$out"/offline/ladrc-undisturbed \
  "$out"/offline/pid-undisturbed "$out"/offline/aadrc-service-undisturbed \
  "$out"/offline/aadrc-disturbed "$out"/offline/aadrc-service-disturbed \
  "$out"/offline/assc-disturbed "$out"/offline/ladrc-disturbed "$out"/offline/pid-disturbed \
  --out "$out/report"
echo
echo "demo: report at $out/report/index.html (Markdown: $out/report/report.md); the graph's"
echo "      bag, its parameters, node logs and summary in $out/graph-aadrc-service-disturbed(.run)"
