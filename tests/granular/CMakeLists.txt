# The DEM bed alone: these tests link nothing but molesim_granular (plus Catch2).
molesim_test(test_contact SOURCES test_contact.cpp LINK molesim_granular LABEL granular sanitize)
molesim_test(test_integrators SOURCES test_integrators.cpp LINK molesim_granular LABEL granular)
molesim_test(test_boundaries SOURCES test_boundaries.cpp LINK molesim_granular LABEL granular)
molesim_test(test_effects SOURCES test_effects.cpp LINK molesim_granular LABEL granular)
molesim_test(test_neighbor SOURCES test_neighbor.cpp LINK molesim_granular LABEL granular)
molesim_test(test_health SOURCES test_health.cpp LINK molesim_granular LABEL granular)
molesim_test(test_static_friction SOURCES test_static_friction.cpp LINK molesim_granular LABEL granular sanitize)
