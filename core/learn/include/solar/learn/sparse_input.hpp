// A feature vector as it reaches the learner: (index, value) pairs of the active channels only.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "solar/channels/code.hpp"
#include "solar/numeric/math.hpp"

namespace solar::learn {

// Up to Capacity active entries of an M-long channel vector. Bad entries (NaN, infinity,
// negative values, indices outside [0, M), a NaN-coded value) mark the whole vector invalid:
// the learner refuses it, so nothing bad reaches the linkage matrix.
template <num::Real S, int M, int Capacity>
struct SparseInput {
    static constexpr int kInputs = M;
    static constexpr int kCapacity = Capacity;

    std::array<std::int32_t, static_cast<std::size_t>(Capacity)> index{};
    std::array<S, static_cast<std::size_t>(Capacity)> value{};
    int count = 0;
    bool valid = true;

    void clear() noexcept {
        count = 0;
        valid = true;
    }
    void push(int i, S v) noexcept {
        if (count >= Capacity || i < 0 || i >= M || !num::is_finite(v) || v < S{0}) {
            valid = false;
            return;
        }
        if (v == S{0}) return;
        index[static_cast<std::size_t>(count)] = static_cast<std::int32_t>(i);
        value[static_cast<std::size_t>(count)] = v;
        ++count;
    }
    // Appends a 1-D or joint channel code whose channels start at `offset` in the vector. With a
    // `tail_floor` (>= 0), a code's far tail is left out: values at or below it are dropped, those
    // below twice it taper linearly to 0 there (2 (w - floor)), so the entries still change
    // continuously with the coded value; values from twice the floor up are kept as they are.
    // Bad values (NaN, infinite, negative) still reach push and make the vector invalid.
    template <class Code>
    void add(const Code& code, int offset, S tail_floor = S{0}) noexcept {
        if (code.status == channels::Input::kNotFinite ||
            code.status == channels::Input::kBadLayout) {
            valid = false;
            return;
        }
        for (int k = 0; k < Code::kActive; ++k) {
            const S w = code.weight[static_cast<std::size_t>(k)];
            const int i = offset + code.index(k);
            if (w >= tail_floor + tail_floor)  // the code's body (and +inf, refused by push)
                push(i, w);
            else if (w > tail_floor)
                push(i, (w - tail_floor) + (w - tail_floor));
            else if (!(w >= S{0}))  // NaN, -inf, negative: refused
                push(i, w);
        }
    }
};

// The output side: a few active output channels with their activations.
template <num::Real S, int K, int Capacity = 9>
using SparseOutput = SparseInput<S, K, Capacity>;

template <num::Real S, int K, int Capacity = 9, class Code>
[[nodiscard]] SparseOutput<S, K, Capacity> output_from(const Code& code) noexcept {
    SparseOutput<S, K, Capacity> out;
    out.add(code, 0);
    return out;
}

}  // namespace solar::learn
