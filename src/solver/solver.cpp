// Solver settings, summaries and the backend factory.
#include "skid/solver.hpp"

#include <cmath>
#include <cstdio>

#include "skid/check.hpp"
#include "skid/names.hpp"
#include "skid/rti.hpp"

namespace skid {

bool SolverParams::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (backend != SolverBackend::kIpopt && backend != SolverBackend::kRti)
    return fail("solver.backend: must be ipopt or rti");
  if (ipopt.hessian != HessianMode::kLimitedMemory && ipopt.hessian != HessianMode::kExact &&
      ipopt.hessian != HessianMode::kGaussNewton)
    return fail("solver.ipopt.hessian: must be limited-memory, exact or gauss-newton");
  if (!(common.tol > 0.0) || !std::isfinite(common.tol))
    return fail("solver.tol: must be finite and > 0, got " + std::to_string(common.tol));
  if (common.max_iter_init < 1)
    return fail("solver.max_iter_init: must be >= 1, got " + std::to_string(common.max_iter_init));
  if (common.max_iter < 1)
    return fail("solver.max_iter: must be >= 1, got " + std::to_string(common.max_iter));
  if (rti.qp_max_iter < 1)
    return fail("solver.rti.qp_max_iter: must be >= 1, got " + std::to_string(rti.qp_max_iter));
  if (!(rti.qp_tol > 0.0) || !std::isfinite(rti.qp_tol))
    return fail("solver.rti.qp_tol: must be finite and > 0, got " + std::to_string(rti.qp_tol));
  if (!(rti.qp_tol_init > 0.0) || !std::isfinite(rti.qp_tol_init))
    return fail("solver.rti.qp_tol_init: must be finite and > 0, got " +
                std::to_string(rti.qp_tol_init));
  for (const auto& kv : ipopt.options) {
    if (kv.first.empty()) return fail("solver.ipopt.options: empty option name");
    if (kv.second.empty())
      return fail("solver.ipopt.options." + kv.first + ": empty value");
  }
  // Solver threading (its cross-checks with the daemon's settings: src/app_config/app_config.cpp).
  Check c("solver", error);
  // A plan is sampled for at most one OCP stage past its estimate (checked against ocp.stage_dt_s
  // with the daemon's period in app_config); 1 s bounds it on its own.
  c.range("async.max_plan_age_s", async.max_plan_age_s, 0.0, 1.0, /*lo_open=*/true);
  c.range("async.delay_quantile", async.delay_quantile, 0.0, 1.0);
  c.range("async.max_delay_s", async.max_delay_s, 0.0, 1.0);
  c.int_range("async.fifo_priority", async.fifo_priority, 0, 99);
  c.int_range("async.cpu_affinity", async.cpu_affinity, -1, 1023);
  return c.ok();
}

const char* to_string(SolveStatus s) { return enum_name(s); }  // skid/names.hpp

std::string SolveSummary::BriefReport() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s, %d iterations, objective %.6g, violation %.3g, %.0f us",
                to_string(status), iterations, objective, constraint_violation, solve_time_us);
  return buf;
}

#ifndef SKID_WITH_IPOPT
std::unique_ptr<Solver> make_ipopt_solver(const Model&, const OcpParams&, const SolverParams&,
                                          std::string* error) {
  if (error) *error = "solver.backend: ipopt is not in this build (configured with SKID_WITH_IPOPT=OFF)";
  return nullptr;
}
#endif

std::unique_ptr<Solver> make_solver(const Model& model, const OcpParams& ocp,
                                    const SolverParams& params, std::string* error) {
  std::string e;
  if (!ocp.IsValid(&e) || !params.IsValid(&e)) {
    if (error) *error = e;
    return nullptr;
  }
  switch (params.backend) {
    case SolverBackend::kIpopt: return make_ipopt_solver(model, ocp, params, error);
    case SolverBackend::kRti: return make_rti_solver(model, ocp, params, error);
  }
  if (error) *error = "solver.backend: unknown backend";
  return nullptr;
}

}  // namespace skid
