#include "app/common.h"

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

const char* ControllerColour(ControllerKind k) {
  static const char* const palette[] = {"#d62728", "#2ca02c", "#1f77b4",
                                        "#9467bd", "#ff7f0e", "#8c564b"};
  if (k.desired()) return "black";
  return palette[k.id() % (sizeof palette / sizeof palette[0])];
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
  app->add_option("--config", o->config, "case configuration (JSON)")->capture_default_str();
  app->add_option("--set", o->sets,
                  "override a config value by dotted path: --set plant.Ma=-0.3 "
                  "--set mrac.gamma=[2e-6,1e-6,1e-6] (repeatable)")
      ->allow_extra_args(false);
}

CaseConfig LoadCase(const CaseOptions& o) { return LoadConfig(o.config, o.sets); }

CLI::Validator FiniteIn(double lo, double hi) {
  const std::string range = "[" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size())
          return "\"" + text + "\" is not a number";
        if (!std::isfinite(v) || v < lo || v > hi)
          return text + " is not a finite number in " + range;
        return "";
      },
      "NUMBER in " + range);
}

CLI::Validator IntegerIn(long long lo, long long hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (text.empty() || end != text.c_str() + text.size())
          return "\"" + text + "\" is not an integer";
        if (errno == ERANGE || v < lo || v > hi) return text + " is not an integer in " + range;
        return "";
      },
      "INTEGER in " + range);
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
