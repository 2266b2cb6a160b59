// skid::Model: a thin wrapper over codegen/generated/skid_model_gen.c. The generated code stores
// matrices column-major, which is Eigen's default for the fixed-size types used here, so results
// are written straight into the Eigen objects.
#include "skid/model.hpp"

#include <cassert>
#include <cmath>

#include "skid/check.hpp"
#include "skid_model_gen.h"

namespace skid {

bool PlatformParams::IsValid(std::string* error) const {
  // Every bad field is reported, not just the first.
  Check c("platform", error, Check::Report::kAll);
  c.positive("wheel_radius_m", wheel_radius_m);
  c.positive("half_track_m", half_track_m);
  c.positive("half_wheelbase_m", half_wheelbase_m);
  c.non_negative("dead_zone_rad_s", dead_zone_rad_s);
  c.positive("dead_zone_width_rad_s", dead_zone_width_rad_s);
  return c.ok();
}

Model::Model(const PlatformParams& params) : params_(params) {
  assert(params.IsValid(nullptr) && "checked where the parameters enter (config, factories)");
  p_[0] = params.wheel_radius_m;
  p_[1] = params.half_track_m;
  p_[2] = params.dead_zone_rad_s;
  p_[3] = params.dead_zone_width_rad_s;
  set_slip(ModelSlip());
}

bool ModelSlip::usable() const {
  return std::isfinite(radius_scale) && radius_scale > 0.0 && std::isfinite(icr_expansion) &&
         icr_expansion > 0.0 && std::isfinite(lateral_slip_gain);
}

void Model::set_slip(const ModelSlip& slip) {
  assert(slip.usable());
  slip_ = slip;
  p_[4] = slip.radius_scale;
  p_[5] = slip.icr_expansion;
  p_[6] = slip.lateral_slip_gain;
}

WheelSpeeds Model::effective(const WheelSpeeds& u) const {
  WheelSpeeds g;
  skid_gen_effective(u.data(), p_, g.data());
  return g;
}

Vec3 Model::rate(const Pose& x, const WheelSpeeds& u) const {
  Vec3 f;
  skid_gen_rate(x.data(), u.data(), p_, f.data());
  return f;
}

void Model::rate(const Pose& x, const WheelSpeeds& u, Vec3* f, Mat33* dfdx, Mat32* dfdu) const {
  Vec3 f_l;
  Mat33 dfdx_l;
  Mat32 dfdu_l;
  skid_gen_rate_jac(x.data(), u.data(), p_, f_l.data(), dfdx_l.data(), dfdu_l.data());
  if (f != nullptr) *f = f_l;
  if (dfdx != nullptr) *dfdx = dfdx_l;
  if (dfdu != nullptr) *dfdu = dfdu_l;
}

Pose Model::step(Integrator integ, const Pose& x, const WheelSpeeds& u, double dt_s) const {
  Pose xn;
  if (integ == Integrator::kRk4) {
    skid_gen_rk4_step(x.data(), u.data(), p_, dt_s, xn.data());
  } else {
    skid_gen_euler_step(x.data(), u.data(), p_, dt_s, xn.data());
  }
  return xn;
}

void Model::step(Integrator integ, const Pose& x, const WheelSpeeds& u, double dt_s, Pose* xn,
                 Mat33* A, Mat32* B) const {
  Pose xn_l;
  Mat33 A_l;
  Mat32 B_l;
  if (integ == Integrator::kRk4) {
    skid_gen_rk4_step_jac(x.data(), u.data(), p_, dt_s, xn_l.data(), A_l.data(), B_l.data());
  } else {
    skid_gen_euler_step_jac(x.data(), u.data(), p_, dt_s, xn_l.data(), A_l.data(), B_l.data());
  }
  if (xn != nullptr) *xn = xn_l;
  if (A != nullptr) *A = A_l;
  if (B != nullptr) *B = B_l;
}

Mat55 Model::step_hessian(Integrator integ, const Pose& x, const WheelSpeeds& u, double dt_s,
                          const Vec3& lambda) const {
  Mat55 H;
  if (integ == Integrator::kRk4) {
    skid_gen_rk4_step_hess(x.data(), u.data(), p_, dt_s, lambda.data(), H.data());
  } else {
    skid_gen_euler_step_hess(x.data(), u.data(), p_, dt_s, lambda.data(), H.data());
  }
  return H;
}

void Model::residual(const Pose& x, const WheelSpeeds& u, const Pose& x_ref,
                     const Vec3& rate_ref, const WheelSpeeds& u_ref, const ResidualWeights& w,
                     Residual* r, ResidualJac* J) const {
  Residual r_l;
  ResidualJac J_l;
  skid_gen_residual(x.data(), u.data(), p_, x_ref.data(), rate_ref.data(), u_ref.data(),
                    w.pose.data(), w.rate.data(), w.effort.data(), r_l.data(), J_l.data());
  if (r != nullptr) *r = r_l;
  if (J != nullptr) *J = J_l;
}

void Model::stage(Integrator integ, const Pose& x, const WheelSpeeds& u, double dt_s,
                  const Pose& x_ref, const Vec3& rate_ref, const WheelSpeeds& u_ref,
                  const ResidualWeights& w, Pose* xn, Mat33* A, Mat32* B, Residual* r,
                  ResidualJac* J) const {
  // Outputs are written in place: the generated code reads only the inputs, which are distinct
  // objects from the outputs in every caller (x, u are plan entries; xn, A, B, r, J are buffers).
  auto* fn = integ == Integrator::kRk4 ? skid_gen_rk4_stage : skid_gen_euler_stage;
  fn(x.data(), u.data(), p_, dt_s, x_ref.data(), rate_ref.data(), u_ref.data(), w.pose.data(),
     w.rate.data(), w.effort.data(), xn->data(), A->data(), B->data(), r->data(), J->data());
}

Mat55 Model::residual_hessian(const Pose& x, const WheelSpeeds& u, const ResidualWeights& w,
                              const Residual& mult) const {
  Mat55 H;
  skid_gen_residual_hess(x.data(), u.data(), p_, w.rate.data(), mult.data(), H.data());
  return H;
}

Vec2 Model::twist(const WheelSpeeds& u) const {
  const double r = params_.wheel_radius_m * slip_.radius_scale;
  const double c = params_.half_track_m * slip_.icr_expansion;
  return Vec2(0.5 * r * (u[0] + u[1]), 0.5 * r / c * (u[0] - u[1]));
}

WheelSpeeds Model::wheel_speeds(double v_mps, double w_radps) const {
  // The slip acts as an effective radius r sv and an effective half track c chi.
  const double r = params_.wheel_radius_m * slip_.radius_scale;
  const double c = params_.half_track_m * slip_.icr_expansion;
  // v = r/2 (wR + wL), w = r/(2c) (wR - wL)  =>  wR = (v + c w) / r, wL = (v - c w) / r.
  return WheelSpeeds((v_mps + c * w_radps) / r, (v_mps - c * w_radps) / r);
}

}  // namespace skid
