// The machine a figure was measured on, for the reports of the CLI's benchmarks.
#pragma once

#include <fstream>
#include <string>
#include <thread>

namespace solar::cli {

// The CPU's model name from /proc/cpuinfo ("unknown CPU" where there is none).
inline std::string cpu_name() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown CPU";
}
inline unsigned cpu_count() {
    return std::thread::hardware_concurrency();
}

}  // namespace solar::cli
