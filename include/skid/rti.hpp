// Structured SQP real-time-iteration backend: Gauss-Newton SQP with a Riccati-based
// primal-dual interior-point QP (Mehrotra predictor-corrector). No heap allocation in solve().
#pragma once
#include <memory>
#include <string>

#include "skid/solver.hpp"

namespace skid {

std::unique_ptr<Solver> make_rti_solver(const Model& model, const OcpParams& ocp,
                                        const SolverParams& params, std::string* error);

}  // namespace skid
