# The sim-to-real diagnosis: its units, the measured-data readers, and the short self-check run
# through the command.
molesim_test(test_diagnosis SOURCES test_diagnosis.cpp LINK molesim_diagnosis LABEL diagnosis BINARY)
# The bounded Levenberg-Marquardt fit of the calibration and the refits, on problems with known answers.
molesim_test(test_lm SOURCES test_lm.cpp LINK molesim_diagnosis LABEL diagnosis)
