#pragma once
// Private: small helpers the assembly search and the handover search share.
#include <chrono>
#include <cstdint>

namespace dualasm::search_util {

/// SplitMix64: a well-mixed 64-bit hash, for per-key seeds independent of evaluation order.
inline std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// f(), with its wall time (s) added to `acc`.
template <class F>
auto timed(double& acc, F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = f();
  acc += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace dualasm::search_util
