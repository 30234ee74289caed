// `solar fxcompare`: the float and the fixed-point learner side by side on the same inputs.
#pragma once

#include <CLI/CLI.hpp>

namespace solar::cli {

void add_fxcompare_command(CLI::App& app);

}  // namespace solar::cli
