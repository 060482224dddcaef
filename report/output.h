#pragma once
// Writing results: output directories created only once the inputs are valid, files written to
// a temporary name and renamed, number formatting, provenance, and the gnuplot driver. The
// report layer and the application both write through these.
#include <string>
#include <utility>
#include <vector>

#include "adaptune/src/config.h"

namespace adaptune {

/// The JSON every results file carries: program version, git commit, and the resolved config.
Json Provenance(const CaseConfig& cfg);

/// The keys every result file carries besides its provenance (docs/outputs.md): "format", the
/// file's kind and format number ("adaptune-cost-2"; a reader refuses a format it does not
/// know), "version", the program's (adaptune --version), and "timing" with "wall_time_s" (s,
/// the wall time the result took), added to any other timing keys `j` already has.
void StampResult(Json* j, const std::string& format, double wall_time_s);

/// The format of each result file this version writes (docs/outputs.md): the writers stamp
/// them, and the readers of results (`report --in`, `pareto --tuned`) refuse any other.
/// (montecarlo's summary.json: kMonteCarloFormat, report/montecarlo_io.h.)
namespace formats {
inline constexpr const char* kSimulate = "adaptune-simulate-summary-1";
inline constexpr const char* kCost = "adaptune-cost-1";
inline constexpr const char* kTdm = "adaptune-tdm-1";
inline constexpr const char* kMargins = "adaptune-margins-1";
inline constexpr const char* kL1Cond = "adaptune-l1cond-1";
inline constexpr const char* kEquivalence = "adaptune-equivalence-1";
inline constexpr const char* kTuneResult = "adaptune-tune-result-1";
inline constexpr const char* kMap = "adaptune-map-1";
inline constexpr const char* kWorstCase = "adaptune-worstcase-1";
inline constexpr const char* kFrf = "adaptune-frf-1";
inline constexpr const char* kHq = "adaptune-hq-1";
inline constexpr const char* kParetoFront = "adaptune-pareto-front-3";
inline constexpr const char* kPipeline = "adaptune-reproduce-pipeline-1";
inline constexpr const char* kSeeds = "adaptune-seeds-2";
}  // namespace formats

/// An output directory that is only created once the inputs are validated. Files are written
/// to a temporary name and renamed, so a reader never sees half a file. Create() also takes the
/// directory's lock (an flock on DIR/.adaptune.lock, held until this object is destroyed or the
/// process ends, also by kill -9): a second adaptune writing the same directory is refused.
class OutputDir {
 public:
  /// @throws ConfigError naming --out if `path` is empty or exists as a non-directory.
  explicit OutputDir(std::string path);
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  /// Creates the directory (and parents) and takes its lock.
  /// @throws ConfigError naming --out (and the other process) if another process holds it.
  void Create() const;
  std::string Path(const std::string& name) const;
  void WriteText(const std::string& name, const std::string& content) const;
  void WriteJson(const std::string& name, const Json& j) const;
  const std::string& dir() const { return dir_; }
  /// The lock's file descriptor once Create() has run, else -1 (close-on-exec; a child that
  /// should hold the lock too clears the flag between fork and exec).
  int lock_fd() const { return lock_fd_; }

 private:
  std::string dir_;
  mutable int lock_fd_ = -1;
};

/// The lock file of every output directory.
inline constexpr const char* kLockFile = ".adaptune.lock";

/// Writes `content` to `path` via `path.tmp` + rename; on any failure (a full disk included) the
/// temporary is removed, and an interrupt removes it too (ScopedTempFile).
/// @throws std::runtime_error.
void WriteFileAtomic(const std::string& path, const std::string& content);

/// v as %.{digits}g, "inf"/"nan" spelled out.
std::string Sig(double v, int digits);
/// Formats v for CSV: Sig(v, 10).
inline std::string Csv(double v) { return Sig(v, 10); }

/// A gnuplot string literal that denotes exactly `s`, whatever it contains; no byte of `s` can
/// trigger gnuplot's substitutions. gnuplot (5.4; `help quotes`, `help substitution`) substitutes
/// backquoted commands everywhere but inside single quotes (in double quotes too) and `@name`
/// macros outside quotes, where its macro scanner counts every ' as a single quote even inside
/// double quotes; in single quotes a backslash is literal, and the documented doubling '' of a
/// quote fails when the quote is the first character or follows another doubled quote. So `s` is
/// cut into runs: bytes other than ' " ` @ and control characters single-quoted as they are, the
/// others as octal escapes in double quotes, and the runs joined by gnuplot's string
/// concatenation: "it's\n" becomes 'it'."\047".'s'."\012". A string without those bytes is
/// just 'single-quoted'. The GnuplotString tests round-trip every byte through gnuplot.
/// @throws std::invalid_argument if `s` contains a NUL byte (a gnuplot string cannot hold one).
std::string GnuplotString(const std::string& s);

/// A POSIX shell word that denotes exactly `s`: `s` itself when it holds only letters, digits and
/// _-.,/:=+, else single-quoted (a ' written as '\''). The rerun commands that the results carry
/// quote every word that comes from input (paths, commands, overrides) with it, so that pasting
/// one into a shell runs adaptune and nothing else.
std::string ShellQuote(const std::string& s);

/// The gnuplot literal naming the file `path` (for `set output` or a data file): GnuplotString
/// of the path, with "./" before a relative one so that none of gnuplot's special file names
/// applies ('<cmd' reads from a shell command and '|cmd' writes to one, '-' is standard input,
/// '+' and '++' are pseudo-files, '$name' a datablock, a leading '~' the home directory and ''
/// the previous file). @throws std::invalid_argument if `path` is empty or holds a NUL byte.
std::string GnuplotFile(const std::string& path);

/// Empty if the file `path` is a complete figure, else what is wrong with it. The format is that
/// of the name's extension once a trailing ".tmp" is dropped: an SVG starts with "<?xml" or
/// "<svg" and ends with "</svg>" (then only whitespace); a PNG starts with the PNG signature and
/// ends with an IEND chunk. Any other extension is not a figure.
std::string FigureDefect(const std::string& path);

/// Runs gnuplot on `script` (written next to the outputs as a temporary file, started without a
/// shell). The script writes each of `figures` (final paths, .png or .svg) as PATH.tmp with
/// `set output` (paths in the script through GnuplotFile); once gnuplot has exited with status 0
/// and every PATH.tmp is a complete figure (FigureDefect), they are renamed to PATH, so that a
/// failed plot leaves no half-written figure and no temporary file.
/// @throws std::runtime_error naming the figures if gnuplot is missing, fails, or leaves a
/// figure missing or incomplete.
void RunGnuplot(const std::string& script, const std::string& work_dir,
                const std::vector<std::string>& figures);

/// Draws each (name, gnuplot body) of `figures` as name.png and name.svg in `out` (pngcairo and
/// a dynamic svg terminal, both of `size` "W,H" and font Sans 10) with one RunGnuplot; returns
/// the file names written, in order.
std::vector<std::string> DrawPngAndSvg(
    const OutputDir& out, const std::vector<std::pair<std::string, std::string>>& figures,
    const std::string& size);

}  // namespace adaptune
