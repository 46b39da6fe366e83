cmake_minimum_required(VERSION 3.20)
# ITK's CMake configuration needs the C language enabled as well.
project(heartmesh VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(HEARTMESH_BUILD_TESTS "Build the test suite" ON)
option(HEARTMESH_BUILD_BENCH "Build the benchmarks (needs VTK for the comparison)" OFF)
option(HEARTMESH_BUILD_PYTHON "Build the Python module (import heartmesh; pybind11, Debian's python3)" ON)
option(HEARTMESH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/sanitize.sh)" OFF)
if(HEARTMESH_SANITIZE)
  # Every finding aborts, except pointer-overflow, which scripts/ubsan.supp silences in ITK's own
  # neighborhood iterator (ITK 5.2 offsets a null pointer there; not our code).
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                      -fsanitize-recover=pointer-overflow)
  add_link_options(-fsanitize=address,undefined)
endif()
option(HEARTMESH_TSAN "Build with ThreadSanitizer, parallel loops on std::thread (scripts/sanitize.sh thread)" OFF)
if(HEARTMESH_TSAN)
  add_compile_options(-fsanitize=thread)
  add_compile_definitions(HEARTMESH_TSAN)
  add_link_options(-fsanitize=thread)
endif()

find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta ITKIOGDCM ITKSmoothing ITKImageGrid
  ITKAnisotropicSmoothing ITKImageIntensity ITKDistanceMap)
include(${ITK_USE_FILE})
find_package(TBB REQUIRED)
find_package(CGAL REQUIRED)
include(CGAL_TBB_support)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
include(CGAL_Eigen3_support)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
# libdeflate (Debian's libdeflate-dev): the .vtu and .vtp arrays' zlib blocks (io/vtk_xml.h).
find_path(DEFLATE_INCLUDE_DIR libdeflate.h REQUIRED)
find_library(DEFLATE_LIBRARY deflate REQUIRED)

# The report's 3-D view (src/render/view.h): web/src/view.js with three.js (web/package.json,
# versions pinned in web/package-lock.json; scripts/install-deps.sh runs npm ci), bundled by
# esbuild into one script and embedded in the library as a string, so report.html opens offline.
find_program(HEARTMESH_ESBUILD esbuild PATHS ${CMAKE_SOURCE_DIR}/web/node_modules/.bin NO_DEFAULT_PATH)
if(NOT HEARTMESH_ESBUILD)
  message(FATAL_ERROR "web/node_modules/.bin/esbuild is missing: run scripts/install-deps.sh (npm ci in web/)")
endif()
add_executable(heartmesh_embed tools/embed.cpp)
set(HEARTMESH_VIEW_JS ${CMAKE_BINARY_DIR}/web/view.js)
add_custom_command(OUTPUT ${HEARTMESH_VIEW_JS}
  COMMAND ${HEARTMESH_ESBUILD} ${CMAKE_SOURCE_DIR}/web/src/view.js --bundle --minify --format=iife
          --log-level=warning --outfile=${HEARTMESH_VIEW_JS}
  DEPENDS ${CMAKE_SOURCE_DIR}/web/src/view.js ${CMAKE_SOURCE_DIR}/web/package-lock.json
  COMMENT "Bundling the report's 3-D view (esbuild)")
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/web/view_bundle.cpp
  COMMAND heartmesh_embed kViewBundle ${HEARTMESH_VIEW_JS} ${CMAKE_BINARY_DIR}/web/view_bundle.cpp
  DEPENDS heartmesh_embed ${HEARTMESH_VIEW_JS})

add_library(heartmesh STATIC
  ${CMAKE_BINARY_DIR}/web/view_bundle.cpp
  src/core/geometry.cpp
  src/core/parallel.cpp
  src/core/atomic_file.cpp
  src/io/volume_io.cpp
  src/io/slice_stack.cpp
  src/io/dicom_io.cpp
  src/io/rawiv.cpp
  src/io/completeness.cpp
  src/io/mesh_io.cpp
  src/io/vtk_xml.cpp
  src/io/mesh_complete.cpp
  src/io/surface_io.cpp
  src/phantom/phantom.cpp
  src/phantom/from_labels.cpp
  src/phantom/noise.cpp
  src/preprocess/preprocess.cpp
  src/surface/marching_cubes.cpp
  src/surface/isovalue.cpp
  src/surface/surface_ops.cpp
  src/surface/surface_params.cpp
  src/surface/smooth_surface.cpp
  src/surface/smooth_surface_params.cpp
  src/surface/level_set.cpp
  src/flow/flow.cpp
  src/curate/curate.cpp
  src/curate/curate_params.cpp
  src/segment/atom_graph.cpp
  src/segment/segment.cpp
  src/segment/assignments.cpp
  src/segment/enhanced_sides.cpp
  src/segment/vessels.cpp
  src/segment/vein_stubs.cpp
  src/segment/wall_probe.cpp
  src/segment/enhancement.cpp
  src/segment/segmentation_input.cpp
  src/offset/offset.cpp
  src/offset/offset_params.cpp
  src/stuff/stuff.cpp
  src/stuff/stuff_params.cpp
  src/stuff/graded_lattice.cpp
  src/mesh/valves.cpp
  src/mesh/caps.cpp
  src/mesh/mesh_labels.cpp
  src/mesh/laplace.cpp
  src/mesh/fibres.cpp
  src/mesh/mesh_elements.cpp
  src/pipeline/recipe.cpp
  src/pipeline/run_stages.cpp
  src/pipeline/stages.cpp
  src/pipeline/stages/surface.cpp
  src/pipeline/stages/flow.cpp
  src/pipeline/stages/curate.cpp
  src/pipeline/stages/segment.cpp
  src/pipeline/stages/blood_pool.cpp
  src/pipeline/stages/labels.cpp
  src/pipeline/stages/offset.cpp
  src/pipeline/stages/mesh.cpp
  src/pipeline/stages/fibres.cpp
  src/pipeline/stages/surfaces.cpp
  src/pipeline/stages/report.cpp
  src/render/raster.cpp
  src/render/report.cpp
  src/render/view.cpp
  src/evaluate/evaluate.cpp
  src/check/plausibility.cpp
)
target_include_directories(heartmesh PUBLIC include PRIVATE src)
# GDCM (under ITK's DICOM reader), for silencing its messages: Debian's libgdcm-dev.
find_path(GDCM_INCLUDE_DIR gdcmTrace.h PATH_SUFFIXES gdcm-3.0 REQUIRED)
find_library(GDCM_COMMON_LIBRARY gdcmCommon REQUIRED)
target_include_directories(heartmesh SYSTEM PRIVATE ${GDCM_INCLUDE_DIR})
target_compile_options(heartmesh PRIVATE -Wall -Wextra)
# Precompiled: the headers nearly every translation unit parses (nlohmann's JSON, the standard
# library's containers), about a fifth of a unit's compile time. A unit still includes what it
# uses: scripts/lint.sh runs clang-tidy without the precompiled header, so a missing include fails.
set(HEARTMESH_PRECOMPILED <nlohmann/json.hpp> <algorithm> <array> <cmath> <cstdint> <filesystem> <functional>
    <map> <optional> <string> <vector>)
target_precompile_headers(heartmesh PRIVATE ${HEARTMESH_PRECOMPILED})
# The embedded page (a byte array) and the OpenMP unit (other predefined macros) compile without.
set_source_files_properties(${CMAKE_BINARY_DIR}/web/view_bundle.cpp src/mesh/laplace.cpp
                            PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
# Eigen's sparse products in the Laplace solves run on OpenMP threads (row by row, so the sums
# are the same for any thread count); nothing else of ours uses OpenMP.
# Not under ThreadSanitizer: libgomp is not instrumented, so it cannot see OpenMP's barriers
# (Eigen then runs the products on one thread).
if(NOT HEARTMESH_TSAN)
  set_source_files_properties(src/mesh/laplace.cpp PROPERTIES COMPILE_OPTIONS -fopenmp)
endif()
target_link_libraries(heartmesh
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE ${ITK_LIBRARIES} ${GDCM_COMMON_LIBRARY} Eigen3::Eigen ${OpenMP_CXX_LIBRARIES} CGAL::CGAL CGAL::TBB_support TBB::tbb PNG::PNG ZLIB::ZLIB ${DEFLATE_LIBRARY})

# The CLI's operator new replacement (huge pages) stays out of sanitizer builds: ASan replaces it.
if(HEARTMESH_SANITIZE OR HEARTMESH_TSAN)
  add_executable(heartmesh_cli apps/heartmesh/main.cpp)
else()
  add_executable(heartmesh_cli apps/heartmesh/main.cpp apps/heartmesh/huge_pages.cpp)
endif()
set_target_properties(heartmesh_cli PROPERTIES OUTPUT_NAME heartmesh)
target_link_libraries(heartmesh_cli PRIVATE heartmesh CLI11::CLI11 TBB::tbb)

# The Python module: heartmesh._core (python/heartmesh_core.cpp) beside the package's Python
# part in build/python/heartmesh/; scripts/build.sh puts build/python on Debian's python3 path.
# Not in sanitizer builds (the interpreter is not instrumented).
if(HEARTMESH_BUILD_PYTHON AND NOT HEARTMESH_SANITIZE AND NOT HEARTMESH_TSAN)
  if(NOT PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(PYTHON_EXECUTABLE /usr/bin/python3)  # Debian's, whose numpy the module is built for
  endif()
  find_package(pybind11 CONFIG REQUIRED)
  set_target_properties(heartmesh PROPERTIES POSITION_INDEPENDENT_CODE ON)
  pybind11_add_module(heartmesh_python python/heartmesh_core.cpp)
  set_target_properties(heartmesh_python PROPERTIES OUTPUT_NAME _core
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/heartmesh)
  target_link_libraries(heartmesh_python PRIVATE heartmesh)
  target_include_directories(heartmesh_python PRIVATE ${CMAKE_SOURCE_DIR}/include)
  configure_file(python/heartmesh/__init__.py ${CMAKE_BINARY_DIR}/python/heartmesh/__init__.py COPYONLY)
endif()

if(HEARTMESH_BUILD_TESTS)
  # Scan variants with exact truth (tools/variants.h), for the tests and bench/variants.sh.
  add_library(heartmesh_variants STATIC tools/variants.cpp)
  target_link_libraries(heartmesh_variants PUBLIC heartmesh)
  target_include_directories(heartmesh_variants PUBLIC tools PRIVATE src)
  add_executable(heartmesh_variant tools/make_variant.cpp)
  set_target_properties(heartmesh_variant PROPERTIES OUTPUT_NAME heartmesh-variant)
  target_link_libraries(heartmesh_variant PRIVATE heartmesh_variants CLI11::CLI11)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HEARTMESH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
