cmake_minimum_required(VERSION 3.25)
project(mpsflow LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# The CPU backend is compiled by the host compiler with OpenMP (never through nvcc).
nanobind_add_module(_core NB_STATIC cpp/bind/module.cpp cpp/bind/cpu_solver.cpp)
target_include_directories(_core PRIVATE cpp)
target_link_libraries(_core PRIVATE OpenMP::OpenMP_CXX)
target_compile_options(_core PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-O3 -fno-math-errno -Wall -Wextra>)

include(cmake/cuda_backend.cmake)

install(TARGETS _core LIBRARY DESTINATION mpsflow)
