// adaptune cost: the tuning cost J of one controller (docs/model.md section 11), as DIR/cost.json.
#include <chrono>
#include <iostream>

#include "adaptune/evaluators/tracking_cost.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct CostOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string out;
  CommonFlags f;
};

int Run(const CostOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const ControllerKind kind = ParseController(o.controller);
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  const CostTerms c = TuningCost(cfg, kind);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Json j = ToJson(c);
  j["controller"] = Name(kind);
  j["command"] = ToJson(cfg.command);
  j["horizon_s"] = cfg.sim.horizon;
  j["weights"] = {{"w_inf", cfg.cost.w_inf},
                  {"w_2", cfg.cost.w_2},
                  {"w_u", cfg.cost.w_u},
                  {"diverged_penalty", cfg.cost.diverged_penalty}};
  j["provenance"] = Provenance(cfg);
  StampResult(&j, formats::kCost, wall);
  out.Create();
  out.WriteJson("cost.json", j);
  std::cout << Name(kind) << ": J = " << c.J << " (linf " << c.linf << ", rms " << c.rms
            << ", control " << c.control << ")"
            << (c.diverged ? "; DIVERGED at t = " + FormatNumber(c.survived_s) + " s" : "")
            << "\nwrote " << out.Path("cost.json") << "\n";
  return 0;
}

}  // namespace

void RegisterCost(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<CostOptions>();
  CLI::App* sub = app.add_subcommand(
      "cost", "tuning cost J = w_inf max|e| + w_2 rms(e) + w_u rms(u - u_ideal)/max|u_ideal|");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "one of " + ControllerNames())
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, false, "", "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
