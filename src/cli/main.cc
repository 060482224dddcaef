// adaptune: one executable, one subcommand per capability. main only parses and dispatches;
// every subcommand lives in its own cmd_*.cc and calls the library.
#include <iostream>

#include "adaptune/version.h"
#include "src/cli/common.h"

int main(int argc, char** argv) {
  using namespace adaptune::cli;
  CLI::App app{
      "adaptune: tuning and robustness assessment of MRAC with hedging and L1 adaptive "
      "augmentation of a short-period load-factor controller (Bierling et al.)"};
  app.set_version_flag("--version",
                       std::string(adaptune::kVersion) + " (" + adaptune::kGitCommit + ")");
  app.require_subcommand(1);
  RegisterSimulate(app);
  RegisterBench(app);
  RegisterTdm(app);
  RegisterCost(app);
  RegisterMargins(app);
  RegisterL1Cond(app);
  RegisterTune(app);
  RegisterMap(app);
  RegisterFrf(app);
  RegisterReproduce(app);
  RegisterReport(app);
  RegisterEquivalence(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  return ExitCode();
}
