cmake_minimum_required(VERSION 3.20...3.31)
project(dualasm VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# LTO makes the pybind11 module link take ~17 s for no measurable gain here.
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# scikit-build-core defines SKBUILD (=2); option(... ${SKBUILD}) would read "2" as OFF.
if(DEFINED SKBUILD)
  set(_dualasm_default_python ON)
else()
  set(_dualasm_default_python OFF)
endif()
option(DUALASM_BUILD_PYTHON "Build the pybind11 extension dualasm._core" ${_dualasm_default_python})
option(DUALASM_BUILD_TESTS "Build the GoogleTest suite (ctest)" OFF)
# Sanitizers for dualasm_core, dualasm_render and the GoogleTest suite, e.g. "address,undefined"
# (scripts/sanitize.sh). Halts on the first error; -O1 keeps the suite fast enough to run in CI.
set(DUALASM_SANITIZE "" CACHE STRING "Sanitizers to build with (-fsanitize=...), e.g. address,undefined")
if(DUALASM_SANITIZE AND DUALASM_BUILD_PYTHON)
  # The extension would need libasan preloaded into python; nobody should ship such a wheel.
  message(FATAL_ERROR "DUALASM_SANITIZE is for plain C++ builds: add -DDUALASM_BUILD_PYTHON=OFF")
endif()
function(dualasm_sanitize target)
  if(DUALASM_SANITIZE)
    set(_flags -fsanitize=${DUALASM_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
    # After the build type's -O3 on the command line, so -O1 wins.
    target_compile_options(${target} PRIVATE ${_flags} -O1 -g)
    target_link_options(${target} PRIVATE ${_flags})
    # Under ASan Eigen switches to its own aligned malloc, whose free reads a header before
    # the block. Debian's KDL and OMPL (not instrumented) call out-of-line Eigen functions
    # such as MatrixXd::resize that bind to our exported copies: our free would then meet
    # their plain-malloc blocks. Keep the plain malloc (16-byte aligned on x86-64) here too.
    target_compile_definitions(${target} PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endfunction()

include(cmake/Dependencies.cmake)

file(GLOB_RECURSE DUALASM_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/*.cpp)
list(FILTER DUALASM_SOURCES EXCLUDE REGEX "/cpp/src/render/")
add_library(dualasm_core SHARED ${DUALASM_SOURCES})
add_library(dualasm::core ALIAS dualasm_core)
set_target_properties(dualasm_core PROPERTIES EXPORT_NAME core OUTPUT_NAME dualasm_core)
target_include_directories(dualasm_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(dualasm_core SYSTEM PUBLIC
  ${orocos_kdl_INCLUDE_DIRS} ${OMPL_INCLUDE_DIR})
target_include_directories(dualasm_core SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS} ${TINYXML_INCLUDE_DIR})
target_link_libraries(dualasm_core
  PUBLIC Eigen3::Eigen ${orocos_kdl_LIBRARIES} fcl ${OMPL_LIBRARIES} Threads::Threads
  PRIVATE ${urdfdom_LIBRARIES} ${TINYXML_LIBRARY} assimp::assimp nlohmann_json::nlohmann_json)
target_compile_options(dualasm_core PRIVATE -Wall -Wextra)
dualasm_sanitize(dualasm_core)
target_compile_definitions(dualasm_core PUBLIC DUALASM_VERSION="${PROJECT_VERSION}")

if(DEFINED SKBUILD)
  # Inside the wheel the install prefix is site-packages/dualasm: find our own .so there.
  set_target_properties(dualasm_core PROPERTIES INSTALL_RPATH "$ORIGIN")
endif()

# The picture rasterizer is a library of its own: a controller that links the planner
# (dualasm::core) links no renderer.
file(GLOB DUALASM_RENDER_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/src/render/*.cpp)
add_library(dualasm_render SHARED ${DUALASM_RENDER_SOURCES})
add_library(dualasm::render ALIAS dualasm_render)
set_target_properties(dualasm_render PROPERTIES EXPORT_NAME render OUTPUT_NAME dualasm_render)
target_link_libraries(dualasm_render PUBLIC dualasm_core)
target_compile_options(dualasm_render PRIVATE -Wall -Wextra)
dualasm_sanitize(dualasm_render)
if(DEFINED SKBUILD)
  set_target_properties(dualasm_render PROPERTIES INSTALL_RPATH "$ORIGIN")
endif()

if(DUALASM_BUILD_PYTHON)
  add_subdirectory(cpp/bindings)
endif()

if(DUALASM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

include(cmake/Install.cmake)
