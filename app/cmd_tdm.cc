// adaptune tdm: the time-delay margin by simulation and the handling-qualities delay margin
// (docs/model.md, section 12), as DIR/tdm.json; --strip adds the stability strip.
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <sstream>

#include "adaptune/evaluators/time_delay_margin.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct TdmOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string out;
  bool check = false;
  double required = std::numeric_limits<double>::quiet_NaN();  // s; NaN: tdm.required
  std::string strip;                                           // MIN:MAX:N, empty: none
  CommonFlags f;
};

Json SearchSettings(const TdmParams& t) {
  return Json{{"horizon_s", t.horizon},
              {"first_window_s", {t.first_window.begin, t.first_window.end}},
              {"last_window_s", {t.last_window.begin, t.last_window.end}},
              {"quiet_g", t.quiet_g},
              {"scan_step_s", t.scan_step},
              {"resolution_s", t.resolution},
              {"max_delay_s", t.max_delay},
              {"required_s", t.required},
              {"pitch_break", t.pitch_break},
              {"hq_grid_s", t.hq_grid}};
}

// The unstable stretches of a strip: [first, last] delay of each run of unstable verdicts.
Json StripSummary(const std::vector<DelayVerdict>& strip, const std::string& spec) {
  Json pockets = Json::array();
  int unstable = 0;
  for (size_t i = 0; i < strip.size(); ++i) {
    if (strip[i].stable) continue;
    ++unstable;
    size_t j = i;
    while (j + 1 < strip.size() && !strip[j + 1].stable) ++j;
    pockets.push_back({strip[i].tau, strip[j].tau});
    unstable += static_cast<int>(j - i);
    i = j;
  }
  Json first = nullptr;
  for (const auto& v : strip)
    if (!v.stable) {
      first = v.tau;
      break;
    }
  return Json{{"spec", spec},
              {"points", strip.size()},
              {"min_s", strip.front().tau},
              {"max_s", strip.back().tau},
              {"unstable", unstable},
              {"first_unstable_s", first},
              {"unstable_intervals_s", pockets},
              {"file", "strip.csv"}};
}

std::string StripCsv(const std::vector<DelayVerdict>& strip) {
  std::string s = "tau_s,stable,diverged,peak_first_g,peak_last_g\n";
  for (const auto& v : strip)
    s += FormatNumber(v.tau) + "," + (v.stable ? "1" : "0") + "," + (v.diverged ? "1" : "0") + "," +
         FormatNumber(v.peak_first) + "," + FormatNumber(v.peak_last) + "\n";
  return s;
}

// Two panels against the delay: the verdict, and peak_last / peak_first on a log axis (a
// diverged run has no peaks and is drawn at the top of the verdict panel only).
std::string StripScript(const std::string& csv, const std::string& png, const std::string& svg,
                        const std::string& title, double margin, const TdmParams& tdm) {
  const double quiet_g = tdm.quiet_g;
  const auto window = [](const TimeWindow& w) {
    return "[" + FormatNumber(w.begin) + "," + FormatNumber(w.end) + "] s";
  };
  std::ostringstream body;
  body << "set datafile separator ','\nset grid\nset key top left font 'Sans,9'\n"
       << "set multiplot layout 2,1 title " << GnuplotString(title) << "\n"
       << "set xlabel 'pure delay tau (s)'\nset ylabel 'verdict'\nset yrange [-0.2:1.2]\n"
       << "set ytics ('unstable' 0, 'stable' 1)\nset arrow 1 from " << margin << ", graph 0 to "
       << margin << ", graph 1 nohead dt 2 lc 'black'\n"
       << "plot " << GnuplotFile(csv) << " using 'tau_s':'stable' with steps lw 1.5 lc 'blue' "
       << "title 'verdict', '' using 'tau_s':(column('diverged') > 0 ? 0 : 1/0) with points pt 2 "
       << "lc 'red' title 'diverged'\n"
       << "unset ytics\nset ytics\nset autoscale y\nset logscale y\nset format y '%g'\n"
       << "set ylabel "
       << GnuplotString("peak |n_z| " + window(tdm.last_window) + " / peak " +
                        window(tdm.first_window))
       << "\n"
       << "plot " << GnuplotFile(csv)
       << " using 'tau_s':(column('diverged') > 0 || column('peak_first_g') "
       << "<= 0 ? 1/0 : column('peak_last_g')/column('peak_first_g')) with linespoints pt 7 ps 0.3 "
       << "lw 1 lc 'blue' title 'peak ratio (> 1: growing)', 1 with lines dt 2 lc 'red' title "
       << "'ratio 1', '' using 'tau_s':(column('peak_last_g') < " << quiet_g
       << " ? column('peak_last_g')/column('peak_first_g') : 1/0) with points pt 6 lc 'dark-green' "
       << "title 'last window quiet (stable)'\n"
       << "unset multiplot\n";
  return "set terminal pngcairo size 1100,700 font 'Sans,10'\nset output " +
         GnuplotFile(png + ".tmp") + "\n" + body.str() +
         "set terminal svg size 1100,700 font 'Sans,11' background '#ffffff'\n" + "set output " +
         GnuplotFile(svg + ".tmp") + "\n" + body.str();
}

// Six significant digits for the console (the JSON keeps every digit).
int Run(const TdmOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const ControllerKind kind = ParseController(o.controller);
  const bool given = !std::isnan(o.required);
  RequireThat(!given || o.check, "--required", "only meaningful with --check");
  Require(!given || (std::isfinite(o.required) && o.required >= 0.0), "--required", o.required,
          "--required >= 0");
  const double required = given ? o.required : cfg.tdm.required;
  const std::string required_field = given ? "--required" : "tdm.required";
  Require(required <= cfg.tdm.max_delay, required_field, required,
          required_field + " <= tdm.max_delay = " + FormatNumber(cfg.tdm.max_delay));
  const std::vector<double> strip_taus =
      o.strip.empty() ? std::vector<double>{}
                      : ParseDelayStrip(o.strip, cfg.tdm.max_delay, "--strip");
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  Json result;
  std::string summary;
  double margin_for_plot = 0.0;
  if (o.check) {
    const TdmCheck c = CheckDelayMargin(cfg, kind, required);
    result = ToJson(c);
    margin_for_plot = c.margin_s;
    summary = c.satisfied ? "stable for every scanned delay up to " + Sig(required, 6) + " s"
                          : "NOT stable up to " + Sig(required, 6) + " s: margin " +
                                Sig(c.margin_s, 6) + " s";
    summary += " (" + std::to_string(c.simulations()) + " simulations)";
  } else {
    const TdmResult r = TimeDelayMargin(cfg, kind);
    result = ToJson(r);
    margin_for_plot = r.margin_s;
    summary = "time-delay margin " + (r.at_least ? ">= " : std::string()) + Sig(r.margin_s, 6) +
              " s (" + std::to_string(r.simulations()) + " simulations)";
    const HqDelayMargin hq = HqDelayMargins(cfg, kind);
    result["hq_delay_margin_s"] = hq.MarginJson();
    result["hq_delay_margin"] = ToJson(hq);
    summary += "; HQ delay margin";
    for (int L = 1; L <= 3; ++L)
      summary += std::string(L == 1 ? " " : ", ") + "level " + std::to_string(L) + " " +
                 (hq.margin_s[L - 1]
                      ? (hq.at_least[L - 1] ? ">= " : "") + Sig(*hq.margin_s[L - 1], 6) + " s"
                      : std::string("none"));
  }
  std::vector<DelayVerdict> strip;
  if (!strip_taus.empty()) {
    strip = StabilityStrip(cfg, kind, strip_taus);
    result["strip"] = StripSummary(strip, o.strip);
    summary += "; strip " + o.strip + ": " +
               std::to_string(result["strip"]["unstable"].get<int>()) + " unstable of " +
               std::to_string(strip.size());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  result["controller"] = Name(kind);
  result["mode"] = o.check ? "check" : "search";
  result["plant"] = kind == ControllerKind::kDesired
                        ? "desired plant (design coefficients, no pitch break, lambda = 1)"
                        : std::string("case plant, pitch break ") +
                              (cfg.tdm.pitch_break ? "on" : "off") + " (tdm.pitch_break)";
  result["settings"] = SearchSettings(cfg.tdm);
  result["provenance"] = Provenance(cfg);
  StampResult(&result, formats::kTdm, wall);
  out.Create();
  if (!strip.empty()) {
    out.WriteText("strip.csv", StripCsv(strip));
    if (WillPlot(o.f.plot, "tdm")) {
      const std::string png = out.Path("strip.png"), svg = out.Path("strip.svg");
      RunGnuplot(StripScript(out.Path("strip.csv"), png, svg,
                             std::string(Name(kind)) + ": stability strip " + o.strip +
                                 " (dashed: margin found by the search)",
                             margin_for_plot, cfg.tdm),
                 out.dir(), {png, svg});
      result["strip"]["figures"] = {"strip.png", "strip.svg"};
    }
  }
  out.WriteJson("tdm.json", result);
  std::cout << Name(kind) << ": " << summary << " in " << Sig(wall, 6) << " s\nwrote "
            << out.Path("tdm.json") << (strip.empty() ? "" : ", " + out.Path("strip.csv")) << "\n";
  return 0;
}

}  // namespace

void RegisterTdm(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<TdmOptions>();
  CLI::App* sub = app.add_subcommand(
      "tdm", "time-delay margin by simulation: scan in tdm.scan_step, bisect to tdm.resolution");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "one of " + ControllerNames())
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  sub->add_flag("--check", o->check,
                "the tuner's cheaper question: stable for every scanned delay up to "
                "tdm.required? (bisects only when it is not)");
  sub->add_option("--required", o->required,
                  "with --check: the required margin in s (default tdm.required)")
      ->check(FiniteIn(0, 1e6));
  sub->add_option("--strip", o->strip,
                  "MIN:MAX:N: also run every one of N delays from MIN to MAX s and write "
                  "strip.csv and strip.png/.svg (the verdict and peak ratio against the delay)");
  AddCommonFlags(sub, &o->f, true, "the --strip figures strip.png and strip.svg", "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
