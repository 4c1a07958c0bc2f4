// The one 2D-slice mapping (docs/physics.md, "One slice"): one slice thickness b for the bed, the mole
// and every projectile, b_i = m_i / (rho_s pi r_i^2) of the bed's discs, mass-weighted; the mole and a
// tip get f = 4 b / (pi D), a ball the volume fraction of the slab |z| < b/2 through its centre.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <string>

#include "coupling/mole_coupler.hpp"
#include "granular/body_contact.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

using namespace molesim;
using scenarios::Scenario;

TEST_CASE("Slice thickness from the paper's discs and quartz", "[mapping]") {
  const Scenario sc = Scenario::defaults();
  const auto t = scenarios::slice_thickness(sc);
  const double pi = std::numbers::pi;
  CHECK(t.small == Approx(0.022e-3 / (2650.0 * pi * 0.6e-3 * 0.6e-3)).epsilon(1e-14));
  CHECK(t.large == Approx(0.05e-3 / (2650.0 * pi * 0.9e-3 * 0.9e-3)).epsilon(1e-14));
  CHECK(t.small == Approx(7.3405e-3).epsilon(1e-4));
  CHECK(t.large == Approx(7.4146e-3).epsilon(1e-4));
  // mass-weighted (half of each by number): (0.022 b_s + 0.05 b_l) / 0.072
  CHECK(t.b == Approx((0.022 * t.small + 0.05 * t.large) / 0.072).epsilon(1e-14));
  CHECK(t.b == Approx(7.392e-3).epsilon(1e-4));
  // the grain density scales it and is not part of the bed
  const Scenario dense = Scenario::from_string("", {"material.grain_density=5300"});
  CHECK(scenarios::slice_thickness(dense).b == Approx(0.5 * t.b).epsilon(1e-14));
  // the mole: one b with the bed
  CHECK(scenarios::hammer_spec(sc).slice_thickness == t.b);
  CHECK(coupling::SliceMapping{t.b, 0.027}.fraction() == Approx(4.0 * t.b / (pi * 0.027)).epsilon(1e-15));
}

TEST_CASE("Sphere-slab fraction: exact volume of the slab through the centre", "[mapping]") {
  const double D = 0.0244, R = 0.5 * D;
  for (const double b : {1e-4, 2e-3, 7.39e-3, 0.02, D}) {
    // numerical volume of the slab |z| < b/2 of the ball (midpoint rule on the disc sections)
    const int n = 200000;
    double v = 0.0;
    for (int k = 0; k < n; ++k) {
      const double z = -0.5 * b + (k + 0.5) * b / n;
      v += std::numbers::pi * (R * R - z * z) * b / n;
    }
    INFO("b = " << b);
    CHECK(coupling::sphere_fraction(b, D) == Approx(v / (4.0 / 3.0 * std::numbers::pi * R * R * R)).epsilon(1e-9));
  }
  CHECK(coupling::sphere_fraction(D, D) == 1.0);
  CHECK(coupling::sphere_fraction(2.0 * D, D) == 1.0);
  CHECK(coupling::sphere_fraction(1e-6, D) == Approx(1.5 * 1e-6 / D).epsilon(1e-9));  // thin slab: 3b/(2D)
}

TEST_CASE("Penetrator masses: a ball and a tip by their fraction, density and slice modes as given", "[mapping]") {
  const Scenario ball = Scenario::from_string("", {"penetrator.shape=disc", "penetrator.radius=0.0122", "penetrator.mass=0.0112"});
  const double b = scenarios::slice_thickness(ball).b;
  const double fb = coupling::sphere_fraction(b, 0.0244);
  CHECK(fb == Approx(0.4405).epsilon(1e-3));
  CHECK(scenarios::penetrator_fraction(ball) == fb);
  CHECK(scenarios::penetrator_body(ball).mass == Approx(0.0112 * fb).epsilon(1e-15));
  const Scenario tip = Scenario::from_string("", {"penetrator.mass=0.1"});
  const double ft = 4.0 * b / (std::numbers::pi * 0.02);
  CHECK(scenarios::penetrator_fraction(tip) == Approx(ft).epsilon(1e-15));
  CHECK(scenarios::penetrator_body(tip).mass == Approx(0.1 * ft).epsilon(1e-15));
  const Scenario dens = Scenario::from_string("", {"penetrator.mass_mode=density"});
  const auto bd = scenarios::penetrator_body(dens);
  CHECK(bd.mass == Approx(35.0 * granular::polygon_area(bd.vertices)).epsilon(1e-15));
  const Scenario two_d = Scenario::from_string("", {"penetrator.shape=disc", "penetrator.mass=0.0322", "penetrator.mass_mode=slice"});
  CHECK(scenarios::penetrator_body(two_d).mass == 0.0322);
  CHECK(scenarios::penetrator_fraction(two_d) == 1.0);
}

TEST_CASE("mole.slice_thickness is no longer a knob: the error names the key that replaced it", "[mapping]") {
  try {
    (void)Scenario::from_string("", {"mole.slice_thickness=1.5e-3"});
    FAIL("no error");
  } catch (const scenarios::InputError& e) {
    const std::string m = e.what();
    CHECK(m.find("mole.slice_thickness") != std::string::npos);
    CHECK(m.find("material.grain_density") != std::string::npos);
    CHECK(m.find('\n') == std::string::npos);
  }
  try {
    (void)Scenario::from_string("[mole]\nslice_thickness = 1.5e-3\n", {}, "test.toml");
    FAIL("no error");
  } catch (const scenarios::InputError& e) {
    CHECK(std::string(e.what()).find("material.grain_density") != std::string::npos);
  }
  try {
    (void)Scenario::from_string("", {"material.grain_density=0"});
    FAIL("no error");
  } catch (const scenarios::InputError& e) {
    CHECK(std::string(e.what()).find("material.grain_density") != std::string::npos);
  }
}
