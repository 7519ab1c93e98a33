#include "talus/analysis/fabric.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "talus/core/error.hpp"

namespace talus::analysis {

namespace {
constexpr Real kNaN = std::numeric_limits<Real>::quiet_NaN();
}  // namespace

std::vector<Real> default_fabric_class_edges() {
  std::vector<Real> e;
  for (int k = 0; k <= 12; ++k) e.push_back(0.25 * k);
  return e;
}

Real signed_anisotropy(const Mat2& f, Real angle) {
  const Real fxy = 0.5 * (f(0, 1) + f(1, 0));
  return 2 * ((f(0, 0) - f(1, 1)) * std::cos(2 * angle) + 2 * fxy * std::sin(2 * angle));
}

FabricAccumulator::FabricAccumulator(Real mean_fn, FabricSettings settings)
    : mean_fn_(mean_fn), settings_(std::move(settings)) {
  TALUS_REQUIRE(mean_fn > 0 && std::isfinite(mean_fn),
                "FabricAccumulator: <fn> must be > 0, got " << mean_fn);
  const auto& e = settings_.class_edges;
  TALUS_REQUIRE(!e.empty() && e.front() == 0, "FabricAccumulator: the first class edge must be 0");
  for (std::size_t k = 1; k < e.size(); ++k) {
    TALUS_REQUIRE(e[k] > e[k - 1], "FabricAccumulator: class edges must increase strictly");
  }
  TALUS_REQUIRE(
      settings_.orientation_bins >= 1,
      "FabricAccumulator: orientation_bins must be >= 1, got " << settings_.orientation_bins);
  TALUS_REQUIRE(settings_.network_split > 0 && std::isfinite(settings_.network_split),
                "FabricAccumulator: network_split must be > 0, got " << settings_.network_split);
  data_.assign(network_offset(2), 0.0);
}

void FabricAccumulator::add(const ContactSample& c) {
  if (!accepted(c, settings_.walls)) return;
  std::size_t g = classes();  // other
  Real xi = 0;
  if (force_carrying(c, settings_.force_threshold)) {
    xi = c.fn / mean_fn_;
    const auto& e = settings_.class_edges;
    const auto it = std::upper_bound(e.begin(), e.end(), xi);
    g = static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - e.begin() - 1, 0));
  }
  double* d = group(g);
  const Mat2 s = force_branch(c);
  d[0] += 1;
  if (g < classes()) {
    const Vec2& n = c.normal;
    d[1] += xi;
    d[2] += n.x() * n.x();
    d[3] += n.x() * n.y();
    d[4] += n.y() * n.y();
    if (!c.wall) {  // the networks: grain-grain contacts only
      double* w = data_.data() + network_offset(xi >= settings_.network_split ? 1 : 0);
      w[0] += 1;
      w[1] += n.x() * n.x();
      w[2] += n.x() * n.y();
      w[3] += n.y() * n.y();
      Real th = std::atan2(n.y(), n.x());
      if (th < 0) th += kPi;
      const int bins = settings_.orientation_bins;
      const int k = std::clamp(static_cast<int>(th / kPi * bins), 0, bins - 1);
      w[kNetworkHead + static_cast<std::size_t>(k)] += 1;
    }
  }
  d[5] += s(0, 0);
  d[6] += s(0, 1);
  d[7] += s(1, 0);
  d[8] += s(1, 1);
}

void FabricAccumulator::merge(const FabricAccumulator& other) {
  TALUS_REQUIRE(other.mean_fn_ == mean_fn_ && other.settings_ == settings_,
                "FabricAccumulator::merge: different <fn> or settings");
  for (std::size_t k = 0; k < data_.size(); ++k) data_[k] += other.data_[k];
}

FabricResult FabricAccumulator::result() const {
  FabricResult r;
  const std::size_t nc = classes();
  Mat2 total_s = Mat2::Zero();
  Mat2 total_nn = Mat2::Zero();
  std::int64_t fc = 0;
  auto sums = [this](std::size_t g, Mat2& nn, Mat2& s) {
    const double* d = group(g);
    nn << d[2], d[3], d[3], d[4];
    s << d[5], d[6], d[7], d[8];
  };
  for (std::size_t g = 0; g <= nc; ++g) {
    Mat2 nn, s;
    sums(g, nn, s);
    total_s += s;
    if (g < nc) {
      total_nn += nn;
      fc += std::llround(group(g)[0]);
    }
  }
  r.count = fc;
  r.fabric = fc > 0 ? Mat2(total_nn / static_cast<Real>(fc)) : Mat2::Constant(kNaN);
  const Principal pf = principal(r.fabric);
  r.f1 = pf.major;
  r.f2 = pf.minor;
  r.a = 2 * (pf.major - pf.minor);
  r.theta = pf.angle;
  r.stress_angle = principal(total_s).angle;
  r.a_prime = signed_anisotropy(r.fabric, r.stress_angle);
  r.mu_star = partial_mu_star(total_s, total_s);
  {
    Mat2 nn, s;
    sums(nc, nn, s);
    r.mu_star_other = partial_mu_star(s, total_s);
  }
  const auto& e = settings_.class_edges;
  for (std::size_t g = 0; g < nc; ++g) {
    FabricClass c;
    Mat2 nn, s;
    sums(g, nn, s);
    c.lower = e[g];
    c.upper = g + 1 < nc ? e[g + 1] : std::numeric_limits<Real>::infinity();
    c.count = std::llround(group(g)[0]);
    c.fraction = fc > 0 ? static_cast<Real>(c.count) / static_cast<Real>(fc) : kNaN;
    if (c.count > 0) {
      const Real n = static_cast<Real>(c.count);
      c.xi_mean = group(g)[1] / n;
      c.fabric = nn / n;
      c.a_prime = signed_anisotropy(c.fabric, r.stress_angle);
    } else {
      c.xi_mean = kNaN;
      c.fabric = Mat2::Constant(kNaN);
      c.a_prime = kNaN;
    }
    c.mu_star = partial_mu_star(s, total_s);
    r.classes.push_back(c);
  }
  const int bins = settings_.orientation_bins;
  for (int k = 0; k <= bins; ++k) r.orientation_edges.push_back(kPi * k / bins);
  for (int strong = 0; strong < 2; ++strong) {
    const double* w = data_.data() + network_offset(strong);
    FabricNetwork& net = strong ? r.strong : r.weak;
    net.count = std::llround(w[0]);
    if (net.count > 0) {
      const Real n = static_cast<Real>(net.count);
      net.fabric << w[1] / n, w[2] / n, w[2] / n, w[3] / n;
      const Principal p = principal(net.fabric);
      net.a = 2 * (p.major - p.minor);
      net.theta = p.angle;
      for (int k = 0; k < bins; ++k) {
        net.orientation.push_back(w[kNetworkHead + static_cast<std::size_t>(k)] / (n * kPi / bins));
      }
    } else {
      net.fabric = Mat2::Constant(kNaN);
      net.a = net.theta = kNaN;
      net.orientation.assign(static_cast<std::size_t>(bins), kNaN);
    }
  }
  // xi0: first sign change of a' between consecutive non-empty classes.
  r.xi0 = kNaN;
  const FabricClass* prev = nullptr;
  for (const auto& c : r.classes) {
    if (c.count == 0) continue;
    if (c.a_prime == 0) {
      r.xi0 = c.xi_mean;
      break;
    }
    if (prev && prev->a_prime * c.a_prime < 0) {
      const Real t = prev->a_prime / (prev->a_prime - c.a_prime);
      r.xi0 = prev->xi_mean + t * (c.xi_mean - prev->xi_mean);
      break;
    }
    prev = &c;
  }
  return r;
}

FabricAccumulator FabricAccumulator::unpack(const double* data, Real mean_fn,
                                            FabricSettings settings) {
  FabricAccumulator a(mean_fn, std::move(settings));
  std::copy(data, data + a.data_.size(), a.data_.begin());
  return a;
}

FabricResult compute_fabric(const std::vector<ContactSample>& contacts,
                            const FabricSettings& settings) {
  Real sum = 0;
  std::int64_t n = 0;
  for (const auto& c : contacts) {
    if (accepted(c, settings.walls) && force_carrying(c, settings.force_threshold)) {
      sum += c.fn;
      ++n;
    }
  }
  TALUS_REQUIRE(n > 0, "compute_fabric: no force-carrying contact");
  FabricAccumulator acc(sum / static_cast<Real>(n), settings);
  for (const auto& c : contacts) acc.add(c);
  return acc.result();
}

}  // namespace talus::analysis
