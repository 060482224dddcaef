// adaptune margins: analytic margins of the LTI baseline loop broken at u_cmd, as
// DIR/margins.json (+ a Bode plot).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "adaptune/evaluators/analytic_margins.h"
#include "adaptune/evaluators/time_delay_margin.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct MarginsOptions {
  CaseOptions c;
  std::string controller = "desired";
  std::string out;
  MarginOptions grid;
  CommonFlags f;
  bool simulate = false;
};

std::string BodeScript(const std::string& csv, const std::string& png, const std::string& title,
                       const LoopMargins& m) {
  std::ostringstream g;
  g.precision(10);
  g << "set terminal pngcairo size 1200,900 font 'Sans,10'\n"
    << "set output " << GnuplotFile(png) << "\n"
    << "set datafile separator ','\n"
    << "set logscale x\nset grid\nset format x '10^{%L}'\n"
    << "set multiplot layout 2,1 title " << GnuplotString(title) << "\n"
    << "set ylabel '|L| (dB)'\nset key top right\n";
  for (const auto& c : m.gain_crossovers)
    g << "set arrow from " << c.omega << ", graph 0 to " << c.omega
      << ", graph 1 nohead dt 2 lc 'red'\n";
  for (const auto& p : m.phase_crossovers)
    g << "set arrow from " << p.omega << ", graph 0 to " << p.omega
      << ", graph 1 nohead dt 2 lc 'blue'\n";
  g << "plot " << GnuplotFile(csv)
    << " using 1:2 with lines lw 2 lc 'black' title 'L(j{/Symbol w})', "
    << "0 with lines lc 'gray' notitle, "
    << "NaN with lines dt 2 lc 'red' title 'gain crossover', "
    << "NaN with lines dt 2 lc 'blue' title 'phase crossover'\n"
    << "set ylabel 'phase (deg)'\nset xlabel '{/Symbol w} (rad/s)'\n"
    << "plot " << GnuplotFile(csv) << " using 1:3 with lines lw 2 lc 'black' title 'arg L', "
    << "-180 with lines lc 'gray' notitle, 180 with lines lc 'gray' notitle\n"
    << "unset multiplot\n";
  return g.str();
}

int Run(const MarginsOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const ControllerKind kind = ParseController(o.controller);
  Require(o.grid.omega_min > 0.0, "--omega-min", o.grid.omega_min, "--omega-min > 0");
  Require(o.grid.omega_max > o.grid.omega_min, "--omega-max", o.grid.omega_max,
          "--omega-max > --omega-min = " + FormatNumber(o.grid.omega_min));
  Require(o.grid.points_per_decade >= 10, "--points-per-decade", o.grid.points_per_decade,
          "--points-per-decade >= 10");
  const StateSpace loop = BrokenLoop(cfg, kind, "--controller");
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  const LoopMargins m = ComputeMargins(loop, o.grid);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Json j = ToJson(m);
  j["controller"] = Name(kind);
  j["loop"] =
      "baseline controller broken at u_cmd: u_cmd -> modelled input channel (no pure delay) -> " +
      std::string(kind == ControllerKind::kDesired
                      ? "desired plant (design coefficients, lambda = 1)"
                      : "case plant (its coefficients and lambda)") +
      ", pitch break off -> -u_BL; closed loop 1 + L = 0";
  j["grid"] = {{"omega_min_rad_s", o.grid.omega_min},
               {"omega_max_rad_s", o.grid.omega_max},
               {"points_per_decade", o.grid.points_per_decade}};
  double sim_wall = 0.0;
  std::string sim_summary;
  if (o.simulate) {
    const auto s0 = std::chrono::steady_clock::now();
    const TdmResult r = TimeDelayMargin(cfg, kind);
    const double sw = std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
    Json s = ToJson(r);
    sim_wall = sw;
    if (!r.at_least && std::isfinite(m.time_delay_margin_s))
      s["minus_analytic_s"] = r.margin_s - m.time_delay_margin_s;
    j["simulated"] = s;
    std::ostringstream ss;
    ss.precision(6);
    ss << "\nsimulated time-delay margin " << (r.at_least ? ">= " : "") << r.margin_s << " s ("
       << r.simulations() << " simulations, " << sw << " s)";
    if (!r.at_least && std::isfinite(m.time_delay_margin_s))
      ss << ", simulated - analytic = " << (r.margin_s - m.time_delay_margin_s) * 1e3 << " ms";
    sim_summary = ss.str();
  }
  j["provenance"] = Provenance(cfg);
  StampResult(&j, formats::kMargins, wall + sim_wall);
  j["timing"]["margins_s"] = wall;
  if (o.simulate) j["timing"]["simulate_s"] = sim_wall;

  out.Create();
  out.WriteJson("margins.json", j);
  std::string wrote = out.Path("margins.json");
  if (o.f.plot) {
    const FrequencyResponse fr =
        LoopFrequencyResponse(loop, o.grid.omega_min, o.grid.omega_max, 100);
    std::ostringstream csv;
    csv << "omega_rad_s,magnitude_db,phase_deg\n";
    for (size_t i = 0; i < fr.omega.size(); ++i)
      csv << Csv(fr.omega[i]) << ',' << Csv(fr.magnitude_db[i]) << ',' << Csv(fr.phase_deg[i])
          << '\n';
    out.WriteText("loop_frequency_response.csv", csv.str());
    wrote += ", " + out.Path("loop_frequency_response.csv");
  }
  if (WillPlot(o.f.plot, "margins")) {
    const std::string png = out.Path("bode.png");
    std::ostringstream title;
    title.precision(4);
    title << Name(kind) << " loop broken at u_{cmd}: TDM " << m.time_delay_margin_s << " s, PM "
          << m.phase_margin_deg << " deg at " << m.crossover_rad_s << " rad/s, GM "
          << m.gain_margin_db << " dB at " << m.phase_crossover_rad_s << " rad/s";
    RunGnuplot(BodeScript(out.Path("loop_frequency_response.csv"), png + ".tmp", title.str(), m),
               out.dir(), {png});
    wrote += ", " + out.Path("bode.png");
  }
  std::cout << Name(kind) << ": " << m.Brief() << sim_summary << "\nwrote " << wrote << "\n";
  for (const auto& w : m.warnings) std::cout << "warning: " << w << "\n";
  return 0;
}

}  // namespace

void RegisterMargins(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<MarginsOptions>();
  CLI::App* sub = app.add_subcommand(
      "margins", "analytic gain/phase/time-delay margins of the LTI loop broken at u_cmd");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "desired or baseline (LTI loops only)")
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  sub->add_option("--omega-min", o->grid.omega_min, "rad/s, low end of the search grid")
      ->check(FiniteIn(1e-9, 1e9))
      ->capture_default_str();
  sub->add_option("--omega-max", o->grid.omega_max, "rad/s, high end of the search grid")
      ->check(FiniteIn(1e-9, 1e9))
      ->capture_default_str();
  sub->add_option("--points-per-decade", o->grid.points_per_decade, "search grid density")
      ->check(IntegerIn(10, 100000))
      ->capture_default_str();
  AddCommonFlags(sub, &o->f, false,
                 "bode.png (with --plot loop_frequency_response.csv is written too)", "");
  sub->add_flag("--simulate", o->simulate,
                "also run the simulated margin search (adaptune tdm) and report the difference");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
