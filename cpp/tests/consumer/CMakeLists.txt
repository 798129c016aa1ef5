# A downstream project: proves that an installed legofn is found and linked with find_package.
cmake_minimum_required(VERSION 3.22)
project(legofn_consumer LANGUAGES CXX)
find_package(legofn 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE legofn::core)
