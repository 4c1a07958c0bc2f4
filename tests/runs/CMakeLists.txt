# The runners on small beds: the coupled hammering mole, effects on the mole, body placement, the tip
# trend of a tip study: molesim_runs.
molesim_test(test_coupled SOURCES test_coupled.cpp LINK molesim_runs LABEL coupled)
molesim_test(test_effects_coupled SOURCES test_effects_coupled.cpp LINK molesim_runs LABEL coupled)
molesim_test(test_placement SOURCES test_placement.cpp LINK molesim_runs LABEL runs)
molesim_test(test_tip_trend SOURCES test_tip_trend.cpp LINK molesim_runs LABEL runs)
molesim_test(test_mapping SOURCES test_mapping.cpp LINK molesim_runs LABEL runs)
molesim_test(test_insertion SOURCES test_insertion.cpp LINK molesim_runs LABEL runs)
molesim_test(test_pinning SOURCES test_pinning.cpp LINK molesim_runs LABEL coupled)
molesim_test(test_window SOURCES test_window.cpp LINK molesim_runs LABEL coupled)
