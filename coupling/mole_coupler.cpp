#include "coupling/mole_coupler.hpp"

#include <cmath>
#include <numbers>

#include "coupling/penetrator.hpp"

namespace molesim::coupling {

double disc_slice_thickness(double mass, double radius, double grain_density) {
  return mass / (grain_density * std::numbers::pi * radius * radius);
}

double cylinder_fraction(double b, double diameter) { return 4.0 * b / (std::numbers::pi * diameter); }

double sphere_fraction(double b, double diameter) {
  if (b >= diameter) return 1.0;
  const double q = b / diameter;
  return 0.5 * q * (3.0 - q * q);
}

double SliceMapping::fraction() const { return cylinder_fraction(slice_thickness, mole_diameter); }

mole::MoleParams scale_to_slice(const mole::MoleParams& p, const SliceMapping& map) {
  const double f = map.fraction();
  mole::MoleParams s = p;
  s.m_hammer *= f;
  s.m_casing *= f;
  s.m_suppressor *= f;
  s.k_drive *= f;
  s.k_brake *= f;
  s.c_brake *= f;
  s.brake_preload *= f;  // a force: extensive (the geometry w0 = F0/k_b is unchanged)
  s.tether_force *= f;
  return s;
}

granular::Body make_casing_body(const CasingGeometry& g, double slice_mass) {
  const double hull = g.length - mole::tip_length(g.tip);
  granular::Body b = make_tip_body(g.tip, hull, slice_mass, g.tip_mu, g.k_factor, granular::BodyMotion::Prescribed);
  b.name = "casing-" + g.tip.name();
  // tip_outline order: point, right flank..., base-right, top-right, top-left, left flank... .
  // Edges whose both ends are at y >= 0 (at or above the tip base) are hull or back cap.
  for (std::size_t e = 0; e < b.vertices.size(); ++e) {
    const auto& a = b.vertices[e];
    const auto& c = b.vertices[(e + 1) % b.vertices.size()];
    if (a.y >= -1e-12 && c.y >= -1e-12) b.edge_mu[e] = g.hull_mu;
  }
  b.gravity = false;  // gravity on the casing is in the mole model
  return b;
}

MoleCoupler::MoleCoupler(Bed& bed, std::size_t casing, mole::MoleIntegrator& mole)
    : bed_(bed), casing_(casing), mole_(mole) {
  y_ref_ = bed_.pose(casing_).y;
}

MoleCoupler::MoleCoupler(Bed& bed, std::size_t casing, mole::MoleIntegrator& mole, double y_ref)
    : bed_(bed), casing_(casing), mole_(mole), y_ref_(y_ref) {}

void MoleCoupler::set_lateral_load(const LateralLoad& load) {
  lat_ = load;
  vx_ = lat_.on() ? bed_.pose(casing_).vx : 0.0;
}

void MoleCoupler::sync(const mole::MoleState& ms) {
  // the casing moves along the mole's axis; x stays where it is unless pinned (lateral_load.hpp: x then
  // moves at vx_, by the bed's own prescribed motion); the angle stays fixed
  BodyPose p = bed_.pose(casing_);
  p.y = y_ref_ - ms.z_c;
  p.vy = -ms.v_c;
  p.vx = lat_.on() ? vx_ : 0.0;
  p.omega = 0.0;
  bed_.set_pose(casing_, p);
}

double MoleCoupler::step(mole::MoleState& ms, double f_extra) {
  sync(ms);                                   // 1. casing kinematics into the bed
  bed_.step();                                // 2. bed step, step-averaged grain force
  const BodyLoad load = bed_.load(casing_);
  f_last_ = -load.fy;                         //    upward force on the casing acts along -z
  fx_last_ = load.fx;
  if (lat_.on()) {
    vx_ = lat_.velocity_after(vx_, bed_.pose(casing_).x, load.fx, bed_.dt());  // pinning: m_tot x'' = F_scoop(x) + F_bed,x
    if (lat_gamma_ > 0.0) vx_ *= std::exp(-lat_gamma_ * bed_.dt());
  }
  mole_.advance(ms, bed_.dt(), f_last_ + f_extra);  // 3. mole over the same dt (CVODE, impacts)
  sync(ms);                                   // 4. casing motion back to the bed
  return f_last_;
}

double MoleCoupler::scoop_load() const { return lat_.on() ? lat_.load_at(bed_.pose(casing_).x) : 0.0; }

double MoleCoupler::bed_work() const { return bed_.load(casing_).work; }

}  // namespace molesim::coupling
