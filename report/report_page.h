#pragma once
// The MRAC-vs-L1 report of a reproduce directory: report.html (self-contained, figures as
// base64 SVG data URIs) and report.md (links the figure files), built only from the results
// already in the directory, so that `adaptune report --in DIR` rebuilds it byte for byte.
#include <string>
#include <vector>

namespace adaptune {

/// The tuning directory of one controller and seed in a reproduce directory: "tune_K_seedS".
std::string TuneDir(const std::string& controller, const std::string& seed);

/// The files a complete reproduce directory holds, relative to it (checked before anything is
/// written). @throws ConfigError naming --in and the first missing file.
void CheckReportInputs(const std::string& dir);

/// Figures the report makes itself (gnuplot, from the sim_* time series), relative paths.
std::vector<std::string> ReportFigures();

/// Writes DIR/figures/*.svg (unless `draw_figures` is false: they are there already, drawn
/// from the same time series), DIR/report.html and DIR/report.md. @throws std::runtime_error.
void WriteReport(const std::string& dir, bool draw_figures = true);

}  // namespace adaptune
