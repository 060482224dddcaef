// A consumer of the installed adaptune package: loads the paper case, computes L1's tuning cost
// J on the case's tuning command and writes it, with its provenance, as OUT/cost.json (the same
// file `adaptune cost --controller l1 --out OUT` writes, to compare against).
//   consumer OUT [CONFIG]       CONFIG defaults to the installed paper.json
#include <adaptune/evaluators/tracking_cost.h>
#include <adaptune/report/output.h>
#include <adaptune/src/config.h>
#include <adaptune/src/controllers/registry.h>
#include <adaptune/version.h>

#include <exception>
#include <iostream>

#include "src/config.h"  // the consumer's own, at a path that adaptune's headers also have

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::cerr << "usage: consumer OUT [CONFIG]\n";
    return 2;
  }
  try {
    const adaptune::CaseConfig cfg = adaptune::LoadConfig(argc == 3 ? argv[2] : ADAPTUNE_CASE);
    const adaptune::ControllerKind kind = adaptune::ParseController("l1");
    const adaptune::CostTerms c = adaptune::TuningCost(cfg, kind);
    adaptune::OutputDir out(argv[1]);
    out.Create();
    adaptune::Json j = adaptune::ToJson(c);
    j["controller"] = adaptune::Name(kind);
    j["provenance"] = adaptune::Provenance(cfg);
    out.WriteJson("cost.json", j);
    std::cout << "adaptune " << adaptune::kVersion << ": l1 J = " << adaptune::Sig(c.J, 17)
              << " (beside " << consumer::kOwnConfig << ")\n";
    return c.diverged ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "consumer: " << e.what() << "\n";
    return 1;
  }
}
