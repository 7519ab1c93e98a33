#include "talus/analysis/stress.hpp"

#include <cmath>
#include <limits>

#include "talus/core/error.hpp"

namespace talus::analysis {

Principal principal(const Mat2& m) {
  const Real sxx = m(0, 0), syy = m(1, 1), sxy = 0.5 * (m(0, 1) + m(1, 0));
  const Real c = 0.5 * (sxx + syy);
  const Real d = 0.5 * (sxx - syy);
  const Real r = std::hypot(d, sxy);
  Principal p;
  p.major = c + r;
  p.minor = c - r;
  p.angle = 0.5 * std::atan2(2 * sxy, sxx - syy);  // in [-pi/2, pi/2]
  if (p.angle <= -0.5 * kPi) p.angle += kPi;
  return p;
}

Real partial_mu_star(const Mat2& m, const Mat2& total) {
  const Real trace = total(0, 0) + total(1, 1);
  if (trace == 0) return std::numeric_limits<Real>::quiet_NaN();
  return (m(0, 1) + m(1, 0)) / trace;
}

Stress make_stress(const Mat2& sum, Real volume, std::int64_t count) {
  TALUS_REQUIRE(volume > 0, "stress: the volume (area) must be > 0, got " << volume);
  Stress s;
  s.sigma = sum / volume;
  s.count = count;
  s.p = 0.5 * (s.sigma(0, 0) + s.sigma(1, 1));
  s.mu_star = partial_mu_star(s.sigma, s.sigma);
  const Principal pr = principal(s.sigma);
  s.sigma1 = pr.major;
  s.sigma2 = pr.minor;
  s.angle = pr.angle;
  s.q = 0.5 * (pr.major - pr.minor);
  s.skew = 0.5 * (s.sigma(0, 1) - s.sigma(1, 0));
  return s;
}

void StressAccumulator::add(const ContactSample& c) {
  if (!accepted(c, walls_)) return;
  sum_ += force_branch(c);
  ++count_;
}

void StressAccumulator::merge(const StressAccumulator& other) {
  TALUS_REQUIRE(other.walls_ == walls_, "StressAccumulator::merge: different wall policies");
  sum_ += other.sum_;
  count_ += other.count_;
}

Stress StressAccumulator::result(Real volume) const {
  return make_stress(sum_, volume, count_);
}

std::vector<double> StressAccumulator::pack() const {
  return {sum_(0, 0), sum_(0, 1), sum_(1, 0), sum_(1, 1), static_cast<double>(count_)};
}

StressAccumulator StressAccumulator::unpack(const double* data, WallPolicy walls) {
  StressAccumulator a(walls);
  a.sum_ << data[0], data[1], data[2], data[3];
  a.count_ = static_cast<std::int64_t>(std::llround(data[4]));
  return a;
}

}  // namespace talus::analysis
