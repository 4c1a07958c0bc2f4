# The molesim command as a user runs it: bad scenarios, the scenario CLI, what a run prints and keeps,
# resume after a kill, the bed cache, the checksums of short shipped runs, ParaView on the XDMF files.
molesim_test(test_scenario_cli SOURCES test_scenario_cli.cpp LINK molesim_runs LABEL cli sanitize BINARY)
molesim_test(test_run_output SOURCES test_run_output.cpp LINK molesim_runs LABEL cli BINARY)
molesim_test(test_resume SOURCES test_resume.cpp LINK molesim_runs LABEL resume sanitize BINARY)
molesim_test(test_bad_scenarios SOURCES test_bad_scenarios.cpp LINK molesim_runs LABEL scenario sanitize BINARY)

# ParaView's own readers (the default one, the legacy XDMF Reader, the Xdmf3 ones) on molesim's XDMF
# descriptors (needs pvpython: Debian paraview + python3-paraview)
add_test(NAME "XDMF: ParaView's readers open impact, tip-study and hammer snapshots as stored"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viz/xdmf_paraview.sh $<TARGET_FILE:molesim>)
set_tests_properties("XDMF: ParaView's readers open impact, tip-study and hammer snapshots as stored" PROPERTIES
                     LABELS viz SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# The bed cache (runs/bed.cpp, io/bed_cache.cpp): a built and a cached bed give identical results; the key
# covers the relaxation's thread count.  Runs in its own private cache folder.
add_test(NAME bed_cache_built_equals_cached COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cache_compare.sh
         $<TARGET_FILE:molesim> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/bed_cache)
set_tests_properties(bed_cache_built_equals_cached PROPERTIES LABELS scenario TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# Behaviour unchanged by moves and refactors: short shipped runs hashed dataset by dataset against
# the checksums recorded before (tests/app/checksums/run.sh; skipped on another toolchain).  Re-record
# only for a change that is meant to change results:  tests/app/checksums/run.sh ... record
set(MOLESIM_TOOLCHAIN "${CMAKE_CXX_COMPILER_ID}-${CMAKE_CXX_COMPILER_VERSION}-${CMAKE_BUILD_TYPE}-native=${MOLESIM_NATIVE}-sanitize=${MOLESIM_SANITIZE}")
add_test(NAME checksums_of_short_runs_unchanged COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checksums/run.sh
         $<TARGET_FILE:molesim> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checksums "${MOLESIM_TOOLCHAIN}" check)
set_tests_properties(checksums_of_short_runs_unchanged PROPERTIES LABELS scenario TIMEOUT 600 SKIP_RETURN_CODE 77
                     ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# Side by side with LAMMPS until rest (bench/compare_lammps --short, docs/lammps.md): a 2,000-disc bed
# settled by LAMMPS, a 12.2 mm ball at 3.6 m/s for 0.2 s, molesim (material.friction_cap = absolute)
# against LAMMPS gran/hooke within a tolerance from LAMMPS's own dt/3 and 2-rank spread.  25-80 s;
# skipped (exit 77) when lmp is not installed; the settled bed is kept in the build tree and reused.
add_test(NAME lammps_agreement_until_rest_short
         COMMAND ${PROJECT_SOURCE_DIR}/bench/compare_lammps --short --skip-without-lmp
                 --molesim $<TARGET_FILE:molesim> --out ${CMAKE_CURRENT_BINARY_DIR}/compare_lammps_short)
set_tests_properties(lammps_agreement_until_rest_short PROPERTIES LABELS lammps TIMEOUT 300 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
# The same for the static-friction law: molesim material.tangential = spring (spring_frame = projected,
# friction_cap = absolute) against LAMMPS gran/hooke/history + fix wall/gran hooke/history on a bed
# LAMMPS settled under that law; the first 127 ms agree to round-off (4.5e-5 mm, while LAMMPS's 1 and 2
# ranks agree within 1 um).  Its own out directory: the settled bed differs from the hooke one.
add_test(NAME lammps_spring_agreement_until_rest_short
         COMMAND ${PROJECT_SOURCE_DIR}/bench/compare_lammps --short --law spring --skip-without-lmp
                 --molesim $<TARGET_FILE:molesim> --out ${CMAKE_CURRENT_BINARY_DIR}/compare_lammps_spring_short)
set_tests_properties(lammps_spring_agreement_until_rest_short PROPERTIES LABELS lammps TIMEOUT 300 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The LAMMPS bed engine against the native one (tests/app/engine_compare.py, docs/lammps.md "The LAMMPS
# engine"): one bed, a disc at 3.6 m/s for 0.3 s under two laws; identical to 1e-8 m over 20 ms, and the
# whole trajectory within 2x LAMMPS's own dt/3 sensitivity; a 3-stroke hammer to rest the same way; plus the
# engine's refusals.  ~150 s alone;
# skipped (exit 77) when molesim was built without liblammps.
add_test(NAME lammps_engine_equals_native_engine
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine_compare.py $<TARGET_FILE:molesim>
                 ${CMAKE_CURRENT_BINARY_DIR}/engine_compare)
set_tests_properties(lammps_engine_equals_native_engine PROPERTIES LABELS "lammps;engine" TIMEOUT 900 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
# LAMMPS's own pair granular on the engine (tests/app/engine_pair_granular.py, docs/lammps.md "LAMMPS's own
# contact models"): the same law as gran/hooke and the native engine to 1e-8 m over 20 ms (viscous and
# spring), rolling sds making the bed stronger beyond the dt/3 sensitivity, the tether drag on a free
# body equal to the native engine's, and the refusals.  ~10 s; skipped (exit 77) without LAMMPS.
add_test(NAME lammps_pair_granular_same_law_and_rolling
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine_pair_granular.py $<TARGET_FILE:molesim>
                 ${CMAKE_CURRENT_BINARY_DIR}/engine_pair_granular)
set_tests_properties(lammps_pair_granular_same_law_and_rolling PROPERTIES LABELS "lammps;engine" TIMEOUT 300 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
# The 3D engine's body contact against LAMMPS's own (tests/app/engine3d_compare.py): a ball dropped on a
# 1,200-sphere bed, molesim's body of revolution vs the same ball as a LAMMPS atom in plain lmp; the
# ball's height agrees to 1e-9 m over 10 ms and 1e-6 m over 40 ms (measured 2e-16 m).  ~15 s; skipped
# (exit 77) without the LAMMPS engine or lmp.
add_test(NAME lammps_3d_body_contact_equals_lammps_pair
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine3d_compare.py $<TARGET_FILE:molesim>
                 ${CMAKE_CURRENT_BINARY_DIR}/engine3d_compare)
set_tests_properties(lammps_3d_body_contact_equals_lammps_pair PROPERTIES LABELS "lammps;engine" TIMEOUT 600 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
# One LAMMPS bed over two MPI ranks (tests/app/engine_mpi_compare.py, docs/parallel.md "One bed over many
# ranks"): `mpirun -np 2` against one rank on the same bed, a 2D and a 3D impact and a 1-stroke hammer;
# identical to 1e-8 m early, the whole runs within 2x LAMMPS's dt/3 sensitivity; a 3D bed built on both
# ranks together; a bed too narrow for 3 ranks refused (exit 2).  ~45 s; skipped (exit 77) without the
# LAMMPS engine or mpirun.
add_test(NAME lammps_engine_two_ranks_equal_one
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine_mpi_compare.py $<TARGET_FILE:molesim>
                 ${CMAKE_CURRENT_BINARY_DIR}/engine_mpi_compare)
set_tests_properties(lammps_engine_two_ranks_equal_one PROPERTIES LABELS "lammps;engine;mpi" TIMEOUT 600 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
# Polydisperse 3D beds (tests/app/engine3d_sizes.py, bed.size_distribution): a 1,200-sphere bed built by
# LAMMPS per distribution, its radii read back from the data file: in range, the bidisperse count exact,
# the uniform and the truncated log-normal within the 1 % Kolmogorov-Smirnov distance.  ~5 s; skipped
# (exit 77) without the LAMMPS engine.
add_test(NAME lammps_3d_size_distributions
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine3d_sizes.py $<TARGET_FILE:molesim>
                 ${CMAKE_CURRENT_BINARY_DIR}/engine3d_sizes)
set_tests_properties(lammps_3d_size_distributions PROPERTIES LABELS "lammps;engine" TIMEOUT 300 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
# Checkpoints and `molesim resume` on the LAMMPS engine (tests/app/engine_resume.py, docs/checkpoints.md
# "The LAMMPS engine"): a 3-stroke hammer SIGKILLed after its checkpoint at stroke 2 and resumed gives
# byte-identical results.h5, in 2D, in 3D with the bed built in the killed process, and under mpirun -np 2
# (a resume on another rank count refused).  ~30 s; skipped (exit 77) without the LAMMPS engine.
add_test(NAME lammps_engine_resume_byte_identical
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/engine_resume.py $<TARGET_FILE:molesim>
                 ${CMAKE_CURRENT_BINARY_DIR}/engine_resume)
set_tests_properties(lammps_engine_resume_byte_identical PROPERTIES LABELS "lammps;engine;resume;mpi" TIMEOUT 600 SKIP_RETURN_CODE 77
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
