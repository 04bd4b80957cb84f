// Portable, seedable random numbers. Results depend only on the seed, never on the standard library, the thread
// count or the process count: streams are derived from (run seed, stream id) by SplitMix64.
#pragma once

#include <cstdint>
#include <initializer_list>

namespace pdma::pinning {

/// SplitMix64 finaliser (Steele, Lea & Flood 2014).
constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// A seed for stream (seed, ids...): e.g. derive_seed(run_seed, {topology_id}).
constexpr std::uint64_t derive_seed(std::uint64_t seed, std::initializer_list<std::uint64_t> ids) noexcept {
  std::uint64_t h = splitmix64(seed);
  for (std::uint64_t id : ids) h = splitmix64(h ^ splitmix64(id + 0x632BE59BD9B4E019ULL));
  return h;
}

/// xoshiro256** (Blackman & Vigna 2018), seeded through SplitMix64. Satisfies UniformRandomBitGenerator.
class Rng {
 public:
  using result_type = std::uint64_t;
  explicit Rng(std::uint64_t seed) noexcept;
  static constexpr result_type min() noexcept { return 0; }
  static constexpr result_type max() noexcept { return ~result_type{0}; }
  result_type operator()() noexcept;
  /// Uniform integer in [0, n) without modulo bias (Lemire's method); n >= 1.
  std::uint64_t uniform_int(std::uint64_t n) noexcept;
  /// Uniform double in [0, 1) with 53 random bits.
  double uniform01() noexcept;
  /// true with probability p.
  bool bernoulli(double p) noexcept { return uniform01() < p; }

 private:
  std::uint64_t s_[4];
};

}  // namespace pdma::pinning
