#pragma once
// Writing results: output directories created only once the inputs are valid, files written to
// a temporary name and renamed, number formatting, provenance, and the gnuplot driver. The
// report layer and the application both write through these.
#include <string>
#include <vector>

#include "src/config.h"

namespace adaptune {

/// The JSON every results file carries: program version, git commit, and the resolved config.
Json Provenance(const CaseConfig& cfg);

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

}  // namespace adaptune
