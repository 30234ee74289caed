// Model files: bit-exact round trip; each kind of damage refused with its own error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <solar/learn/learn.hpp>
#include <vector>

namespace solar::learn::test {
namespace {

namespace ch = solar::channels;
constexpr int kM = 30, kK = 9;
using Learner = QHebb<kM, kK, float>;

std::unique_ptr<Learner> trained(int divergence_power = 1) {
    auto l = std::make_unique<Learner>();
    Params p;
    p.weighting = Weighting::kDivergence;
    p.divergence_power = divergence_power;
    p.q = 3.5;
    l->reset(p);
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, 10>> in({0.f, 1.f});
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kK>> out({-1.f, 1.f});
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    for (int n = 0; n < 2000; ++n) {
        SparseInput<float, kM, 9> v;
        const float x = u(rng);
        for (int px = 0; px < 3; ++px) v.add(in.encode(x), px * 10);
        l->update(v, output_from<float, kK>(out.encode(x - 0.5f)));
    }
    return l;
}

std::vector<std::byte> bytes_of(const Learner& l) {
    std::vector<std::byte> b(model_bytes<kM, kK, float>());
    EXPECT_EQ(save_model(l, b), b.size());
    return b;
}

TEST(ModelIo, RoundTripIsBitExact) {
    const auto a = trained();
    const auto file = bytes_of(*a);
    auto b = std::make_unique<Learner>();
    auto scratch = std::make_unique<ModelScratch<kM, kK, float>>();
    ASSERT_EQ(load_model(*b, file, *scratch), LoadError::kOk);
    EXPECT_EQ(bytes_of(*b), file);
    EXPECT_EQ(b->samples(), a->samples());
    // Weights are derived from D (the loaded marginal is recomputed exactly, the original's was
    // kept by increments since its last renormalisation): equal to float rounding.
    for (int j = 0; j < kM; ++j)
        EXPECT_NEAR(a->column_weight(j), b->column_weight(j), 1e-5f * (1 + a->column_weight(j)));
    const ModelInfo info = inspect_model(file);
    EXPECT_EQ(info.status, LoadError::kOk);
    EXPECT_EQ(info.inputs, static_cast<std::uint32_t>(kM));
    EXPECT_EQ(info.outputs, static_cast<std::uint32_t>(kK));
    EXPECT_EQ(info.scalar_bytes, 4);
    EXPECT_EQ(info.params.q, 3.5);
    EXPECT_EQ(info.params.weighting, Weighting::kDivergence);
}

// Changes bytes of a model file and gives it a valid checksum again: what a buggy writer, not a
// damaged card, would produce.
template <class T>
std::vector<std::byte> patched(std::vector<std::byte> file, std::size_t at, T value) {
    std::memcpy(file.data() + at, &value, sizeof(T));
    const std::uint32_t crc = crc32(std::span<const std::byte>(file.data(), file.size() - 4));
    std::memcpy(file.data() + file.size() - 4, &crc, 4);
    return file;
}

TEST(ModelIo, TheDivergencePowerIsKeptAndAVersion2FileMeansPower1) {
    const auto cubed = trained(3);
    const auto file = bytes_of(*cubed);
    auto b = std::make_unique<Learner>();
    auto scratch = std::make_unique<ModelScratch<kM, kK, float>>();
    ASSERT_EQ(load_model(*b, file, *scratch), LoadError::kOk);
    EXPECT_EQ(b->params().divergence_power, 3);
    EXPECT_EQ(bytes_of(*b), file);
    for (int j = 0; j < kM; ++j)  // weighs its inputs as the learner that wrote it
        EXPECT_NEAR(cubed->column_weight(j), b->column_weight(j),
                    1e-4f * (1 + cubed->column_weight(j)));
    EXPECT_EQ(inspect_model(file).params.divergence_power, 3);

    // A version 2 file (before the power was stored: 0 at byte 106) was written by a learner
    // that weighted by the divergence itself.
    auto v2 = patched(patched(bytes_of(*trained()), 4, std::uint16_t{2}), 106, std::uint8_t{0});
    ASSERT_EQ(load_model(*b, v2, *scratch), LoadError::kOk);
    EXPECT_EQ(b->params().divergence_power, 1);
    const ModelInfo info = inspect_model(v2);
    EXPECT_EQ(info.status, LoadError::kOk);
    EXPECT_EQ(info.params.divergence_power, 1);

    // Version 3 (before the scalar format byte, 0 there: floating point) reads as it was.
    const auto v3 = patched(bytes_of(*trained()), 4, std::uint16_t{3});
    ASSERT_EQ(load_model(*b, v3, *scratch), LoadError::kOk);
    EXPECT_EQ(inspect_model(v3).scalar, ScalarFormat::kFloat32);
}

TEST(ModelIo, EachDamageIsRefusedWithItsOwnErrorAndTheLearnerIsUnchanged) {
    const auto good = bytes_of(*trained());
    auto target = trained();
    const auto before = bytes_of(*target);
    auto scratch = std::make_unique<ModelScratch<kM, kK, float>>();

    auto truncated = good;
    truncated.resize(good.size() - 100);
    EXPECT_EQ(load_model(*target, truncated, *scratch), LoadError::kTruncated);

    auto flipped = good;
    flipped[kModelHeaderBytes + 37] ^= std::byte{0x10};
    EXPECT_EQ(load_model(*target, flipped, *scratch), LoadError::kBadChecksum);

    auto magic = good;
    magic[0] = std::byte{'X'};
    EXPECT_EQ(load_model(*target, magic, *scratch), LoadError::kBadMagic);

    for (const int v : {1, 5}) {  // version 1 stored stale input weights; 5 is from the future
        auto version = good;
        version[4] = static_cast<std::byte>(v);
        EXPECT_EQ(load_model(*target, version, *scratch), LoadError::kBadVersion);
    }

    auto other = std::make_unique<QHebb<kM + 1, kK, float>>();
    std::vector<std::byte> other_file(model_bytes<kM + 1, kK, float>());
    save_model(*other, other_file);
    EXPECT_EQ(load_model(*target, other_file, *scratch), LoadError::kSizeMismatch);
    auto as_double = std::make_unique<QHebb<kM, kK, double>>();
    std::vector<std::byte> double_file(model_bytes<kM, kK, double>());
    save_model(*as_double, double_file);
    EXPECT_EQ(load_model(*target, double_file, *scratch), LoadError::kScalarMismatch);
    EXPECT_EQ(inspect_model(double_file).scalar, ScalarFormat::kFloat64);

    EXPECT_EQ(bytes_of(*target), before);  // untouched by every refusal
    EXPECT_EQ(load_model(*target, std::span<const std::byte>{}, *scratch), LoadError::kTruncated);
}

TEST(ModelIo, NumbersThatCannotBeAModelAreRefused) {
    const auto good = bytes_of(*trained());
    auto target = trained();
    const auto before = bytes_of(*target);
    auto scratch = std::make_unique<ModelScratch<kM, kK, float>>();
    const double inf = std::numeric_limits<double>::infinity();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    struct Case {
        const char* what;
        std::vector<std::byte> file;
        LoadError expected;
    };
    constexpr LoadError kParams = LoadError::kBadParams, kValues = LoadError::kBadValues;
    const Case cases[] = {
        {"scale inf", patched(good, 120, inf), kValues},
        {"scale 0", patched(good, 120, 0.0), kValues},
        {"scale above 1", patched(good, 120, 2.0), kValues},
        {"q out of range", patched(good, 16, 100.0), kParams},
        {"gamma NaN", patched(good, 24, std::nan("")), kParams},
        {"renormalise_below overflows float", patched(good, 64, 1e-40), kParams},
        {"weighting 7", patched(good, 104, std::uint8_t{7}), kParams},
        {"divergence power 0", patched(good, 106, std::uint8_t{0}), kParams},
        {"divergence power 9", patched(good, 106, std::uint8_t{9}), kParams},
        {"D NaN", patched(good, kModelHeaderBytes + 4 * 17, nan), kValues},
        {"D inf", patched(good, kModelHeaderBytes, std::numeric_limits<float>::infinity()),
         kValues},
        {"D negative", patched(good, kModelHeaderBytes + 4 * 3, -1.f), kValues},
    };
    for (const Case& c : cases) {
        EXPECT_EQ(load_model(*target, c.file, *scratch), c.expected) << c.what;
        EXPECT_EQ(inspect_model(c.file).status, c.expected) << c.what;
    }
    EXPECT_EQ(bytes_of(*target), before);  // untouched by every refusal
    EXPECT_EQ(load_model(*target, good, *scratch), LoadError::kOk);
}

}  // namespace
}  // namespace solar::learn::test
