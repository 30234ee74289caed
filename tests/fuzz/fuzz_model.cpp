// Fuzz target: model files: core's readers (learn::load_model for float, double and fixed-point
// learners, load_regression, load_familiarity) and the car's pair file around them
// (apps/drive/brain.hpp: split_models, oversized_reason). Small learners (30 inputs, 9 channels)
// keep an input a few kilobytes; the car's own (1.5 MB files) are loaded whole by the unit and
// fault tests. The first byte picks the reader; its low bit stamps each CRC-32 afresh, so
// mutations reach the checks behind the checksum. Property: whatever loads saves, loads again
// and saves to the same bytes. SOLAR_FUZZ_WRITE_SEEDS=DIR writes the seed corpus (trained
// learners' files) to DIR and exits.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "drive/brain.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace solar;
namespace ch = solar::channels;
constexpr int kM = 30, kK = 9, kP = 4;
using Bytes = std::vector<std::byte>;

template <class S>
struct Small {
    learn::QHebb<kM, kK, S> learner;
    learn::ModelScratch<kM, kK, S> scratch;
};
using Regression = learn::LocalRegression<kK, kP, float>;
using Familiarity = learn::Familiarity<float>;

void stamp_crc(std::span<std::byte> part) {
    if (part.size() < 4) return;
    const std::uint32_t crc = learn::crc32(part.first(part.size() - 4));
    std::memcpy(part.data() + part.size() - 4, &crc, 4);
}

template <class S>
Bytes save(const learn::QHebb<kM, kK, S>& l) {
    Bytes b(learn::model_bytes<kM, kK, S>());
    SOLAR_FUZZ_REQUIRE(learn::save_model(l, b) == b.size(), "a learner saves");
    return b;
}
Bytes save(const Regression& r) {
    Bytes b(learn::regression_bytes<kK, kP, float>());
    SOLAR_FUZZ_REQUIRE(learn::save_regression(r, b) == b.size(), "a regression saves");
    return b;
}
Bytes save(const Familiarity& f) {
    Bytes b(learn::familiarity_bytes<float>());
    SOLAR_FUZZ_REQUIRE(learn::save_familiarity(f, b) == b.size(), "a familiarity saves");
    return b;
}

template <class S>
void model_round_trip(std::span<const std::byte> in) {
    static auto* a = new Small<S>();
    static auto* b = new Small<S>();
    if (learn::load_model(a->learner, in, a->scratch) != learn::LoadError::kOk) return;
    const Bytes once = save(a->learner);
    SOLAR_FUZZ_REQUIRE(learn::load_model(b->learner, once, b->scratch) == learn::LoadError::kOk,
                       "what a model saves loads again");
    SOLAR_FUZZ_REQUIRE(save(b->learner) == once, "and saves to the same bytes");
}

learn::LoadError load(Regression& r, std::span<const std::byte> in) {
    return learn::load_regression(r, in);
}
learn::LoadError load(Familiarity& f, std::span<const std::byte> in) {
    return learn::load_familiarity(f, in);
}

// The regressions' and the familiarity's files: load, save, load again, the same bytes.
template <class Part>
void part_round_trip(std::span<const std::byte> in) {
    static auto* a = new Part();
    static auto* b = new Part();
    if (load(*a, in) != learn::LoadError::kOk) return;
    const Bytes once = save(*a);
    SOLAR_FUZZ_REQUIRE(load(*b, once) == learn::LoadError::kOk, "what a part saves loads again");
    SOLAR_FUZZ_REQUIRE(save(*b) == once, "and saves to the same bytes");
}

// Seeds: each reader's file from a trained small learner, and a pair file of them.
std::unique_ptr<Small<float>> trained() {
    auto s = std::make_unique<Small<float>>();
    learn::Params p;
    p.weighting = learn::Weighting::kDivergence;
    p.q = 3.5;
    (void)s->learner.reset(p);
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, 10>> in({0.f, 1.f});
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kK>> out({-1.f, 1.f});
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    for (int n = 0; n < 300; ++n) {
        learn::SparseInput<float, kM, 9> v;
        const float x = u(rng);
        for (int px = 0; px < 3; ++px) v.add(in.encode(x), px * 10);
        s->learner.update(v, learn::output_from<float, kK>(out.encode(x - 0.5f)));
    }
    return s;
}

void write_seed(const std::string& dir, const char* name, std::uint8_t pick, const Bytes& b) {
    const std::string path = dir + "/" + name;
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) std::abort();
    std::fputc(pick, f);
    std::fwrite(b.data(), 1, b.size(), f);
    std::fclose(f);
}

void write_seeds(const std::string& dir) {
    const auto s = trained();
    const Bytes model = save(s->learner);
    Familiarity fam;
    for (int i = 0; i < 200; ++i) fam.add(0.01f * static_cast<float>(i % 100), 0.5f);
    const Bytes reg = save(Regression{}), f = save(fam);
    write_seed(dir, "float-model", 0 << 1, model);
    write_seed(dir, "double-model", 1 << 1, save(Small<double>{}.learner));
    write_seed(dir, "fixed-model", 2 << 1, save(Small<num::q16_16>{}.learner));
    write_seed(dir, "regression", 3 << 1, reg);
    write_seed(dir, "familiarity", 4 << 1, f);
    Bytes pair(drive::kPairHeaderBytes);
    std::memcpy(pair.data(), drive::kPairMagic.data(), 4);
    std::memcpy(pair.data() + 4, &drive::kPairVersion, 2);
    const std::uint32_t sizes[4] = {
        static_cast<std::uint32_t>(model.size()), static_cast<std::uint32_t>(model.size()),
        static_cast<std::uint32_t>(reg.size()), static_cast<std::uint32_t>(f.size())};
    std::memcpy(pair.data() + 8, sizes, sizeof sizes);
    for (const Bytes* part : {&model, &model, &reg, &f})
        pair.insert(pair.end(), part->begin(), part->end());
    write_seed(dir, "pair", 5 << 1, pair);
    std::exit(0);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    if (const char* dir = std::getenv("SOLAR_FUZZ_WRITE_SEEDS")) write_seeds(dir);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    Bytes file(size - 1);
    if (!file.empty()) std::memcpy(file.data(), data + 1, file.size());
    const bool stamp = data[0] & 1;
    switch ((data[0] >> 1) % 6) {
        case 0:
            if (stamp) stamp_crc(file);
            model_round_trip<float>(file);
            break;
        case 1:
            if (stamp) stamp_crc(file);
            model_round_trip<double>(file);
            break;
        case 2:
            if (stamp) stamp_crc(file);
            model_round_trip<num::q16_16>(file);
            break;
        case 3:
            if (stamp) stamp_crc(file);
            part_round_trip<Regression>(file);
            break;
        case 4:
            if (stamp) stamp_crc(file);
            part_round_trip<Familiarity>(file);
            break;
        default: {  // the car's pair file: its parts, each read by its reader
            const drive::PairParts parts = drive::split_models(file);
            (void)drive::oversized_reason(file);
            if (parts.error != learn::LoadError::kOk) break;
            SOLAR_FUZZ_REQUIRE(parts.steer.size() + parts.throttle.size() +
                                       parts.regression.size() + parts.familiarity.size() <=
                                   file.size(),
                               "the parts lie inside the file");
            if (stamp)
                for (auto part : {parts.steer, parts.throttle, parts.regression, parts.familiarity})
                    stamp_crc({file.data() + (part.data() - file.data()), part.size()});
            model_round_trip<float>(parts.steer);
            model_round_trip<float>(parts.throttle);
            part_round_trip<Regression>(parts.regression);
            part_round_trip<Familiarity>(parts.familiarity);
            break;
        }
    }
    return 0;
}
