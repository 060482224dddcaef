// adaptune equivalence: the paper's three equivalence claims (docs/model.md section 8) measured on
// the case (evaluators/equivalence.h), written as equivalence.json.
#include <chrono>
#include <iostream>

#include "adaptune/evaluators/equivalence.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct EquivalenceOptions {
  CaseOptions c;
  std::string out;
  double horizon = -1.0;
  CommonFlags f;
};

int RunEquivalence(const EquivalenceOptions& o) {
  const CaseConfig base = LoadCase(o.c);
  const double horizon = o.horizon < 0 ? base.sim.horizon : o.horizon;
  base.sim.CheckHorizon(horizon, o.horizon < 0 ? "sim.horizon" : "--horizon");
  OutputDir out(o.out);
  const auto t0 = std::chrono::steady_clock::now();
  const Json checks = EquivalenceChecks(base, horizon);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.Create();
  bool all = true;
  for (const auto& c : checks) all = all && c["holds"].get<bool>();
  Json j{{"horizon_s", horizon},
         {"checks", checks},
         {"all_hold", all},
         {"provenance", Provenance(base)}};
  StampResult(&j, formats::kEquivalence, wall);
  out.WriteJson("equivalence.json", j);
  for (const auto& c : checks)
    std::cout << c["id"].get<std::string>() << ": " << (c["holds"].get<bool>() ? "holds" : "FAILS")
              << ", max |nz difference| " << c["max_abs_difference"]["nz"].get<double>() << " g\n";
  std::cout << "wrote " << out.Path("equivalence.json") << "\n";
  // A claim that does not hold is a failed verification (the file is written).
  return all ? 0 : kExitInfeasible;
}

}  // namespace

void RegisterEquivalence(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<EquivalenceOptions>();
  CLI::App* sub = app.add_subcommand(
      "equivalence", "measure the paper's equivalence claims (docs/model.md section 8)");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--horizon", o->horizon, "run length in s (default sim.horizon)")
      ->check(FiniteIn(1e-9, 1e9));
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, false, "", "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return RunEquivalence(*o); }); });
}

}  // namespace adaptune::cli
