// Walls: infinite lines, segments and polylines. Each wall is one rigid body that only
// translates; each axis is fixed, driven at an imposed velocity (with a linear ramp),
// or driven by an imposed force or pressure (then the wall has a mass and is solved
// with the contacts). Walls are not subject to gravity.
#pragma once

#include <string>
#include <vector>

#include "talus/core/archive.hpp"
#include "talus/core/types.hpp"
#include "talus/geometry/periodic_box.hpp"

namespace talus::bodies {

/// Drive of one axis of a wall.
struct AxisDrive {
  enum class Kind { fixed, velocity, force, pressure };
  Kind kind = Kind::fixed;
  Real value = 0.0;      ///< m/s (velocity), N/m (force), N/m^2 (pressure)
  Real ramp_time = 0.0;  ///< s; the value grows linearly from 0 to `value` over the ramp
  Real start = 0.0;      ///< s: the ramp runs over [start, start + ramp_time]
  Real initial = 0.0;    ///< the value at the start of the ramp
  /// The ramped value at time t (s).
  Real at(Real t) const {
    const Real s = t - start;
    if (ramp_time > 0 && s < ramp_time)
      return initial + (value - initial) * (s > 0 ? s / ramp_time : 0.0);
    return value;
  }
  /// True when this axis is a degree of freedom of the contact problem.
  bool dynamic() const { return kind == Kind::force || kind == Kind::pressure; }
};

/// A straight piece of a wall at its current position.
struct Segment {
  Vec2 a, b;
};

class Wall {
 public:
  enum class Shape { line, segment, polyline };

  /// `points`: line: one point; segment: 2; polyline: >= 2 vertices (m). `normal`: lines only.
  Wall(std::string name, Shape shape, std::vector<Vec2> points, const Vec2& normal, int material,
       AxisDrive drive_x, AxisDrive drive_y, Real mass);

  const std::string& name() const { return name_; }
  Shape shape() const { return shape_; }
  int material() const { return material_; }
  const AxisDrive& drive(int axis) const { return drive_[axis]; }
  /// Replaces the drive of one axis (a protocol changing stage, e.g. from a pressure to an
  /// imposed velocity). A dynamic drive needs mass() > 0. The velocity of the axis is kept:
  /// an imposed velocity takes over at the next step.
  void set_drive(int axis, const AxisDrive& drive);
  Real mass() const { return mass_; }

  /// Number of straight pieces (1 for a line or a segment).
  int n_segments() const;
  /// Piece k at the current position (for a line: its point twice).
  Segment segment(int k) const;
  /// A point on the line and its unit normal (lines only), at the current position.
  Vec2 line_point() const { return points_[0] + displacement_; }
  const Vec2& line_normal() const { return normal_; }

  /// Displacement from the initial position (m) and current velocity (m/s).
  const Vec2& displacement() const { return displacement_; }
  Vec2& displacement() { return displacement_; }
  const Vec2& velocity() const { return velocity_; }
  Vec2& velocity() { return velocity_; }

  /// Inverse mass per axis (1/(kg/m)); 0 on an axis that is not dynamic.
  Vec2 inverse_mass() const;
  /// External force on the dynamic axes at time t (N/m); pressure acts along
  /// the sum over pieces of length * left normal of (b - a) (the line normal for lines,
  /// with length 1).
  Vec2 external_force(Real t) const;
  /// Imposed velocity on the velocity-driven or fixed axes at time t (m/s); dynamic axes keep v.
  Vec2 imposed_velocity(Real t, const Vec2& v) const;

  /// Sum of the contact forces that the disks exert on this wall over the last step (N/m).
  const Vec2& reaction() const { return reaction_; }
  Vec2& reaction() { return reaction_; }

  /// Saves or loads what a run changes: drives, mass, motion and reaction (not the shape).
  void checkpoint(core::Archive& ar) {
    ar.tag("wall " + name_);
    for (AxisDrive& d : drive_) ar(d.kind, d.value, d.ramp_time, d.start, d.initial);
    ar(mass_, displacement_, velocity_, reaction_);
  }

 private:
  std::string name_;
  Shape shape_;
  std::vector<Vec2> points_;
  Vec2 normal_;
  int material_;
  AxisDrive drive_[2];
  Real mass_;
  Vec2 displacement_ = Vec2::Zero();
  Vec2 velocity_ = Vec2::Zero();
  Vec2 reaction_ = Vec2::Zero();
};

/// Closest point (m) of piece `piece` of `wall` to the point x, given in x's own frame: with
/// periodicity the image of x nearest to the piece is used and the point shifted back, so
/// x - result is the minimum-image vector from the wall to x. For a line it is the foot of
/// the perpendicular (t = 0); for a segment `t` in [0, 1] is the parameter along the piece.
Vec2 closest_point(const Wall& wall, int piece, const Vec2& x, const geometry::PeriodicBox& box,
                   Real& t);

}  // namespace talus::bodies
