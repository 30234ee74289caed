#!/usr/bin/env bash
# The test command (README, Quick start): installs what is missing, then builds and tests
# host (warnings as errors), host-asan (ASan + UBSan), fuzz (clang's libFuzzer: every fuzz target
# for seconds, and its regressions), aarch64 (cross, under qemu-user), mcu (bare-metal Cortex-M3,
# under qemu-system-arm),
# and checks formatting. Stops at the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
step() { printf '\n== %s (%ss)\n' "$1" "$(($(date +%s) - start))"; }

step "dependencies"
tools/setup-deps.sh

step "format (clang-format --dry-run --Werror)"
git ls-files -z -- '*.hpp' '*.cpp' '*.h' '*.cc' | xargs -0 -r clang-format --dry-run --Werror

for preset in host host-asan fuzz aarch64 mcu; do
  step "configure + build $preset"
  mkdir -p build
  cmake --preset "$preset" >"build/configure-$preset.log" || { cat "build/configure-$preset.log"; exit 1; }
  grep -h -- '-- solar:' "build/configure-$preset.log" || true  # the instruction set, the sanitizers
  cmake --build --preset "$preset"
  step "ctest $preset"
  ctest --preset "$preset"
done

step "done: all suites passed"
