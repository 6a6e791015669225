#include "mpdm/common/smoothing.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Dense>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

// Least-squares polynomial of degree `degree` (<= 2) through samples[begin, end) in the local
// variable u = (j - at) * dt; returns value, first and second derivative at u = 0.
std::array<double, 3> FitAt(std::span<const double> samples, std::size_t begin, std::size_t end,
                            std::size_t at, double dt, int degree) {
  // Power sums of u and u^k y give the normal equations of the monomial basis 1, u, u^2.
  std::array<double, 5> su{};
  std::array<double, 3> suy{};
  for (std::size_t j = begin; j < end; ++j) {
    const double u = (static_cast<double>(j) - static_cast<double>(at)) * dt;
    double p = 1.0;
    for (int k = 0; k < 5; ++k, p *= u) {
      su[static_cast<std::size_t>(k)] += p;
      if (k < 3) suy[static_cast<std::size_t>(k)] += p * samples[j];
    }
  }
  const int m = degree + 1;
  Eigen::MatrixXd normal(m, m);
  Eigen::VectorXd rhs(m);
  for (int r = 0; r < m; ++r) {
    rhs(r) = suy[static_cast<std::size_t>(r)];
    for (int c = 0; c < m; ++c) normal(r, c) = su[static_cast<std::size_t>(r + c)];
  }
  const Eigen::VectorXd coeff = normal.ldlt().solve(rhs);
  return {coeff(0), m > 1 ? coeff(1) : 0.0, m > 2 ? 2.0 * coeff(2) : 0.0};
}

}  // namespace

SmoothedSignal SmoothSavitzkyGolay(std::span<const double> samples, double dt, int half_window) {
  MPDM_CHECK_ARGUMENT(dt > 0 && std::isfinite(dt), "dt", "must be positive");
  MPDM_CHECK_ARGUMENT(half_window >= 1, "half_window", "must be at least 1");
  const std::size_t n = samples.size();
  SmoothedSignal out;
  out.value.resize(n);
  out.rate.resize(n);
  out.rate2.resize(n);
  if (n == 0) return out;

  const std::size_t window = 2 * static_cast<std::size_t>(half_window) + 1;
  if (n < window) {
    const int degree = static_cast<int>(std::min<std::size_t>(2, n - 1));
    for (std::size_t i = 0; i < n; ++i) {
      const std::array<double, 3> f = FitAt(samples, 0, n, i, dt, degree);
      out.value[i] = f[0];
      out.rate[i] = f[1];
      out.rate2[i] = f[2];
    }
    return out;
  }

  // Interior: the centred fit is a fixed convolution. For a symmetric window the normal equations
  // decouple: value = sum (S4 - S2 k^2) y / (N S4 - S2^2), rate = sum k y / (S2 dt),
  // rate2 = 2 sum (N k^2 - S2) y / ((N S4 - S2^2) dt^2), with S2 = sum k^2, S4 = sum k^4.
  const int h = half_window;
  double s2 = 0, s4 = 0;
  for (int k = -h; k <= h; ++k) {
    s2 += static_cast<double>(k) * k;
    s4 += static_cast<double>(k) * k * k * k;
  }
  const double count = static_cast<double>(window);
  const double det = count * s4 - s2 * s2;
  std::vector<double> c0(window), c1(window), c2(window);
  for (int k = -h; k <= h; ++k) {
    const double kk = static_cast<double>(k) * k;
    c0[k + h] = (s4 - s2 * kk) / det;
    c1[k + h] = k / (s2 * dt);
    c2[k + h] = 2.0 * (count * kk - s2) / (det * dt * dt);
  }
  for (std::size_t i = h; i + h < n; ++i) {
    double v = 0, r = 0, r2 = 0;
    const double* y = samples.data() + (i - h);
    for (std::size_t k = 0; k < window; ++k) {
      v += c0[k] * y[k];
      r += c1[k] * y[k];
      r2 += c2[k] * y[k];
    }
    out.value[i] = v;
    out.rate[i] = r;
    out.rate2[i] = r2;
  }
  // Ends: the window slides inwards and the fit is evaluated off-centre.
  for (std::size_t i = 0; i < static_cast<std::size_t>(h); ++i) {
    for (const std::size_t at : {i, n - 1 - i}) {
      const std::size_t begin = at < static_cast<std::size_t>(h) ? 0 : n - window;
      const std::array<double, 3> f = FitAt(samples, begin, begin + window, at, dt, 2);
      out.value[at] = f[0];
      out.rate[at] = f[1];
      out.rate2[at] = f[2];
    }
  }
  return out;
}

}  // namespace mpdm
