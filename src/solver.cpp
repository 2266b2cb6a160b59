// Solver settings, summaries and the backend factory.
#include "skid/solver.hpp"

#include <cmath>
#include <cstdio>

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
  if (hessian != HessianMode::kLimitedMemory && hessian != HessianMode::kExact &&
      hessian != HessianMode::kGaussNewton)
    return fail("solver.hessian: must be limited-memory, exact or gauss-newton");
  if (!(tol > 0.0) || !std::isfinite(tol))
    return fail("solver.tol: must be finite and > 0, got " + std::to_string(tol));
  if (max_iter_init < 1)
    return fail("solver.max_iter_init: must be >= 1, got " + std::to_string(max_iter_init));
  if (max_iter < 1) return fail("solver.max_iter: must be >= 1, got " + std::to_string(max_iter));
  if (qp_max_iter < 1)
    return fail("solver.qp_max_iter: must be >= 1, got " + std::to_string(qp_max_iter));
  if (!(qp_tol > 0.0) || !std::isfinite(qp_tol))
    return fail("solver.qp_tol: must be finite and > 0, got " + std::to_string(qp_tol));
  if (!(qp_tol_init > 0.0) || !std::isfinite(qp_tol_init))
    return fail("solver.qp_tol_init: must be finite and > 0, got " + std::to_string(qp_tol_init));
  for (const auto& kv : ipopt_options) {
    if (kv.first.empty()) return fail("solver.ipopt_options: empty option name");
    if (kv.second.empty())
      return fail("solver.ipopt_options." + kv.first + ": empty value");
  }
  return true;
}

const char* to_string(SolveStatus s) { return enum_name(s); }  // skid/names.hpp

std::string SolveSummary::BriefReport() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s, %d iterations, objective %.6g, violation %.3g, %.0f us",
                to_string(status), iterations, objective, constraint_violation, solve_time_us);
  return buf;
}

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
