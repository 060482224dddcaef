#include "report/output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "adaptune/version.h"

namespace adaptune {

namespace fs = std::filesystem;

Json Provenance(const CaseConfig& cfg) {
  return Json{{"program", "adaptune"},
              {"version", kVersion},
              {"git_commit", kGitCommit},
              {"config", cfg.resolved}};
}

OutputDir::OutputDir(std::string path) : dir_(std::move(path)) {
  RequireThat(!dir_.empty(), "--out", "an output directory is required");
  std::error_code ec;
  RequireThat(!fs::exists(dir_, ec) || fs::is_directory(dir_, ec), "--out",
              "\"" + dir_ + "\" exists and is not a directory");
}

void OutputDir::Create() const {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("cannot create " + dir_ + ": " + ec.message());
}

std::string OutputDir::Path(const std::string& name) const {
  return (fs::path(dir_) / name).string();
}

void OutputDir::WriteText(const std::string& name, const std::string& content) const {
  WriteFileAtomic(Path(name), content);
}

void OutputDir::WriteJson(const std::string& name, const Json& j) const {
  WriteText(name, j.dump(2) + "\n");
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp);
    out << content;
    out.flush();
    if (!out) throw std::runtime_error("write failed: " + tmp);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

double MaxAbs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

std::string Sig(double v, int digits) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

void RunGnuplot(const std::string& script, const std::string& work_dir,
                const std::vector<std::string>& figures) {
  const std::string path = (fs::path(work_dir) / ".plot.gp.tmp").string();
  {
    std::ofstream out(path);
    out << script;
  }
  const std::string cmd = "gnuplot " + path + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot start gnuplot");
  std::string output;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe)) output += buf;
  const int rc = pclose(pipe);
  std::error_code ec;
  fs::remove(path, ec);
  if (rc != 0)
    throw std::runtime_error("gnuplot failed (is gnuplot installed? scripts/install-deps.sh): " +
                             output);
  for (const auto& f : figures) fs::rename(f + ".tmp", f);
}

}  // namespace adaptune
