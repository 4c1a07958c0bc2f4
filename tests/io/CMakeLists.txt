# Bed import/export (LAMMPS data, CSV), including `molesim export-bed`: molesim_io and the command.
molesim_test(test_bed_io SOURCES test_bed_io.cpp LINK molesim_runs LABEL io BINARY)
