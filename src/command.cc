#include "adaptune/src/command.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace adaptune {

double ChirpParams::Value(double t) const {
  const double tp = t - start;
  if (tp < 0.0 || tp > duration) return 0.0;
  const double c = std::log(omega_max / omega_min) / duration;
  const double phase = omega_min * (std::exp(c * tp) - 1.0) / c;
  double w = 1.0;
  if (fade > 0.0) {
    if (tp < fade) w = 0.5 * (1.0 - std::cos(M_PI * tp / fade));
    if (duration - tp < fade) w = 0.5 * (1.0 - std::cos(M_PI * (duration - tp) / fade));
  }
  return amplitude * w * std::sin(phase);
}

double ChirpParams::Frequency(double t) const {
  const double c = std::log(omega_max / omega_min) / duration;
  return omega_min * std::exp(c * std::clamp(t - start, 0.0, duration));
}

ChirpParams ReadChirp(JsonReader r) {
  ChirpParams c;
  c.omega_min = r.Positive("omega_min");
  c.omega_max = r.Positive("omega_max");
  Require(c.omega_min < c.omega_max, r.PathOf("omega_min"), c.omega_min,
          r.PathOf("omega_min") + " < " + r.PathOf("omega_max"));
  c.amplitude = r.Number("amplitude");
  c.duration = r.Positive("duration");
  c.fade = r.NonNegative("fade");
  Require(2.0 * c.fade <= c.duration, r.PathOf("fade"), c.fade,
          "2 * " + r.PathOf("fade") + " <= " + r.PathOf("duration"));
  c.start = r.NonNegative("start");
  r.Finish();
  return c;
}

Json ToJson(const ChirpParams& c) {
  return Json{{"omega_min", c.omega_min}, {"omega_max", c.omega_max}, {"amplitude", c.amplitude},
              {"duration", c.duration},   {"fade", c.fade},           {"start", c.start}};
}

std::vector<double> CommandSpec::Sample(double dt, int steps) const {
  std::vector<double> r(steps + 1, initial);
  switch (kind) {
    case Kind::kSteps:
      for (const auto& [ts, v] : switches) {
        // A switch past the last sample has no effect (and must not reach lround, whose result
        // would overflow for a switch time of 1e18 s or more).
        if (!(ts / dt < steps + 0.5)) continue;
        const long n0 = std::lround(ts / dt);
        for (long n = std::max(0L, n0); n <= steps; ++n) r[n] = v;
      }
      break;
    case Kind::kTable:
      for (int n = 0; n <= steps; ++n) {
        const double t = n * dt;
        if (t <= table_t.front()) {
          r[n] = table_r.front();
        } else if (t >= table_t.back()) {
          r[n] = table_r.back();
        } else {
          const auto it = std::upper_bound(table_t.begin(), table_t.end(), t);
          const size_t i = (it - table_t.begin()) - 1;
          const double w = (t - table_t[i]) / (table_t[i + 1] - table_t[i]);
          r[n] = table_r[i] + w * (table_r[i + 1] - table_r[i]);
        }
      }
      break;
    case Kind::kChirp:
      for (int n = 0; n <= steps; ++n) r[n] = chirp.Value(n * dt);
      break;
  }
  return r;
}

double CommandSpec::FirstStepTime() const {
  return switches.empty() ? 0.0 : switches.front().first;
}
double CommandSpec::FirstStepValue() const {
  return switches.empty() ? initial : switches.front().second;
}

std::string CommandSpec::Describe() const {
  std::ostringstream os;
  switch (kind) {
    case Kind::kSteps:
      os << "steps:";
      for (size_t i = 0; i < switches.size(); ++i)
        os << (i ? "," : "") << FormatNumber(switches[i].first) << "="
           << FormatNumber(switches[i].second);
      break;
    case Kind::kTable:
      os << "table of " << table_t.size() << " points";
      break;
    case Kind::kChirp:
      os << "chirp " << FormatNumber(chirp.omega_min) << "-" << FormatNumber(chirp.omega_max)
         << " rad/s, " << FormatNumber(chirp.amplitude) << " g, " << FormatNumber(chirp.duration)
         << " s";
      break;
  }
  return os.str();
}

namespace {

void CheckSwitches(const std::vector<std::pair<double, double>>& s, const std::string& path) {
  for (size_t i = 0; i < s.size(); ++i) {
    RequireThat(std::isfinite(s[i].first) && std::isfinite(s[i].second) && s[i].first >= 0.0, path,
                "switch times must be finite and >= 0, values finite");
    if (i) RequireThat(s[i].first > s[i - 1].first, path, "switch times must be increasing");
  }
}

}  // namespace

CommandSpec ReadCommand(JsonReader r) {
  CommandSpec c;
  c.kind = CommandSpec::Kind::kSteps;
  c.initial = r.Number("initial");
  const Json& steps = r.Raw("steps");
  RequireThat(steps.is_array(), r.PathOf("steps"), "expected an array of [t, value] pairs");
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string p = r.PathOf("steps") + "[" + std::to_string(i) + "]";
    RequireThat(steps[i].is_array() && steps[i].size() == 2 && steps[i][0].is_number() &&
                    steps[i][1].is_number(),
                p, "expected [t, value]");
    c.switches.emplace_back(steps[i][0].get<double>(), steps[i][1].get<double>());
  }
  CheckSwitches(c.switches, r.PathOf("steps"));
  r.Finish();
  return c;
}

Json ToJson(const CommandSpec& c) {
  Json j{{"kind", c.kind == CommandSpec::Kind::kSteps
                      ? "steps"
                      : (c.kind == CommandSpec::Kind::kTable ? "table" : "chirp")},
         {"initial", c.initial},
         {"description", c.Describe()}};
  if (c.kind == CommandSpec::Kind::kSteps) {
    Json s = Json::array();
    for (const auto& [t, v] : c.switches) s.push_back({t, v});
    j["steps"] = s;
  } else if (c.kind == CommandSpec::Kind::kTable) {
    j["t"] = c.table_t;
    j["r"] = c.table_r;
  } else {
    j["chirp"] = ToJson(c.chirp);
  }
  return j;
}

CommandSpec StepCommand(double t0, double amplitude) {
  CommandSpec c;
  c.switches = {{t0, amplitude}};
  return c;
}

namespace {

// `s` without the spaces and tabs around it.
std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

}  // namespace

CommandSpec ParseCommandArgument(const std::string& arg, const ChirpParams& chirp) {
  const std::string path = "--command";
  CommandSpec c;
  if (arg == "chirp") {
    c.kind = CommandSpec::Kind::kChirp;
    c.chirp = chirp;
    return c;
  }
  if (arg.rfind("steps:", 0) == 0) {
    std::stringstream ss(arg.substr(6));
    std::string item;
    while (std::getline(ss, item, ',')) {
      const auto eq = item.find('=');
      RequireThat(eq != std::string::npos, path,
                  "\"" + item + "\" is not of the form T=VALUE (e.g. steps:1=1,11=0)");
      double t = 0.0, v = 0.0;
      RequireThat(ParseDecimal(Trim(item.substr(0, eq)), &t), path,
                  "bad time in \"" + item + "\" (a finite decimal number)");
      RequireThat(ParseDecimal(Trim(item.substr(eq + 1)), &v), path,
                  "bad value in \"" + item + "\" (a finite decimal number)");
      c.switches.emplace_back(t, v);
    }
    RequireThat(arg.back() != ',', path, "a trailing comma in \"" + arg + "\"");
    RequireThat(!c.switches.empty(), path, "no steps given");
    CheckSwitches(c.switches, path);
    return c;
  }
  RequireThat(std::ifstream(arg).good(), path,
              "\"" + arg + "\" is neither steps:T=V,... nor chirp nor a readable CSV file");
  std::istringstream in(ReadInputFile(arg, path));
  c.kind = CommandSpec::Kind::kTable;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (Trim(line).empty() || line[0] == '#') continue;
    const std::string where = arg + ":" + std::to_string(lineno);
    const size_t comma = line.find(',');
    const std::string f0 = Trim(line.substr(0, comma));
    // The first line may be a header (t,r): its first field begins with a letter, which no
    // number does.
    if (lineno == 1 && !f0.empty() && std::isalpha(static_cast<unsigned char>(f0[0]))) continue;
    double t = 0.0, r = 0.0;
    RequireThat(comma != std::string::npos && line.find(',', comma + 1) == std::string::npos, path,
                where + ": expected two fields t,r");
    RequireThat(ParseDecimal(f0, &t), path,
                where + ": t = \"" + f0 + "\" is not a finite decimal number");
    const std::string f1 = Trim(line.substr(comma + 1));
    RequireThat(ParseDecimal(f1, &r), path,
                where + ": r = \"" + f1 + "\" is not a finite decimal number");
    RequireThat(c.table_t.empty() || t > c.table_t.back(), path,
                where + ": times must be increasing");
    c.table_t.push_back(t);
    c.table_r.push_back(r);
  }
  RequireThat(!c.table_t.empty(), path, arg + ": no data rows");
  return c;
}

}  // namespace adaptune
