include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenMP REQUIRED)

# Every stage is one .cpp in src/; the glob keeps the list in one place.
file(GLOB LEGOFN_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(legofn_core STATIC ${LEGOFN_CORE_SOURCES})
add_library(legofn::core ALIAS legofn_core)
set_target_properties(legofn_core PROPERTIES EXPORT_NAME core OUTPUT_NAME legofn_core)
target_include_directories(legofn_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(legofn_core PUBLIC Eigen3::Eigen nanoflann::nanoflann Ceres::ceres
                                         OpenMP::OpenMP_CXX)
target_compile_features(legofn_core PUBLIC cxx_std_17)
target_compile_options(legofn_core PRIVATE -Wall -Wextra -Wpedantic -Werror
                                           $<$<CONFIG:Release>:-O3>)

install(TARGETS legofn_core EXPORT legofnTargets COMPONENT core
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/legofn DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT core)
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
