#include "adaptune/tuner/rng.h"

#include <sstream>
#include <stdexcept>

namespace adaptune::tuner {

std::uint64_t Rng::Below(std::uint64_t n) {
  if (n <= 1) return 0;
  // Accept draws below the largest multiple of n that fits, so every residue is equally likely.
  const std::uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  std::uint64_t x;
  do {
    x = engine_();
  } while (x >= limit);
  return x % n;
}

std::string Rng::State() const {
  std::ostringstream os;
  os << engine_;
  return os.str();
}

void Rng::SetState(const std::string& text) {
  std::istringstream is(text);
  std::mt19937_64 e;
  is >> e;
  if (is.fail()) throw std::invalid_argument("not an mt19937_64 state");
  engine_ = e;
}

}  // namespace adaptune::tuner
