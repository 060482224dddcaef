#include "adaptune/evaluators/pitch_criteria.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace adaptune {
namespace {

constexpr double kDeg = 180.0 / M_PI;

std::string Str(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

// The finite points of a Bode plot, ascending in omega.
struct Bode {
  std::vector<double> lw, g, p;  // log10 omega, dB, deg
  double Omega(size_t i) const { return std::pow(10.0, lw[i]); }
};

// Linear interpolation of y at x between (x0, y0) and (x1, y1).
double Lerp(double x0, double y0, double x1, double y1, double x) {
  return x1 == x0 ? y0 : y0 + (y1 - y0) * (x - x0) / (x1 - x0);
}

// The first log10 omega where the phase comes down to `level`; nullopt if the phase starts at
// or below it, or never reaches it.
std::optional<double> PhaseCrossing(const Bode& b, double level, std::string* why) {
  if (b.p.empty()) return std::nullopt;
  if (b.p[0] <= level) {
    *why = "the phase is already at or below " + Str(level) + " deg at the lowest frequency (" +
           Str(b.Omega(0)) + " rad/s)";
    return std::nullopt;
  }
  for (size_t i = 0; i + 1 < b.p.size(); ++i)
    if (b.p[i + 1] <= level) return Lerp(b.p[i], b.lw[i], b.p[i + 1], b.lw[i + 1], level);
  *why = "the phase stays above " + Str(level) + " deg up to the highest frequency (" +
         Str(b.Omega(b.p.size() - 1)) + " rad/s)";
  return std::nullopt;
}

// y(log10 omega) by interpolation; nullopt outside the data.
std::optional<double> At(const Bode& b, const std::vector<double>& y, double lw) {
  if (b.lw.empty() || lw < b.lw.front() || lw > b.lw.back()) return std::nullopt;
  for (size_t i = 0; i + 1 < b.lw.size(); ++i)
    if (lw <= b.lw[i + 1]) return Lerp(b.lw[i], y[i], b.lw[i + 1], y[i + 1], lw);
  return y.back();
}

std::string Open(const std::optional<double>& lo, const std::optional<double>& hi,
                 const std::string& what) {
  if (lo && hi) return Str(*lo) + " <= " + what + " <= " + Str(*hi);
  if (lo) return what + " >= " + Str(*lo);
  if (hi) return what + " <= " + Str(*hi);
  return "any " + what;
}

Json Opt(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

template <class Region, class Test>
LevelVerdict Verdict(const std::vector<Region>& regions, Test contains) {
  LevelVerdict v;
  v.defined = static_cast<int>(regions.size());
  v.level = v.defined + 1;
  for (size_t i = 0; i < regions.size(); ++i)
    if (contains(regions[i])) {
      v.level = static_cast<int>(i) + 1;
      break;
    }
  return v;
}

}  // namespace

BandwidthResult PitchAttitudeBandwidth(const std::vector<double>& omega,
                                       const std::vector<double>& gain_db,
                                       const std::vector<double>& phase_deg, double gain_margin_db,
                                       double phase_margin_deg) {
  if (omega.size() != gain_db.size() || omega.size() != phase_deg.size())
    throw std::invalid_argument("PitchAttitudeBandwidth: sizes differ");
  Bode b;
  for (size_t i = 0; i < omega.size(); ++i) {
    if (!(omega[i] > 0.0) || !std::isfinite(gain_db[i]) || !std::isfinite(phase_deg[i])) continue;
    if (!b.lw.empty() && std::log10(omega[i]) <= b.lw.back())
      throw std::invalid_argument("PitchAttitudeBandwidth: omega must be ascending");
    b.lw.push_back(std::log10(omega[i]));
    b.g.push_back(gain_db[i]);
    b.p.push_back(phase_deg[i]);
  }
  BandwidthResult r;
  std::vector<std::string> why;
  if (b.lw.size() < 2) {
    r.message = "fewer than two usable points of theta/r";
    return r;
  }
  std::string w;
  if (const auto l135 = PhaseCrossing(b, -180.0 + phase_margin_deg, &w)) {
    r.omega_bw_phase = std::pow(10.0, *l135);
  } else {
    why.push_back("omega_BW,phase not determined: " + w);
  }
  w.clear();
  const auto l180 = PhaseCrossing(b, -180.0, &w);
  if (l180) {
    r.omega_180 = std::pow(10.0, *l180);
    r.gain_at_180_db = *At(b, b.g, *l180);
    const double target = r.gain_at_180_db + gain_margin_db;
    // Down from omega_180: the first stretch where the gain comes up to the target.
    double hi_lw = *l180, hi_g = r.gain_at_180_db;
    size_t k = 0;
    while (k + 1 < b.lw.size() && b.lw[k + 1] <= *l180) ++k;
    for (size_t j = k + 1; j-- > 0;) {
      if (b.lw[j] > *l180) continue;
      if (b.g[j] >= target) {
        r.omega_bw_gain = std::pow(10.0, Lerp(hi_g, hi_lw, b.g[j], b.lw[j], target));
        break;
      }
      hi_lw = b.lw[j];
      hi_g = b.g[j];
    }
    if (!r.omega_bw_gain)
      why.push_back("omega_BW,gain not determined: the gain is never " + Str(gain_margin_db) +
                    " dB above its value at omega_180 within the data");
    const double l2 = *l180 + std::log10(2.0);
    if (const auto p2 = At(b, b.p, l2)) {
      r.phase_delay_s = -(*p2 + 180.0) / (kDeg * 2.0 * *r.omega_180);
    } else {
      why.push_back("tau_p not determined: 2 omega_180 = " + Str(2.0 * *r.omega_180) +
                    " rad/s is above the highest frequency (" + Str(b.Omega(b.lw.size() - 1)) +
                    " rad/s)");
    }
  } else {
    why.push_back("omega_180 not determined: " + w + " (no omega_BW,gain, no tau_p)");
  }
  if (r.omega_bw_phase && r.omega_bw_gain) {
    const bool gain = *r.omega_bw_gain < *r.omega_bw_phase;
    r.omega_bw = gain ? r.omega_bw_gain : r.omega_bw_phase;
    r.limited_by = gain ? "gain" : "phase";
  } else if (r.omega_bw_phase) {
    r.omega_bw = r.omega_bw_phase;
    r.limited_by = "phase";
    why.push_back("omega_BW taken as omega_BW,phase");
  }
  for (const auto& s : why) r.message += (r.message.empty() ? "" : "; ") + s;
  return r;
}

DropbackResult GibsonDropback(const std::vector<double>& t, const std::vector<double>& q,
                              double t_step, double t_release, double steady_tolerance) {
  if (t.size() != q.size()) throw std::invalid_argument("GibsonDropback: t and q lengths differ");
  if (!(t_release > t_step)) throw std::invalid_argument("GibsonDropback: t_release <= t_step");
  DropbackResult d;
  size_t i0 = 0;
  while (i0 < t.size() && t[i0] < t_step) ++i0;
  size_t ir = i0;
  while (ir < t.size() && t[ir] < t_release) ++ir;
  if (ir <= i0 + 1 || ir + 1 >= t.size()) {
    d.message = "the run does not cover the hold and the time after the release";
    return d;
  }
  const double sign = q[ir - 1] >= 0.0 ? 1.0 : -1.0;
  d.q_ss = sign * q[ir - 1];
  if (!(d.q_ss > 0.0)) {
    d.message = "no steady pitch rate at the release";
    return d;
  }
  d.valid = true;
  std::vector<double> theta(t.size(), 0.0);
  for (size_t i = i0 + 1; i < t.size(); ++i)
    theta[i] = theta[i - 1] + 0.5 * sign * (q[i - 1] + q[i]) * (t[i] - t[i - 1]);
  d.q_peak = -std::numeric_limits<double>::infinity();
  for (size_t i = i0; i < ir; ++i) d.q_peak = std::max(d.q_peak, sign * q[i]);
  d.q_peak_ratio = d.q_peak / d.q_ss;
  d.theta_release = theta[ir];
  d.theta_end = theta.back();
  d.theta_peak = *std::max_element(theta.begin() + ir, theta.end());
  d.dropback_rad = d.theta_release - d.theta_end;
  d.dropback_ratio_s = d.dropback_rad / d.q_ss;
  d.peak_drop_ratio_s = (d.theta_peak - d.theta_end) / d.q_ss;
  // Steady: q over the last second of the hold within the tolerance of q_ss, |q| over the last
  // second of the run below it.
  double hold_dev = 0.0, tail = 0.0;
  for (size_t i = i0; i < ir; ++i)
    if (t[i] >= t_release - 1.0) hold_dev = std::max(hold_dev, std::abs(sign * q[i] - d.q_ss));
  for (size_t i = ir; i < t.size(); ++i)
    if (t[i] >= t.back() - 1.0) tail = std::max(tail, std::abs(q[i]));
  d.steady = hold_dev <= steady_tolerance * d.q_ss && tail <= steady_tolerance * d.q_ss;
  if (!d.steady)
    d.message = "not steady: over the last second of the hold q moves by " +
                Str(hold_dev / d.q_ss) + " q_ss and at the end |q| reaches " + Str(tail / d.q_ss) +
                " q_ss (tolerance " + Str(steady_tolerance) + ")";
  return d;
}

const char* Name(HqCriterion c) {
  switch (c) {
    case HqCriterion::kCap:
      return "cap";
    case HqCriterion::kTauE:
      return "tau_e";
    case HqCriterion::kBandwidth:
      return "bandwidth";
    case HqCriterion::kDropback:
      return "dropback";
  }
  return "?";
}

HqCriterion ParseHqCriterion(const std::string& name, const std::string& field) {
  for (HqCriterion c :
       {HqCriterion::kCap, HqCriterion::kTauE, HqCriterion::kBandwidth, HqCriterion::kDropback})
    if (name == Name(c)) return c;
  throw ConfigError(
      field, field + " = \"" + name + "\" is not a criterion (cap, tau_e, bandwidth or dropback)");
}

bool NeedsChirp(HqCriterion c) { return c != HqCriterion::kDropback; }

std::string LevelVerdict::Name() const {
  if (level <= 0) return "not evaluated";
  if (level > defined) return "worse than " + std::to_string(defined);
  return std::to_string(level);
}

bool CapRegion::Contains(double cap, double zeta) const {
  return (!cap_min || cap >= *cap_min) && (!cap_max || cap <= *cap_max) &&
         (!zeta_min || zeta >= *zeta_min) && (!zeta_max || zeta <= *zeta_max);
}

double BandwidthRegion::BoundAt(double omega_bw) const {
  if (tau_p_max.empty() || omega_bw < tau_p_max.front().first)
    return -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < tau_p_max.size(); ++i)
    if (omega_bw <= tau_p_max[i + 1].first)
      return Lerp(tau_p_max[i].first, tau_p_max[i].second, tau_p_max[i + 1].first,
                  tau_p_max[i + 1].second, omega_bw);
  return tau_p_max.back().second;
}

bool BandwidthRegion::Contains(double omega_bw, double tau_p) const {
  return tau_p <= BoundAt(omega_bw);
}

bool DropbackRegion::Contains(double db_ratio_s, double q_ratio) const {
  return db_ratio_s >= db_min_s && db_ratio_s <= db_max_s && q_ratio <= q_ratio_max;
}

LevelVerdict CapLevel(const HqLevels& l, double cap, double zeta) {
  return Verdict(l.cap, [&](const CapRegion& r) { return r.Contains(cap, zeta); });
}
LevelVerdict DelayLevel(const HqLevels& l, double tau_e) {
  return Verdict(l.tau_e, [&](const DelayRegion& r) { return tau_e <= r.max_s; });
}
LevelVerdict BandwidthLevel(const HqLevels& l, double omega_bw, double tau_p) {
  return Verdict(l.bandwidth,
                 [&](const BandwidthRegion& r) { return r.Contains(omega_bw, tau_p); });
}
LevelVerdict DropbackLevel(const HqLevels& l, double db_ratio_s, double q_ratio) {
  return Verdict(l.dropback,
                 [&](const DropbackRegion& r) { return r.Contains(db_ratio_s, q_ratio); });
}

Json ToJson(const HqLevels& l) {
  Json cap = Json::array(), tau = Json::array(), bw = Json::array(), db = Json::array();
  for (const auto& r : l.cap)
    cap.push_back({{"cap_min", Opt(r.cap_min)},
                   {"cap_max", Opt(r.cap_max)},
                   {"zeta_min", Opt(r.zeta_min)},
                   {"zeta_max", Opt(r.zeta_max)},
                   {"region", Open(r.cap_min, r.cap_max, "CAP") + ", " +
                                  Open(r.zeta_min, r.zeta_max, "zeta_sp")}});
  for (const auto& r : l.tau_e) tau.push_back({{"max_s", r.max_s}});
  for (const auto& r : l.bandwidth) {
    Json pts = Json::array();
    for (const auto& [w, t] : r.tau_p_max) pts.push_back({w, t});
    bw.push_back({{"tau_p_max_s", pts}});
  }
  for (const auto& r : l.dropback)
    db.push_back({{"db_over_qss_min_s", r.db_min_s},
                  {"db_over_qss_max_s", r.db_max_s},
                  {"qpeak_over_qss_max", r.q_ratio_max}});
  return Json{{"cap", cap},
              {"tau_e", tau},
              {"bandwidth", bw},
              {"bandwidth_gain_margin_db", l.bandwidth_gain_margin_db},
              {"bandwidth_phase_margin_deg", l.bandwidth_phase_margin_deg},
              {"dropback", db}};
}

Json ToJson(const BandwidthResult& b) {
  return Json{{"omega_bw_rad_s", Opt(b.omega_bw)},
              {"omega_bw_phase_rad_s", Opt(b.omega_bw_phase)},
              {"omega_bw_gain_rad_s", Opt(b.omega_bw_gain)},
              {"omega_180_rad_s", Opt(b.omega_180)},
              {"gain_at_omega_180_db", b.omega_180 ? Json(b.gain_at_180_db) : Json(nullptr)},
              {"phase_delay_s", Opt(b.phase_delay_s)},
              {"limited_by", b.limited_by},
              {"message", b.message}};
}

Json ToJson(const DropbackResult& d) {
  auto num = [&](double v) { return d.valid && std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"valid", d.valid},
              {"steady", d.steady},
              {"q_ss_rad_s", num(d.q_ss)},
              {"q_peak_rad_s", num(d.q_peak)},
              {"q_peak_over_q_ss", num(d.q_peak_ratio)},
              {"dropback_over_q_ss_s", num(d.dropback_ratio_s)},
              {"peak_drop_over_q_ss_s", num(d.peak_drop_ratio_s)},
              {"theta_release_rad", num(d.theta_release)},
              {"theta_peak_rad", num(d.theta_peak)},
              {"theta_end_rad", num(d.theta_end)},
              {"message", d.message}};
}

Json ToJson(const CriterionOutcome& o) {
  Json j = ToJson(o.verdict);
  j["criterion"] = Name(o.criterion);
  j["value"] = std::isfinite(o.value) ? Json(o.value) : Json(nullptr);
  return j;
}

Json ToJson(const LevelVerdict& v) {
  return Json{{"level", v.evaluated() ? Json(v.level) : Json(nullptr)},
              {"level_name", v.Name()},
              {"levels_defined", v.defined},
              {"reason", v.reason}};
}

}  // namespace adaptune
