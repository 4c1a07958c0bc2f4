// The coupling sees the bed only through coupling/bed.hpp: a stand-in engine (a bed that answers
// with a force of its own law) drives the mole exactly as the mole alone would be driven by that
// force, and receives the casing's pose along the axis only.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "coupling/bed.hpp"
#include "coupling/mole_coupler.hpp"
#include "mole/three_mass.hpp"

using namespace molesim;

namespace {
// A bed that is a linear spring on the casing below y0 (k per metre of embedding) plus a constant
// drag: not a DEM, which is the point: the coupler must work with any engine.
class SpringBed final : public coupling::Bed {
 public:
  double k = 2e4, y0 = 0.0, drag = 1.5, t = 0.0;
  coupling::BodyPose p{0.123, 0.0, 0.4, 0.0, 0.0, 0.0};
  std::vector<coupling::BodyPose> seen;
  coupling::BodyLoad l;
  double dt() const override { return 2e-5; }
  double time() const override { return t; }
  coupling::BodyPose pose(std::size_t) const override { return p; }
  void set_pose(std::size_t, const coupling::BodyPose& q) override { p = q; seen.push_back(q); }
  void step() override {
    // the body moves at its velocity over the step; the force is the spring at the step's end
    p.y += p.vy * dt();
    t += dt();
    l.fy = (p.y < y0 ? k * (y0 - p.y) : 0.0) + drag;
    l.work += -l.fy * p.vy * dt();
  }
  coupling::BodyLoad load(std::size_t) const override { return l; }
  double grain_kinetic_energy() const override { return 0.0; }
  void set_velocity_damping(double) override {}
  coupling::BedFrame frame(std::size_t) const override { return {}; }
  granular::StageTimes stage_times() const override { return {}; }
};
}  // namespace

TEST_CASE("bed interface: the coupler drives the mole with the engine's force and moves the casing along its axis", "[coupling]") {
  mole::MoleParams mp = mole::hp3_like_preset();
  mole::MoleIntegrator coupled(mp), alone(mp);
  mole::MoleState ms, ref;
  coupled.start_stroke(ms);
  alone.start_stroke(ref);
  SpringBed bed;
  coupling::MoleCoupler c(bed, 0, coupled);
  // the same bed law evaluated by hand for the lone mole: y = y_ref - z_c, force along +z = -fy
  SpringBed shadow;
  double f_max = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double f = c.step(ms);
    shadow.p.y = -ref.z_c;
    shadow.p.vy = -ref.v_c;
    shadow.step();
    alone.advance(ref, shadow.dt(), -shadow.l.fy);
    REQUIRE(f == -shadow.l.fy);
    f_max = std::max(f_max, shadow.l.fy);
  }
  CHECK(ms.z_c == ref.z_c);  // bit for bit: the coupler adds nothing of its own
  CHECK(ms.v_c == ref.v_c);
  CHECK(ms.z_h == ref.z_h);
  // the stroke moved the casing into the spring (the comparison is not vacuous): ~70 um, > 1 N
  CHECK(std::abs(ms.z_c) > 1e-5);
  CHECK(f_max > bed.drag + 0.5);
  // the casing's pose: y from the mole, x and the angle untouched, no sideways or angular velocity
  CHECK(bed.p.y == -ms.z_c);
  CHECK(bed.p.vy == -ms.v_c);
  CHECK(bed.p.x == 0.123);
  CHECK(bed.p.theta == 0.4);
  CHECK(bed.p.vx == 0.0);
  CHECK(c.bed_work() == bed.l.work);
}
