// adaptune: one executable, one subcommand per capability. main only parses and dispatches;
// every subcommand lives in its own cmd_*.cc and calls the library.
#include <iostream>
#include <set>
#include <string>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "adaptune/report/interrupt.h"
#include "adaptune/version.h"
#include "app/common.h"
#include "app/mpi.h"

int main(int argc, char** argv) {
  using namespace adaptune::cli;
  // Not under AddressSanitizer (gcc's __SANITIZE_ADDRESS__): its allocator replaces glibc's and
  // refuses every mallopt, and the warning would be an extra stderr line in every CLI test.
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
  // Every simulation allocates its trajectory (a few hundred kB) and frees it at the end. Above
  // glibc's mmap threshold (128 kB at start) such blocks are mapped and unmapped per run, and
  // trimming returns the heap's top to the kernel: fresh page faults on every run, which cost
  // 10-30 % of a 25 s run on this VM. Keep them in the process: 32 MiB is the largest mmap
  // threshold glibc accepts on 64-bit.
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1 || mallopt(M_TRIM_THRESHOLD, 256 << 20) != 1)
    std::cerr << "adaptune: warning: mallopt refused the allocation thresholds\n";
#endif
  // SIGINT / SIGTERM / SIGHUP: end the children and remove the temporaries, then die by it.
  adaptune::InstallInterruptHandlers();
  CLI::App app{
      "adaptune: tuning and robustness assessment of MRAC with hedging and L1 adaptive "
      "augmentation of a short-period load-factor controller (Bierling et al.)"};
  app.set_version_flag("--version",
                       std::string(adaptune::kVersion) + " (" + adaptune::kGitCommit + ")");
  app.require_subcommand(1);
  int exit_code = 0;
  RegisterSimulate(app, &exit_code);
  RegisterBench(app, &exit_code);
  RegisterTdm(app, &exit_code);
  RegisterCost(app, &exit_code);
  RegisterMargins(app, &exit_code);
  RegisterL1Cond(app, &exit_code);
  RegisterTune(app, &exit_code);
  RegisterMap(app, &exit_code);
  RegisterFrf(app, &exit_code);
  RegisterReproduce(app, &exit_code);
  RegisterReport(app, &exit_code);
  RegisterEquivalence(app, &exit_code);
  RegisterPareto(app, &exit_code);
  RegisterHq(app, &exit_code);
  RegisterMonteCarlo(app, &exit_code);
  RegisterWorstCase(app, &exit_code);
  RegisterMerge(app, &exit_code);
  app.footer(kExitCodesHelp);
  // Text flags get the name of what they take instead of CLI11's TEXT.
  const std::pair<const char*, const char*> kTextTypes[] = {{"--controller", "NAME"},
                                                            {"--controllers", "LIST"},
                                                            {"--set", "PATH=VALUE"},
                                                            {"--axis", "PATH=SPEC"},
                                                            {"--grid", "NAME"},
                                                            {"--strip", "MIN:MAX:N"},
                                                            {"--command", "SPEC"},
                                                            {"--profile", "NAME"},
                                                            {"--seed", "INT"},
                                                            {"--tuned", "CONTROLLER=PATH"},
                                                            {"--what", "{sim,cost,tdm_check,tdm}"},
                                                            {"--kernel", "{best,generic,avx512}"}};
  for (CLI::App* sub : app.get_subcommands({})) {
    sub->footer(kExitCodesHelp);
    for (CLI::Option* opt : sub->get_options())
      for (const auto& [flag, type] : kTextTypes)
        if (opt->check_lname(std::string(flag).substr(2)) && opt->get_type_name() == "TEXT")
          opt->type_name(type);
  }
  // Under mpirun (an MPI build): rank 0 runs the subcommand, the others serve its work items.
  // MPI is initialised only for the subcommands that distribute.
  static const std::set<std::string> distributed = {"tune", "pareto", "map", "montecarlo"};
  const std::string sub = argc > 1 ? argv[1] : "";
  mpi::Session mpi_session(&argc, &argv, mpi::Built() && distributed.count(sub) > 0);
  if (mpi::Size() > 1 && !mpi::Initialised()) {
    // Several copies of a command that would each run the whole job (and race for --out).
    if (mpi::Rank() == 0) {
      if (!mpi::Built())
        std::cerr << "adaptune: error: this adaptune is built without MPI "
                     "(-DADAPTUNE_WITH_MPI=ON); under mpirun with "
                  << mpi::Size() << " ranks every rank would run the whole job\n";
      else
        std::cerr << "adaptune: error: " << (sub.empty() ? "(no subcommand)" : sub)
                  << " runs in one process; under mpirun with " << mpi::Size()
                  << " ranks only tune, pareto, map and montecarlo distribute their work\n";
    }
    return mpi::Rank() == 0 ? kExitBadInput : 0;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other bad input: the flag, the value and the rule.
    // Every rank parsed the same command line: rank 0 says why, the others end quietly.
    if (mpi::Rank() != 0) return 0;
    // An unknown first word reads as "A subcommand is required": name the word instead.
    if (argc > 1 && argv[1][0] != '-' && app.get_subcommands().empty()) {
      std::cerr << "adaptune: error: \"" << argv[1]
                << "\" is not a subcommand (adaptune --help lists them)\n";
      return kExitBadInput;
    }
    // So does an unknown option before the subcommand: name it.
    if (argc > 1 && app.get_subcommands().empty()) {
      const std::string first = argv[1];
      if (app.get_option_no_throw(first.substr(0, first.find('='))) == nullptr) {
        std::cerr << "adaptune: error: " << first
                  << " is not an option of adaptune; a subcommand's options follow it (adaptune "
                     "--help lists the subcommands, adaptune SUBCOMMAND --help their options)\n";
        return kExitBadInput;
      }
    }
    // Arguments the command does not take, in the order given. (CLI11 checks the required
    // options first, so a misspelt flag, simulate --contrller mrac, read as "--out is required",
    // and its own message lists them last to first.)
    if (const std::vector<std::string> extra = app.remaining(true); !extra.empty()) {
      std::cerr << "adaptune: error: the following argument"
                << (extra.size() > 1 ? "s were" : " was") << " not expected:";
      for (const std::string& a : extra) std::cerr << ' ' << a;
      std::cerr << " (see --help)\n";
      return kExitBadInput;
    }
    std::cerr << "adaptune: error: " << e.what() << " (see --help)\n";
    return kExitBadInput;
  }
  mpi_session.SetExitCode(exit_code);
  return exit_code;
}
