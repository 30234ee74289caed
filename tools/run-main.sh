#!/usr/bin/env bash
# The main job (README, Quick start): solar-drive on host_sim runs the standard scenarios
# (teach 60 s, then 10 autonomous laps with the person as safety driver; person following
# 180 s) and writes out/drive/report.md, report.json and PNGs. Exit 3: a threshold missed.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-deps.sh
cmake --preset host-release >/dev/null
cmake --build --preset host-release --target solar-drive solar >/dev/null
build/host-release/bin/solar-drive --out out/drive "$@"
