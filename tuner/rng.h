#pragma once
#include <cstdint>
#include <random>
#include <string>

namespace adaptune::tuner {

/// The tuner's one source of randomness: std::mt19937_64, whose output sequence the C++
/// standard fixes, with distributions written here rather than taken from <random>, whose
/// algorithms differ between standard libraries. So a seed gives the same draws everywhere.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  /// Uniform on [0, 1): the top 53 bits of one 64-bit draw.
  double Uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform on [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  /// Uniform integer in [0, n), n >= 1, without modulo bias (rejection).
  std::uint64_t Below(std::uint64_t n);
  /// True with probability p.
  bool Bernoulli(double p) { return Uniform01() < p; }

  /// The engine's state as the standard's text form (operator<<), and back.
  std::string State() const;
  /// @throws std::invalid_argument if `text` is not an mt19937_64 state.
  void SetState(const std::string& text);

  bool operator==(const Rng& o) const { return engine_ == o.engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace adaptune::tuner
