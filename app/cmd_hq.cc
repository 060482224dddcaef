// adaptune hq: the handling-qualities criteria of MIL-STD-1797A / MIL-HDBK-1797 for each
// controller (docs/model.md section 19): LOES fits of q/r and nz/r, CAP, equivalent time delay,
// bandwidth and phase delay, Gibson's dropback; nominal and at given delays or at each
// controller's HQ delay margins. Writes hq.json, hq.csv, loes.csv and the CAP, bandwidth and
// LOES-fit charts.
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <iostream>
#include <memory>
#include <sstream>

#include "adaptune/evaluators/hq_criteria.h"
#include "adaptune/evaluators/time_delay_margin.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct HqOptions {
  CaseOptions c;
  std::string controllers;          // not given: every registered controller
  std::vector<std::string> delays;  // extra delays (s): comma-separated lists, repeatable
  bool at_hq_margins = false;
  CommonFlags f;
  int threads = 0;
  std::string out;
  CLI::App* sub = nullptr;
};

std::string Cell(const Json& v) { return v.is_number() ? Csv(v.get<double>()) : "nan"; }

// One row per evaluation (the figures plot from it).
std::string HqCsv(const std::vector<Json>& evals) {
  std::ostringstream csv;
  csv << "controller,label,delay_s,nominal,loes_status,omega_sp_rad_s,zeta_sp,one_over_T_theta2,"
         "tau_e_s,fit_cost,cap,cap_level,tau_e_level,omega_bw_rad_s,tau_p_s,bandwidth_level,"
         "db_over_qss_s,qpeak_over_qss,dropback_level\n";
  for (const Json& e : evals) {
    const Json& c = e["criteria"];
    const auto level = [](const Json& k) {
      return k["level"].is_number() ? k["level"].dump() : "";
    };
    csv << e["controller"].get<std::string>() << ",\"" << e["label"].get<std::string>() << "\","
        << Csv(e["delay_s"].get<double>()) << "," << (e["label"] == "nominal" ? 1 : 0) << ","
        << e["loes"]["status"].get<std::string>() << "," << Cell(e["loes"]["omega_sp_rad_s"]) << ","
        << Cell(e["loes"]["zeta_sp"]) << "," << Cell(e["loes"]["one_over_T_theta2"]) << ","
        << Cell(e["loes"]["tau_e_s"]) << "," << Cell(e["loes"]["fit_cost"]) << ","
        << Cell(c["cap"]["value"]) << "," << level(c["cap"]) << "," << level(c["tau_e"]) << ","
        << Cell(c["bandwidth"]["omega_bw_rad_s"]) << "," << Cell(c["bandwidth"]["phase_delay_s"])
        << "," << level(c["bandwidth"]) << "," << Cell(c["dropback"]["value"]) << ","
        << Cell(c["dropback"]["q_peak_over_q_ss"]) << "," << level(c["dropback"]) << "\n";
  }
  return csv.str();
}

// The points of one controller in hq.csv: filled for the nominal evaluation, open for the
// delayed ones (joined by a thin line in delay order).
std::string Markers(const std::string& csv, const std::vector<ControllerKind>& kinds,
                    const std::string& x, const std::string& y) {
  std::ostringstream g;
  for (ControllerKind k : kinds) {
    const std::string sel = "strcol('controller') eq " + GnuplotString(Name(k));
    g << ", " << GnuplotFile(csv) << " using (" << sel << " ? column('" << x << "') : NaN):(" << sel
      << " ? column('" << y << "') : NaN) with linespoints lw 0.8 dt 2 pt 6 ps 1.3 lc rgb '"
      << ControllerColour(k) << "' notitle"
      << ", " << GnuplotFile(csv) << " using (" << sel << " && column('nominal') == 1 ? column('"
      << x << "') : NaN):(column('" << y << "')) with points pt 7 ps 1.8 "
      << "lc rgb '" << ControllerColour(k) << "' title " << GnuplotString(Name(k)) << " noenhanced";
  }
  return g.str();
}

std::string Bound(const std::optional<double>& v, double fallback) {
  return FormatNumber(v ? *v : fallback);
}

// The charts' ranges: the boundaries' own, widened to every plotted marker.
struct Extent {
  double lo, hi;
  void Take(const Json& v, double margin, bool log) {
    if (!v.is_number()) return;
    const double x = v.get<double>();
    if (!std::isfinite(x) || (log && x <= 0.0)) return;
    lo = std::min(lo, log ? x / margin : x - margin);
    hi = std::max(hi, log ? x * margin : x + margin);
  }
};

std::string CapChart(const HqParams& hp, const std::string& csv, const std::vector<Json>& rows,
                     const std::vector<ControllerKind>& kinds) {
  Extent x{0.1, 10.0}, y{0.01, 100.0};
  for (const Json& e : rows) {
    x.Take(e["criteria"]["cap"]["zeta_sp"], 1.3, true);
    y.Take(e["criteria"]["cap"]["value"], 1.3, true);
  }
  const double x0 = x.lo, x1 = x.hi, y0 = y.lo, y1 = y.hi;
  std::ostringstream g;
  // reset: nothing of the chart drawn before it (reset keeps the terminal and the output).
  g << "reset\nset datafile separator ','\nset datafile columnheaders\nset logscale xy\nset grid\n"
    << "set xrange [" << x0 << ":" << x1 << "]\nset yrange [" << y0 << ":" << y1 << "]\n"
    << "set xlabel 'zeta_{sp} (LOES of q/r)'\nset ylabel 'CAP = omega_{sp}^2 / (n/alpha) "
       "(1/(g s^2))'\n"
    << "set title "
    << GnuplotString("CAP against short-period damping, Category " + hp.category +
                     " level boundaries (filled: nominal; open: with delay)")
    << "\nset key outside right\n";
  const char* dash[] = {"1", "2", "4"};
  for (size_t k = 0; k < hp.levels.cap.size(); ++k) {
    const CapRegion& r = hp.levels.cap[k];
    g << "set object " << k + 1 << " rect from " << Bound(r.zeta_min, x0) << ","
      << Bound(r.cap_min, y0) << " to " << Bound(r.zeta_max, x1) << "," << Bound(r.cap_max, y1)
      << " fs empty border lc rgb 'gray30' lw 2 dt " << dash[k % 3] << "\n"
      << "set label " << k + 1 << " 'Level " << k + 1 << "' at " << Bound(r.zeta_min, x0)
      << "*1.05," << Bound(r.cap_max, y1) << "/1.25 textcolor rgb 'gray30'\n";
  }
  g << "plot NaN notitle" << Markers(csv, kinds, "zeta_sp", "cap") << "\n"
    << "unset object\nunset label\nunset logscale xy\n";
  return g.str();
}

std::string BandwidthChart(const HqParams& hp, const std::string& csv,
                           const std::vector<Json>& rows,
                           const std::vector<ControllerKind>& kinds) {
  Extent x{0.0, 12.0}, y{0.0, 0.3};
  for (const Json& e : rows) {
    x.Take(e["criteria"]["bandwidth"]["omega_bw_rad_s"], 0.5, false);
    y.Take(e["criteria"]["bandwidth"]["phase_delay_s"], 0.05, false);
  }
  const double x1 = x.hi, y1 = y.hi;
  std::ostringstream g;
  // reset: nothing of the chart drawn before it (reset keeps the terminal and the output).
  g << "reset\nset datafile separator ','\nset datafile columnheaders\nset grid\n"
    << "set xrange [0:" << x1 << "]\nset yrange [0:" << y1 << "]\n"
    << "set xlabel 'omega_{BW,theta} (rad/s)'\nset ylabel 'phase delay tau_p (s)'\n"
    << "set title "
    << GnuplotString("Pitch-attitude bandwidth and phase delay, Category " + hp.category +
                     " boundaries (level k below and right of its line)")
    << "\nset key outside right\n";
  int arrow = 0;
  const char* dash[] = {"1", "2", "4"};
  for (size_t k = 0; k < hp.levels.bandwidth.size(); ++k) {
    const auto& pts = hp.levels.bandwidth[k].tau_p_max;
    auto seg = [&](double a, double b, double c, double d) {
      g << "set arrow " << ++arrow << " from " << a << "," << b << " to " << c << "," << d
        << " nohead lw 2 lc rgb 'gray30' dt " << dash[k % 3] << "\n";
    };
    seg(pts.front().first, 0.0, pts.front().first, pts.front().second);
    for (size_t i = 0; i + 1 < pts.size(); ++i)
      seg(pts[i].first, pts[i].second, pts[i + 1].first, pts[i + 1].second);
    if (pts.back().first < x1) seg(pts.back().first, pts.back().second, x1, pts.back().second);
    g << "set label " << k + 1 << " 'Level " << k + 1 << "' at " << pts.front().first + 0.1 << ","
      << pts.front().second / 2 << " textcolor rgb 'gray30'\n";
  }
  g << "plot NaN notitle" << Markers(csv, kinds, "omega_bw_rad_s", "tau_p_s") << "\n"
    << "unset arrow\nunset label\n";
  return g.str();
}

// The nominal q/r of each controller, measured (trusted points; phase on the desired loop's
// branch) and its LOES, on the frf grid: what the fit's mismatch is made of.
std::string LoesCsv(const std::vector<const HqEvaluation*>& nominal) {
  std::ostringstream csv;
  csv << "controller,omega_rad_s,q_r_db,q_r_deg,loes_db,loes_deg\n";
  for (const HqEvaluation* e : nominal) {
    const bool fitted = e->loes_q.status != LoesStatus::kInsufficientData;
    std::vector<std::complex<double>> l;
    for (double w : e->omega) l.push_back(e->loes_q.model.At(w));
    const std::vector<double> l_deg = UnwrappedPhaseDeg(l);
    for (size_t i = 0; i < e->omega.size(); ++i) {
      const double w = e->omega[i];
      csv << Name(e->kind) << ',' << Csv(w) << ',' << Csv(e->theta_db[i] + 20.0 * std::log10(w))
          << ',' << Csv(e->theta_deg[i] + 90.0) << ','
          << (fitted ? Csv(20.0 * std::log10(std::abs(l[i]))) : "nan") << ','
          << (fitted ? Csv(l_deg[i]) : "nan") << '\n';
    }
  }
  return csv.str();
}

std::string LoesChart(const std::string& csv, const std::vector<ControllerKind>& kinds) {
  std::ostringstream g;
  const auto series = [&](const std::string& col, const std::string& style, bool title) {
    std::ostringstream p;
    for (ControllerKind k : kinds) {
      const std::string sel = "strcol('controller') eq " + GnuplotString(Name(k));
      p << (p.tellp() > 0 ? ", " : "") << GnuplotFile(csv) << " using 'omega_rad_s':(" << sel
        << " ? column('" << col << "') : NaN) with " << style << " lc rgb '" << ControllerColour(k)
        << "' " << (title ? "title " + GnuplotString(Name(k)) + " noenhanced" : "notitle");
    }
    return p.str();
  };
  // reset: nothing of the chart drawn before it (reset keeps the terminal and the output).
  g << "reset\nset datafile separator ','\nset datafile columnheaders\nset grid\nset logscale x\n"
    << "set multiplot layout 2,1 title 'q/r at the nominal delay: measured (points, trusted "
       "coherence) and its LOES (lines)'\n"
    << "set key outside right\nset ylabel 'magnitude (dB)'\nunset xlabel\n"
    << "plot " << series("q_r_db", "points pt 7 ps 0.5", true) << ", "
    << series("loes_db", "lines lw 2", false) << "\n"
    << "set ylabel 'phase (deg)'\nset xlabel 'omega (rad/s)'\n"
    << "plot " << series("q_r_deg", "points pt 7 ps 0.5", true) << ", "
    << series("loes_deg", "lines lw 2", false) << "\n"
    << "unset multiplot\nunset logscale x\n";
  return g.str();
}

std::vector<std::string> WriteFigures(const OutputDir& out, const HqParams& hp,
                                      const std::vector<Json>& rows,
                                      const std::vector<ControllerKind>& kinds) {
  const std::string csv = out.Path("hq.csv");
  const std::vector<std::pair<std::string, std::string>> figs = {
      {"cap_zeta", CapChart(hp, csv, rows, kinds)},
      {"bandwidth_phase_delay", BandwidthChart(hp, csv, rows, kinds)},
      {"loes_fit", LoesChart(out.Path("loes.csv"), kinds)}};
  return DrawPngAndSvg(out, figs, "1100,800");
}

int Run(const HqOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const HqParams hp = ReadHqParams(cfg);
  const FrfParams fp = ReadFrf(cfg);
  const MapParams mp = ReadMapParams(cfg);
  CheckPulseRun(cfg, hp, mp);
  std::vector<ControllerKind> kinds = AllControllers();
  if (o.sub->count("--controllers") > 0) kinds = ParseControllerList(o.controllers);
  std::string delay_list;  // --delays 0.1,0.2 --delays 0.3: one list
  for (const std::string& d : o.delays) delay_list += (delay_list.empty() ? "" : ",") + d;
  const std::vector<double> delays = o.sub->count("--delays") > 0
                                         ? ParseNumberList(delay_list, "--delays", 0.0, 1e6)
                                         : std::vector<double>{};
  for (size_t i = 0; i < delays.size(); ++i) {
    const double d = delays[i];
    Require(d <= cfg.tdm.max_delay, "--delays", d,
            "--delays <= tdm.max_delay = " + FormatNumber(cfg.tdm.max_delay));
    RequireThat(std::find(delays.begin(), delays.begin() + i, d) == delays.begin() + i, "--delays",
                FormatNumber(d) + " is given twice");
  }
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0 (0: all cores)");
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
  // The HQ delay margins first (each a scan of map steps), then every evaluation.
  std::vector<HqDelayMargin> margins(o.at_hq_margins ? kinds.size() : 0);
  arena.execute([&] {
    tbb::parallel_for(size_t{0}, margins.size(),
                      [&](size_t i) { margins[i] = HqDelayMargins(cfg, kinds[i]); });
  });
  std::vector<HqStudyItem> items;
  std::vector<size_t> owner;  // index into kinds
  for (size_t i = 0; i < kinds.size(); ++i) {
    std::vector<std::pair<double, std::string>> at{{cfg.input.tau, "nominal"}};
    for (double d : delays) at.push_back({d, "delay " + FormatNumber(d) + " s"});
    if (o.at_hq_margins)
      for (int L = 1; L <= 3; ++L) {
        const auto& m = margins[i].margin_s[L - 1];
        if (!m) continue;
        const std::string what = "HQ delay margin level " + std::to_string(L);
        bool merged = false;
        for (auto& [d, label] : at)
          if (d == *m && label.rfind("HQ delay margin", 0) == 0) {
            label += "/" + std::to_string(L);  // no comma: hq.csv is read by gnuplot
            merged = true;
          }
        if (!merged) at.push_back({*m, what});
      }
    // Nominal first, then the delays in ascending order (the charts join them in this order).
    std::stable_sort(at.begin() + 1, at.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [d, label] : at) {
      items.push_back({kinds[i], d, label});
      owner.push_back(i);
    }
  }
  const std::vector<HqEvaluation> evals = arena.execute([&] { return HqStudy(cfg, hp, items); });

  out.Create();
  Json controllers = Json::object();
  std::vector<Json> rows;
  std::vector<std::string> names;
  for (size_t i = 0; i < kinds.size(); ++i) names.push_back(Name(kinds[i]));
  for (size_t k = 0; k < evals.size(); ++k) {
    const Json e = ToJson(evals[k]);
    rows.push_back(e);
    const std::string name = Name(kinds[owner[k]]);
    if (!controllers.contains(name)) {
      controllers[name] = e;
      controllers[name]["delayed"] = Json::array();
      if (o.at_hq_margins) {
        controllers[name]["hq_delay_margin_s"] = margins[owner[k]].MarginJson();
        controllers[name]["hq_delay_margin"] = ToJson(margins[owner[k]]);
      }
    } else {
      controllers[name]["delayed"].push_back(e);
    }
  }
  const PlantParams truth = MakeCell(cfg, mp, {}, {}).truth;
  Json j{{"controllers", controllers},
         {"order", names},
         {"n_alpha_g_per_rad", LoadFactorPerAlpha(truth)},
         {"scenario",
          {{"plant", "the map's nominal truth plant (plant with map.pitch_break)"},
           {"pitch_break", truth.pitch_break},
           {"chirp", "the frf section's chirp on the same loop"},
           {"pulse_step_time_s", mp.step_time},
           {"pulse_amplitude_g", mp.step_amplitude},
           {"pulse_release_s", mp.step_time + hp.hold_s},
           {"pulse_horizon_s", mp.step_time + hp.hold_s + hp.after_release_s}}},
         {"hq_criteria", ToJson(hp)},
         {"frf", ToJson(fp)},
         {"provenance", Provenance(cfg)}};
  StampResult(&j, formats::kHq,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  j["timing"]["threads"] = o.threads > 0 ? o.threads : tbb::this_task_arena::max_concurrency();
  out.WriteJson("hq.json", j);
  out.WriteText("hq.csv", HqCsv(rows));
  std::vector<const HqEvaluation*> nominal;
  for (size_t k = 0; k < evals.size(); ++k)
    if (k == 0 || owner[k] != owner[k - 1]) nominal.push_back(&evals[k]);
  out.WriteText("loes.csv", LoesCsv(nominal));
  std::vector<std::string> figs;
  if (WillPlot(o.f.plot, "hq")) figs = WriteFigures(out, hp, rows, kinds);
  for (const auto& e : evals) std::cout << e.Brief() << "\n";
  std::cout << "wrote " << out.Path("hq.json") << ", hq.csv, loes.csv";
  for (const auto& f : figs) std::cout << ", " << f;
  std::cout << "\n";
  return 0;
}

}  // namespace

void RegisterHq(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<HqOptions>();
  CLI::App* sub = app.add_subcommand(
      "hq",
      "handling-qualities criteria (MIL-STD-1797A): LOES fit, CAP, tau_e, bandwidth and phase "
      "delay, Gibson dropback, with levels");
  o->sub = sub;
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controllers", o->controllers,
                  "comma-separated registered controllers (default: all)");
  sub->add_option("--delays", o->delays,
                  "comma-separated pure delays input.tau (s) evaluated besides the nominal one "
                  "(repeatable)")
      ->type_name("SECONDS,...")
      ->check(NonEmpty());
  sub->add_flag("--at-hq-margins", o->at_hq_margins,
                "also evaluate each controller at its HQ delay margins (levels 1, 2, 3)");
  sub->add_option("--threads", o->threads, "worker threads (0: all cores)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, true, "the CAP, bandwidth and LOES-fit charts (.png, .svg)", "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
