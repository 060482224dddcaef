#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "src/config.h"

namespace adaptune::cli {

/// Exit codes: 0 success, 1 runtime failure, 2 bad input (config, flags, values).
inline constexpr int kExitRuntime = 1;
inline constexpr int kExitBadInput = 2;

/// --config and --set, shared by every subcommand that runs the case.
struct CaseOptions {
  std::string config = "configs/paper.json";
  std::vector<std::string> sets;
};
void AddCaseOptions(CLI::App* app, CaseOptions* o);
/// Loads and validates; @throws ConfigError.
CaseConfig LoadCase(const CaseOptions& o);

/// The JSON every results file carries: program version, git commit, and the resolved config.
Json Provenance(const CaseConfig& cfg);

/// Runs `body`, mapping ConfigError (and CLI::ParseError-like input errors) to exit code 2
/// with one message on stderr, any other exception to exit code 1.
int Guarded(const std::function<int()>& body);

/// An output directory that is only created once the inputs are validated. Files are written
/// to a temporary name and renamed, so a reader never sees half a file.
class OutputDir {
 public:
  /// @throws ConfigError naming --out if `path` is empty or exists as a non-directory.
  explicit OutputDir(std::string path);
  /// Creates the directory (and parents).
  void Create() const;
  std::string Path(const std::string& name) const;
  void WriteText(const std::string& name, const std::string& content) const;
  void WriteJson(const std::string& name, const Json& j) const;
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

/// Writes `content` to `path` via `path.tmp` + rename. @throws std::runtime_error.
void WriteFileAtomic(const std::string& path, const std::string& content);

/// max |v_i| (0 for an empty vector).
double MaxAbs(const std::vector<double>& v);
/// max |a_i - b_i|; infinity when the lengths differ.
double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b);

/// v as %.{digits}g, "inf"/"nan" spelled out.
std::string Sig(double v, int digits);
/// Formats v for CSV: Sig(v, 10).
inline std::string Csv(double v) { return Sig(v, 10); }

/// Runs gnuplot on `script` (written next to the outputs as a temporary file). The script writes
/// each of `figures` (final paths) as PATH.tmp with `set output`; once gnuplot has succeeded
/// they are renamed to PATH, so that a failed plot leaves no half-written figure.
/// @throws std::runtime_error if gnuplot is missing or fails.
void RunGnuplot(const std::string& script, const std::string& work_dir,
                const std::vector<std::string>& figures);

/// The subcommand registry: one function per subcommand, each in its own cmd_*.cc file.
void RegisterSimulate(CLI::App& app);
void RegisterBench(CLI::App& app);
void RegisterTdm(CLI::App& app);
void RegisterCost(CLI::App& app);
void RegisterMargins(CLI::App& app);
void RegisterL1Cond(CLI::App& app);
void RegisterTune(CLI::App& app);
void RegisterMap(CLI::App& app);
void RegisterFrf(CLI::App& app);
void RegisterReproduce(CLI::App& app);
void RegisterReport(CLI::App& app);
void RegisterEquivalence(CLI::App& app);

/// Set by a subcommand's callback; main returns it.
int& ExitCode();

}  // namespace adaptune::cli
