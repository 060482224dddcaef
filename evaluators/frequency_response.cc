#include "adaptune/evaluators/frequency_response.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <unsupported/Eigen/FFT>

#include "adaptune/src/input_channel.h"

namespace adaptune {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = 180.0 / M_PI;

// Block means of `factor` samples (only whole blocks): the anti-alias filter and decimator.
std::vector<double> BlockAverage(const std::vector<double>& v, int factor) {
  if (factor == 1) return v;
  std::vector<double> out(v.size() / factor);
  for (size_t i = 0; i < out.size(); ++i) {
    double s = 0.0;
    for (int k = 0; k < factor; ++k) s += v[i * factor + k];
    out[i] = s / factor;
  }
  return out;
}

int DecimationFactor(double sample_time, double dt) {
  return static_cast<int>(std::lround(sample_time / dt));
}

// Removes the least-squares line through v[0..n-1] and multiplies by w.
void DetrendAndWindow(const double* v, int n, const std::vector<double>& w, double* out) {
  const double nbar = 0.5 * (n - 1);
  double mean = 0.0;
  for (int i = 0; i < n; ++i) mean += v[i];
  mean /= n;
  double sxy = 0.0, sxx = 0.0;
  for (int i = 0; i < n; ++i) {
    sxy += (i - nbar) * (v[i] - mean);
    sxx += (i - nbar) * (i - nbar);
  }
  const double slope = sxx > 0.0 ? sxy / sxx : 0.0;
  for (int i = 0; i < n; ++i) out[i] = w[i] * (v[i] - mean - slope * (i - nbar));
}

int NextPowerOfTwo(int n) {
  int p = 1;
  while (p < n) p *= 2;
  return p;
}

}  // namespace

FrfParams ReadFrf(const CaseConfig& cfg) {
  // Every key is optional: an absent key keeps the default of FrfParams (docs/model.md section 15,
  // the values configs/paper.json spells out), so a config written before this section existed
  // (a tuner's output, say) still runs. A present key is validated, an unknown one rejected.
  JsonReader r(cfg.frf, "frf");
  FrfParams p;
  if (r.Has("omega_min")) p.omega_min = r.Positive("omega_min");
  if (r.Has("omega_max")) p.omega_max = r.Positive("omega_max");
  Require(p.omega_max > p.omega_min, r.PathOf("omega_max"), p.omega_max,
          r.PathOf("omega_max") + " > " + r.PathOf("omega_min"));
  if (r.Has("points")) p.points = r.Integer("points");
  Require(p.points >= 2, r.PathOf("points"), p.points, r.PathOf("points") + " >= 2");
  SpectralOptions& s = p.spectral;
  if (r.Has("windows_s")) s.windows_s = r.Numbers("windows_s");
  for (size_t i = 0; i < s.windows_s.size(); ++i) {
    const std::string path = r.PathOf("windows_s") + "[" + std::to_string(i) + "]";
    Require(s.windows_s[i] > 0.0, path, s.windows_s[i], path + " > 0");
    if (i)
      Require(s.windows_s[i] > s.windows_s[i - 1], path, s.windows_s[i],
              path + " > " + r.PathOf("windows_s") + "[" + std::to_string(i - 1) +
                  "] (ascending window lengths)");
  }
  if (r.Has("overlap")) s.overlap = r.NonNegative("overlap");
  Require(s.overlap < 1.0, r.PathOf("overlap"), s.overlap, r.PathOf("overlap") + " < 1");
  if (r.Has("min_segments")) s.min_segments = r.Integer("min_segments");
  Require(
      s.min_segments >= 2, r.PathOf("min_segments"), s.min_segments,
      r.PathOf("min_segments") + " >= 2 (one segment gives a coherence of 1 whatever the data)");
  if (r.Has("min_periods")) s.min_periods = r.NonNegative("min_periods");
  if (r.Has("max_periods")) s.max_periods = r.Positive("max_periods");
  Require(s.max_periods > s.min_periods, r.PathOf("max_periods"), s.max_periods,
          r.PathOf("max_periods") + " > " + r.PathOf("min_periods"));
  if (r.Has("sample_time")) s.sample_time = r.Positive("sample_time");
  const int factor = DecimationFactor(s.sample_time, cfg.sim.dt);
  RequireThat(factor >= 1 && std::abs(factor * cfg.sim.dt - s.sample_time) <= 1e-9 * s.sample_time,
              r.PathOf("sample_time"),
              FormatNumber(s.sample_time) +
                  " must be a whole multiple of sim.dt = " + FormatNumber(cfg.sim.dt));
  if (r.Has("zero_pad")) s.zero_pad = r.Integer("zero_pad");
  // At most 64: the FFT then holds up to 64 times a window's samples (2^19 points for a 126 s
  // window at 0.02 s), far finer than the frequency grid needs.
  Require(s.zero_pad >= 1 && s.zero_pad <= 64, r.PathOf("zero_pad"), s.zero_pad,
          "1 <= " + r.PathOf("zero_pad") + " <= 64");
  if (r.Has("combine"))
    s.combine = r.Choice("combine", {"best_coherence", "inverse_variance"}) == "best_coherence"
                    ? WindowCombine::kBestCoherence
                    : WindowCombine::kInverseVariance;
  if (r.Has("lead_s")) p.lead_s = r.NonNegative("lead_s");
  if (r.Has("tail_s")) p.tail_s = r.NonNegative("tail_s");
  if (r.Has("coherence_min")) p.coherence_min = r.NonNegative("coherence_min");
  Require(p.coherence_min <= 1.0, r.PathOf("coherence_min"), p.coherence_min,
          r.PathOf("coherence_min") + " <= 1");
  if (r.Has("muad")) p.muad = ReadMuad(r.Object("muad"));
  r.Finish();

  // Cross-checks against the run: Nyquist, and every window must give min_segments segments.
  const double nyquist = M_PI / s.sample_time;
  Require(p.omega_max < 0.5 * nyquist, r.PathOf("omega_max"), p.omega_max,
          r.PathOf("omega_max") + " < pi / (2 " + r.PathOf("sample_time") +
              ") = " + FormatNumber(0.5 * nyquist) + " rad/s (half the Nyquist frequency)");
  const int n = (FrfSteps(cfg, p) + 1) / factor;
  for (size_t i = 0; i < s.windows_s.size(); ++i) {
    const std::string path = r.PathOf("windows_s") + "[" + std::to_string(i) + "]";
    const int m = static_cast<int>(std::lround(s.windows_s[i] / s.sample_time));
    Require(m >= 16, path, s.windows_s[i], path + " >= 16 " + r.PathOf("sample_time"));
    const int k = static_cast<int>(SegmentStarts(n, m, s.overlap).size());
    Require(k >= s.min_segments, path, s.windows_s[i],
            path + " <= the longest window giving " + r.PathOf("min_segments") + " = " +
                std::to_string(s.min_segments) + " segments of the " +
                FormatNumber(n * s.sample_time) + " s record (" + r.PathOf("lead_s") +
                " + chirp.start + chirp.duration + " + r.PathOf("tail_s") + "); it gives " +
                std::to_string(k));
  }
  return p;
}

Json ToJson(const FrfParams& p) {
  const SpectralOptions& s = p.spectral;
  return Json{{"omega_min", p.omega_min},
              {"omega_max", p.omega_max},
              {"points", p.points},
              {"windows_s", s.windows_s},
              {"overlap", s.overlap},
              {"min_segments", s.min_segments},
              {"min_periods", s.min_periods},
              {"max_periods", s.max_periods},
              {"sample_time", s.sample_time},
              {"zero_pad", s.zero_pad},
              {"combine",
               s.combine == WindowCombine::kBestCoherence ? "best_coherence" : "inverse_variance"},
              {"lead_s", p.lead_s},
              {"tail_s", p.tail_s},
              {"coherence_min", p.coherence_min},
              {"muad", ToJson(p.muad)}};
}

CommandSpec FrfCommand(const CaseConfig& cfg, const FrfParams& p) {
  CommandSpec c;
  c.kind = CommandSpec::Kind::kChirp;
  c.chirp = cfg.chirp;
  c.chirp.start += p.lead_s;
  return c;
}

int FrfSteps(const CaseConfig& cfg, const FrfParams& p) {
  const double length = p.lead_s + cfg.chirp.start + cfg.chirp.duration + p.tail_s;
  cfg.sim.CheckHorizon(length, "frf.lead_s + chirp.start + chirp.duration + frf.tail_s");
  return StepsFor(length, cfg.sim.dt);
}

std::vector<double> LogGrid(double lo, double hi, int n) {
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i)
    w[i] = n == 1 ? lo : lo * std::pow(hi / lo, static_cast<double>(i) / (n - 1));
  return w;
}

std::vector<int> SegmentStarts(int samples, int window_samples, double overlap) {
  if (window_samples <= 0 || window_samples > samples) return {};
  const int hop = std::max(1, static_cast<int>(std::lround(window_samples * (1.0 - overlap))));
  const int span = samples - window_samples;
  const int k = (span + hop - 1) / hop + 1;
  std::vector<int> starts(k, 0);
  for (int i = 1; i < k; ++i)
    starts[i] = static_cast<int>(std::lround(static_cast<double>(i) * span / (k - 1)));
  return starts;
}

bool SpectralEstimate::resolved(size_t i) const { return std::isfinite(window_s[i]); }

SpectralEstimate WelchEstimate(const std::vector<double>& x, const std::vector<double>& y,
                               double ts, double window_s, double overlap, int zero_pad,
                               const std::vector<double>& omega) {
  if (x.size() != y.size()) throw std::invalid_argument("WelchEstimate: x and y differ in size");
  const int n = static_cast<int>(x.size());
  const int m = static_cast<int>(std::lround(window_s / ts));
  const std::vector<int> starts = SegmentStarts(n, m, overlap);
  if (starts.empty() || m < 2)
    throw std::invalid_argument("WelchEstimate: window of " + FormatNumber(window_s) +
                                " s does not fit the " + FormatNumber(n * ts) + " s record");
  if (zero_pad < 1 || static_cast<long long>(zero_pad) * m > (1 << 26))
    throw std::invalid_argument("WelchEstimate: zero_pad " + std::to_string(zero_pad) +
                                " times the window's " + std::to_string(m) +
                                " samples exceeds 2^26 FFT points");
  const int nfft = NextPowerOfTwo(zero_pad * m);
  const double dw = 2.0 * M_PI / (nfft * ts);
  for (double w : omega)
    if (!(w >= 0.0 && w < M_PI / ts))
      throw std::invalid_argument("WelchEstimate: omega = " + FormatNumber(w) +
                                  " rad/s is not below the Nyquist frequency");

  // Symmetric Hann window.
  std::vector<double> win(m);
  double u = 0.0;
  for (int i = 0; i < m; ++i) {
    win[i] = 0.5 * (1.0 - std::cos(2.0 * M_PI * i / (m - 1)));
    u += win[i] * win[i];
  }
  const int bins = nfft / 2 + 1;
  std::vector<double> sxx(bins, 0.0), syy(bins, 0.0);
  std::vector<std::complex<double>> sxy(bins, 0.0);
  std::vector<double> bx(nfft, 0.0), by(nfft, 0.0);
  std::vector<std::complex<double>> fx, fy;
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  for (int s0 : starts) {
    DetrendAndWindow(x.data() + s0, m, win, bx.data());
    DetrendAndWindow(y.data() + s0, m, win, by.data());
    fft.fwd(fx, bx);
    fft.fwd(fy, by);
    for (int k = 0; k < bins; ++k) {
      sxx[k] += std::norm(fx[k]);
      syy[k] += std::norm(fy[k]);
      sxy[k] += std::conj(fx[k]) * fy[k];
    }
  }
  // One-sided density per rad/s: G = 2 ts / (2 pi U K) sum_k conj(X_k) Y_k.
  const double scale = 2.0 * ts / (2.0 * M_PI * u * starts.size());

  SpectralEstimate e;
  e.omega = omega;
  for (double w : omega) {
    const double pos = w / dw;
    const int k0 = std::min(static_cast<int>(std::floor(pos)), bins - 2);
    const double f = pos - k0;
    const double gxx = scale * ((1.0 - f) * sxx[k0] + f * sxx[k0 + 1]);
    const double gyy = scale * ((1.0 - f) * syy[k0] + f * syy[k0 + 1]);
    const std::complex<double> gxy = scale * ((1.0 - f) * sxy[k0] + f * sxy[k0 + 1]);
    e.gxx.push_back(gxx);
    e.gyy.push_back(gyy);
    e.gxy.push_back(gxy);
    e.H.push_back(gxx > 0.0 ? gxy / gxx : std::complex<double>(kNaN, kNaN));
    e.coherence.push_back(gxx > 0.0 && gyy > 0.0 ? std::norm(gxy) / (gxx * gyy) : kNaN);
    e.window_s.push_back(m * ts);
    e.segments.push_back(static_cast<int>(starts.size()));
  }
  return e;
}

namespace {

// An estimate with every grid point unresolved (NaN), the starting point of each estimate.
SpectralEstimate UnresolvedEstimate(const std::vector<double>& omega) {
  SpectralEstimate e;
  e.omega = omega;
  const size_t np = omega.size();
  e.gxx.assign(np, kNaN);
  e.gyy.assign(np, kNaN);
  e.gxy.assign(np, {kNaN, kNaN});
  e.H.assign(np, {kNaN, kNaN});
  e.coherence.assign(np, kNaN);
  e.window_s.assign(np, kNaN);
  e.segments.assign(np, 0);
  return e;
}

}  // namespace

SpectralEstimate EstimateFrequencyResponse(const std::vector<double>& x,
                                           const std::vector<double>& y, double dt,
                                           const std::vector<double>& omega,
                                           const SpectralOptions& o) {
  const int factor = DecimationFactor(o.sample_time, dt);
  if (factor < 1) throw std::invalid_argument("EstimateFrequencyResponse: sample_time < dt");
  const double ts = factor * dt;
  const std::vector<double> xd = BlockAverage(x, factor), yd = BlockAverage(y, factor);
  const int n = static_cast<int>(xd.size());

  std::vector<SpectralEstimate> per_window;
  for (double tw : o.windows_s) {
    const int m = static_cast<int>(std::lround(tw / ts));
    if (static_cast<int>(SegmentStarts(n, m, o.overlap).size()) < o.min_segments) continue;
    per_window.push_back(WelchEstimate(xd, yd, ts, tw, o.overlap, o.zero_pad, omega));
  }

  SpectralEstimate e = UnresolvedEstimate(omega);
  const size_t np = omega.size();
  for (size_t i = 0; i < np; ++i) {
    // Windows in ascending length; a later (longer) one wins a tie.
    int best = -1;
    double best_score = -1.0;
    double sum_w = 0.0, gxx = 0.0, gyy = 0.0;
    std::complex<double> gxy = 0.0;
    for (size_t k = 0; k < per_window.size(); ++k) {
      const SpectralEstimate& w = per_window[k];
      const double c = w.coherence[i];
      const double periods = omega[i] * w.window_s[i] / (2.0 * M_PI);
      if (!std::isfinite(c) || periods < o.min_periods || periods > o.max_periods) continue;
      double score = c;
      if (o.combine == WindowCombine::kInverseVariance) {
        // The random error of |H| from K averages goes as sqrt((1 - g2) / (2 K g2)), so its
        // inverse variance is proportional to K g2 / (1 - g2) (floored for an exactly linear
        // record).
        score = w.segments[i] * c / std::max(1.0 - c, 1e-12);
        sum_w += score;
        gxx += score * w.gxx[i];
        gyy += score * w.gyy[i];
        gxy += score * w.gxy[i];
      }
      if (score >= best_score) {
        best_score = score;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) continue;
    const SpectralEstimate& w = per_window[best];
    e.window_s[i] = w.window_s[i];
    e.segments[i] = w.segments[i];
    if (o.combine == WindowCombine::kBestCoherence) {
      e.gxx[i] = w.gxx[i];
      e.gyy[i] = w.gyy[i];
      e.gxy[i] = w.gxy[i];
    } else {
      e.gxx[i] = gxx / sum_w;
      e.gyy[i] = gyy / sum_w;
      e.gxy[i] = gxy / sum_w;
    }
    e.H[i] = e.gxy[i] / e.gxx[i];
    e.coherence[i] = std::norm(e.gxy[i]) / (e.gxx[i] * e.gyy[i]);
  }
  return e;
}

StateSpace DesiredLoopModel(const CaseConfig& cfg) {
  const ShortPeriodCoefficients& c = cfg.design;
  const double vg = cfg.plant.V / cfg.plant.g;
  const StateSpace ch = InputChannel::FromParams(cfg.input).ToStateSpace();
  if (ch.D.norm() != 0.0)
    throw std::logic_error("DesiredLoopModel: the input channel must be strictly proper");
  const int nc = ch.states(), n = 3 + nc;
  const Eigen::Vector3d& ky = cfg.baseline.ky;
  // nz = -(V/g) (Za alpha + Ze eta), eta = C_ch x_ch.
  Eigen::RowVectorXd cz = Eigen::RowVectorXd::Zero(n);
  cz(0) = -vg * c.Za;
  cz.tail(nc) = -vg * c.Ze * ch.C.row(0);
  // u = ky' [nz, q, eI] + kr r.
  Eigen::RowVectorXd k = ky[0] * cz;
  k(1) += ky[1];
  k(2) += ky[2];
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(n, n);
  s.A(0, 0) = c.Za;
  s.A(0, 1) = 1.0 + c.Zq;
  s.A.block(0, 3, 1, nc) = c.Ze * ch.C;
  s.A(1, 0) = c.Ma;
  s.A(1, 1) = c.Mq;
  s.A.block(1, 3, 1, nc) = c.Me * ch.C;
  s.A.row(2) = -cz;  // eI' = r - nz
  s.A.bottomRows(nc) = ch.B * k;
  s.A.bottomRightCorner(nc, nc) += ch.A;
  s.B = Eigen::MatrixXd::Zero(n, 1);
  s.B(2, 0) = 1.0;
  s.B.bottomRows(nc) = ch.B * cfg.baseline.kr;
  s.C = cz;
  s.D = Eigen::MatrixXd::Zero(1, 1);
  return s;
}

StateSpace DesiredLoopPitchRateModel(const CaseConfig& cfg) {
  StateSpace s = DesiredLoopModel(cfg);
  s.C.setZero();
  s.C(0, 1) = 1.0;  // states [alpha, q, eI, channel]
  return s;
}

std::vector<std::complex<double>> ExactResponse(const StateSpace& model,
                                                const std::vector<double>& omega) {
  std::vector<std::complex<double>> h;
  h.reserve(omega.size());
  for (double w : omega) h.push_back(model.At(w)(0));
  return h;
}

std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h) {
  std::vector<double> out(h.size(), kNaN);
  bool first = true;
  double prev = 0.0;
  for (size_t i = 0; i < h.size(); ++i) {
    if (!std::isfinite(h[i].real()) || !std::isfinite(h[i].imag()) || h[i] == 0.0) continue;
    double a = std::arg(h[i]) * kDeg;
    if (!first) a += 360.0 * std::round((prev - a) / 360.0);
    out[i] = prev = a;
    first = false;
  }
  return out;
}

Deviation DeviationFrom(const std::vector<std::complex<double>>& measured,
                        const std::vector<std::complex<double>>& reference) {
  if (measured.size() != reference.size())
    throw std::invalid_argument("DeviationFrom: sizes differ");
  Deviation d;
  for (size_t i = 0; i < measured.size(); ++i) {
    const std::complex<double> ratio = measured[i] / reference[i];
    const bool ok = std::isfinite(ratio.real()) && std::isfinite(ratio.imag()) && ratio != 0.0;
    d.db.push_back(ok ? 20.0 * std::log10(std::abs(ratio)) : kNaN);
    d.deg.push_back(ok ? std::arg(ratio) * kDeg : kNaN);
  }
  return d;
}

FrfRun RunFrequencyResponse(const CaseConfig& cfg, const FrfParams& p, ControllerKind kind,
                            const std::vector<std::complex<double>>& desired_exact,
                            const MuadBounds& muad) {
  const std::vector<double> omega = LogGrid(p.omega_min, p.omega_max, p.points);
  FrfRun run;
  run.kind = kind;
  const std::vector<double> r = FrfCommand(cfg, p).Sample(cfg.sim.dt, FrfSteps(cfg, p));
  const ClosedLoop loop(cfg, kind);  // kDesired: the desired loop
  const SimOptions opt = OptionsFor(cfg, Record::kNz);
  const SimulationResult sim = Simulate(loop, r, opt);
  run.status = sim.status;
  run.message = sim.message;

  const int factor = DecimationFactor(p.spectral.sample_time, cfg.sim.dt);
  const std::vector<double> nz_full = sim.traj.nz;
  run.r = BlockAverage(std::vector<double>(r.begin(), r.begin() + nz_full.size()), factor);
  run.nz = BlockAverage(nz_full, factor);
  // Each block mean belongs to the centre of its block.
  for (size_t i = 0; i < run.r.size(); ++i)
    run.t.push_back((i * factor + 0.5 * (factor - 1)) * cfg.sim.dt);

  const size_t np = omega.size();
  if (!sim.ok()) {
    run.estimate = UnresolvedEstimate(omega);
  } else {
    run.estimate = EstimateFrequencyResponse(r, nz_full, cfg.sim.dt, omega, p.spectral);
  }
  const SpectralEstimate& e = run.estimate;
  const Deviation dev = DeviationFrom(e.H, desired_exact);
  run.deviation_db = dev.db;
  run.deviation_deg = dev.deg;
  const std::vector<double> desired_deg = UnwrappedPhaseDeg(desired_exact);
  for (size_t i = 0; i < np; ++i) {
    run.magnitude_db.push_back(e.resolved(i) ? 20.0 * std::log10(std::abs(e.H[i])) : kNaN);
    // The measured phase on the exact desired phase's branch (same value modulo 360).
    run.phase_deg.push_back(e.resolved(i) ? desired_deg[i] + dev.deg[i] : kNaN);
  }
  run.excursions = FindExcursions(muad, run.deviation_db, run.deviation_deg, e.coherence);

  double coh_sum = 0.0;
  int resolved = 0;
  run.min_deviation_db = kNaN;
  for (size_t i = 0; i < np; ++i) {
    if (!e.resolved(i)) continue;
    ++resolved;
    coh_sum += e.coherence[i];
    if (e.coherence[i] < p.coherence_min) continue;
    ++run.reliable_points;
    const double db = run.deviation_db[i], deg = run.deviation_deg[i];
    run.max_abs_deviation_db = std::max(run.max_abs_deviation_db, std::abs(db));
    run.max_abs_deviation_deg = std::max(run.max_abs_deviation_deg, std::abs(deg));
    if (!(db >= run.min_deviation_db)) {
      run.min_deviation_db = db;
      run.min_deviation_db_omega = omega[i];
    }
    if (db > muad.upper_gain_db[i] || db < muad.lower_gain_db[i] || deg > muad.upper_phase_deg[i] ||
        deg < muad.lower_phase_deg[i])
      run.inside_muad = false;
  }
  run.mean_coherence = resolved ? coh_sum / resolved : kNaN;
  if (run.reliable_points == 0) run.inside_muad = false;
  return run;
}

ChirpResponses MeasureChirpResponses(const CaseConfig& cfg, const FrfParams& p,
                                     const ClosedLoop& loop) {
  ChirpResponses out;
  out.omega = LogGrid(p.omega_min, p.omega_max, p.points);
  const std::vector<double> r = FrfCommand(cfg, p).Sample(cfg.sim.dt, FrfSteps(cfg, p));
  const SimulationResult sim = Simulate(loop, r, OptionsFor(cfg, Record::kAll));
  out.status = sim.status;
  out.message = sim.message;
  if (!sim.ok()) {
    out.nz = out.q = UnresolvedEstimate(out.omega);
    return out;
  }
  out.nz = EstimateFrequencyResponse(r, sim.traj.nz, cfg.sim.dt, out.omega, p.spectral);
  out.q = EstimateFrequencyResponse(r, sim.traj.q, cfg.sim.dt, out.omega, p.spectral);
  return out;
}

FrfResult FrequencyResponseStudy(const CaseConfig& cfg, const FrfParams& p,
                                 const std::vector<ControllerKind>& kinds) {
  FrfResult res;
  res.omega = LogGrid(p.omega_min, p.omega_max, p.points);
  res.desired_exact = ExactResponse(DesiredLoopModel(cfg), res.omega);
  res.desired_deg = UnwrappedPhaseDeg(res.desired_exact);
  for (const auto& h : res.desired_exact) res.desired_db.push_back(20.0 * std::log10(std::abs(h)));
  res.muad = EvaluateMuad(p.muad, res.omega);
  res.command = FrfCommand(cfg, p);
  res.horizon_s = FrfSteps(cfg, p) * cfg.sim.dt;
  res.runs.resize(kinds.size());
  tbb::parallel_for(size_t{0}, kinds.size(), [&](size_t i) {
    res.runs[i] = RunFrequencyResponse(cfg, p, kinds[i], res.desired_exact, res.muad);
  });
  return res;
}

std::string FrfRun::Brief() const {
  std::ostringstream os;
  os.precision(3);
  os << Name(kind) << ": " << Name(status);
  if (status != SimStatus::kOk) {
    os << " (" << message << ")";
    return os.str();
  }
  os << ", " << reliable_points << "/" << estimate.size() << " points with trusted coherence, mean "
     << "coherence " << mean_coherence << ", max |deviation| " << max_abs_deviation_db << " dB / "
     << max_abs_deviation_deg << " deg, deepest dip " << min_deviation_db << " dB at "
     << min_deviation_db_omega << " rad/s, " << (inside_muad ? "inside" : "outside") << " MUAD";
  if (!excursions.empty()) os << " (" << excursions.size() << " excursion(s))";
  return os.str();
}

std::string FrfResult::Brief() const {
  std::ostringstream os;
  for (size_t i = 0; i < runs.size(); ++i) os << (i ? "\n" : "") << runs[i].Brief();
  return os.str();
}

Json ToJson(const FrfRun& run, const FrfParams& p) {
  const SpectralEstimate& e = run.estimate;
  std::vector<double> h_re, h_im;
  for (const auto& h : e.H) {
    h_re.push_back(h.real());
    h_im.push_back(h.imag());
  }
  Json exc = Json::array();
  for (const auto& x : run.excursions) {
    Json j = ToJson(x);
    j["trusted"] = x.min_coherence >= p.coherence_min;
    exc.push_back(j);
  }
  return Json{{"controller", Name(run.kind)},
              {"status", Name(run.status)},
              {"message", run.message},
              {"summary",
               {{"reliable_points", run.reliable_points},
                {"inside_muad", run.inside_muad},
                {"max_abs_deviation_db", run.max_abs_deviation_db},
                {"max_abs_deviation_deg", run.max_abs_deviation_deg},
                {"min_deviation_db", run.min_deviation_db},
                {"min_deviation_db_omega_rad_s", run.min_deviation_db_omega},
                {"mean_coherence", run.mean_coherence},
                {"brief", run.Brief()}}},
              {"magnitude_db", run.magnitude_db},
              {"phase_deg", run.phase_deg},
              {"H_real", h_re},
              {"H_imag", h_im},
              {"coherence", e.coherence},
              {"gxx", e.gxx},
              {"gyy", e.gyy},
              {"window_s", e.window_s},
              {"segments", e.segments},
              {"deviation_db", run.deviation_db},
              {"deviation_deg", run.deviation_deg},
              {"muad_excursions", exc}};
}

Json ToJson(const FrfResult& res, const FrfParams& p) {
  Json runs = Json::array();
  for (const auto& r : res.runs) runs.push_back(ToJson(r, p));
  return Json{{"omega_rad_s", res.omega},
              {"desired_exact", {{"magnitude_db", res.desired_db}, {"phase_deg", res.desired_deg}}},
              {"muad",
               {{"upper_gain_db", res.muad.upper_gain_db},
                {"lower_gain_db", res.muad.lower_gain_db},
                {"upper_phase_deg", res.muad.upper_phase_deg},
                {"lower_phase_deg", res.muad.lower_phase_deg}}},
              {"command", ToJson(res.command)},
              {"horizon_s", res.horizon_s},
              {"frf", ToJson(p)},
              {"controllers", runs}};
}

}  // namespace adaptune
