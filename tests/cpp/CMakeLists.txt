include(GoogleTest)
# CTest labels: core (pure code, milliseconds), liggghts (in-process LIGGGHTS instances,
# seconds), slow (test_process: separate LIGGGHTS processes and MPI runs, the bulk of the
# time), golden (tests/golden). `ctest -LE slow` leaves the slow ones out.

# Pure core: spring law, parsers.
add_executable(test_core test_core.cpp)
target_link_libraries(test_core PRIVATE intruder_core GTest::gtest_main)
gtest_discover_tests(test_core PROPERTIES LABELS core)

# Pure core: the strong-force-chain walk of Section 3.
add_executable(test_force_chain_walk test_force_chain_walk.cpp)
target_link_libraries(test_force_chain_walk PRIVATE intruder_core GTest::gtest_main)
gtest_discover_tests(test_force_chain_walk PROPERTIES LABELS core)

# Pure core: exact sphere-box volumes, Froude number, free surface (compute intruder/window).
add_executable(test_window_geometry test_window_geometry.cpp)
target_link_libraries(test_window_geometry PRIVATE intruder_core GTest::gtest_main)
gtest_discover_tests(test_window_geometry PROPERTIES LABELS core)

# In-process LIGGGHTS instances (one MPI rank).
add_library(liggghts_session STATIC liggghts_session.cpp)
target_link_libraries(liggghts_session PUBLIC intruder_styles)
add_executable(test_fix_virtual_spring test_fix_virtual_spring.cpp mpi_main.cpp)
target_link_libraries(test_fix_virtual_spring PRIVATE liggghts_session GTest::gtest)
gtest_discover_tests(test_fix_virtual_spring DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 300 LABELS liggghts)

# Separate processes: error paths, MPI rank counts, the driver against stock liggghts.
find_program(STOCK_LIGGGHTS liggghts REQUIRED)
add_executable(test_process test_process.cpp process.cpp mpi_main.cpp)
target_link_libraries(test_process PRIVATE liggghts_session GTest::gtest)
target_compile_definitions(test_process PRIVATE
  INTRUDER_DRIVER="$<TARGET_FILE:liggghts-intruder>"
  INTRUDER_STOCK_LIGGGHTS="${STOCK_LIGGGHTS}"
  INTRUDER_MPIEXEC="${MPIEXEC_EXECUTABLE}"
  INTRUDER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_process liggghts-intruder)
# two mpiruns started at the same instant can fail in OpenMPI 4.1's ORTE ("Data unpack would
# read past end of buffer", show_help.c): the tests that launch mpirun share one lock
gtest_discover_tests(test_process PROPERTIES TIMEOUT 300 LABELS slow RESOURCE_LOCK mpirun)

add_executable(test_compute_intruder_work test_compute_intruder_work.cpp mpi_main.cpp)
target_link_libraries(test_compute_intruder_work PRIVATE liggghts_session GTest::gtest)
gtest_discover_tests(test_compute_intruder_work DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS liggghts)

add_executable(test_compute_force_chains test_compute_force_chains.cpp process.cpp mpi_main.cpp)
target_link_libraries(test_compute_force_chains PRIVATE liggghts_session GTest::gtest)
target_compile_definitions(test_compute_force_chains PRIVATE
  INTRUDER_DRIVER="$<TARGET_FILE:liggghts-intruder>"
  INTRUDER_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(test_compute_force_chains liggghts-intruder)
gtest_discover_tests(test_compute_force_chains DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 300 LABELS liggghts RESOURCE_LOCK mpirun)

add_executable(test_compute_intruder_window test_compute_intruder_window.cpp mpi_main.cpp)
target_link_libraries(test_compute_intruder_window PRIVATE liggghts_session GTest::gtest)
gtest_discover_tests(test_compute_intruder_window DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS liggghts)
