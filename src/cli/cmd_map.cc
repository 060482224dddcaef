// PLACEHOLDER: replaced by the real subcommand in this session's work on its issue.
#include <iostream>

#include "src/cli/common.h"

namespace adaptune::cli {

void RegisterMap(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("map", "(being built)");
  sub->allow_extras();
  sub->callback([] {
    std::cerr << "adaptune map: not built yet\n";
    ExitCode() = 3;
  });
}

}  // namespace adaptune::cli
