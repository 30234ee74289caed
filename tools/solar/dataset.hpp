// The steering dataset of `solar bench peers` (issue [8]): the simulated person driving host_sim
// scenarios, recorded as drive logs whose segment records mark the multimodal frames (a fork
// within 6 m ahead, an obstacle within 3 m) with every steering value that is right there.
// Train and test logs come from different world seeds, so from different laps.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace solar::cli {

struct DatasetOptions {
    std::string out;                             // folder for the logs and dataset.json
    std::vector<std::string> scenarios;          // bundled names or JSON paths
    double train_s = 45, test_s = 100;           // the person drives this long per log
    unsigned long long test_seed_offset = 1000;  // test world seed = the scenario's + this
    bool progress = true;
};

struct DatasetLog {
    std::string scenario, role;  // role: "train" or "test"
    std::string stem;            // the log's path without .slog / .sidx
    unsigned long long seed = 0;
    std::size_t frames = 0, multimodal = 0;
    // Of the multimodal frames: where the person's own stick was within 0.1 of a right value
    // (reaction delay and steering noise keep it below 1; a check on the labels).
    std::size_t person_valid = 0;
};

// The scenarios of the full dataset: the shipped four and a track of its own, never used to
// tune the learner (boards/host_sim/scenarios/peers/holdout.json).
[[nodiscard]] std::vector<std::string> default_dataset_scenarios();

// Drives and records every scenario twice (train, test); writes out/dataset.json. Empty, with
// `error` set, when a scenario cannot be loaded or a log cannot be written.
std::vector<DatasetLog> make_dataset(const DatasetOptions& o, std::string& error);

}  // namespace solar::cli
