find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.12 CONFIG REQUIRED)

file(GLOB DUALASM_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core MODULE NO_EXTRAS ${DUALASM_BINDING_SOURCES})
target_link_libraries(_core PRIVATE dualasm::core dualasm::render)
target_compile_definitions(_core PRIVATE VERSION_INFO="${PROJECT_VERSION}")
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/lib")
install(TARGETS _core LIBRARY DESTINATION .)
