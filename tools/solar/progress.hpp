// A progress bar on stderr for the CLI's long commands: `label [#####     ]  42 %`.
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <cstddef>
#include <iostream>
#include <string>
#include <utility>

namespace solar::cli {

class Progress {
public:
    Progress(std::string label, std::size_t total, bool on)
        : label_(std::move(label)), total_(std::max<std::size_t>(total, 1)), on_(on) {}
    ~Progress() {
        if (on_ && shown_ >= 0) std::cerr << "\n";
    }
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;
    void tick(std::size_t done) {
        const int pct = static_cast<int>(100 * std::min(done, total_) / total_);
        if (!on_ || pct == shown_) return;
        shown_ = pct;
        std::cerr << fmt::format("\r  {:<28} [{:<30}] {:3d} %", label_,
                                 std::string(static_cast<std::size_t>(pct * 30 / 100), '#'), pct)
                  << std::flush;
    }

private:
    std::string label_;
    std::size_t total_;
    bool on_;
    int shown_ = -1;
};

}  // namespace solar::cli
