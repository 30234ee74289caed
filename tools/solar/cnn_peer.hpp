// The DonkeyCar-style CNN peer of `solar bench peers` (issue [8]), in libtorch: DonkeyCar's
// default "linear" model (five convolutions 24-32-64-64-64, 5×5 strides 2 then 3×3, dense 100
// and 50 with dropout 0.2, two linear outputs: steering and throttle), on our 160×120 RGB frames
// (DonkeyCar's own default size), Adam at lr 1e-3 on the mean squared error. No torch type here:
// a build without libtorch (SOLAR_WITH_TORCH off) has no CNN, and says so.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

namespace solar::cli {

// One frame as the CNN reads it: 8-bit RGB rows, width × 3 bytes each, and its two targets.
struct CnnSample {
    const std::uint8_t* rgb = nullptr;
    float steer = 0, throttle = 0;
};

class CnnPeer {
public:
    // False when this build has no libtorch (the bench then reports the CNN as absent).
    static bool available();
    CnnPeer(int width, int height, std::uint64_t seed);
    ~CnnPeer();
    CnnPeer(const CnnPeer&) = delete;
    CnnPeer& operator=(const CnnPeer&) = delete;

    // Offline: `epochs` passes over the samples in shuffled mini-batches.
    void train(std::span<const CnnSample> samples, int epochs, int batch, bool progress);
    // Online: one Adam step on this frame alone (batch 1).
    void step(const CnnSample& s);
    // The steering (-1..1) for a frame.
    [[nodiscard]] float predict(const std::uint8_t* rgb);
    [[nodiscard]] std::size_t parameter_bytes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace solar::cli
