# Every system dependency in one place, with one message naming what to install.
set(_dualasm_missing "")
macro(_dualasm_require pkg apt)
  find_package(${pkg} QUIET ${ARGN})
  if(NOT ${pkg}_FOUND)
    list(APPEND _dualasm_missing ${apt})
  endif()
endmacro()

_dualasm_require(Eigen3 libeigen3-dev NO_MODULE)
_dualasm_require(orocos_kdl liborocos-kdl-dev)
_dualasm_require(urdfdom liburdfdom-dev)
# TinyXML (urdfdom's own XML parser): the URDF loader checks <collision> elements in the XML.
find_path(TINYXML_INCLUDE_DIR tinyxml.h)
find_library(TINYXML_LIBRARY tinyxml)
if(NOT TINYXML_INCLUDE_DIR OR NOT TINYXML_LIBRARY)
  list(APPEND _dualasm_missing libtinyxml-dev)
endif()
# JSON for Modern C++ (header only, used privately): the hand.json reader.
_dualasm_require(nlohmann_json nlohmann-json3-dev 3.2)
_dualasm_require(fcl libfcl-dev)
_dualasm_require(ompl "libompl-dev;libboost-serialization-dev;libboost-filesystem-dev;libboost-system-dev")
_dualasm_require(assimp libassimp-dev)
_dualasm_require(Threads libc6-dev)
if(DUALASM_BUILD_TESTS)
  _dualasm_require(GTest libgtest-dev)
endif()

if(_dualasm_missing)
  list(REMOVE_DUPLICATES _dualasm_missing)
  list(JOIN _dualasm_missing " " _dualasm_missing_str)
  message(FATAL_ERROR
    "dualasm: missing system packages. Install them with:\n"
    "  sudo apt-get install ${_dualasm_missing_str}\n"
    "(or run scripts/setup.sh, which does this for you)")
endif()
