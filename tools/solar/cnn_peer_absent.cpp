// CnnPeer in a build without libtorch (SOLAR_WITH_TORCH off: the sanitized build): available()
// says there is no CNN, and `solar bench peers` reports it absent without constructing one.
#include <cstdlib>

#include "cnn_peer.hpp"

namespace solar::cli {

struct CnnPeer::Impl {};

bool CnnPeer::available() {
    return false;
}
CnnPeer::CnnPeer(int, int, std::uint64_t) {
    std::abort();
}  // never: available() is false
CnnPeer::~CnnPeer() = default;
void CnnPeer::train(std::span<const CnnSample>, int, int, bool) {}
void CnnPeer::step(const CnnSample&) {}
float CnnPeer::predict(const std::uint8_t*) {
    return 0;
}
std::size_t CnnPeer::parameter_bytes() const {
    return 0;
}

}  // namespace solar::cli
