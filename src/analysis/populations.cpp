#include "talus/analysis/populations.hpp"

#include <cmath>
#include <limits>

#include "talus/core/error.hpp"

namespace talus::analysis {

namespace {
constexpr std::size_t kOther = kPopulationCount;
}  // namespace

const char* population_name(Population p) {
  switch (p) {
    case Population::s_nr:
      return "s-nr";
    case Population::ns_r:
      return "ns-r";
    case Population::s_r:
      return "s-r";
    case Population::ns_nr:
      return "ns-nr";
  }
  return "?";
}

bool is_sliding(const ContactSample& c, Real eta_s) {
  return std::abs(c.ft) >= (1 - eta_s) * c.mu_s * c.fn;
}

bool is_rolling(const ContactSample& c, Real eta_r) {
  return std::abs(c.moment) >= (1 - eta_r) * c.mu_r * c.lever * c.fn;
}

std::optional<Population> classify(const ContactSample& c, const PopulationSettings& s) {
  if (!force_carrying(c, s.force_threshold)) return std::nullopt;
  const bool sl = is_sliding(c, s.eta_s);
  const bool ro = is_rolling(c, s.eta_r);
  if (sl && !ro) return Population::s_nr;
  if (!sl && ro) return Population::ns_r;
  if (sl && ro) return Population::s_r;
  return Population::ns_nr;
}

void PopulationAccumulator::add(const ContactSample& c) {
  if (!accepted(c, settings_.walls)) return;
  const auto p = classify(c, settings_);
  const std::size_t g = p ? static_cast<std::size_t>(*p) : kOther;
  ++count_[g];
  sum_[g] += force_branch(c);
}

void PopulationAccumulator::merge(const PopulationAccumulator& other) {
  const auto& a = settings_;
  const auto& b = other.settings_;
  TALUS_REQUIRE(a.eta_s == b.eta_s && a.eta_r == b.eta_r &&
                    a.force_threshold == b.force_threshold && a.walls == b.walls,
                "PopulationAccumulator::merge: different settings");
  for (std::size_t g = 0; g <= kOther; ++g) {
    count_[g] += other.count_[g];
    sum_[g] += other.sum_[g];
  }
}

PopulationResult PopulationAccumulator::result(Real volume) const {
  TALUS_REQUIRE(volume > 0, "populations: the volume (area) must be > 0, got " << volume);
  PopulationResult r;
  Mat2 total = Mat2::Zero();
  std::int64_t all = 0;
  for (std::size_t g = 0; g <= kOther; ++g) {
    total += sum_[g];
    all += count_[g];
  }
  r.total = make_stress(total, volume, all);
  r.force_carrying = all - count_[kOther];
  auto fill = [&](PopulationStats& st, std::size_t g, std::int64_t denominator) {
    st.count = count_[g];
    st.fraction = denominator > 0 ? static_cast<Real>(count_[g]) / static_cast<Real>(denominator)
                                  : std::numeric_limits<Real>::quiet_NaN();
    st.sigma = sum_[g] / volume;
    st.mu_star = partial_mu_star(sum_[g], total);
  };
  for (std::size_t g = 0; g < kOther; ++g) fill(r.populations[g], g, r.force_carrying);
  fill(r.other, kOther, all);
  const Real a = r[Population::s_nr].mu_star, b = r[Population::ns_r].mu_star;
  r.k = (a + b != 0) ? (a - b) / (a + b) : std::numeric_limits<Real>::quiet_NaN();
  return r;
}

std::vector<double> PopulationAccumulator::pack() const {
  std::vector<double> v;
  v.reserve(kPackSize);
  for (std::size_t g = 0; g <= kOther; ++g) {
    v.push_back(static_cast<double>(count_[g]));
    v.push_back(sum_[g](0, 0));
    v.push_back(sum_[g](0, 1));
    v.push_back(sum_[g](1, 0));
    v.push_back(sum_[g](1, 1));
  }
  return v;
}

PopulationAccumulator PopulationAccumulator::unpack(const double* data,
                                                    const PopulationSettings& settings) {
  PopulationAccumulator a(settings);
  for (std::size_t g = 0; g <= kOther; ++g) {
    const double* d = data + g * kGroupSize;
    a.count_[g] = static_cast<std::int64_t>(std::llround(d[0]));
    a.sum_[g] << d[1], d[2], d[3], d[4];
  }
  return a;
}

}  // namespace talus::analysis
