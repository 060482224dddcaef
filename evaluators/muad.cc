#include "adaptune/evaluators/muad.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>

namespace adaptune {
namespace {

constexpr double kDeg = 180.0 / M_PI;

// Phase of the factor (j omega - root) in radians on a branch that is continuous for
// omega > 0: a left-half-plane root gives a point in the right half plane, atan2 in
// (-pi/2, pi/2); a right-half-plane root gives a point in the left half plane, taken in
// (pi/2, 3pi/2) so that it does not jump when omega passes Im(root).
double FactorPhase(std::complex<double> root, double omega) {
  const double re = -root.real();
  const double im = omega - root.imag();
  double a = std::atan2(im, re);
  if (re < 0.0 && a < 0.0) a += 2.0 * M_PI;
  return a;
}

double PolynomialPhase(const std::vector<std::complex<double>>& roots, double omega) {
  double a = 0.0;
  for (const auto& r : roots) a += FactorPhase(r, omega);
  return a;
}

MuadEnvelope ReadEnvelope(JsonReader r) {
  MuadEnvelope e;
  e.tf.num = TrimLeadingZeros(r.Numbers("num"));
  e.tf.den = TrimLeadingZeros(r.Numbers("den"));
  e.delay_exponent_s = r.Number("delay_exponent_s");
  r.Finish();
  RequireThat(e.tf.den.front() != 0.0, r.PathOf("den"), "must not be all zeros");
  RequireThat(e.tf.num.front() != 0.0, r.PathOf("num"), "must not be all zeros");
  RequireThat(e.tf.num.size() <= e.tf.den.size(), r.path(),
              "improper envelope (numerator degree " + std::to_string(e.tf.num.size() - 1) +
                  " > denominator degree " + std::to_string(e.tf.den.size() - 1) + ")");
  for (const char* key : {"num", "den"}) {
    const auto roots = PolynomialRoots(std::string(key) == "num" ? e.tf.num : e.tf.den);
    for (const auto& z : roots) {
      RequireThat(std::abs(z.real()) > 1e-12 * (1.0 + std::abs(z)), r.PathOf(key),
                  "root " + FormatNumber(z.real()) + " + " + FormatNumber(z.imag()) +
                      "j lies on the imaginary axis (the envelope's phase is undefined there)");
    }
  }
  return e;
}

Json ToJson(const MuadEnvelope& e) {
  return Json{{"num", e.tf.num}, {"den", e.tf.den}, {"delay_exponent_s", e.delay_exponent_s}};
}

}  // namespace

MuadParams ReadMuad(JsonReader r) {
  MuadParams p;
  // An absent envelope keeps its docs/model.md default; a present one must be complete.
  if (r.Has("upper_gain")) p.upper_gain = ReadEnvelope(r.Object("upper_gain"));
  if (r.Has("lower_gain")) p.lower_gain = ReadEnvelope(r.Object("lower_gain"));
  if (r.Has("upper_phase")) p.upper_phase = ReadEnvelope(r.Object("upper_phase"));
  if (r.Has("lower_phase")) p.lower_phase = ReadEnvelope(r.Object("lower_phase"));
  r.Finish();
  return p;
}

Json ToJson(const MuadParams& p) {
  return Json{{"upper_gain", ToJson(p.upper_gain)},
              {"lower_gain", ToJson(p.lower_gain)},
              {"upper_phase", ToJson(p.upper_phase)},
              {"lower_phase", ToJson(p.lower_phase)}};
}

double GainDb(const MuadEnvelope& e, double omega) {
  // |e^(T j omega)| = 1: the exponential does not change the gain.
  return 20.0 * std::log10(std::abs(e.tf.At(omega)));
}

double PhaseDeg(const MuadEnvelope& e, double omega) {
  const std::vector<double> num = TrimLeadingZeros(e.tf.num), den = TrimLeadingZeros(e.tf.den);
  const auto zeros = PolynomialRoots(num), poles = PolynomialRoots(den);
  const double lead = num.front() / den.front() < 0.0 ? M_PI : 0.0;
  // The branch: continuous for omega > 0, with the omega -> 0+ limit in (-180, 180] deg (a
  // right-half-plane zero pair would otherwise start at 360 deg).
  const double dc = (lead + PolynomialPhase(zeros, 0.0) - PolynomialPhase(poles, 0.0)) * kDeg;
  const double turns = std::ceil(dc / 360.0 - 0.5 - 1e-9);
  const double a = lead + PolynomialPhase(zeros, omega) - PolynomialPhase(poles, omega) +
                   e.delay_exponent_s * omega;
  return a * kDeg - 360.0 * turns;
}

MuadBounds EvaluateMuad(const MuadParams& p, const std::vector<double>& omega) {
  MuadBounds b;
  b.omega = omega;
  for (double w : omega) {
    b.upper_gain_db.push_back(GainDb(p.upper_gain, w));
    b.lower_gain_db.push_back(GainDb(p.lower_gain, w));
    b.upper_phase_deg.push_back(PhaseDeg(p.upper_phase, w));
    b.lower_phase_deg.push_back(PhaseDeg(p.lower_phase, w));
  }
  return b;
}

std::vector<MuadExcursion> FindExcursions(const MuadBounds& b, const std::vector<double>& dev_db,
                                          const std::vector<double>& dev_deg,
                                          const std::vector<double>& coherence) {
  const size_t n = b.omega.size();
  if (dev_db.size() != n || dev_deg.size() != n || (!coherence.empty() && coherence.size() != n))
    throw std::invalid_argument("FindExcursions: grid, deviation and coherence sizes differ");
  struct Check {
    const char* name;
    const std::vector<double>* value;
    const std::vector<double>* bound;
    double sign;  // +1: value must stay <= bound; -1: value must stay >= bound
  };
  const Check checks[] = {{"upper_gain", &dev_db, &b.upper_gain_db, 1.0},
                          {"lower_gain", &dev_db, &b.lower_gain_db, -1.0},
                          {"upper_phase", &dev_deg, &b.upper_phase_deg, 1.0},
                          {"lower_phase", &dev_deg, &b.lower_phase_deg, -1.0}};
  std::vector<MuadExcursion> out;
  for (const Check& c : checks) {
    bool open = false;
    MuadExcursion e;
    for (size_t i = 0; i <= n; ++i) {
      const bool valid = i < n && std::isfinite((*c.value)[i]);
      const double excess = valid ? c.sign * ((*c.value)[i] - (*c.bound)[i]) : 0.0;
      if (valid && excess > 0.0) {
        if (!open) {
          e = MuadExcursion{};
          e.bound = c.name;
          e.omega_from = b.omega[i];
          open = true;
        }
        e.omega_to = b.omega[i];
        ++e.points;
        if (excess > e.worst_excess) {
          e.worst_excess = excess;
          e.worst_omega = b.omega[i];
        }
        if (!coherence.empty()) e.min_coherence = std::min(e.min_coherence, coherence[i]);
      } else if (open) {
        out.push_back(e);
        open = false;
      }
    }
  }
  return out;
}

Json ToJson(const MuadExcursion& e) {
  return Json{{"bound", e.bound},
              {"omega_from_rad_s", e.omega_from},
              {"omega_to_rad_s", e.omega_to},
              {"points", e.points},
              {"worst_omega_rad_s", e.worst_omega},
              {"worst_excess", e.worst_excess},
              {"min_coherence", e.min_coherence}};
}

}  // namespace adaptune
