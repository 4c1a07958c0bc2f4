# The sim-to-real diagnosis: its units, the measured-data readers, and the short self-check run
# through the command.
molesim_test(test_diagnosis SOURCES test_diagnosis.cpp LINK molesim_diagnosis LABEL diagnosis BINARY)
