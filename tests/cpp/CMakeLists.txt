find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tests/cpp/<area>/test_<concept>.cpp.
file(GLOB_RECURSE DUALASM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp)
foreach(src ${DUALASM_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dualasm::core GTest::gtest_main)
  dualasm_sanitize(${name})
  if(src MATCHES "/render/")
    target_link_libraries(${name} PRIVATE dualasm::render)
  endif()
  target_compile_definitions(${name} PRIVATE
    DUALASM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DUALASM_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endforeach()

# Builds a small program against the *installed* package (find_package(dualasm)).
find_package(Python 3.9 COMPONENTS Interpreter)
add_test(NAME consumer_build_and_run
  COMMAND ${CMAKE_COMMAND} -DPYTHON=${Python_EXECUTABLE}
    -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DBIN=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -DPROGRAM=consumer -DARGS=${PROJECT_SOURCE_DIR}/urdf/nextage_open_2f85.urdf
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
# The cell-controller example (examples/cpp): IK for key poses, a 12-D plan and its controller
# export, in C++ only.
add_test(NAME example_cell_controller
  COMMAND ${CMAKE_COMMAND} -DPYTHON=${Python_EXECUTABLE}
    -DSRC=${PROJECT_SOURCE_DIR}/examples/cpp -DBIN=${CMAKE_CURRENT_BINARY_DIR}/example
    -DPROGRAM=cell_controller -DARGS=
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
# dualasm::core must not pull in the renderer (a cell controller links the planner only).
add_test(NAME core_does_not_link_render COMMAND ${CMAKE_OBJDUMP} -p $<TARGET_FILE:dualasm_core>)
set_tests_properties(core_does_not_link_render PROPERTIES
  FAIL_REGULAR_EXPRESSION "NEEDED +libdualasm_render" PASS_REGULAR_EXPRESSION "NEEDED")
# C++ benchmarks (bench/cpp/): built with the tests, and ctest runs each with --quick so that
# none can break unnoticed. Run the full one: build/py/tests/cpp/bench_bvh_vs_fcl
add_executable(bench_bvh_vs_fcl ${PROJECT_SOURCE_DIR}/bench/cpp/bvh_vs_fcl.cpp)
target_link_libraries(bench_bvh_vs_fcl PRIVATE dualasm::core)
dualasm_sanitize(bench_bvh_vs_fcl)
add_test(NAME bench_bvh_vs_fcl_quick COMMAND bench_bvh_vs_fcl --quick)
# Path simplification, ours vs OMPL's PathSimplifier: build/py/tests/cpp/bench_simplify_vs_ompl
add_executable(bench_simplify_vs_ompl ${PROJECT_SOURCE_DIR}/bench/cpp/simplify_vs_ompl.cpp)
target_link_libraries(bench_simplify_vs_ompl PRIVATE dualasm::core)
target_compile_definitions(bench_simplify_vs_ompl PRIVATE DUALASM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dualasm_sanitize(bench_simplify_vs_ompl)
add_test(NAME bench_simplify_vs_ompl_quick COMMAND bench_simplify_vs_ompl --quick)
