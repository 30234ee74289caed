// `solar track` (the distribution-field tracker on a video or a folder of frames) and
// `solar bench track` (it and OpenCV's trackers on sequences with ground truth, VOT's figures).
#pragma once

#include <CLI/CLI.hpp>

namespace solar::cli {

void add_track_command(CLI::App& app);
// Adds `track` under the `bench` subcommand.
void add_track_bench_command(CLI::App& bench);

}  // namespace solar::cli
