// adaptune l1cond: the L1 stability condition (docs/model.md section 16; paper eq. 16, 17, 24, 25)
// for MRAC's and L1's input dynamics, as DIR/l1cond.json.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "adaptune/evaluators/l1_condition.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct L1CondOptions {
  CaseOptions c;
  std::string out;
  CommonFlags f;
  L1NormOptions norm;
};

int Run(const L1CondOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  Require(o.norm.rel_tol > 0.0 && o.norm.rel_tol < 1.0, "--rel-tol", o.norm.rel_tol,
          "0 < --rel-tol < 1");
  Require(o.norm.max_rotation > 0.0 && o.norm.max_rotation <= 1.0, "--max-rotation",
          o.norm.max_rotation, "0 < --max-rotation <= 1");
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  const L1ConditionReport rep = L1Condition(cfg, o.norm);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Json j = ToJson(rep);
  j["settings"] = {{"max_rotation_rad", o.norm.max_rotation},
                   {"max_step_s", o.norm.max_step},
                   {"rel_tol", o.norm.rel_tol},
                   {"max_time_s", o.norm.max_time}};
  j["provenance"] = Provenance(cfg);
  StampResult(&j, formats::kL1Cond, wall);
  out.Create();
  out.WriteJson("l1cond.json", j);

  char line[256];
  std::printf("alpha = sum theta_max = %.6g, lambda_max/lambda_min = %.6g, k = %.6g rad/s\n",
              rep.alpha, rep.lambda_ratio, rep.k);
  std::printf("||H||_L1 = %.6g (rows nz %.6g, q %.6g, eI %.6g)\n", rep.H.norm, rep.H.rows[0],
              rep.H.rows[1], rep.H.rows[2]);
  std::printf("%-15s %10s %10s %14s %10s %16s %10s\n", "input dynamics", "bandwidth", "||G||_L1",
              "eq.16 value", "< 1?", "||C-1||_L1", "eq.24");
  for (const auto& c : rep.cases) {
    std::snprintf(line, sizeof line, "%-15s %10.4g %10.5g %14.5g %10s %16.5g %10.5g %s\n",
                  c.name.c_str(), c.filter_bandwidth_rad_s, c.G.norm, c.known,
                  c.known_satisfied() ? "yes" : "no", c.C_minus_1.norm, c.unknown,
                  c.unknown_satisfied() ? "(< 1)" : "(not < 1)");
    std::cout << line;
  }
  std::cout << "(bandwidth 0: no L1 filter; every norm converged to its tail bound: " << ([&] {
    bool all = rep.H.converged;
    for (const auto& c : rep.cases) all = all && c.G.converged && c.C_minus_1.converged;
    return all ? "yes" : "NO";
  }()) << ")\nwrote "
            << out.Path("l1cond.json") << " in " << wall << " s\n";
  return 0;
}

}  // namespace

void RegisterL1Cond(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<L1CondOptions>();
  CLI::App* sub = app.add_subcommand(
      "l1cond", "L1 stability condition (eq. 16, 24) for MRAC's and L1's input dynamics");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, false, "", "");
  sub->add_option("--rel-tol", o->norm.rel_tol,
                  "stop each L1-norm integral when its rigorous tail bound is below this fraction")
      ->check(FiniteIn(1e-15, 0.5))
      ->capture_default_str();
  sub->add_option("--max-rotation", o->norm.max_rotation,
                  "grid step as the phase (rad) the fastest mode turns per step")
      ->check(FiniteIn(1e-9, 1.0))
      ->capture_default_str();
  sub->add_option("--max-steps", o->norm.max_steps,
                  "resource cap: steps of each L1-norm integral before it gives up (not "
                  "converged)")
      ->check(IntegerIn(1, 1000000000))
      ->capture_default_str();
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
