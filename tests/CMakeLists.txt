find_package(GTest REQUIRED)
include(GoogleTest)

set(HEARTMESH_TEST_SOURCES
  volume_io_test.cpp
  phantom_test.cpp
  surface_test.cpp
  cli_test.cpp
  flow_test.cpp
  curate_test.cpp
  valves_test.cpp
  curate_real_test.cpp
  segment_real_test.cpp
  preprocess_test.cpp
  stuff_test.cpp
  mesh_io_test.cpp
  segment_test.cpp
  offset_test.cpp
  pipeline_test.cpp
  evaluate_test.cpp
  core_test.cpp
  report_test.cpp
  plausibility_test.cpp
  variants_test.cpp
  enhancement_test.cpp
  fibres_test.cpp
  segmentation_input_test.cpp
  smooth_surface_test.cpp
  mesh_elements_test.cpp
)
# Sanitizer builds (scripts/sanitize.sh) compile the files of the suites they run: under ASan the
# analytic shapes and graphs, the readers and writers and the CLI; under TSan every thread-count
# test and the whole in-process run.
if(HEARTMESH_SANITIZE)
  set(HEARTMESH_TEST_SOURCES
    volume_io_test.cpp phantom_test.cpp surface_test.cpp cli_test.cpp flow_test.cpp curate_test.cpp
    valves_test.cpp stuff_test.cpp mesh_io_test.cpp segment_test.cpp pipeline_test.cpp plausibility_test.cpp
    enhancement_test.cpp fibres_test.cpp segmentation_input_test.cpp smooth_surface_test.cpp)
elseif(HEARTMESH_TSAN)
  set(HEARTMESH_TEST_SOURCES
    phantom_test.cpp surface_test.cpp flow_test.cpp stuff_test.cpp pipeline_test.cpp enhancement_test.cpp
    segmentation_input_test.cpp)
endif()
add_executable(heartmesh_tests ${HEARTMESH_TEST_SOURCES})
target_link_libraries(heartmesh_tests PRIVATE heartmesh heartmesh_variants GTest::gtest GTest::gtest_main CGAL::CGAL CGAL::Eigen3_support)
target_precompile_headers(heartmesh_tests PRIVATE <gtest/gtest.h> ${HEARTMESH_PRECOMPILED})
target_include_directories(heartmesh_tests PRIVATE ${CMAKE_SOURCE_DIR}/src)  # internal headers of units tested directly (segment/atom_graph.h)
target_compile_definitions(heartmesh_tests PRIVATE
  HEARTMESH_CLI="$<TARGET_FILE:heartmesh_cli>"
  HEARTMESH_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data"
  HEARTMESH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(NOT HEARTMESH_TSAN)  # the TSan suite runs no CLI
  add_dependencies(heartmesh_tests heartmesh_cli)
endif()
gtest_discover_tests(heartmesh_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

# The end-to-end tests read one CLI run that the fixture EndToEndSetup makes before them.
add_executable(heartmesh_e2e_tests e2e_test.cpp)
target_link_libraries(heartmesh_e2e_tests PRIVATE heartmesh GTest::gtest GTest::gtest_main)
target_compile_definitions(heartmesh_e2e_tests PRIVATE
  HEARTMESH_CLI="$<TARGET_FILE:heartmesh_cli>"
  HEARTMESH_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data"
  HEARTMESH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  HEARTMESH_E2E_DIR="${CMAKE_BINARY_DIR}/e2e-run")
add_dependencies(heartmesh_e2e_tests heartmesh_cli)
add_test(NAME EndToEndSetup COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e_setup.sh $<TARGET_FILE:heartmesh_cli>
         ${CMAKE_BINARY_DIR}/e2e-run)
set_tests_properties(EndToEndSetup PROPERTIES FIXTURES_SETUP e2e_run TIMEOUT 900)
gtest_discover_tests(heartmesh_e2e_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 FIXTURES_REQUIRED e2e_run)

# The report's 3-D view in a real browser (Debian's chromium, headless, software WebGL; driven by
# playwright-core from web/node_modules): on the end-to-end fixture's run (tests/web/view_test.mjs).
find_program(HEARTMESH_NODE node)
if(HEARTMESH_NODE)
  add_test(NAME ReportView.InARealBrowser
           COMMAND ${HEARTMESH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/view_test.mjs $<TARGET_FILE:heartmesh_cli>
                   ${CMAKE_BINARY_DIR}/view-test ${CMAKE_BINARY_DIR}/e2e-run/ct.nii.gz ${CMAKE_BINARY_DIR}/e2e-run/out)
  set_tests_properties(ReportView.InARealBrowser PROPERTIES FIXTURES_REQUIRED e2e_run TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()

# The cohort workflow with Debian's Snakemake (workflow/Snakefile): three scans, a rerun, an
# interruption, the Slurm profile's dry run (tests/workflow/cohort_test.py).
add_test(NAME Cohort.SnakemakeWorkflow
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/workflow/cohort_test.py $<TARGET_FILE:heartmesh_cli>)
set_tests_properties(Cohort.SnakemakeWorkflow PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
