# Bed import/export (LAMMPS data, CSV), including `molesim export-bed`: molesim_io and the command.
molesim_test(test_bed_io SOURCES test_bed_io.cpp LINK molesim_runs LABEL io BINARY)
# AtomicH5: what is renamed into place is already complete on disk.
molesim_test(test_atomic_h5 SOURCES test_atomic_h5.cpp LINK molesim_io LABEL io sanitize)
# Archive::table: the checkpoint's strokes by column, bit for bit, and the older layout read.
molesim_test(test_archive_table SOURCES test_archive_table.cpp LINK molesim_io LABEL io sanitize)
