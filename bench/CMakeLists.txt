find_package(benchmark REQUIRED)
find_package(VTK 9 REQUIRED COMPONENTS CommonCore CommonDataModel FiltersCore)

add_executable(bench_extract bench_extract.cpp)
target_link_libraries(bench_extract PRIVATE heartmesh benchmark::benchmark ${VTK_LIBRARIES})
vtk_module_autoinit(TARGETS bench_extract MODULES ${VTK_LIBRARIES})

add_executable(bench_flow bench_flow.cpp ${CMAKE_SOURCE_DIR}/apps/heartmesh/huge_pages.cpp)
target_link_libraries(bench_flow PRIVATE heartmesh)

add_executable(bench_offset bench_offset.cpp ${CMAKE_SOURCE_DIR}/apps/heartmesh/huge_pages.cpp)
target_link_libraries(bench_offset PRIVATE heartmesh)

add_executable(bench_mesh bench_mesh.cpp ${CMAKE_SOURCE_DIR}/apps/heartmesh/huge_pages.cpp)
target_link_libraries(bench_mesh PRIVATE heartmesh CGAL::CGAL)

add_executable(inspect_atoms inspect_atoms.cpp)
target_link_libraries(inspect_atoms PRIVATE heartmesh CLI11::CLI11)

add_executable(inspect_hu inspect_hu.cpp)
target_link_libraries(inspect_hu PRIVATE heartmesh)
add_executable(bench_geodesic bench_geodesic.cpp)
target_link_libraries(bench_geodesic PRIVATE heartmesh CGAL::CGAL CGAL::Eigen3_support)
add_executable(inspect_confusion inspect_confusion.cpp)
target_link_libraries(inspect_confusion PRIVATE heartmesh CLI11::CLI11)
add_executable(bench_fibres bench_fibres.cpp)
target_link_libraries(bench_fibres PRIVATE heartmesh)
# The 3-D view's surface reduction against CGAL's edge collapse (reads src/render/view.h).
add_executable(bench_view bench_view.cpp)
target_link_libraries(bench_view PRIVATE heartmesh CGAL::CGAL)
target_include_directories(bench_view PRIVATE ${CMAKE_SOURCE_DIR}/src)
# The meshes' compression (src/io/vtk_xml.h) against zlib at the same levels.
add_executable(bench_compress bench_compress.cpp)
target_link_libraries(bench_compress PRIVATE heartmesh ZLIB::ZLIB ${DEFLATE_LIBRARY})
target_include_directories(bench_compress PRIVATE ${CMAKE_SOURCE_DIR}/src)
# The smoothed, decimated surfaces (src/surface/smooth_surface.cpp) of a run, one by one.
add_executable(bench_surfaces bench_surfaces.cpp)
target_link_libraries(bench_surfaces PRIVATE heartmesh)
# The wall's 10-node tetrahedra and hexahedra (src/mesh/mesh_elements.cpp) against its stuffing.
add_executable(bench_elements bench_elements.cpp)
target_link_libraries(bench_elements PRIVATE heartmesh)
