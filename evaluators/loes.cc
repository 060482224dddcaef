#include "adaptune/evaluators/loes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <sstream>

namespace adaptune {
namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// MIL-HDBK-1797's phase weight: (pi / 180) per deg^2 against 1 per dB^2.
constexpr double kPhaseWeight = 0.01745;

bool Finite(std::complex<double> z) { return std::isfinite(z.real()) && std::isfinite(z.imag()); }

// The usable points of a response: finite, non-zero, inside [lo, hi].
struct Points {
  std::vector<double> w;
  std::vector<std::complex<double>> h;
  std::vector<double> h_db;
};

Points Usable(const std::vector<double>& omega, const std::vector<std::complex<double>>& h,
              double lo, double hi) {
  if (omega.size() != h.size()) throw std::invalid_argument("LOES: omega and H sizes differ");
  Points p;
  for (size_t i = 0; i < omega.size(); ++i) {
    if (!(omega[i] >= lo && omega[i] <= hi) || !Finite(h[i]) || h[i] == 0.0) continue;
    p.w.push_back(omega[i]);
    p.h.push_back(h[i]);
    p.h_db.push_back(20.0 * std::log10(std::abs(h[i])));
  }
  return p;
}

// The rational part of the LOES (K = 1, no delay) at j omega.
std::complex<double> Rational(const LoesModel& m, double omega) {
  const std::complex<double> s(0.0, omega);
  const std::complex<double> den =
      s * s + 2.0 * m.zeta_sp * m.omega_sp * s + m.omega_sp * m.omega_sp;
  const std::complex<double> num = m.form == LoesForm::kPitchRate ? s + m.one_over_T_theta2 : 1.0;
  return num / den;
}

// Per point: the gain difference G_H - G_R (dB) and the phase difference arg(H / R) unwrapped
// along the grid plus omega tau (deg): the mismatch of the model with K = 1 and its delay.
struct Differences {
  std::vector<double> db, deg;
};

Differences Differ(const Points& p, const LoesModel& m) {
  Differences d;
  double prev = 0.0;
  for (size_t i = 0; i < p.w.size(); ++i) {
    const std::complex<double> r = Rational(m, p.w[i]);
    d.db.push_back(p.h_db[i] - 20.0 * std::log10(std::abs(r)));
    double a = std::arg(p.h[i] / r) * kDeg;
    if (i) a += 360.0 * std::round((prev - a) / 360.0);
    prev = a;
    d.deg.push_back(a);
  }
  for (size_t i = 0; i < p.w.size(); ++i) d.deg[i] += p.w[i] * m.tau_e * kDeg;
  // Whole turns off, so that the mean phase difference lies in (-180, 180].
  double mean = 0.0;
  for (double v : d.deg) mean += v;
  if (!d.deg.empty()) {
    const double shift = 360.0 * std::round(mean / d.deg.size() / 360.0);
    for (double& v : d.deg) v -= shift;
  }
  return d;
}

// The mismatch with the model's own K (gain_db_offset = 20 log10 K).
double Mismatch(const Differences& d, double gain_db) {
  if (d.db.empty()) return kInf;
  double s = 0.0;
  for (size_t i = 0; i < d.db.size(); ++i) {
    const double g = d.db[i] - gain_db;
    s += g * g + kPhaseWeight * d.deg[i] * d.deg[i];
  }
  return 20.0 * s / d.db.size();
}

// K minimising the gain term for given dynamics: 20 log10 K = mean(G_H - G_R).
double BestGainDb(const Differences& d) {
  double mean = 0.0;
  for (double v : d.db) mean += v;
  return d.db.empty() ? 0.0 : mean / d.db.size();
}

// What is searched: the form, and 1/T_theta2 unless it is held fixed.
struct Layout {
  LoesForm form;
  std::optional<double> fixed_zero;
  bool fit_zero() const { return form == LoesForm::kPitchRate && !fixed_zero; }
};

// The search vector: (ln omega_sp, ln zeta_sp, [ln 1/T_theta2,] tau_e).
LoesModel FromVector(const Layout& l, const std::vector<double>& x) {
  LoesModel m;
  m.form = l.form;
  m.omega_sp = std::exp(x[0]);
  m.zeta_sp = std::exp(x[1]);
  m.one_over_T_theta2 = l.form != LoesForm::kPitchRate ? kNaN
                        : l.fixed_zero                 ? *l.fixed_zero
                                                       : std::exp(x[2]);
  m.tau_e = x.back();
  return m;
}

struct Search {
  const Points* points;
  Layout layout;
  int evaluations = 0;
};

double Objective(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  Search* s = static_cast<Search*>(data);
  ++s->evaluations;
  const Differences d = Differ(*s->points, FromVector(s->layout, x));
  const double c = Mismatch(d, BestGainDb(d));
  return std::isfinite(c) ? c : 1e300;
}

struct LocalResult {
  std::vector<double> x;
  double cost = kInf;
  bool converged = false;
};

LocalResult Local(Search* s, const std::vector<double>& lo, const std::vector<double>& hi,
                  std::vector<double> x0, const std::vector<double>& step, double xtol_rel,
                  const LoesFitOptions& o) {
  nlopt::opt opt(nlopt::LN_SBPLX, static_cast<unsigned>(x0.size()));
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_min_objective(Objective, s);
  opt.set_xtol_rel(xtol_rel);
  opt.set_ftol_abs(1e-14);
  opt.set_maxeval(o.max_evaluations);
  opt.set_initial_step(step);
  for (size_t i = 0; i < x0.size(); ++i) x0[i] = std::clamp(x0[i], lo[i], hi[i]);
  LocalResult r;
  r.x = x0;
  try {
    double f = 0.0;
    const nlopt::result res = opt.optimize(r.x, f);
    r.cost = f;
    r.converged = res != nlopt::MAXEVAL_REACHED && res != nlopt::MAXTIME_REACHED;
  } catch (const nlopt::roundoff_limited&) {
    // The point reached is as good as the arithmetic allows.
    std::vector<double> g;
    r.cost = Objective(r.x, g, s);
    r.converged = true;
  }
  return r;
}

}  // namespace

const char* Name(LoesForm f) { return f == LoesForm::kPitchRate ? "q/r" : "nz/r"; }

const char* Name(LoesStatus s) {
  switch (s) {
    case LoesStatus::kOk:
      return "ok";
    case LoesStatus::kInsufficientData:
      return "insufficient_data";
    case LoesStatus::kNotConverged:
      return "not_converged";
    case LoesStatus::kAtBound:
      return "at_bound";
  }
  return "?";
}

std::complex<double> LoesModel::At(double omega) const {
  return gain * Rational(*this, omega) * std::polar(1.0, -omega * tau_e);
}

double LoesMismatch(const std::vector<double>& omega, const std::vector<std::complex<double>>& h,
                    const LoesModel& model) {
  const Points p = Usable(omega, h, -kInf, kInf);
  return Mismatch(Differ(p, model), 20.0 * std::log10(model.gain));
}

LoesFitOptions ReadLoesFitOptions(JsonReader r) {
  LoesFitOptions o;
  if (r.Has("$comment")) r.Raw("$comment");
  if (r.Has("omega_min")) o.omega_min = r.Positive("omega_min");
  if (r.Has("omega_max")) o.omega_max = r.Positive("omega_max");
  Require(o.omega_max > o.omega_min, r.PathOf("omega_max"), o.omega_max,
          r.PathOf("omega_max") + " > " + r.PathOf("omega_min"));
  if (r.Has("min_points")) o.min_points = r.Integer("min_points");
  Require(o.min_points >= 5, r.PathOf("min_points"), o.min_points,
          r.PathOf("min_points") + " >= 5 (the pitch-rate form has 5 parameters)");
  if (r.Has("good_fit_cost")) o.good_fit_cost = r.Positive("good_fit_cost");
  if (r.Has("one_over_T_theta2")) {
    const std::string v = r.String("one_over_T_theta2");
    RequireThat(v == "airframe" || v == "fit", r.PathOf("one_over_T_theta2"),
                "must be \"airframe\" or \"fit\", got \"" + v + "\"");
    o.airframe_zero = v == "airframe";
  }
  r.Finish();
  return o;
}

Json ToJson(const LoesFitOptions& o) {
  return Json{{"omega_min", o.omega_min},
              {"omega_max", o.omega_max},
              {"min_points", o.min_points},
              {"good_fit_cost", o.good_fit_cost},
              {"one_over_T_theta2", o.airframe_zero ? "airframe" : "fit"},
              {"search",
               {{"algorithm", "NLopt LN_SBPLX from a grid of starts, best polished"},
                {"omega_sp_rad_s", {o.omega_sp_min, o.omega_sp_max}},
                {"zeta_sp", {o.zeta_min, o.zeta_max}},
                {"one_over_T_theta2", {o.zero_min, o.zero_max}},
                {"tau_e_s", {o.tau_min, o.tau_max}},
                {"max_evaluations", o.max_evaluations},
                {"xtol_rel", o.xtol_rel}}}};
}

LoesFit FitLoes(const std::vector<double>& omega, const std::vector<std::complex<double>>& h,
                LoesForm form, const LoesFitOptions& o) {
  const Points p = Usable(omega, h, o.omega_min, o.omega_max);
  LoesFit fit;
  fit.model.form = form;
  fit.points = static_cast<int>(p.w.size());
  fit.cost = kInf;
  if (fit.points < o.min_points) {
    std::ostringstream m;
    m << Name(form) << ": " << fit.points << " usable points in [" << o.omega_min << ", "
      << o.omega_max << "] rad/s, the fit needs " << o.min_points;
    fit.status = LoesStatus::kInsufficientData;
    fit.message = m.str();
    return fit;
  }
  const Layout layout{
      form, form == LoesForm::kPitchRate ? o.fixed_one_over_T_theta2 : std::optional<double>()};
  const bool q = layout.fit_zero();
  fit.zero_held = form == LoesForm::kPitchRate && !q;
  std::vector<double> lo{std::log(o.omega_sp_min), std::log(o.zeta_min)};
  std::vector<double> hi{std::log(o.omega_sp_max), std::log(o.zeta_max)};
  std::vector<double> step{0.3, 0.3};
  if (q) {
    lo.push_back(std::log(o.zero_min));
    hi.push_back(std::log(o.zero_max));
    step.push_back(0.3);
  }
  lo.push_back(o.tau_min);
  hi.push_back(o.tau_max);
  step.push_back(0.02);

  Search s{&p, layout};
  LocalResult best;
  // A coarse grid of starts, each searched to a loose tolerance; the best is then polished to
  // xtol_rel with small steps.
  for (double w0 : {0.5, 1.0, 2.0, 4.0})
    for (double z0 : {0.3, 0.8})
      for (double n0 : q ? std::vector<double>{0.3, 1.0, 3.0} : std::vector<double>{1.0}) {
        std::vector<double> x0{std::log(w0), std::log(z0)};
        if (q) x0.push_back(std::log(n0));
        x0.push_back(0.05);
        const LocalResult r = Local(&s, lo, hi, x0, step, 1e-5, o);
        ++fit.starts;
        // Strictly better only: ties keep the earlier start (deterministic).
        if (r.cost < best.cost) best = r;
      }
  std::vector<double> small;
  for (double v : step) small.push_back(0.1 * v);
  const LocalResult polished = Local(&s, lo, hi, best.x, small, o.xtol_rel, o);
  ++fit.starts;
  if (polished.cost <= best.cost)
    best = polished;
  else
    best.converged = best.converged && polished.converged;
  fit.evaluations = s.evaluations;

  fit.model = FromVector(layout, best.x);
  const Differences d = Differ(p, fit.model);
  const double gain_db = BestGainDb(d);
  fit.model.gain = std::pow(10.0, gain_db / 20.0);
  fit.cost = Mismatch(d, gain_db);
  fit.good = fit.cost <= o.good_fit_cost;
  fit.omega = p.w;
  for (size_t i = 0; i < d.db.size(); ++i) {
    fit.mismatch_db.push_back(d.db[i] - gain_db);
    fit.mismatch_deg.push_back(d.deg[i]);
  }
  // A bound of the search (not tau_e = 0, a physical limit) reached by the fit.
  const std::vector<std::string> names =
      q ? std::vector<std::string>{"omega_sp", "zeta_sp", "one_over_T_theta2", "tau_e"}
        : std::vector<std::string>{"omega_sp", "zeta_sp", "tau_e"};
  for (size_t i = 0; i < best.x.size(); ++i) {
    const double tol = 1e-6 * std::max(1.0, hi[i] - lo[i]);
    if (best.x[i] - lo[i] <= tol && !(names[i] == "tau_e" && o.tau_min == 0.0))
      fit.at_bound.push_back(names[i] + " lower");
    if (hi[i] - best.x[i] <= tol) fit.at_bound.push_back(names[i] + " upper");
  }
  if (!best.converged) {
    fit.status = LoesStatus::kNotConverged;
    fit.message = std::string(Name(form)) + ": the best local search stopped after " +
                  std::to_string(o.max_evaluations) + " evaluations without converging";
  } else if (!fit.at_bound.empty()) {
    fit.status = LoesStatus::kAtBound;
    std::string b;
    for (const auto& n : fit.at_bound) b += (b.empty() ? "" : ", ") + n;
    fit.message = std::string(Name(form)) + ": the fit ends on a bound of the search (" + b + ")";
  } else {
    fit.status = LoesStatus::kOk;
  }
  return fit;
}

std::string LoesFit::Brief() const {
  std::ostringstream os;
  os.precision(4);
  os << Name(model.form) << " LOES: " << Name(status);
  if (status == LoesStatus::kInsufficientData) return os.str() + " (" + message + ")";
  os << ", omega_sp " << model.omega_sp << " rad/s, zeta_sp " << model.zeta_sp;
  if (model.form == LoesForm::kPitchRate)
    os << ", 1/T_theta2 " << model.one_over_T_theta2 << " 1/s" << (zero_held ? " (held)" : "");
  os << ", tau_e " << model.tau_e << " s, mismatch " << cost << (good ? " (good fit)" : "")
     << " on " << points << " points";
  return os.str();
}

Json ToJson(const LoesFit& f) {
  const bool ran = f.status != LoesStatus::kInsufficientData;
  auto num = [&](double v) { return ran && std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json j{{"form", Name(f.model.form)},
         {"status", Name(f.status)},
         {"message", f.message},
         {"omega_sp_rad_s", num(f.model.omega_sp)},
         {"zeta_sp", num(f.model.zeta_sp)},
         {"tau_e_s", num(f.model.tau_e)},
         {"gain", num(f.model.gain)},
         {"fit_cost", num(f.cost)},
         {"good_fit", ran && f.good},
         {"points", f.points},
         {"starts", f.starts},
         {"evaluations", f.evaluations},
         {"at_bound", f.at_bound}};
  if (f.model.form == LoesForm::kPitchRate) {
    j["one_over_T_theta2"] = num(f.model.one_over_T_theta2);
    j["one_over_T_theta2_held"] = f.zero_held;
  }
  return j;
}

}  // namespace adaptune
