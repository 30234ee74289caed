// `solar replay LOG`: runs the drive app's learner over a drive log offline.
#pragma once

#include <CLI/CLI.hpp>

namespace solar::cli {

void add_replay_command(CLI::App& app);

}  // namespace solar::cli
