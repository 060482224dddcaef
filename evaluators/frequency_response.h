#pragma once
#include <complex>
#include <string>
#include <vector>

#include "adaptune/evaluators/muad.h"
#include "adaptune/src/closed_loop.h"
#include "adaptune/src/config.h"
#include "adaptune/src/simulator.h"
#include "adaptune/src/transfer_function.h"

namespace adaptune {

/// How several Welch window lengths are merged into one estimate per frequency.
enum class WindowCombine {
  kBestCoherence,    // the qualifying window with the highest coherence (ties: the longer)
  kInverseVariance,  // spectra averaged with CIFER-like weights K g2 / (1 - g2)
};

/// Options of the spectral estimate (config section `frf`, docs/model.md section 15).
struct SpectralOptions {
  std::vector<double> windows_s{10.0, 20.0, 30.0, 45.0, 60.0, 80.0};  // s, Welch windows
  double overlap = 0.8;       // fraction of a window shared by neighbouring segments
  int min_segments = 3;       // a window needs this many segments (coherence of 1 is vacuous)
  double min_periods = 2.0;   // a window is used at omega only if omega T / (2 pi) >= this
  double max_periods = 1e3;   // ... and omega T / (2 pi) <= this (bounds the sweep per window)
  double sample_time = 0.02;  // s, both signals are block-averaged down to this before the FFT
  int zero_pad = 4;           // FFT length >= zero_pad * window samples (power of two)
  WindowCombine combine = WindowCombine::kBestCoherence;
};

/// The whole `frf` section: frequency grid, spectral options, run length, MUAD envelopes.
struct FrfParams {
  double omega_min = 0.1;   // rad/s, the log-spaced grid
  double omega_max = 10.0;  // rad/s
  int points = 100;
  SpectralOptions spectral;
  double lead_s = 30.0;        // s of trim simulated before the chirp (a window can centre on
                               // the sweep's slow start)
  double tail_s = 30.0;        // s simulated after the chirp ends (the response settles, and a
                               // window can centre on the sweep's fast end)
  double coherence_min = 0.6;  // points below it are reported but not trusted
  MuadParams muad;
};

/// Reads and validates `cfg.frf` against the rest of the case (sim.dt, chirp length). Absent
/// keys keep the defaults above (equal to configs/paper.json's).
/// @throws ConfigError naming the field, e.g. `frf.windows_s[3] = 80 violates ...`.
FrfParams ReadFrf(const CaseConfig& cfg);
Json ToJson(const FrfParams& p);

/// The frf run's command: the case's chirp, started lead_s later (docs/model.md section 15).
CommandSpec FrfCommand(const CaseConfig& cfg, const FrfParams& p);
/// The frf run's length: lead_s + chirp.start + chirp.duration + tail_s, in steps of sim.dt.
int FrfSteps(const CaseConfig& cfg, const FrfParams& p);

/// omega_i = lo (hi/lo)^(i/(n-1)), i = 0..n-1.
std::vector<double> LogGrid(double lo, double hi, int n);

/// Segment start indices of a Welch average: K = ceil((N - M) / hop) + 1 segments of M samples
/// with hop = round(M (1 - overlap)), spread evenly from the first to the last sample so that
/// the whole record is used (the actual overlap is then >= the nominal one). Empty if M > N.
std::vector<int> SegmentStarts(int samples, int window_samples, double overlap);

/// One-sided auto- and cross-spectra on a frequency grid, the response H = Gxy/Gxx and the
/// coherence |Gxy|^2/(Gxx Gyy). Spectra are densities per rad/s.
struct SpectralEstimate {
  std::vector<double> omega;  // rad/s
  std::vector<double> gxx, gyy;
  std::vector<std::complex<double>> gxy;
  std::vector<std::complex<double>> H;
  std::vector<double> coherence;
  std::vector<double> window_s;  // window used at each point; NaN where none qualifies
  std::vector<int> segments;     // segments averaged at each point (0 where unresolved)

  bool resolved(size_t i) const;
  size_t size() const { return omega.size(); }
};

/// Welch's modified periodogram with one window length on signals sampled every `ts`:
/// each segment is detrended (least-squares line removed from x and y), multiplied by a Hann
/// window and zero padded to a power of two >= zero_pad M; the averaged spectra are linearly
/// interpolated between FFT bins onto `omega`. Every grid point gets a value (window_s = T).
/// @throws std::invalid_argument if the window is longer than the record or omega is at or
/// above the Nyquist frequency.
SpectralEstimate WelchEstimate(const std::vector<double>& x, const std::vector<double>& y,
                               double ts, double window_s, double overlap, int zero_pad,
                               const std::vector<double>& omega);

/// Input x and output y sampled every `dt`: block-averaged to options.sample_time (the same
/// linear filter on both signals, so it cancels in H and the coherence), estimated with every
/// window of `options`, and combined per frequency over the windows that qualify (enough
/// segments, at least min_periods periods per window). Unqualified points are NaN.
SpectralEstimate EstimateFrequencyResponse(const std::vector<double>& x,
                                           const std::vector<double>& y, double dt,
                                           const std::vector<double>& omega,
                                           const SpectralOptions& options);

/// The desired loop of docs/model.md section 4 as an LTI model r -> nz: design coefficients, no
/// pitch break, lambda = 1, the full modelled input channel (filter, Pade, actuator), the
/// baseline of eq. 32 with its integrator eI' = r - nz, and nz including the eta feedthrough.
/// States [alpha, q, eI, channel].
StateSpace DesiredLoopModel(const CaseConfig& cfg);

/// The desired loop of DesiredLoopModel with the pitch rate q (rad/s) as its output: r -> q.
StateSpace DesiredLoopPitchRateModel(const CaseConfig& cfg);

/// G(j omega) of a single-output model on a grid.
std::vector<std::complex<double>> ExactResponse(const StateSpace& model,
                                                const std::vector<double>& omega);

/// Phase in degrees unwrapped along the grid (non-finite entries skipped and kept NaN); the
/// first finite entry is the principal value in (-180, 180].
std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h);

/// measured / reference in dB and degrees. The phase is the principal value in (-180, 180]:
/// a deviation is small where it means anything, and unwrapping through points of low
/// coherence would carry spurious turns into the trusted ones.
struct Deviation {
  std::vector<double> db, deg;
};
Deviation DeviationFrom(const std::vector<std::complex<double>>& measured,
                        const std::vector<std::complex<double>>& reference);

/// One controller's chirp run and its frequency response against the desired loop.
struct FrfRun {
  ControllerKind kind = ControllerKind::kDesired;
  SimStatus status = SimStatus::kOk;
  std::string message;
  SpectralEstimate estimate;
  std::vector<double> magnitude_db, phase_deg;      // of the measured nz/r
  std::vector<double> deviation_db, deviation_deg;  // measured / exact desired
  std::vector<MuadExcursion> excursions;
  // Summary over the points with coherence >= coherence_min:
  int reliable_points = 0;
  bool inside_muad = true;  // no excursion at a reliable point
  double max_abs_deviation_db = 0.0;
  double max_abs_deviation_deg = 0.0;
  double min_deviation_db = 0.0, min_deviation_db_omega = 0.0;  // the deepest dip
  double mean_coherence = 0.0;                                  // over every resolved point
  // The run at sample_time, for the figures.
  std::vector<double> t, r, nz;
  std::string Brief() const;
};

/// Every controller's run on the same grid.
struct FrfResult {
  std::vector<double> omega;
  std::vector<std::complex<double>> desired_exact;
  std::vector<double> desired_db, desired_deg;
  MuadBounds muad;
  CommandSpec command;
  double horizon_s = 0.0;
  std::vector<FrfRun> runs;  // in the order asked for
  std::string Brief() const;
};

/// Chirp run + estimate + deviation + MUAD check for one controller on the case's true plant
/// (the desired loop on its own nominal plant).
FrfRun RunFrequencyResponse(const CaseConfig& cfg, const FrfParams& p, ControllerKind kind,
                            const std::vector<std::complex<double>>& desired_exact,
                            const MuadBounds& muad);

/// All of `kinds`, in parallel over controllers (oneTBB; each run is serial, so the numbers do
/// not depend on the thread count).
FrfResult FrequencyResponseStudy(const CaseConfig& cfg, const FrfParams& p,
                                 const std::vector<ControllerKind>& kinds);

/// The chirp run of any loop (truth plant, pure delay) and both of its responses measured as
/// RunFrequencyResponse measures nz/r: nz/r and q/r (rad/s per g) by EstimateFrequencyResponse
/// on the frf grid. Every point is unresolved (NaN) when the run diverged. For the loop of
/// RunFrequencyResponse, `nz` is its estimate bit for bit.
struct ChirpResponses {
  SimStatus status = SimStatus::kOk;
  std::string message;
  std::vector<double> omega;
  SpectralEstimate nz, q;
};
ChirpResponses MeasureChirpResponses(const CaseConfig& cfg, const FrfParams& p,
                                     const ClosedLoop& loop);

Json ToJson(const FrfRun& run, const FrfParams& p);
Json ToJson(const FrfResult& result, const FrfParams& p);

}  // namespace adaptune
