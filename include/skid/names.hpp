// Name tables of the core's enums (the protocol's are in skid/protocol.hpp) (see skid/enum_names.hpp): the spelling in config files, on
// the command line, in logs and in JSON summaries.
#pragma once
#include "skid/enum_names.hpp"
#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/solver.hpp"
#include "skid/trajectory.hpp"

namespace skid {

template <>
struct EnumNames<Integrator> {
  static constexpr EnumName<Integrator> kTable[] = {{Integrator::kEuler, "euler"},
                                                    {Integrator::kRk4, "rk4"}};
};

template <>
struct EnumNames<EffortTerm> {
  static constexpr EnumName<EffortTerm> kTable[] = {{EffortTerm::kAbsolute, "absolute"},
                                                    {EffortTerm::kDeviation, "deviation"}};
};

template <>
struct EnumNames<DriveDirection> {
  static constexpr EnumName<DriveDirection> kTable[] = {
      {DriveDirection::kForwardOnly, "forward_only"}, {DriveDirection::kBidirectional, "bidirectional"}};
};

template <>
struct EnumNames<SolverBackend> {
  static constexpr EnumName<SolverBackend> kTable[] = {{SolverBackend::kIpopt, "ipopt"},
                                                       {SolverBackend::kRti, "rti"}};
};

template <>
struct EnumNames<SolverThreading> {
  static constexpr EnumName<SolverThreading> kTable[] = {{SolverThreading::kSync, "sync"},
                                                         {SolverThreading::kAsync, "async"}};
};

template <>
struct EnumNames<HessianMode> {
  static constexpr EnumName<HessianMode> kTable[] = {
      {HessianMode::kLimitedMemory, "limited-memory"},
      {HessianMode::kExact, "exact"},
      {HessianMode::kGaussNewton, "gauss-newton"}};
};

template <>
struct EnumNames<FeasibilityPolicy> {
  static constexpr EnumName<FeasibilityPolicy> kTable[] = {
      {FeasibilityPolicy::kWarn, "warn"},
      {FeasibilityPolicy::kReject, "reject"},
      {FeasibilityPolicy::kRescale, "rescale"}};
};

template <>
struct EnumNames<RestEnds> {
  static constexpr EnumName<RestEnds> kTable[] = {{RestEnds::kCreep, "creep"},
                                                  {RestEnds::kKeep, "keep"}};
};

template <>
struct EnumNames<SolveStatus> {
  static constexpr EnumName<SolveStatus> kTable[] = {
      {SolveStatus::kConverged, "converged"},
      {SolveStatus::kIterationLimit, "iteration-limit"},
      {SolveStatus::kFailed, "failed"},
      {SolveStatus::kNonFinite, "non-finite"}};
};

}  // namespace skid
