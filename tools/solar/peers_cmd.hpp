// `solar bench peers` (qHebb against the learners a car builder would use instead) and
// `solar dataset` (the steering dataset it runs on).
#pragma once

#include <CLI/CLI.hpp>

namespace solar::cli {

// Adds `peers` under the `bench` subcommand.
void add_peers_command(CLI::App& bench);
void add_dataset_command(CLI::App& app);

}  // namespace solar::cli
