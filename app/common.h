#pragma once
#include <CLI/CLI.hpp>
#include <array>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "adaptune/report/output.h"
#include "adaptune/src/config.h"
#include "adaptune/src/controllers/registry.h"

namespace adaptune::cli {

/// Exit codes: 0 success, 1 internal or runtime failure, 2 bad input (config, flags, values),
/// 3 no feasible point or a result that failed its verification (the files are written).
inline constexpr int kExitRuntime = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitInfeasible = 3;
/// The exit codes as the --help footer and the README state them.
inline constexpr const char* kExitCodesHelp =
    "Exit codes: 0 ok; 1 internal or runtime error; 2 bad input (the field is named on stderr, "
    "nothing is written); 3 no feasible point, or a result that failed its verification (the "
    "result files are written).";

/// The flags every subcommand has, so that scripts can pass them to any of them:
///   --plot / --no-plot  draw the subcommand's figures (gnuplot) or not; a subcommand without
///                       figures accepts them and says so in its --help;
///   --quiet             no progress lines on stderr (warnings and errors still appear).
struct CommonFlags {
  bool plot = false;
  bool quiet = false;
};
/// Registers --plot,--no-plot (default `plot_default`; `figures` names what is drawn, empty:
/// the subcommand draws nothing) and --quiet (`progress` names what it silences, empty: the
/// subcommand reports no progress).
void AddCommonFlags(CLI::App* app, CommonFlags* f, bool plot_default, const std::string& figures,
                    const std::string& progress);
/// True when figures are wanted (`plot`) and gnuplot is on PATH. Without gnuplot a warning
/// says that the figures are skipped and the data files written (the run then exits 0).
bool WillPlot(bool plot, const std::string& subcommand);

/// --config and --set, shared by every subcommand that runs the case.
struct CaseOptions {
  std::string config;  // empty: DefaultConfigPath()
  std::vector<std::string> sets;
};
void AddCaseOptions(CLI::App* app, CaseOptions* o);
/// The case file used when no --config is given: an installed adaptune's
/// PREFIX/share/adaptune/configs/paper.json (found from the executable's own path), else
/// configs/paper.json of the working directory (the repository root, as from the build tree).
std::string DefaultConfigPath();
/// The --config file, or DefaultConfigPath() (named on stderr) when none was given.
std::string ConfigPath(const CaseOptions& o);
/// Loads and validates ConfigPath(o) with the --set overrides; @throws ConfigError.
CaseConfig LoadCase(const CaseOptions& o);

/// CLI11 check: a finite number in [lo, hi]; NaN, inf and text are refused with the flag named
/// (CLI11's own Range lets NaN through).
CLI::Validator FiniteIn(double lo, double hi);
/// CLI11 check: an integer in [lo, hi], checked before any cast.
CLI::Validator IntegerIn(long long lo, long long hi);
/// CLI11 check: a value given is not empty (`--config ''` names no file; without the check an
/// empty value would read as the option not given, and the default would run).
CLI::Validator NonEmpty();
/// A comma-separated list of numbers as `flag` gives it, each item checked as FiniteIn(lo, hi)
/// checks one value. An empty item ("0.1,,0.2", a comma at either end) is refused, where CLI11's
/// own delimiter would drop it. @throws ConfigError naming `flag` and the item.
std::vector<double> ParseNumberList(const std::string& text, const std::string& flag, double lo,
                                    double hi);

/// A flag that sets a config field (tune's --population sets tuner.population), as given.
struct FlagField {
  std::string flag, field, value;
};
/// Rethrows `e`; when it blames a field one of `given` set, naming that flag and its value first
/// ("--population 1: tuner.population = 1 violates ..."), with the flag as the error's path.
[[noreturn]] void RethrowNamingFlag(const ConfigError& e, const std::vector<FlagField>& given);

/// Runs `body`, mapping ConfigError (and CLI::ParseError-like input errors) to exit code 2
/// with one message on stderr, any other exception to exit code 1 (out of memory and library
/// errors with a message that says what they mean).
int Guarded(const std::function<int()>& body);

/// CPU time of this process so far (user + system, all threads), in s.
double ProcessCpuSeconds();

/// A controller's colour in every figure: black for the desired loop, the registered controllers
/// in registry order from a fixed palette.
const char* ControllerColour(ControllerKind k);

/// Level colours (green, yellow, orange, red) for levels 1, 2, 3 and worse than 3, as gnuplot
/// colour names and as 0xRRGGBB (for `lc rgb variable`).
inline constexpr std::array<const char*, 4> kLevelColour = {"#1a9850", "#fee08b", "#fc8d59",
                                                            "#d73027"};
inline constexpr std::array<unsigned, 4> kLevelRgb = {0x1a9850, 0xfee08b, 0xfc8d59, 0xd73027};

/// Progress of a batch of runs on stderr: at most one line every two seconds, and the last one,
/// "<label>: done/total runs (x %), t s elapsed, about t s left". Thread-safe (calls may arrive
/// out of order from worker threads); silent when `quiet`.
class ProgressPrinter {
 public:
  ProgressPrinter(std::string label, bool quiet);
  void operator()(size_t done, size_t total);

 private:
  using Clock = std::chrono::steady_clock;
  std::string label_;
  bool quiet_;
  std::mutex mutex_;
  Clock::time_point start_, last_;
  size_t printed_ = 0;
};

/// The subcommand registry: one function per subcommand, each in its own cmd_*.cc file. The
/// subcommand's callback stores its exit code in `*exit_code` (main's, no process-wide state).
void RegisterSimulate(CLI::App& app, int* exit_code);
void RegisterBench(CLI::App& app, int* exit_code);
void RegisterTdm(CLI::App& app, int* exit_code);
void RegisterCost(CLI::App& app, int* exit_code);
void RegisterMargins(CLI::App& app, int* exit_code);
void RegisterL1Cond(CLI::App& app, int* exit_code);
void RegisterTune(CLI::App& app, int* exit_code);
void RegisterMap(CLI::App& app, int* exit_code);
void RegisterFrf(CLI::App& app, int* exit_code);
void RegisterReproduce(CLI::App& app, int* exit_code);
void RegisterReport(CLI::App& app, int* exit_code);
void RegisterEquivalence(CLI::App& app, int* exit_code);
void RegisterPareto(CLI::App& app, int* exit_code);
void RegisterHq(CLI::App& app, int* exit_code);
void RegisterMerge(CLI::App& app, int* exit_code);
void RegisterMonteCarlo(CLI::App& app, int* exit_code);
void RegisterWorstCase(CLI::App& app, int* exit_code);

}  // namespace adaptune::cli
