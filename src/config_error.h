#pragma once
#include <stdexcept>
#include <string>

namespace adaptune {

/// A configuration or command-line value that violates a rule. `path` is the dotted JSON path
/// of the offending field (for example `sim.dt`), `what()` the whole one-line message, in the
/// style `sim.dt = -0.001 violates sim.dt > 0`. The CLI turns it into exit code 2.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string path, const std::string& message)
      : std::runtime_error(message), path_(std::move(path)) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace adaptune
