# The analysis of run records alone: molesim_analysis.
molesim_test(test_analysis SOURCES test_analysis.cpp LINK molesim_analysis LABEL analysis sanitize)
