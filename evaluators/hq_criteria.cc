#include "adaptune/evaluators/hq_criteria.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <tuple>

namespace adaptune {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The array of level objects at `key`, each read by `read` (which must Finish its reader).
template <class T, class Read>
std::vector<T> Levels(JsonReader* r, const std::string& key, Read read) {
  const Json& a = r->Raw(key);
  const std::string path = r->PathOf(key);
  RequireThat(a.is_array() && !a.empty(), path, "expected a non-empty array of levels");
  RequireThat(a.size() <= 3, path, "at most three levels");
  std::vector<T> out;
  for (size_t i = 0; i < a.size(); ++i)
    out.push_back(read(JsonReader(a[i], path + "[" + std::to_string(i) + "]")));
  return out;
}

void SkipComment(JsonReader* r) {
  if (r->Has("$comment")) r->Raw("$comment");
}

std::optional<double> OptionalNonNegative(JsonReader* r, const std::string& key) {
  if (!r->Has(key)) return std::nullopt;
  return r->NonNegative(key);
}

void RequireOrdered(const std::optional<double>& lo, const std::optional<double>& hi,
                    const std::string& path) {
  if (lo && hi) Require(*hi >= *lo, path, *hi, path + " >= its minimum");
}

CapRegion ReadCapRegion(JsonReader r) {
  CapRegion c;
  c.cap_min = OptionalNonNegative(&r, "cap_min");
  c.cap_max = OptionalNonNegative(&r, "cap_max");
  c.zeta_min = OptionalNonNegative(&r, "zeta_min");
  c.zeta_max = OptionalNonNegative(&r, "zeta_max");
  RequireOrdered(c.cap_min, c.cap_max, r.PathOf("cap_max"));
  RequireOrdered(c.zeta_min, c.zeta_max, r.PathOf("zeta_max"));
  r.Finish();
  return c;
}

DelayRegion ReadDelayRegion(JsonReader r) {
  DelayRegion d;
  d.max_s = r.Positive("max_s");
  r.Finish();
  return d;
}

BandwidthRegion ReadBandwidthRegion(JsonReader r) {
  BandwidthRegion b;
  const Json& pts = r.Raw("tau_p_max_s");
  const std::string path = r.PathOf("tau_p_max_s");
  RequireThat(pts.is_array() && !pts.empty(), path,
              "expected a non-empty array of [omega_BW rad/s, tau_p s] points");
  for (size_t i = 0; i < pts.size(); ++i) {
    const std::string p = path + "[" + std::to_string(i) + "]";
    RequireThat(
        pts[i].is_array() && pts[i].size() == 2 && pts[i][0].is_number() && pts[i][1].is_number(),
        p, "expected [omega_BW rad/s, tau_p s]");
    const double w = pts[i][0].get<double>(), t = pts[i][1].get<double>();
    Require(w > 0.0 && std::isfinite(w), p + "[0]", w, p + "[0] > 0");
    Require(t >= 0.0 && std::isfinite(t), p + "[1]", t, p + "[1] >= 0");
    if (i) Require(w > b.tau_p_max.back().first, p + "[0]", w, p + "[0] ascending");
    b.tau_p_max.emplace_back(w, t);
  }
  r.Finish();
  return b;
}

DropbackRegion ReadDropbackRegion(JsonReader r) {
  DropbackRegion d;
  d.db_min_s = r.Number("db_over_qss_min_s");
  d.db_max_s = r.Number("db_over_qss_max_s");
  Require(d.db_max_s >= d.db_min_s, r.PathOf("db_over_qss_max_s"), d.db_max_s,
          r.PathOf("db_over_qss_max_s") + " >= " + r.PathOf("db_over_qss_min_s"));
  d.q_ratio_max = r.Positive("qpeak_over_qss_max");
  r.Finish();
  return d;
}

// A verdict for a run that diverged: worse than every level.
LevelVerdict Diverged(int defined) {
  LevelVerdict v;
  v.defined = defined;
  v.level = defined + 1;
  v.reason = "the run diverged";
  return v;
}

LevelVerdict NotEvaluated(int defined, const std::string& reason) {
  LevelVerdict v;
  v.defined = defined;
  v.reason = reason;
  return v;
}

Json Value(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json WithLevel(Json j, const LevelVerdict& v) {
  j.update(ToJson(v));
  return j;
}

}  // namespace

HqParams ReadHqParams(const CaseConfig& cfg) {
  RequireThat(!cfg.hq_criteria.empty(), "hq_criteria",
              "missing: the handling-qualities boundaries are the case's data (configs/paper.json "
              "has them, configs/README.md documents them)");
  JsonReader r(cfg.hq_criteria, "hq_criteria");
  SkipComment(&r);
  HqParams p;
  p.category = r.String("category");
  RequireThat(!p.category.empty(), r.PathOf("category"), "must not be empty");
  p.loes = ReadLoesFitOptions(r.Object("loes"));
  {
    JsonReader c = r.Object("cap");
    SkipComment(&c);
    p.levels.cap = Levels<CapRegion>(&c, "levels", ReadCapRegion);
    c.Finish();
  }
  {
    JsonReader t = r.Object("tau_e");
    SkipComment(&t);
    p.levels.tau_e = Levels<DelayRegion>(&t, "levels", ReadDelayRegion);
    t.Finish();
  }
  {
    JsonReader b = r.Object("bandwidth");
    SkipComment(&b);
    p.levels.bandwidth_gain_margin_db = b.Positive("gain_margin_db");
    p.levels.bandwidth_phase_margin_deg = b.Positive("phase_margin_deg");
    Require(p.levels.bandwidth_phase_margin_deg < 180.0, b.PathOf("phase_margin_deg"),
            p.levels.bandwidth_phase_margin_deg, b.PathOf("phase_margin_deg") + " < 180");
    p.levels.bandwidth = Levels<BandwidthRegion>(&b, "levels", ReadBandwidthRegion);
    b.Finish();
  }
  {
    JsonReader d = r.Object("dropback");
    SkipComment(&d);
    p.hold_s = d.Positive("hold_s");
    Require(p.hold_s >= 2.0, d.PathOf("hold_s"), p.hold_s,
            d.PathOf("hold_s") + " >= 2 (q_ss is checked over the last second of the hold)");
    p.after_release_s = d.Positive("after_release_s");
    Require(p.after_release_s >= 2.0, d.PathOf("after_release_s"), p.after_release_s,
            d.PathOf("after_release_s") + " >= 2 (the end is checked over the last second)");
    p.steady_tolerance = d.Positive("steady_tolerance");
    p.levels.dropback = Levels<DropbackRegion>(&d, "levels", ReadDropbackRegion);
    d.Finish();
  }
  r.Finish();
  return p;
}

void CheckPulseRun(const CaseConfig& cfg, const HqParams& hp, const MapParams& mp) {
  cfg.sim.CheckHorizon(mp.step_time + hp.hold_s + hp.after_release_s,
                       "map.step_time + hq_criteria.dropback.hold_s + "
                       "hq_criteria.dropback.after_release_s");
}

Json ToJson(const HqParams& p) {
  return Json{{"category", p.category},
              {"loes", ToJson(p.loes)},
              {"levels", ToJson(p.levels)},
              {"dropback_pulse",
               {{"hold_s", p.hold_s},
                {"after_release_s", p.after_release_s},
                {"steady_tolerance", p.steady_tolerance}}}};
}

double LoadFactorPerAlpha(const PlantParams& plant) { return plant.V / plant.g * -plant.coef.Za; }

HqEvaluation EvaluateHq(const CaseConfig& cfg, const HqParams& hp, const FrfParams& fp,
                        const MapParams& mp, const ClosedLoop& loop, const PlantParams& truth,
                        bool chirp, bool pulse) {
  HqEvaluation e;
  e.kind = loop.kind();
  e.delay_s = loop.tau();
  e.n_alpha = LoadFactorPerAlpha(truth);
  const HqLevels& L = hp.levels;
  const int ncap = static_cast<int>(L.cap.size()), ntau = static_cast<int>(L.tau_e.size());
  const int nbw = static_cast<int>(L.bandwidth.size()), ndb = static_cast<int>(L.dropback.size());
  e.cap = e.dropback_loes_s = kNaN;
  e.cap_level = NotEvaluated(ncap, "not asked for");
  e.tau_e_level = NotEvaluated(ntau, "not asked for");
  e.bandwidth_level = NotEvaluated(nbw, "not asked for");
  e.dropback_level = NotEvaluated(ndb, "not asked for");
  if (chirp) {
    e.chirp_run = true;
    const ChirpResponses m = MeasureChirpResponses(cfg, fp, loop);
    e.chirp_status = m.status;
    e.chirp_message = m.message;
    e.omega = m.omega;
    const size_t n = e.omega.size();
    const std::complex<double> nan(kNaN, kNaN);
    e.q_r.assign(n, nan);
    e.nz_r.assign(n, nan);
    e.theta_db.assign(n, kNaN);
    e.theta_deg.assign(n, kNaN);
    // The measured phase on the branch of the desired loop's exact q/r: its deviation from it,
    // unwrapped along the trusted points (it changes slowly, a delay included), added to the
    // exact phase. theta/r = (q/r) / (j omega): 20 log10 omega less, 90 deg more lag.
    const std::vector<std::complex<double>> q_des =
        ExactResponse(DesiredLoopPitchRateModel(cfg), e.omega);
    std::vector<std::complex<double>> ratio(n, nan);
    for (size_t i = 0; i < n; ++i) {
      if (m.nz.resolved(i) && m.nz.coherence[i] >= fp.coherence_min) e.nz_r[i] = m.nz.H[i];
      if (!m.q.resolved(i) || m.q.coherence[i] < fp.coherence_min) continue;
      e.q_r[i] = m.q.H[i];
      ratio[i] = m.q.H[i] / q_des[i];
    }
    const std::vector<double> des_deg = UnwrappedPhaseDeg(q_des),
                              dev_deg = UnwrappedPhaseDeg(ratio);
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(dev_deg[i])) continue;
      e.theta_db[i] = 20.0 * std::log10(std::abs(e.q_r[i]) / e.omega[i]);
      e.theta_deg[i] = des_deg[i] + dev_deg[i] - 90.0;
    }
    // hq_criteria.loes.one_over_T_theta2 = "airframe": 1/T_theta2 held at the airframe's value,
    // -Za with Ze neglected (the approximation of n/alpha above, so that the zero and CAP's
    // n/alpha = (V/g) / T_theta2 agree), MIL-HDBK-1797's alternative to searching it.
    LoesFitOptions q_options = hp.loes;
    if (q_options.airframe_zero && -truth.coef.Za > 0.0)
      q_options.fixed_one_over_T_theta2 = -truth.coef.Za;
    e.loes_q = FitLoes(e.omega, e.q_r, LoesForm::kPitchRate, q_options);
    e.loes_nz = FitLoes(e.omega, e.nz_r, LoesForm::kLoadFactor, hp.loes);
    for (auto [fit, exc] : {std::pair{&e.loes_q, &e.muad_q}, {&e.loes_nz, &e.muad_nz}})
      if (fit->status != LoesStatus::kInsufficientData)
        *exc = FindExcursions(EvaluateMuad(fp.muad, fit->omega), fit->mismatch_db,
                              fit->mismatch_deg, {});
    e.bandwidth = PitchAttitudeBandwidth(e.omega, e.theta_db, e.theta_deg,
                                         L.bandwidth_gain_margin_db, L.bandwidth_phase_margin_deg);
    if (m.status != SimStatus::kOk) {
      e.cap_level = Diverged(ncap);
      e.tau_e_level = Diverged(ntau);
      e.bandwidth_level = Diverged(nbw);
    } else {
      if (e.loes_q.ok()) {
        const LoesModel& q = e.loes_q.model;
        e.cap = q.omega_sp * q.omega_sp / e.n_alpha;
        // The attitude of the LOES after a step and hold: the ramp lags by 2 zeta/omega - T_theta2
        // plus the equivalent delay, through which the attitude goes on rising after the release.
        e.dropback_loes_s = 1.0 / q.one_over_T_theta2 - 2.0 * q.zeta_sp / q.omega_sp - q.tau_e;
        e.cap_level = CapLevel(L, e.cap, q.zeta_sp);
        e.tau_e_level = DelayLevel(L, q.tau_e);
      } else {
        e.cap_level = NotEvaluated(ncap, e.loes_q.message);
        e.tau_e_level = NotEvaluated(ntau, e.loes_q.message);
      }
      if (e.bandwidth.ok())
        e.bandwidth_level = BandwidthLevel(L, *e.bandwidth.omega_bw, *e.bandwidth.phase_delay_s);
      else
        e.bandwidth_level = NotEvaluated(nbw, e.bandwidth.message);
    }
  }
  if (pulse) {
    e.pulse_run = true;
    const double t_release = mp.step_time + hp.hold_s;
    CommandSpec c;
    c.switches = {{mp.step_time, mp.step_amplitude}, {t_release, 0.0}};
    const SimulationResult run =
        Simulate(loop, cfg, c, t_release + hp.after_release_s, Record::kAll);
    e.pulse_status = run.status;
    e.pulse_message = run.message;
    if (!run.ok()) {
      e.dropback_level = Diverged(ndb);
    } else {
      e.dropback =
          GibsonDropback(run.traj.t, run.traj.q, mp.step_time, t_release, hp.steady_tolerance);
      if (!e.dropback.valid || !e.dropback.steady)
        e.dropback_level = NotEvaluated(ndb, e.dropback.message);
      else
        e.dropback_level = DropbackLevel(L, e.dropback.dropback_ratio_s, e.dropback.q_peak_ratio);
    }
  }
  return e;
}

CriterionOutcome OutcomeOf(const HqEvaluation& e, HqCriterion c) {
  switch (c) {
    case HqCriterion::kCap:
      return {c, e.cap_level, e.cap};
    case HqCriterion::kTauE:
      return {c, e.tau_e_level, e.loes_q.ok() ? e.loes_q.model.tau_e : kNaN};
    case HqCriterion::kBandwidth:
      return {c, e.bandwidth_level, e.bandwidth.omega_bw ? *e.bandwidth.omega_bw : kNaN};
    case HqCriterion::kDropback:
      return {c, e.dropback_level, e.dropback.valid ? e.dropback.dropback_ratio_s : kNaN};
  }
  return {};
}

std::vector<HqEvaluation> HqStudy(const CaseConfig& cfg, const HqParams& hp,
                                  const std::vector<HqStudyItem>& items) {
  const FrfParams fp = ReadFrf(cfg);
  const MapParams mp = ReadMapParams(cfg);
  CheckPulseRun(cfg, hp, mp);
  const PlantParams truth = MakeCell(cfg, mp, {}, {}).truth;
  std::vector<HqEvaluation> out(items.size());
  tbb::parallel_for(size_t{0}, items.size(), [&](size_t i) {
    const ClosedLoop loop(cfg, items[i].kind, truth, items[i].delay_s);
    out[i] = EvaluateHq(cfg, hp, fp, mp, loop, truth, true, true);
    out[i].label = items[i].label;
  });
  return out;
}

std::string HqEvaluation::Brief() const {
  std::ostringstream os;
  os.precision(3);
  os << Name(kind) << " (" << label << ", delay " << delay_s << " s): ";
  if (chirp_run) {
    if (chirp_status != SimStatus::kOk) {
      os << "chirp " << Name(chirp_status) << "; ";
    } else {
      os << loes_q.Brief() << "; CAP " << cap << " level " << cap_level.Name() << ", tau_e level "
         << tau_e_level.Name() << ", bandwidth ";
      if (bandwidth.omega_bw) os << *bandwidth.omega_bw << " rad/s";
      if (bandwidth.phase_delay_s) os << " tau_p " << *bandwidth.phase_delay_s << " s";
      os << " level " << bandwidth_level.Name() << "; ";
    }
  }
  if (pulse_run) {
    if (pulse_status != SimStatus::kOk)
      os << "pulse " << Name(pulse_status);
    else
      os << "DB/q_ss " << dropback.dropback_ratio_s << " s, q_peak/q_ss " << dropback.q_peak_ratio
         << " level " << dropback_level.Name();
  }
  return os.str();
}

Json ToJson(const HqEvaluation& e) {
  Json j{{"controller", Name(e.kind)}, {"delay_s", e.delay_s}, {"label", e.label}};
  Json criteria = Json::object();
  if (e.chirp_run) {
    j["chirp"] = {{"status", Name(e.chirp_status)}, {"message", e.chirp_message}};
    j["loes"] = ToJson(e.loes_q);
    j["loes_nz"] = ToJson(e.loes_nz);
    for (auto [key, fit, exc] :
         {std::tuple{"loes", &e.loes_q, &e.muad_q}, {"loes_nz", &e.loes_nz, &e.muad_nz}}) {
      Json x = Json::array();
      for (const auto& m : *exc) x.push_back(ToJson(m));
      const bool ran = fit->status != LoesStatus::kInsufficientData;
      j[key]["mismatch_inside_muad"] = ran ? Json(exc->empty()) : Json(nullptr);
      j[key]["muad_excursions"] = x;
    }
    const bool q_ok = e.loes_q.ok();
    criteria["cap"] = WithLevel(
        {{"value", Value(e.cap)},
         {"unit", "1/(g s^2)"},
         {"omega_sp_rad_s", q_ok ? Json(e.loes_q.model.omega_sp) : Json(nullptr)},
         {"zeta_sp", q_ok ? Json(e.loes_q.model.zeta_sp) : Json(nullptr)},
         {"n_alpha_g_per_rad", e.n_alpha},
         {"definition", "omega_sp^2 / (n/alpha), n/alpha = (V/g)(-Za) of the truth plant"}},
        e.cap_level);
    criteria["tau_e"] =
        WithLevel({{"value", q_ok ? Json(e.loes_q.model.tau_e) : Json(nullptr)},
                   {"unit", "s"},
                   {"tau_e_nz_s", e.loes_nz.ok() ? Json(e.loes_nz.model.tau_e) : Json(nullptr)},
                   {"definition", "equivalent time delay of the q/r LOES (tau_theta)"}},
                  e.tau_e_level);
    Json bw = ToJson(e.bandwidth);
    bw["value"] = bw["omega_bw_rad_s"];
    bw["unit"] = "rad/s";
    bw["definition"] =
        "theta/r = (q/r)/(j omega) measured: omega_BW = min(omega_BW,phase, omega_BW,gain), tau_p "
        "from the phase at 2 omega_180";
    criteria["bandwidth"] = WithLevel(bw, e.bandwidth_level);
  }
  if (e.pulse_run) {
    j["pulse"] = {{"status", Name(e.pulse_status)}, {"message", e.pulse_message}};
    Json db = ToJson(e.dropback);
    db["value"] = db["dropback_over_q_ss_s"];
    db["unit"] = "s";
    db["dropback_loes_s"] = Value(e.dropback_loes_s);
    db["definition"] =
        "Gibson: the map's step held for hold_s then released; DB/q_ss and q_peak/q_ss";
    criteria["dropback"] = WithLevel(db, e.dropback_level);
  }
  j["criteria"] = criteria;
  return j;
}

}  // namespace adaptune
