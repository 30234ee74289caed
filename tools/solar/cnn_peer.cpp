// DonkeyCar's default linear model in libtorch, trained offline (epochs of mini-batches) or
// online (one step per frame). Single-threaded, as the learner it is compared with.
#include "cnn_peer.hpp"

#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <iostream>
#include <numeric>
#include <random>
#include <vector>

namespace solar::cli {

namespace nn = torch::nn;

struct CnnPeer::Impl {
    int width, height;
    nn::Sequential net;
    std::unique_ptr<torch::optim::Adam> adam;
    std::mt19937_64 rng;

    Impl(int w, int h, std::uint64_t seed) : width(w), height(h), rng(seed) {
        torch::manual_seed(seed);
        auto conv = [](int in, int out, int k, int stride) {
            return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride));
        };
        net = nn::Sequential(conv(3, 24, 5, 2), nn::ReLU(), nn::Dropout(0.2),   //
                             conv(24, 32, 5, 2), nn::ReLU(), nn::Dropout(0.2),  //
                             conv(32, 64, 5, 2), nn::ReLU(), nn::Dropout(0.2),  //
                             conv(64, 64, 3, 1), nn::ReLU(), nn::Dropout(0.2),  //
                             conv(64, 64, 3, 1), nn::ReLU(), nn::Dropout(0.2), nn::Flatten());
        const auto flat = net->forward(torch::zeros({1, 3, h, w})).size(1);
        net->push_back(nn::Linear(flat, 100));
        net->push_back(nn::ReLU());
        net->push_back(nn::Dropout(0.2));
        net->push_back(nn::Linear(100, 50));
        net->push_back(nn::ReLU());
        net->push_back(nn::Dropout(0.2));
        net->push_back(nn::Linear(50, 2));  // steering, throttle
        adam = std::make_unique<torch::optim::Adam>(net->parameters(),
                                                    torch::optim::AdamOptions(1e-3));
    }
    // A batch of frames as N × 3 × H × W floats in 0..1.
    [[nodiscard]] torch::Tensor images(const std::vector<const std::uint8_t*>& rgb) const {
        auto t = torch::empty({static_cast<long>(rgb.size()), height, width, 3}, torch::kUInt8);
        const auto bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3;
        for (std::size_t i = 0; i < rgb.size(); ++i)
            std::memcpy(t[static_cast<long>(i)].data_ptr(), rgb[i], bytes);
        return t.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.f);
    }
    void fit(const std::vector<const CnnSample*>& batch) {
        std::vector<const std::uint8_t*> rgb;
        std::vector<float> y;
        for (const CnnSample* s : batch)
            rgb.push_back(s->rgb), y.push_back(s->steer), y.push_back(s->throttle);
        const auto target =
            torch::from_blob(y.data(), {static_cast<long>(batch.size()), 2}, torch::kFloat32);
        net->train();
        adam->zero_grad();
        // Keras' loss for two outputs: the sum of their mean squared errors.
        const auto loss = 2 * torch::mse_loss(net->forward(images(rgb)), target);
        loss.backward();
        adam->step();
    }
};

bool CnnPeer::available() {
    return true;
}
CnnPeer::CnnPeer(int width, int height, std::uint64_t seed)
    : impl_(std::make_unique<Impl>(width, height, seed)) {
    torch::set_num_threads(1);
}
CnnPeer::~CnnPeer() = default;

void CnnPeer::train(std::span<const CnnSample> samples, int epochs, int batch, bool progress) {
    std::vector<std::size_t> order(samples.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    const std::size_t steps_per_epoch =
        (samples.size() + static_cast<std::size_t>(batch) - 1) / static_cast<std::size_t>(batch);
    for (int e = 0; e < epochs; ++e) {
        std::shuffle(order.begin(), order.end(), impl_->rng);
        for (std::size_t b = 0; b < steps_per_epoch; ++b) {
            std::vector<const CnnSample*> mb;
            for (std::size_t i = b * static_cast<std::size_t>(batch);
                 i < std::min(samples.size(), (b + 1) * static_cast<std::size_t>(batch)); ++i)
                mb.push_back(&samples[order[i]]);
            impl_->fit(mb);
            if (progress && (b % 8 == 0 || b + 1 == steps_per_epoch)) {
                const auto done =
                    static_cast<double>(static_cast<std::size_t>(e) * steps_per_epoch + b + 1) /
                    static_cast<double>(static_cast<std::size_t>(epochs) * steps_per_epoch);
                std::cerr << fmt::format("\r  {:<28} [{:<30}] {:3.0f} %", "cnn offline",
                                         std::string(static_cast<std::size_t>(done * 30), '#'),
                                         100 * done)
                          << std::flush;
            }
        }
    }
    if (progress) std::cerr << "\n";
}

void CnnPeer::step(const CnnSample& s) {
    impl_->fit({&s});
}

float CnnPeer::predict(const std::uint8_t* rgb) {
    torch::NoGradGuard no_grad;
    impl_->net->eval();
    const auto out = impl_->net->forward(impl_->images({rgb}));
    return std::clamp(out[0][0].item<float>(), -1.f, 1.f);
}

std::size_t CnnPeer::parameter_bytes() const {
    std::size_t n = 0;
    for (const auto& p : impl_->net->parameters()) n += static_cast<std::size_t>(p.numel());
    return n * sizeof(float);
}

}  // namespace solar::cli
