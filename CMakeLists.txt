cmake_minimum_required(VERSION 3.21)
project(mimic VERSION 0.1.0 LANGUAGES CXX)

# Mimic: a C++17 core (native/), a thin pybind11 module over it, GoogleTest tests, and the
# assembled Blender add-on folder (build/mimic) that holds addon/, operators/ and the module.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MIMIC_BUILD_TESTS "Build the GoogleTest tests" ON)
option(MIMIC_BUILD_PYTHON "Build the Python module and assemble the add-on" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
find_package(OpenSubdiv 3.4 MODULE REQUIRED)
find_package(nanoflann REQUIRED)
find_package(embree 3 REQUIRED)
find_package(CHOLMOD MODULE REQUIRED)
find_package(OpenMP REQUIRED)

add_subdirectory(native)

if(MIMIC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests/native)
  add_subdirectory(bench/native)
endif()

if(MIMIC_BUILD_PYTHON)
  # Blender runs the system interpreter; the module is built once for it (CPython 3.11 ABI).
  if(NOT DEFINED Python_EXECUTABLE)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python 3.11 EXACT REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  # The assembled add-on: one folder Blender can install, and that plain Python imports as `mimic`.
  set(MIMIC_ADDON_DIR ${CMAKE_BINARY_DIR}/mimic)
  add_subdirectory(native/python)
  include(cmake/addon.cmake)
endif()
