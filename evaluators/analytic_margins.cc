#include "adaptune/evaluators/analytic_margins.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "adaptune/evaluators/lti_balance.h"
#include "adaptune/src/input_channel.h"

namespace adaptune {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Wraps an angle (rad) to (-pi, pi].
double WrapPi(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

// Wraps degrees to (-180, 180].
double Wrap180(double d) {
  d = std::remainder(d, 360.0);
  return d <= -180.0 ? d + 360.0 : d;
}

// The loop gain in a form that is cheap to evaluate many times: A balanced, then reduced to
// upper Hessenberg form once (A = Q H Q'), so each frequency costs one complex Hessenberg
// solve. Without the balancing the Householder reduction of the companion-form channel
// (entries from 1e-3 to 1e6) loses about 1e-7 in the phase near the crossovers.
class LoopEvaluator {
 public:
  explicit LoopEvaluator(const StateSpace& unbalanced)
      : n_(unbalanced.states()), d_(unbalanced.D(0, 0)) {
    if (n_ == 0) return;
    const StateSpace ss = Balance(unbalanced);
    Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(ss.A);
    const Eigen::MatrixXd Q = hd.matrixQ();
    H_ = hd.matrixH();
    qb_ = Q.transpose() * ss.B.col(0);
    cq_ = (ss.C.row(0) * Q).transpose();
  }
  std::complex<double> At(double omega) const {
    if (n_ == 0) return d_;
    // Solve (j omega I - H) z = Q'B by Gaussian elimination with partial pivoting restricted
    // to the sub-diagonal (the Hessenberg structure keeps it O(n^2)).
    Eigen::MatrixXcd M = -H_.cast<std::complex<double>>();
    M.diagonal().array() += std::complex<double>(0.0, omega);
    Eigen::VectorXcd z = qb_.cast<std::complex<double>>();
    for (int k = 0; k + 1 < n_; ++k) {
      if (std::abs(M(k + 1, k)) > std::abs(M(k, k))) {
        M.row(k).swap(M.row(k + 1));
        std::swap(z[k], z[k + 1]);
      }
      if (M(k + 1, k) != 0.0) {
        const std::complex<double> f = M(k + 1, k) / M(k, k);
        M.row(k + 1).tail(n_ - k) -= f * M.row(k).tail(n_ - k);
        z[k + 1] -= f * z[k];
      }
    }
    for (int k = n_ - 1; k >= 0; --k) {
      std::complex<double> s = z[k];
      for (int j = k + 1; j < n_; ++j) s -= M(k, j) * z[j];
      z[k] = s / M(k, k);
    }
    return cq_.cast<std::complex<double>>().dot(z) + d_;  // dot conjugates the first argument
  }

 private:
  int n_;
  double d_;
  Eigen::MatrixXd H_;
  Eigen::VectorXd qb_, cq_;
};

// A log-spaced grid with `per_decade` points per decade (exp/log form: its points are the
// margin search's brackets, so they stay as they are).
std::vector<double> LogGridPerDecade(double omega_min, double omega_max, int per_decade) {
  const double decades = std::log10(omega_max / omega_min);
  const int n = std::max(2, static_cast<int>(std::ceil(decades * per_decade)) + 1);
  std::vector<double> w(n);
  const double lmin = std::log(omega_min), lmax = std::log(omega_max);
  for (int i = 0; i < n; ++i) w[i] = std::exp(lmin + (lmax - lmin) * i / (n - 1));
  w.back() = omega_max;
  return w;
}

// Bisection on u = ln(omega) for a sign change of f over [ulo, uhi] (f(ulo) f(uhi) <= 0).
template <class F>
double BisectLog(F f, double ulo, double uhi, double flo, double tol) {
  for (int it = 0; it < 200 && uhi - ulo > tol; ++it) {
    const double um = 0.5 * (ulo + uhi);
    const double fm = f(um);
    if (fm == 0.0) return um;
    if ((fm < 0.0) == (flo < 0.0)) {
      ulo = um;
      flo = fm;
    } else {
      uhi = um;
    }
  }
  return 0.5 * (ulo + uhi);
}

std::string Fmt(double v, int prec) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

}  // namespace

void MarginOptions::Validate() const {
  if (!(omega_min > 0.0)) throw std::invalid_argument("omega_min must be > 0");
  if (!(omega_max > omega_min)) throw std::invalid_argument("omega_max must be > omega_min");
  if (points_per_decade < 10) throw std::invalid_argument("points_per_decade must be >= 10");
  if (!(log_tolerance > 0.0)) throw std::invalid_argument("log_tolerance must be > 0");
}

LoopMargins ComputeMargins(const StateSpace& loop, const MarginOptions& opt) {
  opt.Validate();
  if (loop.B.cols() != 1 || loop.C.rows() != 1)
    throw std::invalid_argument("ComputeMargins needs a SISO loop gain");
  LoopMargins m;
  const int n = loop.states();

  // Closed loop u = -L u: x' = (A - B (1 + D)^-1 C) x.
  const double one_plus_d = 1.0 + loop.D(0, 0);
  if (one_plus_d == 0.0) throw std::invalid_argument("ill-posed loop: 1 + D = 0");
  if (n > 0) {
    const Eigen::MatrixXd Acl = loop.A - loop.B * loop.C / one_plus_d;
    const Eigen::VectorXcd ev = Acl.eigenvalues();
    m.closed_loop_stable = true;
    for (int i = 0; i < n; ++i) {
      m.closed_loop_poles.push_back(ev[i]);
      if (!(ev[i].real() < 0.0)) m.closed_loop_stable = false;
    }
  } else {
    m.closed_loop_stable = true;
  }

  const LoopEvaluator L(loop);
  const std::vector<double> w =
      LogGridPerDecade(opt.omega_min, opt.omega_max, opt.points_per_decade);
  m.grid_points = static_cast<int>(w.size());
  std::vector<std::complex<double>> h(w.size());
  std::vector<double> logmag(w.size()), phase(w.size());  // phase unwrapped along the grid
  for (size_t i = 0; i < w.size(); ++i) {
    h[i] = L.At(w[i]);
    logmag[i] = std::log(std::abs(h[i]));
    phase[i] = i == 0 ? std::arg(h[i]) : phase[i - 1] + WrapPi(std::arg(h[i] / h[i - 1]));
  }
  if (logmag.back() >= 0.0)
    m.warnings.push_back("|L| >= 1 at omega_max = " + Fmt(opt.omega_max, 6) +
                         " rad/s: gain crossovers above the grid are missed");

  auto logmag_at = [&](double u) { return std::log(std::abs(L.At(std::exp(u)))); };

  for (size_t i = 0; i + 1 < w.size(); ++i) {
    const double ulo = std::log(w[i]), uhi = std::log(w[i + 1]);
    // Gain crossover: log|L| changes sign (a zero at the left end counts once).
    const bool gain_cross = (logmag[i] > 0.0 && logmag[i + 1] <= 0.0) ||
                            (logmag[i] < 0.0 && logmag[i + 1] >= 0.0) ||
                            (i == 0 && logmag[0] == 0.0);
    if (gain_cross) {
      const double u = logmag[i + 1] == 0.0 ? uhi
                       : logmag[i] == 0.0
                           ? ulo
                           : BisectLog(logmag_at, ulo, uhi, logmag[i], opt.log_tolerance);
      GainCrossover c;
      c.omega = std::exp(u);
      c.phase_deg = std::arg(L.At(c.omega)) * 180.0 / kPi;
      c.phase_margin_deg = Wrap180(180.0 + c.phase_deg);
      const double lag_deg =
          c.phase_margin_deg < 0.0 ? c.phase_margin_deg + 360.0 : c.phase_margin_deg;
      c.delay_margin_s = lag_deg * kPi / 180.0 / c.omega;
      m.gain_crossovers.push_back(c);
    }
    // Phase crossover: the unwrapped phase passes -180 + 360 k.
    const double klo = std::floor((phase[i] + kPi) / (2.0 * kPi));
    const double khi = std::floor((phase[i + 1] + kPi) / (2.0 * kPi));
    if (klo != khi) {
      const double level = -kPi + 2.0 * kPi * std::max(klo, khi);
      const double p0 = phase[i];
      const std::complex<double> h0 = h[i];
      auto phase_minus_level = [&](double u) {
        return p0 + WrapPi(std::arg(L.At(std::exp(u)) / h0)) - level;
      };
      const double u = BisectLog(phase_minus_level, ulo, uhi, p0 - level, opt.log_tolerance);
      PhaseCrossover p;
      p.omega = std::exp(u);
      p.magnitude = std::abs(L.At(p.omega));
      p.gain_margin_db = -20.0 * std::log10(p.magnitude);
      m.phase_crossovers.push_back(p);
    }
  }

  for (const auto& c : m.gain_crossovers) {
    if (c.delay_margin_s < m.time_delay_margin_s) {
      m.time_delay_margin_s = c.delay_margin_s;
      m.delay_crossover_rad_s = c.omega;
    }
    if (c.phase_margin_deg < m.phase_margin_deg) {
      m.phase_margin_deg = c.phase_margin_deg;
      m.crossover_rad_s = c.omega;
    }
  }
  for (const auto& p : m.phase_crossovers) {
    if (std::abs(p.gain_margin_db) < std::abs(m.gain_margin_db)) {
      m.gain_margin_db = p.gain_margin_db;
      m.phase_crossover_rad_s = p.omega;
    }
  }
  // Stability margin: the grid's minimum of |1 + L|, then golden-section search on ln(omega)
  // between its neighbours (|1 + L| is smooth there; the grid is dense enough to bracket it).
  size_t imin = 0;
  for (size_t i = 1; i < w.size(); ++i)
    if (std::abs(1.0 + h[i]) < std::abs(1.0 + h[imin])) imin = i;
  {
    auto dist = [&](double u) { return std::abs(1.0 + L.At(std::exp(u))); };
    double a = std::log(w[imin == 0 ? 0 : imin - 1]);
    double b = std::log(w[std::min(imin + 1, w.size() - 1)]);
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - g * (b - a), d = a + g * (b - a);
    double fc = dist(c), fd = dist(d);
    for (int it = 0; it < 200 && b - a > opt.log_tolerance; ++it) {
      if (fc < fd) {
        b = d;
        d = c;
        fd = fc;
        c = b - g * (b - a);
        fc = dist(c);
      } else {
        a = c;
        c = d;
        fc = fd;
        d = a + g * (b - a);
        fd = dist(d);
      }
    }
    const double u = 0.5 * (a + b);
    m.stability_margin = std::abs(1.0 + h[imin]);
    m.stability_margin_rad_s = w[imin];
    if (dist(u) < m.stability_margin) {
      m.stability_margin = dist(u);
      m.stability_margin_rad_s = std::exp(u);
    }
  }
  if (!m.closed_loop_stable) {
    m.time_delay_margin_s = 0.0;
    m.warnings.push_back("the closed loop is unstable without delay: time-delay margin 0");
  }
  return m;
}

StateSpace BrokenLoop(const CaseConfig& cfg, ControllerKind kind, const std::string& field) {
  RequireThat(kind == ControllerKind::kDesired || kind == ControllerKind::kBaseline, field,
              std::string(Name(kind)) +
                  " is adaptive (not LTI); analytic margins exist for desired and baseline only");
  const PlantParams p = kind == ControllerKind::kDesired ? DesiredPlant(cfg) : cfg.plant;
  const ShortPeriodCoefficients& c = p.coef;
  const double vg = p.V / p.g;
  const double lambda = p.lambda;
  // nz = na alpha + ne eta (eq. 30 with the eta feedthrough), eI' = -nz (r = 0).
  const double na = -vg * c.Za;
  const double ne = -vg * c.Ze * lambda;
  const Eigen::Vector3d& ky = cfg.baseline.ky;
  StateSpace plant;  // input eta, states [alpha, q, eI], output u_BL
  plant.A.resize(3, 3);
  plant.A << c.Za, 1.0 + c.Zq, 0.0, c.Ma, c.Mq, 0.0, -na, 0.0, 0.0;
  plant.B.resize(3, 1);
  plant.B << c.Ze * lambda, c.Me * lambda, -ne;
  plant.C.resize(1, 3);
  plant.C << ky[0] * na, ky[1], ky[2];
  plant.D = Eigen::MatrixXd::Constant(1, 1, ky[0] * ne);
  StateSpace loop = Series(InputChannel::FromParams(cfg.input).ToStateSpace(), plant);
  // The loop closes with u_cmd = +u_BL; as a negative-feedback loop gain L = -(u_BL / u_cmd).
  loop.C = -loop.C;
  loop.D = -loop.D;
  return loop;
}

LoopMargins AnalyticMargins(const CaseConfig& cfg, ControllerKind kind,
                            const MarginOptions& options) {
  return ComputeMargins(BrokenLoop(cfg, kind), options);
}

FrequencyResponse LoopFrequencyResponse(const StateSpace& loop, double omega_min, double omega_max,
                                        int points_per_decade) {
  MarginOptions o;
  o.omega_min = omega_min;
  o.omega_max = omega_max;
  o.points_per_decade = points_per_decade;
  o.Validate();
  const LoopEvaluator L(loop);
  FrequencyResponse fr;
  fr.omega = LogGridPerDecade(omega_min, omega_max, points_per_decade);
  std::complex<double> prev = 1.0;
  double phase = 0.0;
  for (size_t i = 0; i < fr.omega.size(); ++i) {
    const std::complex<double> h = L.At(fr.omega[i]);
    phase = i == 0 ? std::arg(h) : phase + WrapPi(std::arg(h / prev));
    prev = h;
    fr.magnitude_db.push_back(20.0 * std::log10(std::abs(h)));
    fr.phase_deg.push_back(phase * 180.0 / kPi);
  }
  return fr;
}

std::string LoopMargins::Brief() const {
  std::ostringstream s;
  s.precision(6);
  s << "time-delay margin ";
  if (std::isinf(time_delay_margin_s))
    s << "unbounded (no gain crossover)";
  else
    s << time_delay_margin_s << " s at " << delay_crossover_rad_s << " rad/s";
  s << "; phase margin ";
  if (gain_crossovers.empty())
    s << "none";
  else
    s << phase_margin_deg << " deg at " << crossover_rad_s << " rad/s";
  s << "; gain margin ";
  if (phase_crossovers.empty())
    s << "unbounded (no phase crossover)";
  else
    s << gain_margin_db << " dB at " << phase_crossover_rad_s << " rad/s";
  s << "; " << gain_crossovers.size() << " gain / " << phase_crossovers.size()
    << " phase crossover(s); closed loop " << (closed_loop_stable ? "stable" : "UNSTABLE");
  return s.str();
}

Json ToJson(const LoopMargins& m) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json gains = Json::array();
  for (const auto& c : m.gain_crossovers)
    gains.push_back({{"omega_rad_s", c.omega},
                     {"phase_deg", c.phase_deg},
                     {"phase_margin_deg", c.phase_margin_deg},
                     {"delay_margin_s", c.delay_margin_s}});
  Json phases = Json::array();
  for (const auto& p : m.phase_crossovers)
    phases.push_back({{"omega_rad_s", p.omega},
                      {"magnitude", p.magnitude},
                      {"gain_margin_db", p.gain_margin_db}});
  Json poles = Json::array();
  for (const auto& p : m.closed_loop_poles) poles.push_back({p.real(), p.imag()});
  return Json{{"time_delay_margin_s", num(m.time_delay_margin_s)},
              {"delay_crossover_rad_s", num(m.delay_crossover_rad_s)},
              {"phase_margin_deg", num(m.phase_margin_deg)},
              {"crossover_rad_s", num(m.crossover_rad_s)},
              {"gain_margin_db", num(m.gain_margin_db)},
              {"phase_crossover_rad_s", num(m.phase_crossover_rad_s)},
              {"gain_crossovers", gains},
              {"phase_crossovers", phases},
              {"closed_loop_stable", m.closed_loop_stable},
              {"closed_loop_poles", poles},
              {"grid_points", m.grid_points},
              {"warnings", m.warnings}};
}

}  // namespace adaptune
