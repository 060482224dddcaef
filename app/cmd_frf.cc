// adaptune frf: the chirp runs, their frequency responses nz/r by Welch periodogram, the
// deviation from the desired loop's exact response against the MUAD envelopes (Figs. 10-11).
#include <tbb/task_arena.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "adaptune/evaluators/frequency_response.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct FrfOptions {
  CaseOptions c;
  std::string controllers;  // not given: desired and every registered controller
  int threads = 0;
  std::string out;
  CommonFlags f;
  CLI::App* sub = nullptr;
};

std::string FrfCsv(const FrfResult& res) {
  std::ostringstream csv;
  csv << "controller,omega_rad_s,magnitude_db,phase_deg,coherence,deviation_db,deviation_deg,"
         "muad_upper_gain_db,muad_lower_gain_db,muad_upper_phase_deg,muad_lower_phase_deg,"
         "window_s,segments,desired_magnitude_db,desired_phase_deg\n";
  for (const FrfRun& run : res.runs) {
    for (size_t i = 0; i < res.omega.size(); ++i) {
      csv << Name(run.kind) << ',' << Csv(res.omega[i]) << ',' << Csv(run.magnitude_db[i]) << ','
          << Csv(run.phase_deg[i]) << ',' << Csv(run.estimate.coherence[i]) << ','
          << Csv(run.deviation_db[i]) << ',' << Csv(run.deviation_deg[i]) << ','
          << Csv(res.muad.upper_gain_db[i]) << ',' << Csv(res.muad.lower_gain_db[i]) << ','
          << Csv(res.muad.upper_phase_deg[i]) << ',' << Csv(res.muad.lower_phase_deg[i]) << ','
          << Csv(run.estimate.window_s[i]) << ',' << run.estimate.segments[i] << ','
          << Csv(res.desired_db[i]) << ',' << Csv(res.desired_deg[i]) << '\n';
    }
  }
  return csv.str();
}

// The chirp and every controller's nz at the analysis sample time.
std::string ChirpCsv(const FrfResult& res) {
  std::ostringstream csv;
  csv << "t,r";
  for (const FrfRun& run : res.runs) csv << ",nz_" << Name(run.kind);
  csv << '\n';
  const FrfRun& first = res.runs.front();
  for (size_t i = 0; i < first.t.size(); ++i) {
    csv << Csv(first.t[i]) << ',' << Csv(first.r[i]);
    for (const FrfRun& run : res.runs) csv << ',' << (i < run.nz.size() ? Csv(run.nz[i]) : "nan");
    csv << '\n';
  }
  return csv.str();
}

// Plot of column `col` of frf.csv for one controller (rows of other controllers are NaN, which
// gnuplot leaves out and breaks the line at). With min_coherence >= 0, only those points.
std::string Series(const std::string& csv, ControllerKind k, const std::string& col,
                   const std::string& title, const std::string& style,
                   double min_coherence = -1.0) {
  std::ostringstream s;
  s << GnuplotFile(csv) << " using 2:(strcol(1) eq " << GnuplotString(Name(k));
  if (min_coherence >= 0.0) s << " && column('coherence') >= " << min_coherence;
  s << " ? column('" << col << "') : NaN) with lines " << style;
  if (style.find(" lc ") == std::string::npos) s << " lc rgb '" << ControllerColour(k) << "'";
  if (title.empty())
    s << " notitle";
  else
    s << " title " << GnuplotString(title);
  return s.str();
}

// Each controller thin over every resolved point, thick where its coherence is trusted.
std::string Trusted(const FrfResult& res, const FrfParams& p, const std::string& csv,
                    const std::string& col) {
  std::ostringstream g;
  for (const FrfRun& run : res.runs) {
    g << ", " << Series(csv, run.kind, col, "", "lw 0.8") << ", "
      << Series(csv, run.kind, col, Name(run.kind), "lw 2.2", p.coherence_min);
  }
  return g.str();
}

std::string Fig10Body(const FrfResult& res, const FrfParams& p, const std::string& frf_csv,
                      const std::string& chirp_csv) {
  std::ostringstream g;
  g << "set datafile separator ','\nset datafile columnheaders\nset grid\n"
    << "set multiplot title 'Fig. 10: chirp in n_{z,cmd} and the closed-loop frequency response "
       "n_z/n_{z,cmd} (thick where coherence >= "
    << p.coherence_min << ")'\n"
    << "set origin 0,0.5\nset size 1,0.45\nset xlabel 't (s)'\nset ylabel 'n_z (g)'\n"
    << "set key horizontal top left\n"
    << "plot " << GnuplotFile(chirp_csv)
    << " using 't':'r' with lines lw 1 lc rgb 'gray' title 'command r'";
  for (const FrfRun& run : res.runs)
    g << ", '' using 't':'nz_" << Name(run.kind) << "' with lines lw 1.2 lc rgb '"
      << ControllerColour(run.kind) << "' title '" << Name(run.kind) << "'";
  g << "\nset logscale x\nset xrange [" << res.omega.front() << ":" << res.omega.back() << "]\n"
    << "set xlabel 'omega (rad/s)'\nset key vertical bottom left\n"
    << "set origin 0,0\nset size 0.5,0.5\nset ylabel 'magnitude (dB)'\n"
    << "plot "
    << Series(frf_csv, res.runs.front().kind, "desired_magnitude_db", "desired (exact)",
              "lw 5 lc rgb 'gray80'")
    << Trusted(res, p, frf_csv, "magnitude_db") << "\n"
    << "set origin 0.5,0\nset ylabel 'phase (deg)'\n"
    << "plot "
    << Series(frf_csv, res.runs.front().kind, "desired_phase_deg", "desired (exact)",
              "lw 5 lc rgb 'gray80'")
    << Trusted(res, p, frf_csv, "phase_deg") << "\n"
    << "unset multiplot\nunset logscale x\nunset xrange\n";
  return g.str();
}

std::string Fig11Body(const FrfResult& res, const FrfParams& p, const std::string& frf_csv) {
  const ControllerKind k0 = res.runs.front().kind;
  std::ostringstream g;
  g << "set datafile separator ','\nset datafile columnheaders\nset grid\nset logscale x\n"
    << "set xrange [" << res.omega.front() << ":" << res.omega.back() << "]\n"
    << "set lmargin 12\nset rmargin 22\n"
    << "set multiplot layout 3,1 title 'Fig. 11: deviation from the desired loop (measured / "
       "exact desired) against the MUAD envelopes; thick where coherence >= "
    << p.coherence_min << "'\n"
    << "set key outside right\nset ylabel 'magnitude deviation (dB)'\nunset xlabel\n"
    << "plot "
    << Series(frf_csv, k0, "muad_upper_gain_db", "MUAD upper", "lw 2 dt 2 lc rgb 'gray40'") << ", "
    << Series(frf_csv, k0, "muad_lower_gain_db", "MUAD lower", "lw 2 dt 4 lc rgb 'gray40'")
    << Trusted(res, p, frf_csv, "deviation_db") << "\n"
    << "set ylabel 'phase deviation (deg)'\nset yrange [-180:180]\nset ytics 45\n"
    << "plot "
    << Series(frf_csv, k0, "muad_upper_phase_deg", "MUAD upper", "lw 2 dt 2 lc rgb 'gray40'")
    << ", "
    << Series(frf_csv, k0, "muad_lower_phase_deg", "MUAD lower", "lw 2 dt 4 lc rgb 'gray40'")
    << Trusted(res, p, frf_csv, "deviation_deg") << "\n"
    << "set ylabel 'coherence'\nset xlabel 'omega (rad/s)'\nset yrange [0:1.05]\n"
    << "set ytics 0.2\n"
    << "plot " << p.coherence_min << " with lines lw 1 dt 3 lc rgb 'gray40' title 'trusted above'";
  for (const FrfRun& run : res.runs)
    g << ", " << Series(frf_csv, run.kind, "coherence", Name(run.kind), "lw 1.8");
  g << "\nunset multiplot\nunset logscale x\nunset xrange\nunset yrange\nset ytics auto\n"
    << "unset lmargin\nunset rmargin\n";
  return g.str();
}

// Both figures as PNG and SVG in one gnuplot run; written to temporary names, then renamed.
std::vector<std::string> WriteFigures(const OutputDir& out, const FrfResult& res,
                                      const FrfParams& p) {
  const std::string frf_csv = out.Path("frf.csv"), chirp_csv = out.Path("chirp.csv");
  const std::vector<std::pair<std::string, std::string>> figs = {
      {"fig10_chirp_response", Fig10Body(res, p, frf_csv, chirp_csv)},
      {"fig11_muad_deviation", Fig11Body(res, p, frf_csv)}};
  return DrawPngAndSvg(out, figs, "1400,1000");
}

int Run(const FrfOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const FrfParams p = ReadFrf(cfg);
  std::vector<ControllerKind> kinds{ControllerKind::kDesired};
  for (ControllerKind k : AllControllers()) kinds.push_back(k);
  if (o.sub->count("--controllers") > 0) kinds = ParseControllers(o.controllers, "--controllers");
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0 (0: all cores)");
  OutputDir out(o.out);

  // A task arena of the requested size, not a process-wide limit.
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
  const auto t0 = std::chrono::steady_clock::now();
  const FrfResult res = arena.execute([&] { return FrequencyResponseStudy(cfg, p, kinds); });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  out.Create();
  out.WriteText("frf.csv", FrfCsv(res));
  out.WriteText("chirp.csv", ChirpCsv(res));
  Json j = ToJson(res, p);
  j["provenance"] = Provenance(cfg);
  StampResult(&j, formats::kFrf, wall);
  j["timing"]["threads"] = o.threads > 0 ? o.threads : tbb::this_task_arena::max_concurrency();
  out.WriteJson("frf.json", j);
  const std::vector<std::string> figs =
      WillPlot(o.f.plot, "frf") ? WriteFigures(out, res, p) : std::vector<std::string>{};
  std::cout << res.Brief() << "\nwrote " << out.Path("frf.json") << ", frf.csv, chirp.csv";
  for (const auto& f : figs) std::cout << ", " << f;
  std::cout << "\n";
  return 0;
}

}  // namespace

void RegisterFrf(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<FrfOptions>();
  CLI::App* sub = app.add_subcommand(
      "frf", "chirp frequency responses nz/r, deviation from the desired loop, MUAD (Figs. 10-11)");
  o->sub = sub;
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controllers", o->controllers,
                  "comma-separated list of desired and registered controllers (default: all)");
  sub->add_option("--threads", o->threads, "worker threads (0: all cores)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, true, "fig10_chirp_response and fig11_muad_deviation (.png, .svg)",
                 "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
