find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB LEGOFN_BIND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${LEGOFN_BIND_SOURCES})
target_link_libraries(_core PRIVATE legofn::core legofn::sim)
target_compile_options(_core PRIVATE -Wall -Wextra -Werror)
install(TARGETS _core LIBRARY DESTINATION legofn COMPONENT python)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/sensors/ DESTINATION legofn/presets COMPONENT python
        FILES_MATCHING PATTERN "*.yaml")
