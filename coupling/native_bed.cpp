#include "coupling/native_bed.hpp"

namespace molesim::coupling {

BodyPose NativeBed::pose(std::size_t body) const {
  const double* q = sim_.state().body(body);
  return {q[granular::BX], q[granular::BY], q[granular::BTH], q[granular::BVX], q[granular::BVY], q[granular::BW]};
}

void NativeBed::set_pose(std::size_t body, const BodyPose& p) {
  double* q = sim_.state().body(body);
  q[granular::BX] = p.x;
  q[granular::BY] = p.y;
  q[granular::BTH] = p.theta;
  q[granular::BVX] = p.vx;
  q[granular::BVY] = p.vy;
  q[granular::BW] = p.omega;
}

BodyLoad NativeBed::load(std::size_t body) const {
  const double* q = sim_.state().body(body);
  const granular::Vec2 f = sim_.body_mean_force(body);
  return {f.x, f.y, q[granular::BIX], q[granular::BIY], q[granular::BWORK]};
}

}  // namespace molesim::coupling
