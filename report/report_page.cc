// The MRAC-vs-L1 report: reads a reproduce directory, draws the time-history figures with
// gnuplot and writes one self-contained HTML page and its Markdown twin. Nothing here
// recomputes a result, and nothing depends on the time of day, so rebuilding gives the same bytes.
#include "adaptune/report/report_page.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <sstream>
#include <tuple>

#include "adaptune/report/json_view.h"
#include "adaptune/report/montecarlo_io.h"
#include "adaptune/report/output.h"
#include "adaptune/src/config.h"
#include "adaptune/src/config_error.h"
#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/simulator.h"

namespace adaptune {
namespace fs = std::filesystem;
namespace {

// How the report names a controller: its registry description ("MRAC with hedging", ...).
std::string Label(const std::string& name) {
  return Info(ParseController(name, "seeds.json: tuned")).description;
}

// The inputs of every page whatever was tuned; the per-controller ones are added from
// seeds.json (CheckReportInputs).
std::vector<std::string> RequiredInputs() {
  return {"pipeline.json",
          "config.json",
          "tuned_config.json",
          "seeds.json",
          "tdm_baseline/tdm.json",
          "cost_mrac_at_l1_gains/cost.json",
          "margins/margins.json",
          "margins/bode.png",
          "sim_baseline/timeseries.csv",
          "sim_baseline/summary.json",
          "map_malpha_mq/map.json",
          "map_lambda/map.json",
          "frf/frf.json",
          "frf/fig11_muad_deviation.svg",
          "frf/fig10_chirp_response.svg",
          "hq/hq.json",
          "hq/cap_zeta.svg",
          "hq/bandwidth_phase_delay.svg",
          "hq/loes_fit.svg",
          "l1cond/l1cond.json",
          "equivalence/equivalence.json"};
}

// The format of the result file `rel` of a reproduce directory that this version writes, by its
// name ("" for the case files config.json and tuned_config.json, which have none).
std::string ResultFormat(const std::string& rel) {
  if (rel == "montecarlo/summary.json") return kMonteCarloFormat;
  static const std::pair<const char*, const char*> kByName[] = {
      {"pipeline.json", formats::kPipeline},
      {"seeds.json", formats::kSeeds},
      {"result.json", formats::kTuneResult},
      {"tdm.json", formats::kTdm},
      {"cost.json", formats::kCost},
      {"margins.json", formats::kMargins},
      {"summary.json", formats::kSimulate},
      {"map.json", formats::kMap},
      {"frf.json", formats::kFrf},
      {"hq.json", formats::kHq},
      {"l1cond.json", formats::kL1Cond},
      {"equivalence.json", formats::kEquivalence},
      {"worstcase.json", formats::kWorstCase},
      {"front.json", formats::kParetoFront}};
  const std::string name = fs::path(rel).filename().string();
  for (const auto& [file, format] : kByName)
    if (name == file) return format;
  return "";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Fmt(double v, int digits = 4) { return Sig(v, digits); }

std::string Num(const Json& j, int digits = 4) {
  if (j.is_null()) return "n/a";
  if (j.is_boolean()) return j.get<bool>() ? "yes" : "no";
  if (j.is_number()) return Fmt(j.get<double>(), digits);
  if (j.is_string()) return j.get<std::string>();
  return j.dump();
}

std::string Num(const JsonView& v, int digits = 4) { return Num(v.json(), digits); }

std::string Esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        // C0 controls other than tab and line ends are not allowed in HTML text (and \x01
        // marks the page's figures): the replacement character.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r')
          o += "&#xFFFD;";
        else
          o += c;
    }
  }
  return o;
}

std::string MdCell(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '|' ? std::string("\\|") : std::string(1, c);
  return o;
}

std::string Base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v =
        (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    out += t[v >> 18 & 63];
    out += t[v >> 12 & 63];
    out += t[v >> 6 & 63];
    out += t[v & 63];
  }
  if (i + 1 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16;
    out += t[v >> 18 & 63];
    out += t[v >> 12 & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
    out += t[v >> 18 & 63];
    out += t[v >> 12 & 63];
    out += t[v >> 6 & 63];
    out += '=';
  }
  return out;
}

// A gnuplot SVG drawn with a viewBox only has no intrinsic size as an <img>; give it the
// viewBox's size so that every browser lays it out the same.
std::string SizedSvg(std::string svg) {
  const size_t open = svg.find("<svg");
  if (open == std::string::npos) return svg;
  const size_t close = svg.find('>', open);
  const std::string tag = svg.substr(open, close - open);
  if (tag.find(" width=") != std::string::npos) return svg;
  const size_t vb = tag.find("viewBox=\"");
  if (vb == std::string::npos) return svg;
  double x = 0, y = 0, w = 0, h = 0;
  if (std::sscanf(tag.c_str() + vb + 9, "%lf %lf %lf %lf", &x, &y, &w, &h) != 4) return svg;
  svg.insert(open + 4, " width=\"" + Fmt(w, 10) + "\" height=\"" + Fmt(h, 10) + "\"");
  return svg;
}

/// The page, written twice: HTML and Markdown.
class Doc {
 public:
  explicit Doc(std::string dir) : dir_(std::move(dir)) {}

  void Heading(int level, const std::string& text, const std::string& id = "") {
    html_ << "<h" << level << (id.empty() ? "" : " id=\"" + id + "\"") << ">" << Esc(text) << "</h"
          << level << ">\n";
    md_ << std::string(level, '#') << ' ' << text << "\n\n";
  }
  void Para(const std::string& text) {
    html_ << "<p>" << Esc(text) << "</p>\n";
    md_ << text << "\n\n";
  }
  void List(const std::vector<std::string>& items) {
    html_ << "<ul>\n";
    for (const auto& i : items) {
      html_ << "<li>" << Esc(i) << "</li>\n";
      md_ << "- " << i << "\n";
    }
    html_ << "</ul>\n";
    md_ << "\n";
  }
  void Table(const std::string& caption, const std::vector<std::string>& head,
             const std::vector<std::vector<std::string>>& rows) {
    html_ << "<table>\n<caption>" << Esc(caption) << "</caption>\n<thead><tr>";
    for (const auto& h : head) html_ << "<th>" << Esc(h) << "</th>";
    html_ << "</tr></thead>\n<tbody>\n";
    for (const auto& r : rows) {
      html_ << "<tr>";
      for (const auto& c : r) html_ << "<td>" << Esc(c) << "</td>";
      html_ << "</tr>\n";
    }
    html_ << "</tbody>\n</table>\n";
    md_ << "*" << caption << "*\n\n|";
    for (const auto& h : head) md_ << ' ' << MdCell(h) << " |";
    md_ << "\n|";
    for (size_t i = 0; i < head.size(); ++i) md_ << "---|";
    md_ << "\n";
    for (const auto& r : rows) {
      md_ << "|";
      for (const auto& c : r) md_ << ' ' << MdCell(c) << " |";
      md_ << "\n";
    }
    md_ << "\n";
  }
  /// `rel`: a figure file relative to the directory (SVG or PNG). The file is read and embedded
  /// when the page is rendered (Html), so that every result file is read and checked before any
  /// figure is drawn.
  void Figure(const std::string& rel, const std::string& caption) {
    if (!figures_on_) {
      const std::string note = caption + ": not drawn (reproduce --no-plot, or no gnuplot)";
      html_ << "<p><em>" << Esc(note) << "</em></p>\n";
      md_ << "*" << note << "*\n\n";
      return;
    }
    html_ << kFigureMark << figures_.size() << kFigureMark;
    figures_.push_back({rel, caption});
    md_ << "![" << caption << "](" << rel << ")\n\n*" << caption << "* (`" << rel << "`)\n\n";
    linked_.push_back(rel);
  }
  void Pre(const std::string& summary, const std::string& text) {
    html_ << "<details><summary>" << Esc(summary) << "</summary><pre>" << Esc(text)
          << "</pre></details>\n";
    md_ << "<details><summary>" << summary << "</summary>\n\n```json\n"
        << text << "\n```\n\n"
        << "</details>\n\n";
  }

  std::string Html(const std::string& title) const {
    std::ostringstream o;
    o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
      << Esc(title) << "</title>\n<style>\n"
      << "body{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;"
         "color:#222;line-height:1.45}\n"
      << "table{border-collapse:collapse;margin:1em 0}caption{text-align:left;font-weight:bold;"
         "padding:.3em 0}\n"
      << "th,td{border:1px solid #bbb;padding:.25em .6em;text-align:left;vertical-align:top}"
         "th{background:#eef}\n"
      << "figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}"
         "figcaption{font-size:.9em;color:#555}\n"
      << "pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.8em}"
         "h2{border-bottom:2px solid #446;padding-top:.6em}\n"
      << "</style>\n</head>\n<body>\n"
      << WithFigures(html_.str())
      << "<script>\n"
         "// Marks every figure that decoded with a non-zero size and every table with rows, so\n"
         "// that a headless browser's DOM dump shows whether the page rendered.\n"
         "window.addEventListener('load', function () {\n"
         "  var imgs = document.images, loaded = 0;\n"
         "  for (var i = 0; i < imgs.length; ++i) {\n"
         "    var ok = imgs[i].complete && imgs[i].naturalWidth > 0 && imgs[i].naturalHeight > 0;\n"
         "    imgs[i].setAttribute('data-loaded', ok ? 'yes' : 'no');\n"
         "    if (ok) ++loaded;\n"
         "  }\n"
         "  var tables = document.querySelectorAll('table'), rows = 0;\n"
         "  for (var k = 0; k < tables.length; ++k) {\n"
         "    var n = tables[k].tBodies.length ? tables[k].tBodies[0].rows.length : 0;\n"
         "    tables[k].setAttribute('data-rows', String(n));\n"
         "    if (n > 0) ++rows;\n"
         "  }\n"
         "  document.body.setAttribute('data-check', 'images=' + imgs.length + ' loaded=' +\n"
         "      loaded + ' tables=' + tables.length + ' with_rows=' + rows);\n"
         "});\n"
         "</script>\n</body>\n</html>\n";
    return o.str();
  }
  std::string Markdown() const { return md_.str(); }
  const std::vector<std::string>& linked() const { return linked_; }
  /// A directory whose stages drew no figures (pipeline.json "figures": false): each Figure is
  /// a note instead.
  void NoFigures() { figures_on_ = false; }

 private:
  static constexpr char kFigureMark = '\x01';  // never in escaped text
  std::string FigureHtml(const std::string& rel, const std::string& caption) const {
    const std::string data = ReadFile((fs::path(dir_) / rel).string());
    const bool svg = rel.size() > 4 && rel.substr(rel.size() - 4) == ".svg";
    const std::string uri = svg ? "data:image/svg+xml;base64," + Base64(SizedSvg(data))
                                : "data:image/png;base64," + Base64(data);
    return "<figure><img src=\"" + uri + "\" alt=\"" + Esc(caption) + "\" data-file=\"" + Esc(rel) +
           "\"><figcaption>" + Esc(caption) + " (" + Esc(rel) + ")</figcaption></figure>\n";
  }
  std::string WithFigures(const std::string& html) const {
    std::string out;
    size_t p = 0;
    for (size_t a = html.find(kFigureMark); a != std::string::npos; a = html.find(kFigureMark, p)) {
      const size_t b = html.find(kFigureMark, a + 1);
      out += html.substr(p, a - p);
      const auto& [rel, caption] = figures_.at(std::stoul(html.substr(a + 1, b - a - 1)));
      out += FigureHtml(rel, caption);
      p = b + 1;
    }
    return out + html.substr(p);
  }
  std::string dir_;
  std::ostringstream html_, md_;
  std::vector<std::pair<std::string, std::string>> figures_;  // rel, caption
  std::vector<std::string> linked_;
  bool figures_on_ = true;
};

// pipeline.json's "figures" (false: reproduce --no-plot, or no gnuplot); true when absent.
bool DrawsFigures(const std::string& dir) {
  const fs::path p = fs::path(dir) / "pipeline.json";
  if (!fs::is_regular_file(p)) return true;
  return JsonView(ReadJsonFile(p.string()), "pipeline.json").value("figures", true);
}

bool IsFigure(const std::string& rel) {
  const auto ends = [&](const char* e) {
    const std::string x(e);
    return rel.size() >= x.size() && rel.compare(rel.size() - x.size(), x.size(), x) == 0;
  };
  return ends(".png") || ends(".svg");
}

/// A CSV with a header, as columns; a missing column, a ragged row or a cell that is not a
/// number is a ConfigError naming the file (relative to --in), the line and the column.
class CsvColumns {
 public:
  CsvColumns() = default;
  CsvColumns(const std::string& dir, const std::string& rel) : rel_(rel) {
    std::ifstream in((fs::path(dir) / rel).string());
    if (!in) Fail("cannot be read");
    std::string line;
    std::getline(in, line);
    std::vector<std::string> names;
    {
      std::stringstream ss(line);
      std::string n;
      while (std::getline(ss, n, ',')) names.push_back(n);
    }
    if (names.empty()) Fail("has no header line");
    for (size_t row = 2; std::getline(in, line); ++row) {
      std::stringstream ss(line);
      std::string v;
      size_t i = 0;
      for (; std::getline(ss, v, ','); ++i) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (i >= names.size())
          Fail("line " + std::to_string(row) + " has more cells than the header's " +
               std::to_string(names.size()));
        if (v.empty() || *end != '\0')
          Fail("line " + std::to_string(row) + ", column " + names[i] + ": '" + v +
               "' is not a number");
        cols_[names[i]].push_back(x);
      }
      if (i != names.size())
        Fail("line " + std::to_string(row) + " has " + std::to_string(i) + " cells, the header " +
             std::to_string(names.size()));
    }
  }
  /// The column `name`, non-empty.
  const std::vector<double>& at(const std::string& name) const {
    const auto it = cols_.find(name);
    if (it == cols_.end() || it->second.empty()) Fail("has no column " + name + " with data");
    return it->second;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw ConfigError("--in", "--in: " + rel_ + " " + what);
  }
  std::string rel_;
  std::map<std::string, std::vector<double>> cols_;
};

std::string TfString(const JsonView& tf) {
  const auto poly = [](const JsonView& c) {
    std::string s;
    const int n = static_cast<int>(c.size()) - 1;
    for (int i = 0; i <= n; ++i) {
      const double v = c[i].get<double>();
      if (v == 0 && n > 0) continue;
      std::string term = Fmt(std::abs(v), 6);
      const int p = n - i;
      if (p >= 1) term += p == 1 ? " s" : " s^" + std::to_string(p);
      s += s.empty() ? (v < 0 ? "-" : "") + term : (v < 0 ? " - " : " + ") + term;
    }
    return s.empty() ? std::string("0") : s;
  };
  return "(" + poly(tf["num"]) + ") / (" + poly(tf["den"]) + ")";
}

// --- the figures of Figs. 5-9, MRAC (left) and L1 (right) -------------------------------------

struct Panel {
  std::string ylabel;
  // gnuplot plot elements; %F stands for the controller's CSV and %B for the baseline's (each
  // replaced by its GnuplotFile literal)
  std::vector<std::string> curves;
};

// `curve` with %F replaced by `f` and %B by `b` in one pass (a replacement is not scanned
// again, so a % in a path cannot turn into a placeholder).
std::string Substitute(const std::string& curve, const std::string& f, const std::string& b) {
  std::string s;
  for (size_t i = 0; i < curve.size(); ++i) {
    if (curve[i] == '%' && i + 1 < curve.size() && (curve[i + 1] == 'F' || curve[i + 1] == 'B')) {
      s += curve[i + 1] == 'F' ? f : b;
      ++i;
    } else {
      s += curve[i];
    }
  }
  return s;
}

void DrawFigure(const std::string& dir, const std::vector<std::string>& tuned,
                const std::string& name, const std::string& title, const std::vector<Panel>& rows) {
  const std::string figs = (fs::path(dir) / "figures").string();
  fs::create_directories(figs);
  const std::string svg = (fs::path(figs) / (name + ".svg")).string();
  const std::string tmp = svg + ".tmp";
  const std::string base = (fs::path(dir) / "sim_baseline" / "timeseries.csv").string();
  std::ostringstream g;
  g << "set terminal svg size " << 600 * tuned.size() << "," << 330 * rows.size() + 60
    << " font 'Sans,11' background '#ffffff'\n"
    << "set output " << GnuplotFile(tmp)
    << "\nset datafile separator ','\nset key autotitle columnhead\n"
    << "set grid\nset format y '%.3g'\nset key top right font 'Sans,9'\nset xlabel 't (s)'\n"
    << "set multiplot layout " << rows.size() << "," << tuned.size() << " title "
    << GnuplotString(title) << "\n";
  for (const auto& p : rows) {
    for (const auto& k : tuned) {
      const std::string csv = (fs::path(dir) / ("sim_" + k) / "timeseries.csv").string();
      g << "set title " << GnuplotString(Label(k)) << "\nset ylabel " << GnuplotString(p.ylabel)
        << "\nplot ";
      for (size_t i = 0; i < p.curves.size(); ++i)
        g << (i ? ", " : "") << Substitute(p.curves[i], GnuplotFile(csv), GnuplotFile(base));
      g << "\n";
    }
  }
  g << "unset multiplot\n";
  RunGnuplot(g.str(), figs, {svg});
}

void DrawTimeHistories(const std::string& dir, const std::vector<std::string>& tuned) {
  const std::string ev = " every 20 ";
  DrawFigure(dir, tuned, "fig5_response",
             "Fig. 5 analogue: load factor and pitch rate, tuning command",
             {{"n_z (g)",
               {"%F" + ev + "using 't':'r' with lines lw 1 dt 2 lc 'gray' title 'command r'",
                "%B" + ev + "using 't':'nz' with lines lw 1.5 lc '#999999' title 'baseline'",
                "%F" + ev + "using 't':'nz_des' with lines lw 2.5 lc 'black' title 'desired'",
                "%F" + ev + "using 't':'nz' with lines lw 1.5 lc 'red' title 'adaptive'"}},
              {"q (deg/s)",
               {"%B" + ev +
                    "using 't':(column('q')*180/pi) with lines lw 1.5 lc '#999999' title "
                    "'baseline'",
                "%F" + ev +
                    "using 't':(column('q_des')*180/pi) with lines lw 2.5 lc 'black' title "
                    "'desired'",
                "%F" + ev +
                    "using 't':(column('q')*180/pi) with lines lw 1.5 lc 'red' title "
                    "'adaptive'"}}});
  DrawFigure(dir, tuned, "fig6_errors", "Fig. 6 analogue: errors against the desired response",
             {{"n_z - n_{z,des} (g)",
               {"%B" + ev +
                    "using 't':(column('nz')-column('nz_des')) with lines lw 1.5 lc "
                    "'#999999' title 'baseline'",
                "%F" + ev +
                    "using 't':(column('nz')-column('nz_des')) with lines lw 1.5 lc "
                    "'red' title 'adaptive'"}},
              {"q - q_{des} (deg/s)",
               {"%B" + ev +
                    "using 't':((column('q')-column('q_des'))*180/pi) with lines lw "
                    "1.5 lc '#999999' title 'baseline'",
                "%F" + ev +
                    "using 't':((column('q')-column('q_des'))*180/pi) with lines lw "
                    "1.5 lc 'red' title 'adaptive'"}}});
  DrawFigure(dir, tuned, "fig7_elevator", "Fig. 7 analogue: elevator deflection and rate",
             {{"eta (deg)",
               {"%B" + ev +
                    "using 't':(column('eta')*180/pi) with lines lw 1.5 lc '#999999' "
                    "title 'baseline'",
                "%F" + ev +
                    "using 't':(column('eta')*180/pi) with lines lw 1.5 lc 'red' title "
                    "'adaptive'"}},
              {"eta rate (deg/s)",
               {"%B" + ev +
                    "using 't':(column('eta_rate')*180/pi) with lines lw 1.5 lc "
                    "'#999999' title 'baseline'",
                "%F" + ev +
                    "using 't':(column('eta_rate')*180/pi) with lines lw 1.5 lc 'red' "
                    "title 'adaptive'"}}});
  // The adaptive parameters can chatter fast (a large tuned gain): every 2nd sample, no aliasing.
  const std::string ev2 = " every 2 ";
  DrawFigure(dir, tuned, "fig8_9_adaptive",
             "Figs. 8-9 analogue: adaptive parameters and control-effectiveness estimate",
             {{"theta",
               {"%F" + ev2 +
                    "using 't':'theta_nz' with lines lw 1 lc '#1f5bd1' title "
                    "'theta_{nz}'",
                "%F" + ev2 +
                    "using 't':'theta_q' with lines lw 1 lc '#2ca02c' title "
                    "'theta_q'",
                "%F" + ev2 +
                    "using 't':'theta_eI' with lines lw 1 lc '#c51b8a' title "
                    "'theta_{eI}'"}},
              {"lambda_{hat} - 1",
               {"%F" + ev2 +
                "using 't':(column('lambda_hat')-1) with lines lw 1.5 lc 'black' "
                "title 'lambda_{hat} - 1'"}}});
}

// --- comparisons ------------------------------------------------------------------------------

/// "MRAC 0.203, L1 0.210: L1 higher by 3.4 %" (lower_better: which one is better).
std::string Compare(const std::string& what, double mrac, double l1, const std::string& unit,
                    int better /* -1 lower is better, +1 higher is better, 0 neither */) {
  std::string s = what + ": MRAC " + Fmt(mrac) + unit + ", L1 " + Fmt(l1) + unit;
  if (!std::isfinite(mrac) || !std::isfinite(l1)) return s;
  const double scale = std::max(std::abs(mrac), std::abs(l1));
  if (scale == 0 || std::abs(mrac - l1) <= 1e-9 * scale) return s + ": the same";
  const double rel = 100.0 * std::abs(l1 - mrac) / std::max(std::abs(mrac), 1e-300);
  s += std::string(": L1 ") + (l1 > mrac ? "higher" : "lower") + " by " + Fmt(rel, 3) +
       " % of MRAC's";
  if (better != 0) {
    const bool l1_better = better < 0 ? l1 < mrac : l1 > mrac;
    s += std::string(" (") + (l1_better ? "L1" : "MRAC") + " better)";
  }
  return s;
}

JsonView Controller(const JsonView& list, const std::string& name) {
  for (const auto& c : list.elements())
    if (c.value("controller", "") == name || c.value("name", "") == name) return c;
  list.Fail("has no entry for controller " + name);
}

// Section 6b: the handling-qualities criteria of MIL-STD-1797A / MIL-HDBK-1797 (hq/hq.json),
// every evaluated controller nominal and at its HQ delay margins.
void HqCriteriaSection(Doc* d, const JsonView& hq) {
  const JsonView crit = hq["hq_criteria"];
  const std::string cat = crit["category"].get<std::string>();
  d->Heading(2, "6b. HQ criteria of MIL-STD-1797A / MIL-HDBK-1797 (Category " + cat + ")", "hq");
  const JsonView loes_opt = crit["loes"];
  d->Para(
      "The standard criteria of the pitch response, for each controller on the map's nominal "
      "plant (pitch break " +
      std::string(hq["scenario"]["pitch_break"].get<bool>() ? "on" : "off") +
      "), nominal and with the pure delay at each of its HQ delay margins (section 3). LOES: "
      "q/r = K (s + 1/T_theta2) e^(-tau_e s) / (s^2 + 2 zeta_sp omega_sp s + omega_sp^2) and "
      "nz/r = K e^(-tau_e s) / (same), fitted to the chirp's measured response over " +
      Num(loes_opt["omega_min"]) + " to " + Num(loes_opt["omega_max"]) +
      " rad/s (trusted points only) by the handbook's mismatch M = 20/N sum[(dG dB)^2 + "
      "0.01745 (dphi deg)^2]; M up to about " +
      Num(loes_opt["good_fit_cost"]) +
      " is a good match. CAP = omega_sp^2 / (n/alpha) with n/alpha = (V/g)(-Za) = " +
      Num(hq["n_alpha_g_per_rad"]) +
      " g/rad; tau_e is the q/r LOES delay; bandwidth and phase delay from the measured "
      "theta/r = (q/r)/(j omega); Gibson's dropback DB/q_ss (the attitude at the release minus "
      "its final value, over the steady rate) and q_peak/q_ss from the map's step held " +
      Num(crit["dropback_pulse"]["hold_s"]) +
      " s and released. The boundaries and their sources are configs/paper.json hq_criteria; "
      "the bandwidth boundaries and the CAP floor of level 3 are marked uncertain there. These "
      "criteria judge the loop as a piloted aircraft's pitch response, the levels of section 5 "
      "judge the paper's step-response table: they answer different questions (hq/hq.json).");
  const auto evals = [&](const std::string& k) {
    std::vector<JsonView> v{hq["controllers"][k]};
    for (const auto& e : hq["controllers"][k]["delayed"].elements()) v.push_back(e);
    return v;
  };
  const auto what = [](const JsonView& e) {
    const std::string label = e["label"].get<std::string>();
    return label == "nominal" ? label : label + " (" + Num(e["delay_s"]) + " s)";
  };
  const auto level = [](const JsonView& c) {
    return c["level"].is_null() ? "not evaluated: " + c["reason"].get<std::string>()
                                : "level " + c["level_name"].get<std::string>();
  };
  std::vector<std::vector<std::string>> fits, levels;
  std::vector<std::string> notes;
  for (const auto& kv : hq["order"].elements()) {
    const std::string k = kv.get<std::string>();
    for (const JsonView& e : evals(k)) {
      const JsonView c = e["criteria"];
      if (e["chirp"]["status"].get<std::string>() != "ok" ||
          e["pulse"]["status"].get<std::string>() != "ok")
        notes.push_back(k + ", " + what(e) + ": chirp " + e["chirp"]["status"].get<std::string>() +
                        ", pulse " + e["pulse"]["status"].get<std::string>() +
                        " (a diverged run is worse than every level)");
      const JsonView q = e["loes"], n = e["loes_nz"];
      std::string zero = Num(q["one_over_T_theta2"]);
      for (const auto& b : q["at_bound"].elements())
        if (b.get<std::string>() == "one_over_T_theta2 upper")
          zero = ">= " + zero + " (upper bound: no lead in range)";
      const auto cost = [](const JsonView& f) {
        return f["fit_cost"].is_null()
                   ? f["status"].get<std::string>()
                   : Num(f["fit_cost"], 3) + (f["good_fit"].get<bool>() ? " (good)" : "");
      };
      fits.push_back({k, what(e), Num(q["omega_sp_rad_s"]), Num(q["zeta_sp"]), zero,
                      Num(q["tau_e_s"]), cost(q), Num(q["mismatch_inside_muad"]), cost(n),
                      Num(n["tau_e_s"])});
      const JsonView bw = c["bandwidth"], db = c["dropback"];
      levels.push_back(
          {k, what(e), Num(c["cap"]["value"], 3) + "; " + level(c["cap"]),
           Num(c["tau_e"]["value"], 3) + "; " + level(c["tau_e"]),
           Num(bw["omega_bw_rad_s"], 3) +
               (bw["limited_by"].get<std::string>().empty()
                    ? std::string()
                    : " (" + bw["limited_by"].get<std::string>() + ")") +
               ", " + Num(bw["phase_delay_s"], 3) + "; " + level(bw),
           Num(db["value"], 3) + ", " + Num(db["q_peak_over_q_ss"], 3) + "; " + level(db)});
    }
  }
  d->Table(
      "Low-order equivalent systems of the measured responses (hq/hq.json)",
      {"controller", "evaluation", "omega_sp (rad/s)", "zeta_sp", "1/T_theta2 (1/s)", "tau_e (s)",
       "q/r mismatch M", "q/r mismatch inside MUAD", "nz/r mismatch M", "nz/r tau_e (s)"},
      fits);
  d->Table("Criteria and levels, Category " + cat + " (hq/hq.json)",
           {"controller", "evaluation", "CAP (1/(g s^2)); level", "tau_e (s); level",
            "omega_BW (rad/s, limited by), tau_p (s); level",
            "DB/q_ss (s), q_peak/q_ss (Gibson); level"},
           levels);
  if (!notes.empty()) d->List(notes);
  d->Figure("hq/cap_zeta.svg", "CAP against zeta_sp with the level boundaries");
  d->Figure("hq/bandwidth_phase_delay.svg",
            "Pitch-attitude bandwidth and phase delay with the level boundaries");
  d->Figure("hq/loes_fit.svg", "Measured q/r and its LOES, each controller at the nominal delay");
}

}  // namespace

std::vector<std::string> ReportFigures() {
  return {"figures/fig5_response.svg", "figures/fig6_errors.svg", "figures/fig7_elevator.svg",
          "figures/fig8_9_adaptive.svg"};
}

void CheckReportInputs(const std::string& dir) {
  if (dir.empty() || !fs::is_directory(dir))
    throw ConfigError("--in",
                      "--in: " + dir + " is not a directory (a reproduce output directory)");
  std::vector<std::string> files = RequiredInputs();
  // Every seed's tuning that seeds.json lists (read only once it is known to exist).
  if (fs::is_regular_file(fs::path(dir) / "seeds.json")) {
    const JsonView seeds(ReadJsonFile((fs::path(dir) / "seeds.json").string()), "seeds.json");
    if (seeds["seeds"].empty()) seeds["seeds"].Fail("is empty");
    std::vector<std::string> names;
    for (const auto& k : seeds["tuned"].elements()) names.push_back(k.get<std::string>());
    for (const char* k : {"mrac", "l1"})
      if (std::find(names.begin(), names.end(), k) == names.end())
        throw ConfigError("--in", std::string("--in: seeds.json: the report compares MRAC and L1, "
                                              "but ") +
                                      k + " was not tuned");
    for (const auto& k : names) {
      for (const char* f : {"/strip.svg", "/tdm.json"}) files.push_back("tdm_" + k + f);
      for (const char* f : {"/timeseries.csv", "/summary.json"}) files.push_back("sim_" + k + f);
      for (const auto& s : seeds["seeds"].elements()) {
        files.push_back(TuneDir(k, s.get<std::string>()) + "/result.json");
        files.push_back(TuneDir(k, s.get<std::string>()) + "/convergence.png");
      }
    }
  }
  // The optional results of the page (montecarlo and pareto stages), when present.
  for (const char* f : {"montecarlo/summary.json", "pareto/front.json"})
    if (fs::exists(fs::path(dir) / f)) files.push_back(f);
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() && name.rfind("worstcase_", 0) == 0 &&
        fs::exists(e.path() / "worstcase.json"))
      files.push_back(name + "/worstcase.json");
  }
  const bool figures = DrawsFigures(dir);
  for (const auto& f : files)
    if ((figures || !IsFigure(f)) && !fs::is_regular_file(fs::path(dir) / f))
      throw ConfigError("--in", "--in: " + dir + " lacks " + f +
                                    " (not a complete adaptune reproduce directory)");
  // Every result the page reads must have the format this version writes (docs/outputs.md):
  // a reader refuses a format it does not know. (A writer whose format number rises without
  // this table fails the report tests, which rebuild the page of a fresh reproduce directory.)
  for (const auto& f : files) {
    const std::string expected = ResultFormat(f);
    if (expected.empty()) continue;
    const Json j = ReadJsonFile((fs::path(dir) / f).string());
    const std::string got = j.is_object() && j.contains("format") && j["format"].is_string()
                                ? j["format"].get<std::string>()
                                : std::string("(none)");
    if (got != expected)
      throw ConfigError("--in", "--in: " + f + " has format " + got + ", not " + expected +
                                    " (written by another version of adaptune?)");
  }
}

// A fraction and its interval in percent: "62.0 % [55.1, 68.4]".
static std::string PercentWithInterval(const JsonView& level) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << 100.0 * level["fraction"].get<double>() << " % ["
     << 100.0 * level["ci95"][0].get<double>() << ", " << 100.0 * level["ci95"][1].get<double>()
     << "]";
  return os.str();
}

// Sections 5b and 5c: montecarlo/summary.json and worstcase_<controller>/worstcase.json, each
// when present (a pipeline without a montecarlo section has neither).
static void DispersedSections(Doc* d, const std::string& dir) {
  const auto exists = [&](const std::string& rel) { return fs::exists(fs::path(dir) / rel); };
  const auto J = [&](const std::string& rel) {
    return JsonView(ReadJsonFile((fs::path(dir) / rel).string()), rel);
  };
  if (exists("montecarlo/summary.json")) {
    const JsonView mc = J("montecarlo/summary.json");
    d->Heading(2, "5b. Dispersed robustness (Monte Carlo)", "montecarlo");
    std::string params;
    for (const auto& p : mc["montecarlo"]["parameters"].elements())
      params += (params.empty() ? "" : "; ") + p["describe"].get<std::string>();
    d->Para(std::to_string(mc["evaluated"].get<long>()) + " samples (seed " +
            std::to_string(mc["seed"].get<long>()) +
            ") of every uncertain parameter at once, each flown on the map's " +
            Num(mc["scenario"]["step_amplitude_g"]) +
            " g step by every controller with its "
            "tuned gains: " +
            params +
            ". Fractions of the samples at each handling-quality level, with exact 95 % "
            "(Clopper-Pearson) intervals.");
    std::vector<std::vector<std::string>> rows;
    for (const auto& kv : mc["controllers_order"].elements()) {
      const std::string k = kv.get<std::string>();
      const JsonView c = mc["controllers"][k];
      const JsonView lv = c["levels"];
      const JsonView w = c["worst"]["overshoot"];
      rows.push_back({k, PercentWithInterval(lv["level_1"]), PercentWithInterval(lv["level_2"]),
                      PercentWithInterval(lv["level_3"]), PercentWithInterval(lv["worse"]),
                      Num(c["diverged"]),
                      w.empty() ? "-"
                      : w[0]["status"].get<std::string>() == "diverged"
                          ? "diverged"
                          : Num(100.0 * w[0]["value"].get<double>(), 4) + " %"});
    }
    d->Table("Level fractions over the samples (montecarlo/summary.json)",
             {"controller", "level 1", "level 2", "level 3", "worse than 3", "diverged",
              "worst overshoot"},
             rows);
    if (exists("montecarlo/levels.svg"))
      d->Figure("montecarlo/levels.svg", "Level fractions with their 95 % intervals");
  }
  std::vector<std::vector<std::string>> rows;
  for (const auto& info : Controllers()) {
    const std::string rel = "worstcase_" + info.name + "/worstcase.json";
    if (!exists(rel)) continue;
    const JsonView w = J(rel);
    if (w["objective"].get<std::string>() != "overshoot") continue;  // the table's objective
    const JsonView cmp = w["comparison"];
    // A diverged run's objective is 1e6 (2 - t_end / horizon): say so, with the time it ended.
    const double horizon = w["provenance"]["config"]["map"]["step_time"].get<double>() +
                           w["provenance"]["config"]["map"]["after_step"].get<double>();
    auto pct = [&](const JsonView& v) {
      const double x = v.get<double>();
      if (x < 1e6) return Num(100.0 * x, 4) + " %";
      return "diverged at " + Num((2.0 - x / 1e6) * horizon, 3) + " s";
    };
    std::string at;  // in the order of montecarlo.parameters
    for (const auto& b : w["box"].elements()) {
      const std::string path = b["path"].get<std::string>();
      at += (at.empty() ? "" : ", ") + path + " " + Num(w["worst"]["values"][path], 4);
    }
    rows.push_back({info.name, pct(w["worst"]["objective"]),
                    cmp.contains("grid") ? pct(cmp["grid"]["objective"]) : "-",
                    cmp.contains("montecarlo") ? pct(cmp["montecarlo"]["objective"]) : "-",
                    Num(w["worst"]["outcome"]["level"]), at,
                    std::to_string(w["search"]["evaluations"].get<long>())});
  }
  if (!rows.empty()) {
    d->Heading(2, "5c. Worst case", "worstcase");
    d->Para(
        "The largest overshoot of the 1 g step over the uncertainty box, found by a global "
        "search (GA, then COBYLA), against the worst cell of a grid over the same box and "
        "the worst Monte Carlo sample (worstcase_<controller>/worstcase.json; each file "
        "holds the command that reruns its worst point).");
    d->Table("Worst case per controller",
             {"controller", "search: overshoot", "grid: worst cell", "Monte Carlo: worst sample",
              "level at the worst point", "worst point", "evaluations"},
             rows);
  }
}

void WriteReport(const std::string& dir, bool draw_figures) {
  CheckReportInputs(dir);
  const auto J = [&](const std::string& rel) {
    return JsonView(ReadJsonFile((fs::path(dir) / rel).string()), rel);
  };
  const JsonView pipeline = J("pipeline.json");
  const JsonView tuned = J("tuned_config.json");
  const JsonView report_cfg = tuned.object_or_empty("report");
  const JsonView paper = report_cfg.object_or_empty("paper");
  const JsonView seeds = J("seeds.json");
  // Every tuned controller (registry order), each with its best verified seed's results.
  struct Tuned {
    std::string name, label, seed;
    JsonView result, tdm, summary;
    CsvColumns ts;
  };
  std::vector<Tuned> tc;
  std::vector<std::string> tuned_names;
  for (const auto& k : seeds["tuned"].elements()) {
    Tuned t;
    t.name = k.get<std::string>();
    t.label = Label(t.name);
    t.seed = seeds["controllers"][t.name]["chosen_seed"].get<std::string>();
    t.result = J(TuneDir(t.name, t.seed) + "/result.json");
    t.tdm = J("tdm_" + t.name + "/tdm.json");
    t.summary = J("sim_" + t.name + "/summary.json");
    t.ts = CsvColumns(dir, "sim_" + t.name + "/timeseries.csv");
    tuned_names.push_back(t.name);
    tc.push_back(std::move(t));
  }
  const auto find = [&](const std::string& name) -> const Tuned& {
    for (const auto& t : tc)
      if (t.name == name) return t;
    throw std::runtime_error("no tuned controller " + name);
  };
  // The paper's pair, for the comparisons that are the paper's.
  const Tuned& tm = find("mrac");
  const Tuned& tl = find("l1");
  const std::string chosen[2] = {tm.seed, tl.seed};
  const JsonView tune[2] = {tm.result, tl.result};
  const JsonView mrac_at_l1 = J("cost_mrac_at_l1_gains/cost.json");
  const auto tdm_str0 = [](const JsonView& t) {
    return (t.value("at_least", false) ? ">= " : "") + Num(t["time_delay_margin_s"]) + " s";
  };
  const JsonView tdm_b = J("tdm_baseline/tdm.json");
  const JsonView tdm_m = tm.tdm;
  const JsonView tdm_l = tl.tdm;
  const JsonView margins = J("margins/margins.json");
  const JsonView sum_b = J("sim_baseline/summary.json");
  const JsonView sum_m = tm.summary;
  const JsonView map_m = J("map_malpha_mq/map.json"), map_l = J("map_lambda/map.json");
  const JsonView frf = J("frf/frf.json");
  const JsonView hq_criteria = J("hq/hq.json");
  const JsonView l1c = J("l1cond/l1cond.json");
  const JsonView eq = J("equivalence/equivalence.json");
  const CsvColumns ts_b(dir, "sim_baseline/timeseries.csv");
  const auto& ts_m = tm.ts;
  const auto& ts_l = tl.ts;

  Doc d(dir);
  const bool figures = pipeline.value("figures", true);
  if (!figures) d.NoFigures();
  const std::string title =
      "MRAC with hedging vs L1 adaptive control: reproduction of Bierling "
      "et al., \"Similarities of Hedging and L1 Adaptive Control\"";
  d.Heading(1, title);
  const JsonView prov = pipeline["provenance"];
  d.Para("Profile " + pipeline.value("profile", std::string("?")) + ", tuning seeds " +
         seeds["seeds"].front().get<std::string>() + " to " +
         seeds["seeds"].back().get<std::string>() + " for each controller, adaptune " +
         prov.value("version", std::string("?")) + " (git " +
         prov.value("git_commit", std::string("?")) +
         "). Every number below is read "
         "from the result files of this directory (named with each table); `adaptune report "
         "--in DIR` rebuilds this page from them. Pipeline wall time " +
         Fmt(pipeline["timing"].value("wall_time_s", 0.0), 3) + " s.");

  // 1. The case.
  d.Heading(2, "1. The case", "case");
  const JsonView pl = tuned["plant"];
  const JsonView de = tuned["design"];
  std::vector<std::vector<std::string>> rows;
  for (const char* k : {"Za", "Zq", "Ma", "Mq", "Ze", "Me"})
    rows.push_back({k, Num(pl[k], 6), Num(de[k], 6)});
  rows.push_back({"V (m/s), g (m/s^2)", Num(pl["V"], 6) + ", " + Num(pl["g"], 6), "same"});
  rows.push_back({"lambda (true control effectiveness)", Num(pl["lambda"]), "1 (assumed)"});
  rows.push_back({"pitch break (eq. 31)",
                  std::string(pl["pitch_break"].get<bool>() ? "on" : "off") +
                      ", alpha_b = " + Num(pl["alpha_break_deg"]) +
                      " deg, f = -2 Ma0 (alpha - alpha_b), Ma0 = " + Num(pl["pitch_break_Ma0"]),
                  "not modelled"});
  d.Table("Short-period plant (tuned_config.json: plant = truth, design = the controllers' model)",
          {"coefficient", "plant (truth)", "design (controllers)"}, rows);
  const JsonView in = tuned["input"];
  d.Table(
      "Input channel u_cmd -> [tau] -> structural filter -> computer delay -> actuator -> eta "
      "(tuned_config.json: input)",
      {"element", "transfer function"},
      {{"structural filter", TfString(in["structural_filter"])},
       {"computer delay (2nd-order Pade)", TfString(in["computer_delay"])},
       {"actuator", TfString(in["actuator"])},
       {"pure delay tau (only for the margin)", Num(in["tau"]) + " s"}});
  const JsonView bl = tuned["baseline"];
  d.Table(
      "Baseline controller u_BL = ky' [nz, q, eI] + kr r (eq. 32) and its analytic margins "
      "(margins/margins.json)",
      {"quantity", "value"},
      {{"ky", bl["ky"].dump()},
       {"kr", Num(bl["kr"])},
       {"gain crossover", Num(margins["crossover_rad_s"]) + " rad/s"},
       {"phase margin", Num(margins["phase_margin_deg"]) + " deg"},
       {"gain margin", Num(margins["gain_margin_db"]) + " dB at " +
                           Num(margins["phase_crossover_rad_s"]) + " rad/s"},
       {"analytic time-delay margin", Num(margins["time_delay_margin_s"]) + " s"}});
  d.Figure("margins/bode.png", "Baseline loop broken at u_cmd: Bode plot");
  const JsonView cost = tuned["cost"];
  d.Para("Where the paper leaves gaps, docs/model.md fixes them; the choices and why:");
  d.List(
      {"Structural filter: its transfer function is lost in the paper (Table 2 shows \"0\"); "
       "here " +
           TfString(in["structural_filter"]) + ", a config value.",
       "Baseline gains: the paper gives none; ky = " + bl["ky"].dump() +
           " was chosen so that the nominal loop has the paper's baseline time-delay margin "
           "(analytic " +
           Num(margins["time_delay_margin_s"]) + " s here, paper " +
           (paper.contains("table4") && paper["table4"].contains("baseline")
                ? Num(paper["table4"]["baseline"]) + " s"
                : std::string("n/a")) +
           ") and HQ level 1 on a 1 g step.",
       "Tuning command: " + sum_m["command"].value("description", std::string("?")) + " over " +
           Num(sum_m["horizon_s"]) + " s (not given in the paper).",
       "Tuning cost J = w_inf max|e| + w_2 rms(e) + w_u rms(u_cmd - u_des)/max|u_des| with "
       "w_inf = " +
           Num(cost["w_inf"]) + ", w_2 = " + Num(cost["w_2"]) + ", w_u = " + Num(cost["w_u"]) +
           " (weights not given in the paper), e against the desired "
           "response = the baseline on the nominal plant without the pitch break.",
       "Time-delay margin (case version 2): the largest tau for which every delay in [0, tau] "
       "is stable; a delayed run of the tuning command over " +
           Num(tdm_b["settings"]["horizon_s"]) +
           " s is stable if it did not diverge and the peak |nz| over " +
           tdm_b["settings"]["last_window_s"].dump() + " s is below " +
           Num(tdm_b["settings"]["quiet_g"]) + " g or no larger than the peak over " +
           tdm_b["settings"]["first_window_s"].dump() + " s; found by a " +
           Num(tdm_b["settings"]["scan_step_s"]) + " s scan and bisection to " +
           Num(tdm_b["settings"]["resolution_s"]) + " s; pitch break " +
           (tdm_b["settings"]["pitch_break"].get<bool>() ? "on" : "off") +
           ". Tuning constraint: margin >= " + Num(tdm_b["settings"]["required_s"]) +
           " s, screened on a " + Num(tune[0]["verification"]["screen_scan_step_s"]) +
           " s scan during the search and verified on a " + Num(tune[0]["verification"]["grid_s"]) +
           " s grid for the reported gains.",
       "HQ delay margin (new in case version 2): for each level, the largest delay of a " +
           Num(tdm_b["hq_delay_margin"]["grid_s"]) +
           " s grid up to which the map's 1 g step on the nominal plant keeps that level or "
           "better at every grid delay.",
       "sigma-modification: one sigma per law keeping the paper's leakage rates; sigma_theta "
       "= " +
           Num(tuned["mrac"]["sigma_theta"]) + " (Gamma sigma_theta = 2.5 1/s at Gamma = " +
           Fmt(2.5 / tuned["mrac"]["sigma_theta"].get<double>()) +
           "), "
           "sigma_lambda = " +
           Num(tuned["mrac"]["sigma_lambda"]) +
           " (the paper's 0.01 with gamma_lambda at the paper's scale).",
       "Gains in this page's units (rad, g): the paper's Gamma of about 250 does not transfer; "
       "the plant's load-factor gain is about 1500 g/rad, so the tuned Gamma are of order "
       "1e-6 and are searched on a log scale.",
       "Pitch break read with consistent units: alpha_b in rad, Ma0 fixed at the nominal Ma so "
       "the break does not move when Ma is varied on a map."});

  // 2. Table 3.
  d.Heading(2, "2. Tuned parameters (Table 3 analogue)", "table3");
  const JsonView p3 = paper.object_or_empty("table3");
  const auto paper_val = [&](const char* k, const std::string& key) {
    if (!p3.contains(k) || !p3[k].contains(key)) return std::string("n/a");
    return Num(p3[k][key]);
  };
  const JsonView bm = tune[0]["best"];
  const JsonView bl1 = tune[1]["best"];
  const auto par = [](const JsonView& best, const std::string& k) {
    return best["parameters"].contains(k) ? Num(best["parameters"][k]) : std::string("-");
  };
  // One column per tuned controller, then the paper's two.
  const auto per = [&](const std::function<std::string(const Tuned&)>& f, const std::string& pm,
                       const std::string& pl) {
    std::vector<std::string> r;
    for (const auto& t : tc) r.push_back(f(t));
    r.push_back(pm);
    r.push_back(pl);
    return r;
  };
  const auto row = [&](const std::string& label, const std::function<std::string(const Tuned&)>& f,
                       const std::string& pm = "", const std::string& pl = "") {
    std::vector<std::string> r{label};
    for (auto& c : per(f, pm, pl)) r.push_back(c);
    rows.push_back(r);
  };
  rows.clear();
  std::vector<std::string> gene_names;
  for (const auto& t : tc)
    for (const auto& [k, v] : t.result["best"]["parameters"].items())
      if (std::find(gene_names.begin(), gene_names.end(), k) == gene_names.end())
        gene_names.push_back(k);
  std::sort(gene_names.begin(), gene_names.end(), [](const std::string& a, const std::string& b) {
    static const std::vector<std::string> order{"G_nz", "G_q", "G_eI", "gamma_lambda", "k"};
    const auto ia = std::find(order.begin(), order.end(), a) - order.begin();
    const auto ib = std::find(order.begin(), order.end(), b) - order.begin();
    return ia != ib ? ia < ib : a < b;
  });
  for (const auto& k : gene_names)
    row(
        k, [&](const Tuned& t) { return par(t.result["best"], k); }, paper_val("mrac", k),
        paper_val("l1", k));
  const auto section_value = [&](const Tuned& t, const char* key) {
    const std::string section = Info(ParseController(t.name, "seeds.json")).section;
    return tuned.contains(section) && tuned[section].contains(key) ? Num(tuned[section][key])
                                                                   : std::string("-");
  };
  row(
      "sigma_theta (fixed)", [&](const Tuned& t) { return section_value(t, "sigma_theta"); },
      paper_val("mrac", "sigma"), paper_val("l1", "sigma"));
  row(
      "sigma_lambda (fixed)", [&](const Tuned& t) { return section_value(t, "sigma_lambda"); },
      paper_val("mrac", "sigma"), paper_val("l1", "sigma"));
  row(
      "J", [](const Tuned& t) { return Num(t.result["best"]["J"]); }, paper_val("mrac", "J"),
      paper_val("l1", "J"));
  for (const char* term : {"linf", "rms", "control"})
    row(
        std::string("J term ") + term,
        [&](const Tuned& t) { return Num(t.result["best"]["terms"][term]); }, "n/a", "n/a");
  row(
      "J of the untuned config gains",
      [](const Tuned& t) { return Num(t.result["config_gains"]["J"]); }, "n/a", "n/a");
  row("feasible (margin >= required)",
      [](const Tuned& t) { return Num(t.result["best"]["feasible"]); });
  const auto verif = [](const JsonView& r) {
    const JsonView v = r["verification"];
    return std::string(v["passed"].get<bool>() ? "passed" : "FAILED") + " (" + Num(v["runs"]) +
           " runs on a " + Num(v["grid_s"]) + " s grid, " + Num(v["candidates_tried"]) +
           " candidate(s) tried)";
  };
  row("verification: stable at every grid delay up to the requirement",
      [&](const Tuned& t) { return verif(t.result); });
  const auto bound = [](const JsonView& best) {
    std::string s;
    for (const auto& a : best["at_bound"].elements())
      s += (s.empty() ? "" : ", ") + a.get<std::string>();
    return s.empty() ? std::string("none") : s;
  };
  row("gains on a bound of the search", [&](const Tuned& t) { return bound(t.result["best"]); });
  row("evaluations / generations", [](const Tuned& t) {
    return Num(t.result["evaluations"]) + " / " + Num(t.result["generations"]);
  });
  row("stop reason", [](const Tuned& t) { return Num(t.result["stop_reason"]); });
  row("seed (best verified of the seeds), population", [](const Tuned& t) {
    return Num(t.result["seed"]) + ", " + Num(t.result["options"]["population"]);
  });
  {
    std::vector<std::string> head{"parameter"};
    std::string files;
    for (const auto& t : tc) {
      head.push_back(t.label + " (this run)");
      files += (files.empty() ? "" : ", ") + TuneDir(t.name, t.seed) + "/result.json";
    }
    head.push_back("MRAC (paper)");
    head.push_back("L1 (paper)");
    d.Table("Tuned gains and tracking cost of each controller's best verified seed (" + files +
                "; paper values from the config's report.paper.table3, Gamma in the paper's "
                "units)",
            head, rows);
  }
  for (const auto& t : tc)
    d.Figure(TuneDir(t.name, t.seed) + "/convergence.png",
             t.label + " tuning convergence (seed " + t.seed + ")");

  // 2b. Over the seeds.
  d.Heading(2, "2b. Over the GA seeds: the verdict MRAC vs L1", "seeds");
  const JsonView rt = seeds["rank_test"];
  {
    rows.clear();
    const auto stat = [&](const char* k, const char* what) {
      const JsonView st = seeds["controllers"][k]["statistics"][what];
      return Num(st["median"]) + " [" + Num(st["min"]) + ", " + Num(st["max"]) + "]";
    };
    for (const auto& [what, label] : std::vector<std::pair<const char*, std::string>>{
             {"J", "tuned J"},
             {"time_delay_margin_s", "time-delay margin (s)"},
             {"hq_level_1", "HQ delay margin, level 1 (s)"},
             {"hq_level_2", "HQ delay margin, level 2 (s)"},
             {"hq_level_3", "HQ delay margin, level 3 (s)"}}) {
      std::vector<std::string> r{label};
      for (const auto& t : tc) r.push_back(stat(t.name.c_str(), what));
      rows.push_back(r);
    }
    {
      std::vector<std::string> r{"seeds whose best passed verification"};
      for (const auto& t : tc)
        r.push_back(Num(seeds["controllers"][t.name]["verified_seeds"]) + " of " +
                    std::to_string(seeds["seeds"].size()));
      rows.push_back(r);
    }
    std::vector<std::string> head{"quantity"};
    for (const auto& t : tc) head.push_back(t.label);
    d.Table("Median [min, max] over " + std::to_string(seeds["seeds"].size()) +
                " GA seeds per controller (seeds.json; a margin '>= x' counts as x, a level "
                "not held without delay as 0)",
            head, rows);
    rows.clear();
    for (const auto& t : tc)
      for (const auto& r : seeds["controllers"][t.name]["runs"].elements()) {
        const std::string k = t.name;
        std::string b;
        for (const auto& a : r["at_bound"].elements())
          b += (b.empty() ? "" : ", ") + a.get<std::string>();
        const auto hq_cell = [&](const char* L) {
          const JsonView m = r["hq_delay_margin_s"][L];
          return m.is_null() ? std::string("none") : Num(m);
        };
        rows.push_back({k, Num(r["seed"]), Num(r["J"], 6), Num(r["time_delay_margin_s"]),
                        hq_cell("level_1"), hq_cell("level_2"), hq_cell("level_3"),
                        Num(r["verified"]), b.empty() ? "none" : b});
      }
    d.Table("Every seed's tuned best (tune_<controller>_seed<seed>/result.json)",
            {"controller", "seed", "J", "margin (s)", "HQ L1 (s)", "HQ L2 (s)", "HQ L3 (s)",
             "verified", "gains on a bound"},
            rows);
  }
  d.Para("Mann-Whitney U test (two-sided, " + Num(rt["method"]) +
         ") of J(MRAC) against J(L1) "
         "over the seeds: U(MRAC) = " +
         Num(rt["u_a"]) + ", U(L1) = " + Num(rt["u_b"]) + ", p = " + Num(rt["p_value"]) +
         ". Verdict: " + rt["verdict"].get<std::string>() + "." +
         (seeds["seeds"].size() < 4
              ? " With " + std::to_string(seeds["seeds"].size()) +
                    " seeds per controller the smallest possible two-sided p is above 0.05: "
                    "this profile cannot find a significant difference; the full profile runs "
                    "more seeds."
              : std::string()));
  if (seeds["rank_tests"].size() > 1) {
    rows.clear();
    for (const auto& t : seeds["rank_tests"].elements())
      rows.push_back({Label(t["a"].get<std::string>()) + " vs " + Label(t["b"].get<std::string>()),
                      Num(t["u_a"]), Num(t["u_b"]), Num(t["p_value"]), Num(t["method"]),
                      t["verdict"].get<std::string>()});
    d.Table(
        "Every pair of tuned controllers: two-sided Mann-Whitney U of J over the seeds "
        "(seeds.json rank_tests)",
        {"pair (a vs b)", "U(a)", "U(b)", "p", "method", "verdict (5 % level)"}, rows);
  }
  {
    const double jm = bm["J"].get<double>(), jl = bl1["J"].get<double>();
    const double jx = mrac_at_l1["J"].get<double>();
    d.Para(
        "What hedging does here, stated as measured: both controllers hedge (their reference "
        "model or predictor sees the control deficiency), so this comparison cannot attribute a "
        "difference to hedging itself; it compares hedging alone (MRAC) with hedging plus L1's "
        "adaptive low-pass filter. Run with L1's tuned adaptation gains (Gamma, gamma_lambda), "
        "MRAC scores J = " +
        Fmt(jx) + " (cost_mrac_at_l1_gains/cost.json) against L1's " + Fmt(jl) +
        " and its own tuned " + Fmt(jm) +
        ": the part of the difference that remains at equal adaptation gains is the filter's. "
        "What hedging itself buys is measured against MRAC without hedging (section 2c).");
  }

  // 2c. What hedging buys: MRAC with hedging against the same law with the reference model not
  // hedged, both tuned alike over the same seeds.
  if (std::find(tuned_names.begin(), tuned_names.end(), "mrac_nohedge") != tuned_names.end()) {
    d.Heading(2, "2c. What hedging buys: MRAC with and without hedging", "hedging");
    const Tuned& tn = find("mrac_nohedge");
    const JsonView sm = seeds["controllers"]["mrac"]["statistics"];
    const JsonView sn = seeds["controllers"]["mrac_nohedge"]["statistics"];
    const auto med = [](const JsonView& st, const char* what) {
      return Num(st[what]["median"]) + " [" + Num(st[what]["min"]) + ", " + Num(st[what]["max"]) +
             "]";
    };
    const auto level1_cells = [&](const JsonView& map, const std::string& k) {
      return map["controllers"].contains(k) ? Num(map["controllers"][k]["level_counts"][0])
                                            : std::string("n/a");
    };
    rows.clear();
    rows.push_back({"tuned J, median [min, max] over the seeds", med(sm, "J"), med(sn, "J")});
    rows.push_back({"time-delay margin (s), median [min, max]", med(sm, "time_delay_margin_s"),
                    med(sn, "time_delay_margin_s")});
    for (const char* L : {"hq_level_1", "hq_level_2", "hq_level_3"})
      rows.push_back({std::string("HQ delay margin level ") + (L + 9) + " (s), median [min, max]",
                      med(sm, L), med(sn, L)});
    rows.push_back({"seeds whose best passed verification",
                    Num(seeds["controllers"]["mrac"]["verified_seeds"]),
                    Num(seeds["controllers"]["mrac_nohedge"]["verified_seeds"])});
    rows.push_back({"carried seed: J, margin",
                    Num(tm.result["best"]["J"]) + ", " + tdm_str0(tm.tdm),
                    Num(tn.result["best"]["J"]) + ", " + tdm_str0(tn.tdm)});
    rows.push_back({"Ma x Mq map: cells at level 1", level1_cells(map_m, "mrac"),
                    level1_cells(map_m, "mrac_nohedge")});
    rows.push_back({"lambda map: cells at level 1", level1_cells(map_l, "mrac"),
                    level1_cells(map_l, "mrac_nohedge")});
    d.Table(
        "MRAC with hedging against MRAC without hedging (seeds.json, tdm_*/tdm.json, "
        "map_*/map.json)",
        {"quantity", "MRAC with hedging", "MRAC without hedging"}, rows);
    for (const auto& t : seeds["rank_tests"].elements())
      if ((t["a"].json() == "mrac" && t["b"].json() == "mrac_nohedge") ||
          (t["a"].json() == "mrac_nohedge" && t["b"].json() == "mrac"))
        d.Para("Mann-Whitney U of J over the seeds, " + Label(t["a"].get<std::string>()) + " vs " +
               Label(t["b"].get<std::string>()) + ": p = " + Num(t["p_value"]) + ", " +
               t["verdict"].get<std::string>() + ".");
    d.Para(
        "Without hedging the reference model does not see the control deficiency of the "
        "input channel (actuator, computer delay, structural filter), so the adaptive law "
        "treats the channel's lag as a tracking error to cancel. The numbers above are what "
        "that costs on this case, each controller tuned alike; docs/model.md section 17 has "
        "the untuned comparison (the default gains diverge without hedging).");
  }

  // 3. Table 4.
  d.Heading(2, "3. Time-delay margins (Table 4 analogue)", "table4");
  const JsonView p4 = paper.object_or_empty("table4");
  const auto tdm_str = [](const JsonView& t) {
    return (t.value("at_least", false) ? ">= " : "") + Num(t["time_delay_margin_s"]) + " s";
  };
  const auto p4v = [&](const char* k) {
    return p4.contains(k) ? Num(p4[k]) + " s" : std::string("n/a");
  };
  const auto hq = [](const JsonView& t, const char* L) {
    const JsonView m = t["hq_delay_margin_s"][L];
    return m.is_null() ? std::string("not even at 0 s") : Num(m) + " s";
  };
  const auto row4 = [&](const std::string& name, const JsonView& t, const std::string& extra,
                        const char* key) {
    return std::vector<std::string>{
        name,
        tdm_str(t) + extra,
        p4v(key),
        hq(t, "level_1"),
        hq(t, "level_2"),
        hq(t, "level_3"),
        Num(t["simulations"]) + " + " + Num(t["hq_delay_margin"]["simulations"])};
  };
  d.Table("Stability and handling-qualities delay margins with the tuned gains (tdm_*/tdm.json)",
          {"controller", "time-delay margin (this run)", "paper", "HQ delay margin level 1",
           "level 2", "level 3", "simulations (stability + HQ)"},
          [&] {
            std::vector<std::vector<std::string>> r{
                row4("baseline", tdm_b, " (analytic " + Num(margins["time_delay_margin_s"]) + " s)",
                     "baseline")};
            for (const auto& t : tc) r.push_back(row4(t.label, t.tdm, "", t.name.c_str()));
            return r;
          }());
  for (const auto& tt : tc) {
    const JsonView* t = &tt.tdm;
    const std::string name = tt.label;
    const std::string rel = "tdm_" + tt.name;
    const JsonView st = (*t)["strip"];
    std::string pockets;
    for (const auto& iv : st["unstable_intervals_s"].elements())
      pockets +=
          (pockets.empty() ? "" : ", ") + std::string("[") + Num(iv[0]) + ", " + Num(iv[1]) + "]";
    d.Para(std::string(name) + " stability strip " + Num(st["spec"]) + " (" + Num(st["points"]) +
           " delays): " + Num(st["unstable"]) + " unstable; unstable stretches " +
           (pockets.empty() ? std::string("none") : pockets) + "; margin found by the search " +
           tdm_str(*t) + ".");
    d.Figure(std::string(rel) + "/strip.svg",
             std::string(name) + ": stability verdict and peak ratio against the delay");
  }

  // 4. Time histories.
  d.Heading(2, "4. Time histories on the tuning command (Figs. 5-9)", "histories");
  d.Para(
      "The tuning command on the true plant with the pitch break, tuned gains; one column per "
      "tuned controller, the baseline in grey for comparison (sim_*/timeseries.csv).");
  const auto track_row = [&](const std::string& name, const JsonView& s, const CsvColumns& ts) {
    const JsonView c = s["tracking_cost"];
    return std::vector<std::string>{name,
                                    Num(s["status"]),
                                    Num(c["J"]),
                                    Num(c["terms"]["linf"]),
                                    Num(c["terms"]["rms"]),
                                    Num(c["terms"]["control"]),
                                    Fmt(MaxAbsDiff(ts.at("nz"), ts.at("nz_des"))),
                                    Fmt(MaxAbs(ts.at("eta")) * 180 / M_PI),
                                    Fmt(MaxAbs(ts.at("eta_rate")) * 180 / M_PI)};
  };
  d.Table("Tracking on the tuning command (sim_*/summary.json, sim_*/timeseries.csv)",
          {"controller", "status", "J", "max|e|", "rms(e)", "control term", "max|nz - nz_des| (g)",
           "max|eta| (deg)", "max|eta rate| (deg/s)"},
          [&] {
            std::vector<std::vector<std::string>> r{track_row("baseline", sum_b, ts_b)};
            for (const auto& t : tc) r.push_back(track_row(t.label, t.summary, t.ts));
            return r;
          }());
  const auto figs = ReportFigures();
  d.Figure(figs[0], "Load factor and pitch rate against the reference and the desired response");
  d.Figure(figs[1], "Errors against the desired response");
  d.Figure(figs[2], "Elevator deflection and rate");
  d.Figure(figs[3], "Adaptive parameters theta and the estimate lambda_hat");

  // 5. Maps.
  d.Heading(2, "5. Robust-performance maps (Figs. 12-13)", "maps");
  const auto map_section = [&](const JsonView& m, const std::string& rel, const std::string& name) {
    std::string axes;
    for (const auto& a : m["axes"].elements())
      axes += (axes.empty() ? "" : " x ") + a["path"].get<std::string>() + " in [" +
              Num(a["values"].front()) + ", " + Num(a["values"].back()) + "], " +
              std::to_string(a["values"].size()) + " points";
    d.Para(name + ": " + axes + "; 1 g step at " + Num(m["scenario"]["step_time_s"]) + " s, " +
           Num(m["scenario"]["horizon_s"]) + " s runs, pitch break " +
           (m["scenario"]["pitch_break"].get<bool>() ? "on" : "off") + ".");
    std::vector<std::vector<std::string>> r;
    const auto& base_lv = m["controllers"]["baseline"]["level"];
    for (const auto& info : Controllers()) {
      const std::string k = info.name;
      if (!m["controllers"].contains(k)) continue;
      const JsonView c = m["controllers"][k];
      const JsonView n = c["level_counts"];
      std::string vs = "-";
      if (k != "baseline") {
        int better = 0, same = 0, worse = 0;
        for (size_t i = 0; i < c["level"].size(); ++i) {
          const int a = c["level"][i].get<int>(), b = base_lv[i].get<int>();
          (a < b ? better : a == b ? same : worse)++;
        }
        vs = std::to_string(better) + " / " + std::to_string(same) + " / " + std::to_string(worse);
      }
      r.push_back({k, Num(n[0]), Num(n[1]), Num(n[2]), Num(n[3]), Num(c["diverged"]),
                   Num(c["nominal"]["level"]), vs});
    }
    d.Table("Cells per handling-quality level (" + rel + "/map.json)",
            {"controller", "level 1", "level 2", "level 3", "worse than 3", "diverged",
             "nominal cell level", "vs baseline: better / same / worse"},
            r);
    for (const auto& f : m["figures"].elements()) {
      const std::string fn = f.get<std::string>();
      if (fn.size() > 4 && fn.substr(fn.size() - 4) == ".svg")
        d.Figure(rel + "/" + fn, name + ": " + fn.substr(0, fn.size() - 4));
    }
  };
  map_section(map_m, "map_malpha_mq", "Ma x Mq map (Fig. 12)");
  map_section(map_l, "map_lambda", "Control-effectiveness map (Fig. 13)");

  // 5b, 5c. Dispersed robustness and the worst case (when the config has a montecarlo section).
  DispersedSections(&d, dir);

  // 6. Frequency response.
  d.Heading(2, "6. Frequency-response deviation against MUAD bounds (Figs. 10-11)", "frf");
  rows.clear();
  for (const auto& c : frf["controllers"].elements()) {
    const JsonView s = c["summary"];
    rows.push_back({c["controller"].get<std::string>(), Num(c["status"]), Num(s["reliable_points"]),
                    Num(s["mean_coherence"], 3), Num(s["max_abs_deviation_db"], 3),
                    Num(s["max_abs_deviation_deg"], 3), Num(s["min_deviation_db"], 3),
                    Num(s["inside_muad"])});
  }
  d.Table(
      "Deviation of nz/r from the desired loop's exact response (frf/frf.json; points with "
      "coherence below frf.coherence_min are not trusted)",
      {"controller", "status", "trusted points", "mean coherence", "max |dev| (dB)",
       "max |dev| (deg)", "deepest dip (dB)", "inside MUAD"},
      rows);
  d.Figure("frf/fig11_muad_deviation.svg", "Deviation with MUAD bounds and coherence (Fig. 11)");
  d.Figure("frf/fig10_chirp_response.svg", "Chirp responses (Fig. 10)");

  // 6b. Handling-qualities criteria.
  HqCriteriaSection(&d, hq_criteria);

  // 7. L1 condition.
  d.Heading(2, "7. The L1 stability condition (eq. 16, 17, 24, 25)", "l1cond");
  rows.clear();
  for (const auto& c : l1c["cases"].elements())
    rows.push_back({c["name"].get<std::string>(), c["description"].get<std::string>(),
                    Num(c["G_l1"]["norm"]), Num(c["known_lambda"]["value"]),
                    Num(c["known_lambda"]["satisfied"]), Num(c["C_minus_1_l1"]["norm"]),
                    Num(c["unknown_lambda"]["value"]), Num(c["unknown_lambda"]["satisfied"])});
  d.Table("L1-norm conditions, alpha = sum theta_max = " + Num(l1c["alpha"]) +
              ", ||H||_L1 = " + Num(l1c["H_l1"]["norm"]) + " (l1cond/l1cond.json)",
          {"case", "C(s)", "||G||_L1", "||G||_L1 alpha (eq. 16, < 1)", "holds", "||C - 1||_L1",
           "eq. 24 value (< 1)", "holds"},
          rows);

  // 8. Equivalence.
  d.Heading(2, "8. The equivalence checks of docs/model.md section 8", "equivalence");
  rows.clear();
  for (const auto& c : eq["checks"].elements()) {
    const JsonView df = c["max_abs_difference"];
    std::string extra;
    if (c.contains("bandwidth_check"))
      extra = "; bandwidth vs lambda_hat k: max error " +
              Num(c["bandwidth_check"]["max_relative_error"]) + " of k on " +
              Num(c["bandwidth_check"]["samples"]) + " samples; lambda_hat in [" +
              Num(c["activity"]["lambda_hat_min"]) + ", " + Num(c["activity"]["lambda_hat_max"]) +
              "]";
    rows.push_back({c["id"].get<std::string>(), c["claim"].get<std::string>(),
                    c["setup"].get<std::string>(), Num(df["nz"], 3), Num(df["q"], 3),
                    Num(df["theta_nz"], 3), Num(df["lambda_hat"], 3),
                    c["criterion"].get<std::string>() + extra, Num(c["holds"])});
  }
  d.Para(
      "Each check sets its own adaptation gains (column setup) on the case as given "
      "(config.json, l1.k = " +
      Num(eq["provenance"]["config"]["l1"]["k"]) + "), not the tuned gains.");
  d.Table("Measured max |differences| over the run (equivalence/equivalence.json)",
          {"check", "claim", "setup", "nz (g)", "q (rad/s)", "theta_nz", "lambda_hat", "criterion",
           "holds"},
          rows);

  // 9. Differences.
  d.Heading(2, "9. Where MRAC and L1 differ", "differences");
  std::vector<std::string> diffs;
  diffs.push_back(Compare("Tuned cost J", bm["J"].get<double>(), bl1["J"].get<double>(), "", -1));
  for (const char* t : {"linf", "rms", "control"})
    diffs.push_back(Compare(std::string("J term ") + t, bm["terms"][t].get<double>(),
                            bl1["terms"][t].get<double>(), "", -1));
  for (const char* k : {"G_nz", "G_q", "G_eI", "gamma_lambda"})
    diffs.push_back(Compare(std::string("Tuned ") + k, bm["parameters"][k].get<double>(),
                            bl1["parameters"][k].get<double>(), "", 0));
  if (bl1["parameters"].contains("k"))
    diffs.push_back("L1 filter gain k = " + Num(bl1["parameters"]["k"]) +
                    " rad/s (MRAC has no filter)");
  diffs.push_back(Compare("Time-delay margin", tdm_m["time_delay_margin_s"].get<double>(),
                          tdm_l["time_delay_margin_s"].get<double>(), " s", +1));
  diffs.push_back(Compare("max|nz - nz_des| on the tuning command",
                          MaxAbsDiff(ts_m.at("nz"), ts_m.at("nz_des")),
                          MaxAbsDiff(ts_l.at("nz"), ts_l.at("nz_des")), " g", -1));
  diffs.push_back(Compare("Peak elevator rate", MaxAbs(ts_m.at("eta_rate")) * 180 / M_PI,
                          MaxAbs(ts_l.at("eta_rate")) * 180 / M_PI, " deg/s", -1));
  diffs.push_back(Compare("Final lambda_hat", ts_m.at("lambda_hat").back(),
                          ts_l.at("lambda_hat").back(), "", 0));
  for (const auto& [m, name] : {std::pair{&map_m, "Ma x Mq map"}, {&map_l, "lambda map"}}) {
    const JsonView c = (*m)["controllers"];
    if (!c.contains("mrac") || !c.contains("l1")) continue;
    diffs.push_back(Compare(std::string(name) + ": cells at level 1",
                            c["mrac"]["level_counts"][0].get<double>(),
                            c["l1"]["level_counts"][0].get<double>(), "", +1));
    diffs.push_back(Compare(std::string(name) + ": cells worse than level 3",
                            c["mrac"]["level_counts"][3].get<double>(),
                            c["l1"]["level_counts"][3].get<double>(), "", -1));
  }
  {
    const JsonView fm = Controller(frf["controllers"], "mrac")["summary"];
    const JsonView fl = Controller(frf["controllers"], "l1")["summary"];
    diffs.push_back(Compare("Max |frequency-response deviation|",
                            fm["max_abs_deviation_db"].get<double>(),
                            fl["max_abs_deviation_db"].get<double>(), " dB", -1));
    diffs.push_back("Inside the MUAD bounds: MRAC " + Num(fm["inside_muad"]) + ", L1 " +
                    Num(fl["inside_muad"]));
    const JsonView cm = Controller(l1c["cases"], "mrac");
    const JsonView cl = Controller(l1c["cases"], "l1");
    diffs.push_back(Compare("L1 condition eq. 16 value (C = channel vs C = k/(s+k) channel)",
                            cm["known_lambda"]["value"].get<double>(),
                            cl["known_lambda"]["value"].get<double>(), "", -1));
  }
  d.Para("Computed from the numbers above (relative differences of L1 to MRAC):");
  d.List(diffs);

  // 9b. Trade-off (adaptune pareto), when the pipeline ran it (pareto/front.json).
  if (fs::exists(fs::path(dir) / "pareto/front.json")) {
    const JsonView pf = J("pareto/front.json");
    d.Heading(2, "9b. Trade-off: tracking cost J against time-delay margin", "tradeoff");
    // Format 3 screens the search (and says whether the final population was verified);
    // format 2 searched on the full scan.
    const bool screened = pf["options"].contains("screen_scan_step") && pf["fronts"].size() > 0 &&
                          pf["fronts"][0]["verification"]["verified"].get<bool>();
    d.Para(
        "NSGA-II over the genes and bounds of the tuner, objectives J (minimised) and the "
        "version-2 time-delay margin (maximised, capped at " +
        Num(pf["options"]["max_margin_s"]) + " s; " +
        (screened ? "searched on a " + Num(pf["options"]["screen_scan_step"]) +
                        " s scan, the final population verified with the full search, whose "
                        "values the fronts are"
                  : std::string("the full search")) +
        "); population " + Num(pf["options"]["population"]) + ", " +
        Num(pf["options"]["max_generations"]) + " generations, seed " + Num(pf["options"]["seed"]) +
        ". Hypervolume against the reference point J = " + Num(pf["reference_point"]["J"]) +
        ", margin = " + Num(pf["reference_point"]["time_delay_margin_s"]) +
        " s. The best J at a margin is the smallest J of the front's points with at least "
        "that margin (pareto/front.json, pareto/front.csv).");
    std::vector<std::string> head = {"controller", "points", "margin span (s)", "hypervolume"};
    for (const auto& m : pf["options"]["read_margins_s"].elements())
      head.push_back("best J, margin >= " + Num(m) + " s");
    head.push_back("tune's J (margin) vs front at >= required");
    rows.clear();
    for (const auto& f : pf["fronts"].elements()) {
      std::vector<std::string> r = {
          f["controller"].get<std::string>(), Num(f["points"]),
          Num(f["margin_span_s"]["min"]) + " to " + Num(f["margin_span_s"]["max"]),
          Num(f["hypervolume"])};
      for (const auto& m : pf["options"]["read_margins_s"].elements())
        r.push_back(Num(f["best_J_at_margin_s"][FormatNumber(m.get<double>())]));
      if (f.contains("consistency_with_tune")) {
        const JsonView c = f["consistency_with_tune"];
        r.push_back(Num(c["tune_J"]) + " (" + Num(c["tune_time_delay_margin_s"]) + " s) vs " +
                    Num(c["front_best_J"]) +
                    (c["front_best_J"].is_null()
                         ? ": the front has no point at the required margin"
                         : " (" +
                               (c["relative_difference"].is_null()
                                    ? std::string("tune's J is 0")
                                    : Fmt(100 * c["relative_difference"].get<double>(), 3) + " %") +
                               (c["within_2_percent_or_better"].get<bool>()
                                    ? ", within 2 % or better)"
                                    : ", WORSE than tune by more than 2 %: the front's "
                                      "search had " +
                                          Num(c["front_evaluations"]) +
                                          " evaluations spread over the whole front, tune's " +
                                          Num(c["tune_evaluations"]) + " for this one point)")));
      } else {
        r.push_back("n/a");
      }
      rows.push_back(r);
    }
    d.Table("Fronts (pareto/front.json)", head, rows);
    d.Figure("pareto/front.svg",
             "Pareto fronts of J against the time-delay margin, the constrained tune optimum of "
             "each controller marked");
  }

  // 10. Provenance.
  d.Heading(2, "10. Provenance", "provenance");
  rows.clear();
  for (const auto& s : pipeline["stages"].elements())
    rows.push_back({Num(s["stage"]), s["name"].get<std::string>(), s["command"].get<std::string>(),
                    Num(s["exit_code"]), Fmt(s["wall_time_s"].get<double>(), 3)});
  d.Table("Stages run by adaptune reproduce, from " + dir.substr(0, 0) +
              "the output directory (pipeline.json)",
          {"#", "stage", "command (cwd: the output directory)", "exit code", "wall time (s)"},
          rows);
  d.Table("Versions and settings (pipeline.json)", {"item", "value"},
          {{"program", prov.value("program", std::string("adaptune"))},
           {"version", prov.value("version", std::string("?"))},
           {"git commit", prov.value("git_commit", std::string("?"))},
           {"profile", Num(pipeline["profile"])},
           {"profile settings", pipeline["profile_settings"].dump()},
           {"seed", Num(pipeline["seed"])},
           {"threads (0: all cores)", Num(pipeline["threads"])},
           {"total wall time (s)", Fmt(pipeline["timing"].value("wall_time_s", 0.0), 4)}});
  d.Pre("Resolved config with the tuned gains (tuned_config.json)", tuned.dump(2));

  // Every result file has been read and checked: now the figures, then the page.
  if (draw_figures && figures) DrawTimeHistories(dir, tuned_names);
  WriteFileAtomic((fs::path(dir) / "report.html").string(), d.Html(title));
  WriteFileAtomic((fs::path(dir) / "report.md").string(), d.Markdown());
}

std::string TuneDir(const std::string& controller, const std::string& seed) {
  return "tune_" + controller + "_seed" + seed;
}

}  // namespace adaptune
