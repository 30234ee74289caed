// Running the `solar` CLI (SOLAR_CLI, its path) from a test, and reading the JSON it writes.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace solar::test {

// The CLI's exit status for `args` (output discarded); -1 if it did not exit normally.
inline int run_cli(const std::string& args) {
    const int rc = std::system((std::string(SOLAR_CLI) + " " + args + " >/dev/null 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline nlohmann::json read_json(const std::filesystem::path& p) {
    std::ifstream f(p);
    return nlohmann::json::parse(f);
}

}  // namespace solar::test
