cmake_minimum_required(VERSION 3.22)
project(legofn VERSION 0.1.0 LANGUAGES CXX)

option(LEGOFN_BUILD_TESTS "Build the C++ unit tests" ON)
option(LEGOFN_BUILD_PYTHON "Build the Python bindings (legofn._core)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_subdirectory(cpp)

if(LEGOFN_BUILD_PYTHON)
  add_subdirectory(python/bindings)
endif()
