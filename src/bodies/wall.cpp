#include "talus/bodies/wall.hpp"

#include "talus/core/error.hpp"

namespace talus::bodies {

Wall::Wall(std::string name, Shape shape, std::vector<Vec2> points, const Vec2& normal,
           int material, AxisDrive drive_x, AxisDrive drive_y, Real mass)
    : name_(std::move(name)),
      shape_(shape),
      points_(std::move(points)),
      normal_(normal),
      material_(material),
      drive_{drive_x, drive_y},
      mass_(mass) {
  TALUS_REQUIRE(!points_.empty(), "wall " << name_ << " has no points");
  TALUS_REQUIRE(shape_ == Shape::line || points_.size() >= 2,
                "wall " << name_ << " needs at least two points");
  TALUS_REQUIRE(!(drive_x.dynamic() || drive_y.dynamic()) || mass_ > 0,
                "wall " << name_ << " is force-driven and needs a mass > 0");
  if (shape_ == Shape::line) normal_ = normal_.normalized();
  for (int a = 0; a < 2; ++a)
    if (drive_[a].kind == AxisDrive::Kind::velocity) velocity_[a] = drive_[a].at(0.0);
}

void Wall::set_drive(int axis, const AxisDrive& drive) {
  TALUS_REQUIRE(axis == 0 || axis == 1, "wall axis must be 0 or 1");
  TALUS_REQUIRE(!drive.dynamic() || mass_ > 0,
                "wall " << name_ << " gets a force drive and needs a mass > 0");
  drive_[axis] = drive;
}

int Wall::n_segments() const {
  if (shape_ == Shape::line) return 1;
  return static_cast<int>(points_.size()) - 1;
}

Segment Wall::segment(int k) const {
  if (shape_ == Shape::line) return {points_[0] + displacement_, points_[0] + displacement_};
  return {points_[k] + displacement_, points_[k + 1] + displacement_};
}

Vec2 Wall::inverse_mass() const {
  Vec2 im = Vec2::Zero();
  for (int a = 0; a < 2; ++a)
    if (drive_[a].dynamic()) im[a] = 1.0 / mass_;
  return im;
}

Vec2 Wall::external_force(Real t) const {
  Vec2 pressure_direction = Vec2::Zero();
  if (shape_ == Shape::line) {
    pressure_direction = normal_;
  } else {
    for (std::size_t k = 0; k + 1 < points_.size(); ++k)
      pressure_direction += perp_ccw(points_[k + 1] - points_[k]);
  }
  Vec2 f = Vec2::Zero();
  for (int a = 0; a < 2; ++a) {
    if (drive_[a].kind == AxisDrive::Kind::force) f[a] = drive_[a].at(t);
    if (drive_[a].kind == AxisDrive::Kind::pressure) f[a] = drive_[a].at(t) * pressure_direction[a];
  }
  return f;
}

Vec2 Wall::imposed_velocity(Real t, const Vec2& v) const {
  Vec2 out = v;
  for (int a = 0; a < 2; ++a) {
    if (drive_[a].kind == AxisDrive::Kind::fixed) out[a] = 0.0;
    if (drive_[a].kind == AxisDrive::Kind::velocity) out[a] = drive_[a].at(t);
  }
  return out;
}

Vec2 closest_point(const Wall& wall, int piece, const Vec2& x, const geometry::PeriodicBox& box,
                   Real& t) {
  if (wall.shape() == Wall::Shape::line) {
    t = 0;
    return x - (x - wall.line_point()).dot(wall.line_normal()) * wall.line_normal();
  }
  const Segment seg = wall.segment(piece);
  Vec2 xk = x;
  if (box.periodic()) {
    const Vec2 mid = 0.5 * (seg.a + seg.b);
    xk = mid + box.minimum_image(x - mid);
  }
  return geometry::closest_point_on_segment(xk, seg.a, seg.b, t) + (x - xk);
}

}  // namespace talus::bodies
