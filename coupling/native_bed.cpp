#include "coupling/native_bed.hpp"

#include <cmath>

namespace molesim::coupling {

void append_outline(const granular::Body& b, double x, double y, double theta, BedFrame& fr) {
  const double c = std::cos(theta), sn = std::sin(theta);
  if (b.vertices.empty()) {  // a disc: 48 chords
    for (int k = 0; k <= 48; ++k) {
      const double a = 2.0 * M_PI * k / 48.0;
      fr.outline_x.push_back(x + b.circle_radius * std::cos(a));
      fr.outline_y.push_back(y + b.circle_radius * std::sin(a));
    }
  } else {
    for (std::size_t k = 0; k <= b.vertices.size(); ++k) {
      const auto& v = b.vertices[k % b.vertices.size()];
      fr.outline_x.push_back(x + c * v.x - sn * v.y);
      fr.outline_y.push_back(y + sn * v.x + c * v.y);
    }
  }
}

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

BedFrame NativeBed::frame(std::size_t body) const {
  const granular::BedState& s = sim_.state();
  BedFrame fr;
  fr.t = s.t;
  fr.x.assign(s.x(), s.x() + s.n);
  fr.y.assign(s.y(), s.y() + s.n);
  fr.vx.assign(s.vx(), s.vx() + s.n);
  fr.vy.assign(s.vy(), s.vy() + s.n);
  fr.r = s.r;
  fr.id.assign(s.id.begin(), s.id.end());
  const auto& f = sim_.forces();
  fr.force.resize(s.n);
  for (std::size_t i = 0; i < s.n; ++i) fr.force[i] = f.fx.size() == s.n ? std::hypot(f.fx[i], f.fy[i]) : 0.0;
  const double* bq = s.body(body);
  append_outline(sim_.bodies()[body], bq[granular::BX], bq[granular::BY], bq[granular::BTH], fr);
  return fr;
}

}  // namespace molesim::coupling
