#include "daemon_core/mission.hpp"

#include <algorithm>
#include <cmath>

namespace skid {

void JoinTable::build(const Trajectory& trajectory) {
  points.clear();
  arc_m.clear();
  motion_ends.clear();
  const long n = static_cast<long>(std::floor(trajectory.duration_s() / kStep_s)) + 1;
  points.reserve(static_cast<size_t>(std::max(1L, n)));
  arc_m.reserve(static_cast<size_t>(std::max(1L, n)));
  motion_ends.reserve(static_cast<size_t>(std::max(1L, n)));
  for (long i = 0; i < n; ++i) {
    const Pose q = trajectory.sample(i * kStep_s).pose;
    const Eigen::Vector2d p(q(0), q(1));
    const Eigen::Vector2d step = i == 0 ? Eigen::Vector2d::Zero() : Eigen::Vector2d(p - points.back());
    arc_m.push_back(i == 0 ? 0.0 : arc_m.back() + step.norm());
    // The reference comes to rest here (under 1 mm/s) or reverses: a rejoin never searches past.
    const bool rests = i > 0 && step.norm() < 1e-3 * kStep_s;
    const bool reverses = i > 1 && step.dot(points.back() - points[points.size() - 2]) < 0.0;
    motion_ends.push_back(rests || reverses);
    points.push_back(p);
  }
}

double JoinTable::arc_at(double t_s) const {
  if (arc_m.empty() || !(t_s > 0.0)) return 0.0;
  const double k = t_s / kStep_s;
  const size_t i = static_cast<size_t>(std::floor(k));
  if (i + 1 >= arc_m.size()) return arc_m.back();
  const double w = k - static_cast<double>(i);
  return (1.0 - w) * arc_m[i] + w * arc_m[i + 1];
}

namespace {
std::unique_ptr<Mission> finish(std::unique_ptr<Mission> m, const PlatformParams& platform,
                                const OcpParams& ocp, const SolverParams& solver,
                                std::string* error) {
  m->controller = Controller::make(platform, ocp, solver, *m->trajectory, error);
  if (!m->controller) return nullptr;
  m->join.build(*m->trajectory);
  return m;
}
}  // namespace

std::unique_ptr<Mission> make_mission(const std::string& id, std::unique_ptr<Trajectory> trajectory,
                                      const ReferencePrep& prep, const PlatformParams& platform,
                                      const OcpParams& ocp, const SolverParams& solver,
                                      std::string* error) {
  auto m = std::make_unique<Mission>();
  m->id = id;
  m->owned = std::move(trajectory);
  m->trajectory = m->owned.get();
  m->prep = prep;
  return finish(std::move(m), platform, ocp, solver, error);
}

std::unique_ptr<Mission> make_mission(const std::string& id, const Trajectory& borrowed,
                                      const PlatformParams& platform, const OcpParams& ocp,
                                      const SolverParams& solver, std::string* error) {
  auto m = std::make_unique<Mission>();
  m->id = id;
  m->trajectory = &borrowed;
  return finish(std::move(m), platform, ocp, solver, error);
}

}  // namespace skid
