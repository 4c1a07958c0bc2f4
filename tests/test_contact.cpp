#include <catch2/catch.hpp>
#include "granular/contact_law.hpp"
TEST_CASE("placeholder") { REQUIRE(molesim::granular::reduced_mass(1.0, 1.0) == 0.5); }
