#include "skid-nmpcd/operator/mission_source.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "skid/trajectory_file.hpp"

namespace skid {

namespace {

std::string number(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// A trajectory on a uniformly slower schedule: sample(t) = inner(t * rate), rates scaled.
class SlowedTrajectory final : public Trajectory {
 public:
  SlowedTrajectory(std::unique_ptr<Trajectory> inner, double rate)
      : inner_(std::move(inner)), rate_(rate) {}
  ReferenceSample sample(double t_s) const override {
    ReferenceSample r = inner_->sample(t_s * rate_);
    r.rate *= rate_;
    r.speed_mps *= rate_;
    r.yaw_rate_radps *= rate_;
    return r;
  }
  double duration_s() const override { return inner_->duration_s() / rate_; }
  const std::string& name() const override { return inner_->name(); }
  bool timed() const override { return inner_->timed(); }

 private:
  std::unique_ptr<Trajectory> inner_;
  double rate_;  // (0, 1]
};

// A trajectory moved rigidly: its start pose onto an anchor pose.
class AnchoredTrajectory final : public Trajectory {
 public:
  AnchoredTrajectory(std::unique_ptr<Trajectory> inner, const Pose& anchor)
      : inner_(std::move(inner)) {
    const Pose start = inner_->sample(0.0).pose;
    turn_rad_ = anchor(2) - start(2);
    cos_ = std::cos(turn_rad_);
    sin_ = std::sin(turn_rad_);
    from_ = Vec2(start(0), start(1));
    to_ = Vec2(anchor(0), anchor(1));
  }
  ReferenceSample sample(double t_s) const override {
    ReferenceSample r = inner_->sample(t_s);
    const Vec2 d = Vec2(r.pose(0), r.pose(1)) - from_;
    r.pose(0) = to_(0) + cos_ * d(0) - sin_ * d(1);
    r.pose(1) = to_(1) + sin_ * d(0) + cos_ * d(1);
    r.pose(2) += turn_rad_;
    const double vx = r.rate(0), vy = r.rate(1);
    r.rate(0) = cos_ * vx - sin_ * vy;
    r.rate(1) = sin_ * vx + cos_ * vy;
    return r;  // speed and yaw rate do not depend on the frame
  }
  double duration_s() const override { return inner_->duration_s(); }
  const std::string& name() const override { return inner_->name(); }
  bool timed() const override { return inner_->timed(); }

 private:
  std::unique_ptr<Trajectory> inner_;
  double turn_rad_ = 0.0, cos_ = 1.0, sin_ = 0.0;
  Vec2 from_ = Vec2::Zero(), to_ = Vec2::Zero();
};

// Fewer than the trajectory builder's 4 points (a straight line of 2, say): the longest segment
// halved until there are 4, which keeps the polyline (and a timed one's schedule) as it was.
void add_midpoints(TrajectoryRows* rows) {
  while (rows->x.size() < 4 && rows->x.size() >= 2) {
    size_t longest = 0;
    double longest_m = -1.0;
    for (size_t i = 0; i + 1 < rows->x.size(); ++i) {
      const double d = std::hypot(rows->x[i + 1] - rows->x[i], rows->y[i + 1] - rows->y[i]);
      if (d > longest_m) longest_m = d, longest = i;
    }
    const size_t i = longest;
    auto mid = [i](std::vector<double>* v) {
      if (!v->empty()) v->insert(v->begin() + static_cast<long>(i) + 1, 0.5 * ((*v)[i] + (*v)[i + 1]));
    };
    if (!rows->alpha.empty()) {  // halfway along the shorter turn
      const double a = rows->alpha[i] + 0.5 * wrap_angle(rows->alpha[i + 1] - rows->alpha[i]);
      rows->alpha.insert(rows->alpha.begin() + static_cast<long>(i) + 1, a);
    }
    mid(&rows->t);
    mid(&rows->x);
    mid(&rows->y);
  }
}

}  // namespace

std::string check_points(const operator_v1::Points& points, int max_points) {
  const int n = points.point_size();
  if (n < 2)
    return "points: need at least 2 points, got " + std::to_string(n);
  if (n > max_points)
    return "points: " + std::to_string(n) + " points are more than operator.max_points (" +
           std::to_string(max_points) + ")";
  const bool alpha = points.point(0).has_alpha_rad();
  for (int i = 0; i < n; ++i) {
    const operator_v1::Point& p = points.point(i);
    const std::string at = "point " + std::to_string(i) + ": ";
    if (p.has_alpha_rad() != alpha)
      return at + "alpha_rad " + (alpha ? "missing" : "given") +
             " (point 0 " + (alpha ? "has" : "has none") +
             "): give alpha_rad on every point or on none";
    if (!std::isfinite(p.x_m())) return at + "x_m " + number(p.x_m()) + " is not finite";
    if (!std::isfinite(p.y_m())) return at + "y_m " + number(p.y_m()) + " is not finite";
    if (alpha && !std::isfinite(p.alpha_rad()))
      return at + "alpha_rad " + number(p.alpha_rad()) + " is not finite";
    if (points.timed()) {
      if (!std::isfinite(p.t_s())) return at + "t_s " + number(p.t_s()) + " is not finite";
      if (i > 0 && !(p.t_s() > points.point(i - 1).t_s()))
        return at + "t_s " + number(p.t_s()) + " does not increase (point " +
               std::to_string(i - 1) + ": " + number(points.point(i - 1).t_s()) +
               "); times must strictly increase";
    }
  }
  if (!points.timed() && !(std::isfinite(points.cruise_speed_mps()) && points.cruise_speed_mps() >= 0.0))
    return "points: cruise_speed_mps " + number(points.cruise_speed_mps()) +
           " must be finite and >= 0 (0: trajectory.cruise_speed_mps)";
  return "";
}

std::string check_direction(operator_v1::Direction requested, DriveDirection configured) {
  if (requested == operator_v1::DIRECTION_CONFIGURED) return "";
  const bool want_bidirectional = requested == operator_v1::DIRECTION_BIDIRECTIONAL;
  const bool have_bidirectional = configured == DriveDirection::kBidirectional;
  if (requested != operator_v1::DIRECTION_FORWARD_ONLY && !want_bidirectional)
    return "direction " + std::to_string(static_cast<int>(requested)) + " is not a Direction";
  if (want_bidirectional == have_bidirectional) return "";
  return std::string("direction ") + (want_bidirectional ? "bidirectional" : "forward_only") +
         " differs from the daemon's: it drives " +
         (have_bidirectional ? "bidirectional" : "forward_only") +
         " (drive.direction); give DIRECTION_CONFIGURED or that one";
}

std::unique_ptr<Trajectory> trajectory_of_request(const operator_v1::LoadMissionRequest& request,
                                                  double cruise_speed_mps, std::string* error) {
  const double max_speed = request.max_speed_mps();
  if (!std::isfinite(max_speed) || max_speed < 0.0) {
    *error = "max_speed_mps " + number(max_speed) + " must be finite and >= 0 (0: no limit)";
    return nullptr;
  }
  double cruise = cruise_speed_mps;
  if (request.has_points() && request.points().cruise_speed_mps() > 0.0)
    cruise = request.points().cruise_speed_mps();
  if (max_speed > 0.0) cruise = std::min(cruise, max_speed);

  std::unique_ptr<Trajectory> trajectory;
  if (request.source_case() == operator_v1::LoadMissionRequest::kFile) {
    if (request.file().empty()) {
      *error = "file: empty path";
      return nullptr;
    }
    trajectory = load_trajectory_file(request.file(), error, cruise);
  } else if (request.source_case() == operator_v1::LoadMissionRequest::kPoints) {
    const operator_v1::Points& points = request.points();
    TrajectoryRows rows;
    const bool alpha = points.point_size() > 0 && points.point(0).has_alpha_rad();
    for (const operator_v1::Point& p : points.point()) {
      if (points.timed()) rows.t.push_back(p.t_s());
      rows.x.push_back(p.x_m());
      rows.y.push_back(p.y_m());
      if (alpha) rows.alpha.push_back(p.alpha_rad());
    }
    add_midpoints(&rows);
    trajectory = make_trajectory_from_rows(rows, "points", error, cruise);
  } else {
    *error = "no source: give file or points";
    return nullptr;
  }
  if (!trajectory) return nullptr;
  if (max_speed > 0.0 && trajectory->timed()) {
    const double peak = peak_speed_mps(*trajectory);
    if (peak > max_speed)
      trajectory = std::make_unique<SlowedTrajectory>(std::move(trajectory), max_speed / peak);
  }
  return trajectory;
}

namespace {

class SharedTrajectory final : public Trajectory {
 public:
  explicit SharedTrajectory(std::shared_ptr<const Trajectory> source) : source_(std::move(source)) {}
  ReferenceSample sample(double t_s) const override { return source_->sample(t_s); }
  double duration_s() const override { return source_->duration_s(); }
  const std::string& name() const override { return source_->name(); }
  bool timed() const override { return source_->timed(); }

 private:
  std::shared_ptr<const Trajectory> source_;
};

}  // namespace

std::unique_ptr<Trajectory> shared_view(std::shared_ptr<const Trajectory> source) {
  return std::make_unique<SharedTrajectory>(std::move(source));
}

std::unique_ptr<Trajectory> anchor_trajectory(std::unique_ptr<Trajectory> trajectory,
                                              const Pose& anchor) {
  return std::make_unique<AnchoredTrajectory>(std::move(trajectory), anchor);
}

double peak_speed_mps(const Trajectory& trajectory) {
  constexpr double kStep_s = 0.01;
  const double end = trajectory.duration_s();
  double peak = 0.0;
  for (double t = 0.0; t <= end + kStep_s; t += kStep_s)
    peak = std::max(peak, std::abs(trajectory.sample(std::min(t, end)).speed_mps));
  return peak;
}

}  // namespace skid
