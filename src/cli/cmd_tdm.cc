// adaptune tdm: the time-delay margin by simulation (MODEL.md section 12), as DIR/tdm.json.
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <sstream>

#include "evaluators/time_delay_margin.h"
#include "src/cli/common.h"

namespace adaptune::cli {
namespace {

struct TdmOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string out;
  bool check = false;
  double required = std::numeric_limits<double>::quiet_NaN();  // s; NaN: tdm.required
};

Json SearchSettings(const TdmParams& t) {
  return Json{{"horizon_s", t.horizon},       {"window_s", t.window},
              {"quiet_g", t.quiet_g},         {"scan_step_s", t.scan_step},
              {"resolution_s", t.resolution}, {"max_delay_s", t.max_delay},
              {"required_s", t.required},     {"pitch_break", t.pitch_break}};
}

// Six significant digits for the console (the JSON keeps every digit).
int Run(const TdmOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const ControllerKind kind = ParseController(o.controller);
  const bool given = !std::isnan(o.required);
  RequireThat(!given || o.check, "--required", "only meaningful with --check");
  Require(!given || o.required >= 0.0, "--required", o.required, "--required >= 0");
  const double required = given ? o.required : cfg.tdm.required;
  const std::string required_field = given ? "--required" : "tdm.required";
  Require(required <= cfg.tdm.max_delay, required_field, required,
          required_field + " <= tdm.max_delay = " + FormatNumber(cfg.tdm.max_delay));
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  Json result;
  std::string summary;
  if (o.check) {
    const TdmCheck c = CheckDelayMargin(cfg, kind, required);
    result = ToJson(c);
    summary = c.satisfied ? "stable for every scanned delay up to " + Sig(required, 6) + " s"
                          : "NOT stable up to " + Sig(required, 6) + " s: margin " +
                                Sig(c.margin_s, 6) + " s";
    summary += " (" + std::to_string(c.simulations()) + " simulations)";
  } else {
    const TdmResult r = TimeDelayMargin(cfg, kind);
    result = ToJson(r);
    summary = "time-delay margin " + (r.at_least ? ">= " : std::string()) + Sig(r.margin_s, 6) +
              " s (" + std::to_string(r.simulations()) + " simulations)";
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  result["controller"] = Name(kind);
  result["mode"] = o.check ? "check" : "search";
  result["plant"] = kind == ControllerKind::kDesired
                        ? "desired plant (design coefficients, no pitch break, lambda = 1)"
                        : std::string("case plant, pitch break ") +
                              (cfg.tdm.pitch_break ? "on" : "off") + " (tdm.pitch_break)";
  result["settings"] = SearchSettings(cfg.tdm);
  result["wall_time_s"] = wall;
  result["provenance"] = Provenance(cfg);
  out.Create();
  out.WriteJson("tdm.json", result);
  std::cout << Name(kind) << ": " << summary << " in " << Sig(wall, 6) << " s\nwrote "
            << out.Path("tdm.json") << "\n";
  return 0;
}

}  // namespace

void RegisterTdm(CLI::App& app) {
  auto o = std::make_shared<TdmOptions>();
  CLI::App* sub = app.add_subcommand(
      "tdm", "time-delay margin by simulation: scan in tdm.scan_step, bisect to tdm.resolution");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "desired, baseline, mrac or l1")
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->required();
  sub->add_flag("--check", o->check,
                "the tuner's cheaper question: stable for every scanned delay up to "
                "tdm.required? (bisects only when it is not)");
  sub->add_option("--required", o->required,
                  "with --check: the required margin in s (default tdm.required)");
  sub->callback([o] { ExitCode() = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
