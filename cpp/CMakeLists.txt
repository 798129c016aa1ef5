include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenMP REQUIRED)

# One folder per stage of the paper (src/<stage>/, include/legofn/<stage>/); the glob keeps the
# list in one place. The orchard simulator is a library of its own: only the bindings and the
# tests link it, a robot's build never does.
file(GLOB LEGOFN_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
list(FILTER LEGOFN_CORE_SOURCES EXCLUDE REGEX "/src/sim/")
add_library(legofn_core STATIC ${LEGOFN_CORE_SOURCES})
add_library(legofn::core ALIAS legofn_core)
set_target_properties(legofn_core PROPERTIES EXPORT_NAME core OUTPUT_NAME legofn_core)
target_include_directories(legofn_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The version is project(legofn VERSION ...), the one place it is written.
target_compile_definitions(legofn_core PRIVATE LEGOFN_VERSION="${PROJECT_VERSION}")
# Private headers (util/parallel.hpp, odometry/solver.hpp, ...) stay in src/.
target_include_directories(legofn_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(legofn_core PUBLIC Eigen3::Eigen nanoflann::nanoflann Ceres::ceres
                                         OpenMP::OpenMP_CXX)
target_compile_features(legofn_core PUBLIC cxx_std_17)
target_compile_options(legofn_core PRIVATE -Wall -Wextra -Wpedantic -Werror
                                           $<$<CONFIG:Release>:-O3>)

file(GLOB LEGOFN_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/sim/*.cpp)
add_library(legofn_sim STATIC ${LEGOFN_SIM_SOURCES})
add_library(legofn::sim ALIAS legofn_sim)
target_link_libraries(legofn_sim PUBLIC legofn_core)
target_include_directories(legofn_sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(legofn_sim PRIVATE -Wall -Wextra -Wpedantic -Werror
                                          $<$<CONFIG:Release>:-O3>)
# The floor repeats the numpy model's arithmetic (realism.py) so that its grass hashes see the
# same points bit for bit: no fused multiply-adds, which round differently.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/sim/floor.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

install(TARGETS legofn_core EXPORT legofnTargets COMPONENT core
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/legofn DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT core
        PATTERN sim EXCLUDE)
install(EXPORT legofnTargets NAMESPACE legofn:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/legofn
        COMPONENT core)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/legofnConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/legofnConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/legofn)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/legofnConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/legofnConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/legofnConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/legofn COMPONENT core)

if(LEGOFN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
