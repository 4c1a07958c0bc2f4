#include "coupling/penetrator.hpp"

namespace molesim::coupling {

granular::Body make_tip_body(const mole::TipSpec& tip, double body_height, double mass, double mu,
                             double k_factor, granular::BodyMotion motion) {
  granular::Body b;
  b.name = tip.name();
  for (const auto& p : mole::tip_outline(tip, body_height)) b.vertices.push_back({p.x, p.y});
  b.edge_mu.assign(b.vertices.size(), mu);
  b.mass = mass;
  // rectangle-ish inertia about the base centre, only used for free planar motion
  const double w = tip.base_width, h = body_height + mole::tip_length(tip);
  b.inertia = mass * (w * w + h * h) / 12.0;
  b.k_factor = k_factor;
  b.motion = motion;
  return b;
}

granular::Body make_disc_body(double radius, double mass, double mu, double k_factor,
                              granular::BodyMotion motion) {
  granular::Body b;
  b.name = "disc";
  b.circle_radius = radius;
  b.circle_mu = mu;
  b.mass = mass;
  b.inertia = 0.5 * mass * radius * radius;
  b.k_factor = k_factor;
  b.motion = motion;
  return b;
}

}  // namespace molesim::coupling
