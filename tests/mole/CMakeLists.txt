# The three-mass mole and its tips alone (SUNDIALS CVODE): linked with molesim_mole only.
molesim_test(test_three_mass SOURCES test_three_mass.cpp LINK molesim_mole LABEL mole sanitize)
