find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB LEGOFN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(legofn_tests ${LEGOFN_TEST_SOURCES})
target_link_libraries(legofn_tests PRIVATE legofn::core legofn::sim GTest::gtest GTest::gtest_main)
target_compile_options(legofn_tests PRIVATE -Wall -Wextra -Werror)
gtest_discover_tests(legofn_tests DISCOVERY_TIMEOUT 60)
# The tests also check internals (registration/optimizer.hpp, ...), which stay in src/.
target_include_directories(legofn_tests PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
