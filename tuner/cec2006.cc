#include "adaptune/tuner/cec2006.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace adaptune::tuner {

FitnessValue Cec2006::Fitness(const Genes& x) const {
  if (x.size() != 2) throw std::invalid_argument(Name() + ": expected 2 genes");
  const double x1 = x[0], x2 = x[1];
  double f = 0.0, g1 = 0.0, g2 = 0.0;
  switch (id_) {
    case Cec2006Id::kG06:
      f = std::pow(x1 - 10.0, 3) + std::pow(x2 - 20.0, 3);
      g1 = -std::pow(x1 - 5.0, 2) - std::pow(x2 - 5.0, 2) + 100.0;
      g2 = std::pow(x1 - 6.0, 2) + std::pow(x2 - 5.0, 2) - 82.81;
      break;
    case Cec2006Id::kG08: {
      const double pi2 = 2.0 * std::numbers::pi;
      f = -std::pow(std::sin(pi2 * x1), 3) * std::sin(pi2 * x2) / (std::pow(x1, 3) * (x1 + x2));
      g1 = x1 * x1 - x2 + 1.0;
      g2 = 1.0 - x1 + std::pow(x2 - 4.0, 2);
      break;
    }
    case Cec2006Id::kG24:
      f = -x1 - x2;
      g1 = -2.0 * std::pow(x1, 4) + 8.0 * std::pow(x1, 3) - 8.0 * x1 * x1 + x2 - 2.0;
      g2 = -4.0 * std::pow(x1, 4) + 32.0 * std::pow(x1, 3) - 88.0 * x1 * x1 + 96.0 * x1 + x2 - 36.0;
      break;
  }
  FitnessValue v;
  v.J = f;
  v.violation = std::max(0.0, g1) + std::max(0.0, g2);
  return v;
}

Bounds Cec2006::Bounds() const {
  switch (id_) {
    case Cec2006Id::kG06:
      return {{13.0, 0.0}, {100.0, 100.0}};
    case Cec2006Id::kG08:
      return {{0.0, 0.0}, {10.0, 10.0}};
    case Cec2006Id::kG24:
      return {{0.0, 0.0}, {3.0, 4.0}};
  }
  return {};
}

std::string Cec2006::Name() const {
  switch (id_) {
    case Cec2006Id::kG06:
      return "CEC2006 g06";
    case Cec2006Id::kG08:
      return "CEC2006 g08";
    case Cec2006Id::kG24:
      return "CEC2006 g24";
  }
  return "?";
}

double Cec2006::optimum() const {
  switch (id_) {
    case Cec2006Id::kG06:
      return -6961.81387558015;
    case Cec2006Id::kG08:
      return -0.0958250414180359;
    case Cec2006Id::kG24:
      return -5.50801327159536;
  }
  return 0.0;
}

Genes Cec2006::optimum_point() const {
  switch (id_) {
    case Cec2006Id::kG06:
      return {14.09500000000000064, 0.8429607892154795668};
    case Cec2006Id::kG08:
      return {1.22797135260752599, 4.24537336612274885};
    case Cec2006Id::kG24:
      return {2.32952019747762, 3.17849307411774};
  }
  return {};
}

}  // namespace adaptune::tuner
