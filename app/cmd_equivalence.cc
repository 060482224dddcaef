// adaptune equivalence: the paper's three equivalence claims (docs/model.md section 8) measured on
// the case (evaluators/equivalence.h), written as equivalence.json.
#include <iostream>

#include "app/common.h"
#include "evaluators/equivalence.h"

namespace adaptune::cli {
namespace {

struct EquivalenceOptions {
  CaseOptions c;
  std::string out;
  double horizon = -1.0;
};

int RunEquivalence(const EquivalenceOptions& o) {
  const CaseConfig base = LoadCase(o.c);
  const double horizon = o.horizon < 0 ? base.sim.horizon : o.horizon;
  Require(horizon > 0 && horizon >= 10 * base.sim.dt, "--horizon", horizon, "--horizon >= 10 dt");
  OutputDir out(o.out);
  const Json checks = EquivalenceChecks(base, horizon);
  out.Create();
  bool all = true;
  for (const auto& c : checks) all = all && c["holds"].get<bool>();
  out.WriteJson("equivalence.json", Json{{"horizon_s", horizon},
                                         {"checks", checks},
                                         {"all_hold", all},
                                         {"provenance", Provenance(base)}});
  for (const auto& c : checks)
    std::cout << c["id"].get<std::string>() << ": " << (c["holds"].get<bool>() ? "holds" : "FAILS")
              << ", max |nz difference| " << c["max_abs_difference"]["nz"].get<double>() << " g\n";
  std::cout << "wrote " << out.Path("equivalence.json") << "\n";
  return all ? 0 : kExitRuntime;
}

}  // namespace

void RegisterEquivalence(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<EquivalenceOptions>();
  CLI::App* sub = app.add_subcommand(
      "equivalence", "measure the paper's equivalence claims (docs/model.md section 8)");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--horizon", o->horizon, "run length in s (default sim.horizon)")
      ->check(FiniteIn(1e-9, 1e9));
  sub->add_option("--out", o->out, "output directory")->required();
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return RunEquivalence(*o); }); });
}

}  // namespace adaptune::cli
