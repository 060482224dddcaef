// adaptune simulate: one closed-loop run with its desired response, as CSV + JSON (+ PNG).
#include <chrono>
#include <sstream>

#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/src/simulator.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct SimulateOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string command;
  double horizon = -1.0;
  int every = 1;
  std::string out;
  CommonFlags f;
};

std::string PlotScript(const std::string& csv, const std::string& png, const std::string& title) {
  std::ostringstream g;
  g << "set terminal pngcairo size 1400,1000 font 'Sans,10'\n"
    << "set output " << GnuplotFile(png) << "\n"
    << "set datafile separator ','\n"
    << "set key autotitle columnhead\nset grid\n"
    << "set multiplot layout 2,2 title " << GnuplotString(title) << "\n"
    << "set xlabel 't (s)'\nset ylabel 'n_z (g)'\nset key bottom right\n"
    << "plot " << GnuplotFile(csv)
    << " using 't':'r' with lines lw 1 dt 2 lc 'gray' title 'command r', "
    << "'' using 't':'nz_des' with lines lw 2 lc 'black' title 'desired', "
    << "'' using 't':'nz_m' with lines lw 1.5 lc 'blue' dt 4 title 'reference / predictor', "
    << "'' using 't':'nz' with lines lw 1.5 lc 'red' title 'n_z'\n"
    << "set ylabel 'elevator (deg)'\nset key top right\n"
    << "plot " << GnuplotFile(csv)
    << " using 't':(column('eta')*180/pi) with lines lw 1.5 title 'eta', "
    << "'' using 't':(column('u_cmd')*180/pi) with lines lw 1 dt 2 title 'u_{cmd}'\n"
    << "set ylabel 'theta'\n"
    << "plot " << GnuplotFile(csv) << " using 't':'theta_nz' with lines lw 1.5 title 'theta_{nz}', "
    << "'' using 't':'theta_q' with lines lw 1.5 title 'theta_q', "
    << "'' using 't':'theta_eI' with lines lw 1.5 title 'theta_{eI}'\n"
    << "set ylabel 'lambda_{hat}'\n"
    << "plot " << GnuplotFile(csv)
    << " using 't':'lambda_hat' with lines lw 1.5 title 'lambda_{hat}'\n"
    << "unset multiplot\n";
  return g.str();
}

int Run(const SimulateOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const ControllerKind kind = ParseController(o.controller);
  const CommandSpec command =
      o.command.empty() ? cfg.command : ParseCommandArgument(o.command, cfg.chirp);
  double horizon = cfg.sim.horizon;
  if (o.horizon >= 0) horizon = o.horizon;
  if (o.command == "chirp" && o.horizon < 0) horizon = cfg.chirp.start + cfg.chirp.duration + 5.0;
  cfg.sim.CheckHorizon(horizon, o.horizon >= 0         ? "--horizon"
                                : o.command == "chirp" ? "chirp.start + chirp.duration + 5 s"
                                                       : "sim.horizon");
  Require(o.every >= 1, "--every", o.every, "--every >= 1");
  OutputDir out(o.out);

  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<double> r = command.Sample(cfg.sim.dt, StepsFor(horizon, cfg.sim.dt));
  const DesiredResponse des = ComputeDesired(cfg, r);
  const ClosedLoop loop(cfg, kind);
  const SimOptions opt = OptionsFor(cfg, Record::kAll);
  const SimulationResult run = Simulate(loop, r, opt);
  // A desired loop that diverges leaves nothing to track: the run is reported, the cost not.
  const CostTerms cost = des.diverged ? CostTerms{} : TrackingCost(run, des, cfg.cost);

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.Create();
  std::ostringstream csv;
  csv << "t,r,nz,q,alpha,eta,eta_rate,u_cmd,eta_hat,nz_m,q_m,nz_des,q_des,lambda_hat,theta_nz,"
         "theta_q,theta_eI\n";
  const Trajectory& tr = run.traj;
  for (size_t i = 0; i < tr.size(); i += o.every) {
    csv << Csv(tr.t[i]) << ',' << Csv(tr.r[i]) << ',' << Csv(tr.nz[i]) << ',' << Csv(tr.q[i]) << ','
        << Csv(tr.alpha[i]) << ',' << Csv(tr.eta[i]) << ',' << Csv(tr.eta_rate[i]) << ','
        << Csv(tr.u_cmd[i]) << ',' << Csv(tr.eta_hat[i]) << ',' << Csv(tr.nz_m[i]) << ','
        << Csv(tr.q_m[i]) << ',' << Csv(des.nz[i]) << ',' << Csv(des.q[i]) << ','
        << Csv(tr.lambda_hat[i]) << ',' << Csv(tr.theta_nz[i]) << ',' << Csv(tr.theta_q[i]) << ','
        << Csv(tr.theta_eI[i]) << '\n';
  }
  out.WriteText("timeseries.csv", csv.str());

  Json summary = SimulationSummary(cfg, kind, command, horizon, run, des, cost);
  summary["provenance"] = Provenance(cfg);
  StampResult(&summary, formats::kSimulate, wall);
  out.WriteJson("summary.json", summary);
  const bool plot = WillPlot(o.f.plot, "simulate");
  if (plot) {
    const std::string png = out.Path("timeseries.png");
    RunGnuplot(PlotScript(out.Path("timeseries.csv"), png + ".tmp",
                          std::string(Name(kind)) + ": " + command.Describe()),
               out.dir(), {png});
  }
  std::cout << Name(kind) << ": " << run.Brief();
  if (des.diverged)
    std::cout << "; no tracking cost: the desired loop diverged (" << des.message << ")\n";
  else
    std::cout << "; J = " << cost.J << " (linf " << cost.linf << ", rms " << cost.rms
              << ", control " << cost.control << ")\n";
  std::cout << "wrote " << out.Path("timeseries.csv") << ", " << out.Path("summary.json")
            << (plot ? ", " + out.Path("timeseries.png") : "") << "\n";
  return 0;
}

}  // namespace

void RegisterSimulate(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* sub = app.add_subcommand("simulate", "one closed-loop run against the desired loop");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "one of " + ControllerNames())
      ->capture_default_str();
  sub->add_option("--command", o->command,
                  "steps:T=V,... (e.g. steps:1=1,11=0), chirp, or a CSV file of t,r "
                  "(default: the config's tuning command)");
  sub->add_option("--horizon", o->horizon, "run length in s (default sim.horizon)")
      ->check(FiniteIn(1e-9, 1e9));
  sub->add_option("--every", o->every, "write every N-th sample")
      ->check(IntegerIn(1, 1000000000))
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, false, "timeseries.png", "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
