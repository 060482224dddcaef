// PLACEHOLDER: replaced by the real subcommand in this session's work on its issue.
#include <iostream>

#include "src/cli/common.h"

namespace adaptune::cli {

void RegisterL1Cond(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("l1cond", "(being built)");
  sub->allow_extras();
  sub->callback([] {
    std::cerr << "adaptune l1cond: not built yet\n";
    ExitCode() = 3;
  });
}

}  // namespace adaptune::cli
