// The tracking benchmark's sequences: objects from real photographs moving over real photographs
// along known paths, one sequence per hard case of VOT, generated from the photographs Debian
// packages ship (boards/host_sim/photos), never committed. Also reads a sequence back.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace solar::cli {

struct SequenceInfo {
    std::string name;
    std::string what;  // the hard case, in words
    int frames = 0;
};

// The sequences `make_sequences` writes, in order.
[[nodiscard]] std::vector<SequenceInfo> track_sequence_list(int frames);

// Writes every sequence into `out/NAME/`: `00000.png` ... (320 x 240 colour), `groundtruth.txt`
// (one `x,y,w,h` line per frame, the target's box, VOT's format), and `out/sequences.json`
// (names, what each is, frames, the photographs used with their packages' versions). Frames
// per sequence `frames` (>= 10); `seed` drives the noise and the shaking. Returns the sequences
// written, or empty with `error` set (a photograph missing: build the `photos` target).
std::vector<SequenceInfo> make_sequences(const std::filesystem::path& photos,
                                         const std::filesystem::path& out, int frames,
                                         unsigned seed, bool progress, std::string& error);

struct Sequence {
    std::string name;
    std::vector<cv::Mat> frames;  // BGR, 8 bits
    std::vector<cv::Rect2f> truth;
};

// Reads a folder of frames (every .png/.jpg in name order) and, where there is one, its
// `groundtruth.txt`. False with `error` set when there are no frames, a frame does not load,
// or the ground truth has another number of lines or a malformed one.
bool read_sequence(const std::filesystem::path& dir, Sequence& s, bool need_truth,
                   std::string& error);

}  // namespace solar::cli
