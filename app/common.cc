#include "app/common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace adaptune::cli {

namespace fs = std::filesystem;

void AddCaseOptions(CLI::App* app, CaseOptions* o) {
  app->add_option("--config", o->config, "case configuration (JSON)")->capture_default_str();
  app->add_option("--set", o->sets,
                  "override a config value by dotted path: --set plant.Ma=-0.3 "
                  "--set mrac.gamma=[2e-6,1e-6,1e-6] (repeatable)")
      ->allow_extra_args(false);
}

CaseConfig LoadCase(const CaseOptions& o) { return LoadConfig(o.config, o.sets); }

int Guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const ConfigError& e) {
    std::cerr << "adaptune: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "adaptune: failed: " << e.what() << "\n";
    return kExitRuntime;
  }
}

}  // namespace adaptune::cli
