#include "pivot/calibration/local_structure.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace pivot::calib {

namespace {

// One factor's ordering and window widths.
struct Ordered {
  std::vector<size_t> order;  // pose indices sorted by the factor
  std::vector<int> widths;
};

struct WindowMax {
  double s = 0;
  int start = 0, width = 0;
};

// Largest window statistic of the per-pose scores z (axes 0-2: the centred,
// variance-scaled residual; 3: its standardised squared length) taken in the
// order `order` (through `perm`: the pose at rank q is perm[order[q]]).
double window_stat(const Eigen::Vector4d& sum, int w) {
  const double e = std::max(0.0, sum(3));
  return (sum.head<3>().squaredNorm() + e * e) / w;
}

WindowMax scan_max(const std::vector<Eigen::Vector4d>& z, const Ordered& o, const std::vector<size_t>& perm,
                   std::vector<Eigen::Vector4d>& prefix) {
  const size_t n = o.order.size();
  prefix.assign(n + 1, Eigen::Vector4d::Zero());
  for (size_t q = 0; q < n; ++q) prefix[q + 1] = prefix[q] + z[perm[o.order[q]]];
  WindowMax best;
  for (int w : o.widths) {
    const size_t uw = static_cast<size_t>(w);
    for (size_t a = 0; a + uw <= n; ++a) {
      const double s = window_stat(prefix[a + uw] - prefix[a], w);
      if (s > best.s) best = {s, static_cast<int>(a), w};
    }
  }
  return best;
}

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

}  // namespace

LocalScanReport local_scan(const std::vector<LocalFactor>& factors, const std::vector<Eigen::Vector3d>& r,
                           const LocalScanOptions& opt) {
  LocalScanReport rep;
  const size_t n = r.size();
  if (n < 20 || factors.empty()) return rep;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : r) mean += v;
  mean /= static_cast<double>(n);
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : r) var += (v - mean).cwiseAbs2();
  var /= static_cast<double>(n - 1);
  const Eigen::Vector3d sd = var.cwiseSqrt().cwiseMax(1e-300);
  // Scores: the scaled residual (a shift that agrees in direction) and its
  // standardised squared length (a local rise of the scatter whatever its
  // direction: a joint error's direction in the tracker frame turns with the
  // other joints, so window means of the vector alone can cancel).
  std::vector<Eigen::Vector4d> z(n);
  double e_mean = 0, e_var = 0;
  for (size_t i = 0; i < n; ++i) {
    z[i].head<3>() = (r[i] - mean).cwiseQuotient(sd);
    z[i](3) = z[i].head<3>().squaredNorm();
    e_mean += z[i](3);
  }
  e_mean /= static_cast<double>(n);
  for (const Eigen::Vector4d& v : z) e_var += (v(3) - e_mean) * (v(3) - e_mean);
  const double e_sd = std::sqrt(e_var / static_cast<double>(n - 1));
  for (Eigen::Vector4d& v : z) v(3) = e_sd > 1e-12 ? (v(3) - e_mean) / e_sd : 0.0;

  std::vector<Ordered> ord(factors.size());
  std::vector<size_t> identity(n);
  std::iota(identity.begin(), identity.end(), size_t{0});
  std::vector<Eigen::Vector4d> prefix;
  std::vector<WindowMax> observed(factors.size());
  double observed_max = 0;
  for (size_t f = 0; f < factors.size(); ++f) {
    Ordered& o = ord[f];
    o.order = identity;
    const std::vector<double>& v = factors[f].value;
    std::stable_sort(o.order.begin(), o.order.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
    for (double fr : opt.window_fractions) {
      const int w = std::max(opt.min_window, static_cast<int>(std::lround(fr * static_cast<double>(n))));
      if (w < static_cast<int>(n) && std::find(o.widths.begin(), o.widths.end(), w) == o.widths.end())
        o.widths.push_back(w);
    }
    observed[f] = scan_max(z, o, identity, prefix);
    LocalScanResult res;
    res.name = factors[f].name;
    res.n = static_cast<int>(n);
    res.scan_chi2 = observed[f].s;
    if (observed[f].width > 0) {
      const size_t a = static_cast<size_t>(observed[f].start), b = a + static_cast<size_t>(observed[f].width);
      res.lo = v[o.order[a]];
      res.hi = v[o.order[b - 1]];
      res.window_n = observed[f].width;
      for (size_t q = a; q < b; ++q) res.window_mean_um += (r[o.order[q]] - mean) * 1000.0;
      res.window_mean_um /= observed[f].width;
    }
    // Runs of the signs of r - mean along the factor, per axis.
    for (int axis = 0; axis < 3; ++axis) {
      double n_pos = 0, n_neg = 0, runs = 0;
      int last = 0;
      for (size_t q = 0; q < n; ++q) {
        const double d = z[o.order[q]](axis);
        const int s = d > 0 ? 1 : (d < 0 ? -1 : 0);
        if (s == 0) continue;
        (s > 0 ? n_pos : n_neg) += 1;
        if (s != last) runs += 1;
        last = s;
      }
      const double m = n_pos + n_neg;
      if (n_pos < 2 || n_neg < 2) continue;
      const double mu = 2 * n_pos * n_neg / m + 1;
      const double v2 = 2 * n_pos * n_neg * (2 * n_pos * n_neg - m) / (m * m * (m - 1));
      const double zr = (runs - mu) / std::sqrt(v2);
      res.runs_z = std::min(res.runs_z, zr);
    }
    res.runs_p = std::min(1.0, 3.0 * normal_cdf(res.runs_z));
    rep.factors.push_back(res);
    if (observed[f].s > observed_max) {
      observed_max = observed[f].s;
      rep.worst = static_cast<int>(f);
    }
  }

  // Permutation null: shuffle the residuals among the poses.
  std::mt19937_64 g(opt.seed);
  std::vector<size_t> perm = identity;
  std::vector<int> exceed(factors.size(), 0);
  int exceed_family = 0;
  for (int b = 0; b < opt.permutations; ++b) {
    std::shuffle(perm.begin(), perm.end(), g);
    double mx = 0;
    for (size_t f = 0; f < factors.size(); ++f) {
      const double s = scan_max(z, ord[f], perm, prefix).s;
      if (s >= observed[f].s) ++exceed[f];
      mx = std::max(mx, s);
    }
    if (mx >= observed_max) ++exceed_family;
  }
  rep.permutations = opt.permutations;
  for (size_t f = 0; f < factors.size(); ++f) rep.factors[f].scan_p = (1.0 + exceed[f]) / (1.0 + opt.permutations);
  rep.family_p = (1.0 + exceed_family) / (1.0 + opt.permutations);
  double runs_min = 1;
  for (const LocalScanResult& f : rep.factors) runs_min = std::min(runs_min, f.runs_p);
  rep.runs_family_p = std::min(1.0, runs_min * static_cast<double>(rep.factors.size()));
  rep.flagged = rep.family_p < opt.alpha || rep.runs_family_p < opt.alpha;
  return rep;
}

}  // namespace pivot::calib
