// adaptune report: rebuilds DIR/report.html and DIR/report.md from the results a reproduce run
// left in DIR, without recomputing any of them.
#include <iostream>

#include "adaptune/report/report_page.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct ReportOptions {
  std::string in;
  CommonFlags f;
};

int RunReport(const ReportOptions& o) {
  CheckReportInputs(o.in);
  // The directory's lock: one writer at a time (another report --in, a reproduce replacing it).
  const OutputDir lock(o.in);
  lock.Create();
  // Checks its inputs (ConfigError naming --in) before writing anything; --no-plot (or no
  // gnuplot) rewrites the page with the figures already drawn in DIR/figures.
  WriteReport(o.in, WillPlot(o.f.plot, "report"));
  std::cout << "wrote " << o.in << "/report.html and " << o.in << "/report.md\n";
  return 0;
}

}  // namespace

void RegisterReport(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<ReportOptions>();
  CLI::App* sub = app.add_subcommand(
      "report", "rebuild report.html and report.md of a reproduce directory from its results");
  sub->add_option("--in", o->in, "a directory written by adaptune reproduce")
      ->type_name("DIR")
      ->required();
  AddCommonFlags(sub, &o->f, true,
                 "the report's time-history figures anew (--no-plot: keep those in DIR/figures)",
                 "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return RunReport(*o); }); });
}

}  // namespace adaptune::cli
