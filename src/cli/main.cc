// adaptune: one executable, one subcommand per capability. main only parses and dispatches;
// every subcommand lives in its own cmd_*.cc and calls the library.
#include <iostream>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "adaptune/version.h"
#include "src/cli/common.h"

int main(int argc, char** argv) {
  using namespace adaptune::cli;
#ifdef __GLIBC__
  // Every simulation allocates its trajectory (a few hundred kB) and frees it at the end. With
  // glibc's adaptive thresholds those blocks go back to the kernel and come back as fresh page
  // faults on every run (10-30 % of a 25 s run, and contention between tuner threads); keep
  // them in the process instead.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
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
