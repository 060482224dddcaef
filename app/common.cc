#include "app/common.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace adaptune::cli {

namespace fs = std::filesystem;

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

const char* ControllerColour(ControllerKind k) {
  static const char* const palette[] = {"#d62728", "#2ca02c", "#1f77b4",
                                        "#9467bd", "#ff7f0e", "#8c564b"};
  if (k.desired()) return "black";
  return palette[k.id() % (sizeof palette / sizeof palette[0])];
}

void AddCommonFlags(CLI::App* app, CommonFlags* f, bool plot_default, const std::string& figures,
                    const std::string& progress) {
  f->plot = plot_default;
  app->add_flag("--plot,!--no-plot", f->plot,
                figures.empty() ? std::string("accepted; this subcommand draws no figures")
                                : "draw " + figures + " (gnuplot; default " +
                                      (plot_default ? "on" : "off") + ")");
  app->add_flag("--quiet", f->quiet,
                progress.empty() ? std::string("accepted; this subcommand reports no progress")
                                 : "no " + progress + " on stderr");
}

bool WillPlot(bool plot, const std::string& subcommand) {
  if (!plot) return false;
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string d; std::getline(dirs, d, ':');) {
    const fs::path exe = fs::path(d.empty() ? "." : d) / "gnuplot";
    std::error_code ec;
    if (fs::is_regular_file(exe, ec) && access(exe.c_str(), X_OK) == 0) return true;
  }
  std::cerr << "adaptune " << subcommand
            << ": warning: gnuplot is not on PATH: figures skipped, the data files are written "
               "(install gnuplot, or pass --no-plot to silence this)\n";
  return false;
}

std::string DefaultConfigPath() {
  // ADAPTUNE_SHARE_FROM_BIN: the installed share/adaptune/configs relative to the installed
  // bin/ (GNUInstallDirs' layout, set by CMakeLists.txt on this target only).
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path() / ADAPTUNE_SHARE_FROM_BIN / "paper.json";
    if (fs::is_regular_file(installed, ec)) return installed.lexically_normal().string();
  }
  return "configs/paper.json";
}

std::string ConfigPath(const CaseOptions& o) {
  if (!o.config.empty()) return o.config;
  const std::string path = DefaultConfigPath();
  std::error_code ec;
  RequireThat(fs::exists(path, ec), "--config",
              "no --config given, and the default case " + path +
                  " is not in the working directory (run from the checkout's root, give "
                  "--config FILE, or use an installed adaptune, which finds its own)");
  std::cerr << "adaptune: config: " << path
            << " (the default case; --config FILE chooses another)\n";
  return path;
}

ProgressPrinter::ProgressPrinter(std::string label, bool quiet)
    : label_(std::move(label)), quiet_(quiet), start_(Clock::now()), last_(start_) {}

void ProgressPrinter::operator()(size_t done, size_t total) {
  if (quiet_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = Clock::now();
  if (done < total && now - last_ < std::chrono::seconds(2)) return;
  if (done <= printed_) return;
  printed_ = done;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double left = done > 0 ? elapsed / done * (total - done) : 0.0;
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << label_ << ": " << done << "/" << total << " runs ("
     << 100.0 * done / total << " %), " << elapsed << " s elapsed, about " << left << " s left\n";
  std::cerr << os.str() << std::flush;
}

void AddCaseOptions(CLI::App* app, CaseOptions* o) {
  app->add_option("--config", o->config, "case configuration (JSON)")
      ->type_name("FILE")
      ->check(NonEmpty())
      ->default_str(DefaultConfigPath());
  app->add_option("--set", o->sets,
                  "override a config value by dotted path: --set plant.Ma=-0.3 "
                  "--set mrac.gamma=[2e-6,1e-6,1e-6] (repeatable)")
      ->allow_extra_args(false);
}

CaseConfig LoadCase(const CaseOptions& o) { return LoadConfig(ConfigPath(o), o.sets); }

CLI::Validator FiniteIn(double lo, double hi) {
  const std::string range = "[" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size())
          return "\"" + text + "\" is not a number";
        double decimal = 0.0;
        // strtod also reads hex (0x10) and skips leading spaces; a flag takes decimal numbers.
        if (std::isfinite(v) && !ParseDecimal(text, &decimal))
          return "\"" + text + "\" is not a decimal number";
        if (!std::isfinite(v) || v < lo || v > hi)
          return text + " is not a finite number in " + range;
        return "";
      },
      "NUMBER in " + range);
}

CLI::Validator NonEmpty() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        return text.empty() ? "an empty value (leave the option out for its default)" : "";
      },
      "");
}

std::vector<double> ParseNumberList(const std::string& text, const std::string& flag, double lo,
                                    double hi) {
  const CLI::Validator check = FiniteIn(lo, hi);
  std::vector<double> out;
  size_t begin = 0;
  for (int item = 1;; ++item) {
    const size_t comma = text.find(',', begin);
    std::string value = text.substr(begin, comma == std::string::npos ? comma : comma - begin);
    const std::string where = flag + " item " + std::to_string(item) + " of \"" + text + "\"";
    if (value.empty()) throw ConfigError(flag, where + " is empty");
    const std::string error = check(value);
    if (!error.empty()) throw ConfigError(flag, where + ": " + error);
    out.push_back(std::strtod(value.c_str(), nullptr));
    if (comma == std::string::npos) return out;
    begin = comma + 1;
  }
}

CLI::Validator IntegerIn(long long lo, long long hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (text.empty() || end != text.c_str() + text.size() ||
            std::isspace(static_cast<unsigned char>(text[0])))
          return "\"" + text + "\" is not an integer";
        if (errno == ERANGE || v < lo || v > hi) return text + " is not an integer in " + range;
        return "";
      },
      "INTEGER in " + range);
}

void RethrowNamingFlag(const ConfigError& e, const std::vector<FlagField>& given) {
  for (const FlagField& f : given) {
    // The config's check names the field; ApplyOverride's names "--set FIELD", which the user
    // did not type: both become "--flag VALUE: FIELD: ...".
    const std::string set = "--set " + f.field;
    if (e.path() != f.field && e.path() != set) continue;
    std::string what = e.what();
    if (what.rfind(set + ": ", 0) == 0) what = f.field + what.substr(set.size());
    throw ConfigError(f.flag, f.flag + " " + f.value + ": " + what);
  }
  throw e;
}

int Guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const ConfigError& e) {
    std::cerr << "adaptune: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::bad_alloc&) {
    std::cerr << "adaptune: failed: out of memory: the run needs more memory than this machine "
                 "gives it (smaller grids, horizons or populations need less; see the resource "
                 "caps in configs/README.md)\n";
    return kExitRuntime;
  } catch (const Json::exception& e) {
    // Input JSON is parsed and checked before any work (exit 2); a JSON library error here is
    // adaptune's own fault.
    std::cerr << "adaptune: failed: internal error in JSON handling (please report): " << e.what()
              << "\n";
    return kExitRuntime;
  } catch (const std::exception& e) {
    std::cerr << "adaptune: failed: " << e.what() << "\n";
    return kExitRuntime;
  }
}

}  // namespace adaptune::cli
